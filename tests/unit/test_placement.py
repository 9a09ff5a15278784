"""Pattern placement for the wind (landing/placement.py) and the planning-time switches of
make_config (R_min from the estimate, side, final length), hand-derived."""

from __future__ import annotations

import math

import pytest

from crosswind.guidance.controller import WindFeatures, make_config
from crosswind.guidance.features import plan_summary
from crosswind.guidance.follow import VFGains
from crosswind.guidance.geometry import GuidanceError
from crosswind.guidance.landing.pattern import PatternMode
from crosswind.guidance.landing.placement import (
    CRAB_WAYPOINTS,
    MAX_EXTENSION_M,
    crab_speeds,
    crosswind_right_mps,
    extend_final,
    final_shortfall_m,
    mirror_spec,
    pattern_side,
    settling_distance_m,
    shallow_final,
    side_for_wind,
)
from crosswind.guidance.landing.spec import (
    AircraftLimits,
    LandingSpec,
    spec_from_runway,
)
from crosswind.guidance.primitives import Helix, Line
from crosswind.guidance.wind import WindEstimate, WindSource

LIMITS = AircraftLimits()  # 20 deg bank, 8 m/s max wind, 40 m floor
PAPER = VFGains()


def wind(n: float, e: float, valid: bool = True) -> WindEstimate:
    return WindEstimate(n, e, valid, WindSource.ESTIMATOR)


def test_mirror_moves_the_circuit_across_the_centreline_and_keeps_the_final(
        spec: LandingSpec) -> None:
    m = mirror_spec(spec)
    assert m.wp("C").position_ned == (300.0, -250.0, spec.wp("C").position_ned[2])
    assert m.wp("D").position_ned == (-100.0, -250.0, spec.wp("D").position_ned[2])
    for name in "AEFGHIJ":
        assert m.wp(name).position_ned == spec.wp(name).position_ned
    assert (pattern_side(spec), pattern_side(m)) == (1, -1)
    assert mirror_spec(m).waypoints == spec.waypoints


def test_the_circuit_goes_to_the_side_the_crosswind_blows_towards(spec: LandingSpec) -> None:
    assert side_for_wind(spec, wind(0.0, 3.0)) == 1  # blowing east = right of a north runway
    assert side_for_wind(spec, wind(0.0, -3.0)) == -1
    assert side_for_wind(mirror_spec(spec), wind(0.0, 3.0)) == 1
    # Too little crosswind, a pure headwind or an invalid estimate: the configured side.
    assert side_for_wind(mirror_spec(spec), wind(5.0, 0.9)) == -1
    assert side_for_wind(mirror_spec(spec), wind(0.0, 5.0, valid=False)) == -1
    assert side_for_wind(spec, None) == 1


def test_crosswind_component_follows_the_runway_heading() -> None:
    east_runway = spec_from_runway((0.0, 0.0), math.pi / 2)
    # Runway heading east: its right is south, so a wind blowing south (north -5) is +5; the
    # circuit goes south (right) for it, north (left) for a wind blowing north.
    assert crosswind_right_mps(east_runway, wind(-5.0, 0.0)) == pytest.approx(5.0)
    assert crosswind_right_mps(east_runway, wind(0.0, 5.0)) == pytest.approx(0.0)
    assert side_for_wind(east_runway, wind(-5.0, 0.0)) == 1
    assert side_for_wind(east_runway, wind(5.0, 0.0)) == -1
    left = spec_from_runway((0.0, 0.0), math.pi / 2, side=-1)
    right = spec_from_runway((0.0, 0.0), math.pi / 2, side=1)
    for a, b in zip(mirror_spec(left).waypoints, right.waypoints, strict=True):
        assert a.position_ned == pytest.approx(b.position_ned, abs=1e-9)


def test_settling_distance_is_the_slow_pole_of_the_line_loop() -> None:
    # a = (pi/6)(2/pi)(0.1/13) = 1/390, V a / tau = 1/30: slow pole (1 - sqrt(1 - 4/30))/2
    # = 0.034525 /s; 8.85 m -> 3 m takes ln(2.95) / 0.034525 = 31.3 s = 407 m at 13 m/s.
    slow = 0.5 * (1.0 - math.sqrt(1.0 - 4.0 / 30.0))
    expected = 13.0 * math.log(8.85 / 3.0) / slow
    assert settling_distance_m(8.85, 3.0, 13.0, 13.0, PAPER, 1.0) == pytest.approx(expected)
    assert settling_distance_m(2.0, 3.0, 13.0, 13.0, PAPER, 1.0) == 0.0


def test_no_extension_with_feedforward_and_d_e_moved_back_without(spec: LandingSpec) -> None:
    # Feed-forward: 1 m exit error, already within half the 6 m window.
    assert final_shortfall_m(spec, 24.0, 124.0, wind(0.0, 3.0), PAPER, 1.0, True, 8.0) == 0.0
    short = final_shortfall_m(spec, 24.0, 124.0, wind(0.0, 3.0), PAPER, 1.0, False, 8.0)
    assert short > 0.0
    longer = extend_final(spec, 120.0)
    assert longer.wp("D").position_ned[:2] == (-220.0, 250.0)
    assert longer.wp("E").position_ned[:2] == (-220.0, 0.0)
    assert [w.position_ned for w in longer.waypoints if w.name not in "DE"] == \
        [w.position_ned for w in spec.waypoints if w.name not in "DE"]
    capped = extend_final(spec, 10_000.0)
    assert capped.wp("E").position_ned[0] == -100.0 - MAX_EXTENSION_M


def test_every_switch_off_plans_the_paper_pattern_whatever_the_wind(spec: LandingSpec) -> None:
    base = make_config(spec, LIMITS)
    windy = make_config(spec, LIMITS, features=WindFeatures(), wind=wind(0.0, -7.0))
    assert windy.pattern == base.pattern


def test_wind_radius_uses_the_valid_estimate_else_the_configured_max(spec: LandingSpec) -> None:
    # Eq. (12) at 13 + 3 m/s and 20 deg: 16^2 / (g tan 20) = 71.7 m (above the 40 m floor).
    f = WindFeatures(wind_radius=True)
    cfg = make_config(spec, LIMITS, features=f, wind=wind(0.0, 3.0))
    assert cfg.pattern.min_radius.eq12_m == pytest.approx(16.0**2 / (9.80665 * math.tan(
        math.radians(20.0))))
    invalid = make_config(spec, LIMITS, features=f, wind=wind(0.0, 3.0, valid=False))
    assert invalid.pattern == make_config(spec, LIMITS).pattern  # 13 + 8 m/s
    assert cfg.max_bank_rad == LIMITS.max_bank_rad


def test_place_for_wind_mirrors_and_lengthens_when_needed(spec: LandingSpec) -> None:
    f = WindFeatures(place_for_wind=True)
    cfg = make_config(spec, LIMITS, features=f, wind=wind(0.0, -7.0))
    p = cfg.pattern
    assert pattern_side(p.spec) == -1
    assert p.spec.wp("E").position_ned[0] < spec.wp("E").position_ned[0]
    with_ff = make_config(spec, LIMITS, features=WindFeatures(place_for_wind=True,
                                                              feedforward=True),
                          wind=wind(0.0, -7.0))
    assert with_ff.pattern.spec.wp("E").position_ned == mirror_spec(spec).wp("E").position_ned


def glide_deg(spec: LandingSpec, a: str, b: str) -> float:
    """Descent angle from waypoint a to b (deg)."""
    drop = spec.wp(a).altitude_m - spec.wp(b).altitude_m
    return math.degrees(math.atan2(drop, spec.distance_m(a, b)))


def test_shallow_final_moves_f_then_e_and_d_back_to_the_limit(spec: LandingSpec) -> None:
    # Table 6: E-F 20 m over 150 m (7.6 deg), F-G 15 m over 130 m (6.6 deg). At 4 deg F moves
    # to 15 / tan 4 = 214.5 m before G and E a further 20 / tan 4 = 286.0 m back.
    s = shallow_final(spec, math.radians(4.0))
    g_n = spec.wp("G").position_ned[0]
    assert s.wp("F").position_ned[0] == pytest.approx(g_n - 15.0 / math.tan(math.radians(4.0)))
    assert s.wp("E").position_ned[0] == pytest.approx(
        g_n - 35.0 / math.tan(math.radians(4.0)))
    assert (glide_deg(s, "E", "F"), glide_deg(s, "F", "G")) == pytest.approx((4.0, 4.0))
    # D moves with E (the base leg keeps its shape); heights, G and the rest stay.
    d_shift = s.wp("D").position_ned[0] - spec.wp("D").position_ned[0]
    assert d_shift == pytest.approx(s.wp("E").position_ned[0] - spec.wp("E").position_ned[0])
    assert s.wp("D").position_ned[1:] == spec.wp("D").position_ned[1:]
    for name in "ABCGHIJ":
        assert s.wp(name) == spec.wp(name)
    for name in "DEF":
        assert s.wp(name).altitude_m == spec.wp(name).altitude_m


def test_shallow_final_moves_only_the_legs_that_are_too_steep(spec: LandingSpec) -> None:
    assert shallow_final(spec, math.radians(8.0)) is spec  # both legs already shallower
    s = shallow_final(spec, math.radians(7.0))  # F-G (6.6 deg) stays, E-F (7.6 deg) moves
    assert s.wp("F") == spec.wp("F")
    assert glide_deg(s, "E", "F") == pytest.approx(7.0)


@pytest.mark.parametrize("bad_deg", [0.0, -2.0, 30.0, float("nan")])
def test_shallow_final_refuses_a_limit_outside_0_30_deg(spec: LandingSpec, bad_deg: float) -> None:
    with pytest.raises(GuidanceError, match="max_glide"):
        shallow_final(spec, math.radians(bad_deg))
    with pytest.raises(GuidanceError, match="max_final_glide_rad"):
        WindFeatures(max_final_glide_rad=math.radians(bad_deg) if bad_deg else -0.1)


@pytest.mark.parametrize("mode", [PatternMode.STRAIGHT, PatternMode.HELIX, PatternMode.LL])
def test_glide_limit_plans_no_leg_to_g_steeper_than_it(spec: LandingSpec,
                                                      mode: PatternMode) -> None:
    limit = math.radians(4.0)
    cfg = make_config(spec, LIMITS, mode, features=WindFeatures(max_final_glide_rad=limit))
    p = cfg.pattern
    assert p.spec.wp("E").position_ned[0] < spec.wp("E").position_ned[0]
    steepest = 0.0
    for leg in p.legs[:p.gate_index + 1]:
        prim = leg.primitive
        if isinstance(prim, Line):
            qn, qe, qd = prim.direction
            steepest = max(steepest, math.atan2(qd, math.hypot(qn, qe)))
        elif isinstance(prim, Helix):
            steepest = max(steepest, -prim.path_angle_rad, prim.path_angle_rad)
    assert steepest <= limit + 1e-9
    paper = make_config(spec, LIMITS, mode).pattern
    assert paper.legs[paper.gate_index].primitive != p.legs[p.gate_index].primitive


@pytest.mark.parametrize("mode", [PatternMode.STRAIGHT, PatternMode.LL])
def test_glide_crosswind_threshold_keeps_the_paper_final_in_light_or_unknown_wind(
        spec: LandingSpec, mode: PatternMode) -> None:
    f = WindFeatures(max_final_glide_rad=math.radians(4.0), glide_min_crosswind_mps=4.5)
    paper = make_config(spec, LIMITS, mode).pattern
    shallow = make_config(spec, LIMITS, mode,
                          features=WindFeatures(max_final_glide_rad=math.radians(4.0))).pattern
    assert shallow.spec.wp("F") != paper.spec.wp("F")
    # 4 m/s across the north runway, a 6 m/s headwind (no crosswind), an invalid estimate,
    # none at all: the spec's own final; 5 m/s across (either side): the shallow one.
    for w in (wind(0.0, 4.0), wind(-6.0, 0.0), wind(0.0, 6.0, valid=False), None):
        assert make_config(spec, LIMITS, mode, features=f, wind=w).pattern == paper
    for w in (wind(0.0, 5.0), wind(0.0, -5.0)):
        assert make_config(spec, LIMITS, mode, features=f, wind=w).pattern.spec.wp("F") == \
            shallow.spec.wp("F")
    with pytest.raises(GuidanceError, match="glide_min_crosswind_mps"):
        WindFeatures(glide_min_crosswind_mps=-1.0)


def test_crab_speeds_raise_e_f_g_to_the_crosswind_over_sin_max_crab(spec: LandingSpec) -> None:
    # 8 m/s from the west across a north runway, 40 deg: 8 / sin 40 = 12.45 m/s; E and F fly
    # 12, G 11 in Table 6, so all three rise; the airspeed limit caps the floor.
    s = crab_speeds(spec, wind(0.0, 8.0), math.radians(40.0), 18.0)
    for name in CRAB_WAYPOINTS:
        assert s.wp(name).airspeed_mps == pytest.approx(8.0 / math.sin(math.radians(40.0)))
    for name in "ABCDHIJ":
        assert s.wp(name) == spec.wp(name)
    assert s.wp("G").position_ned == spec.wp("G").position_ned
    capped = crab_speeds(spec, wind(0.0, -8.0), math.radians(20.0), 15.0)
    assert [capped.wp(n).airspeed_mps for n in CRAB_WAYPOINTS] == [15.0, 15.0, 15.0]


def test_crab_speeds_leave_the_pattern_alone_in_light_or_unknown_wind(spec: LandingSpec) -> None:
    limit = math.radians(40.0)
    assert crab_speeds(spec, wind(0.0, 5.0), limit, 18.0) is spec  # 7.8 m/s < 11 at G
    assert crab_speeds(spec, wind(12.0, 0.0), limit, 18.0) is spec  # a headwind: no crab
    assert crab_speeds(spec, wind(0.0, 8.0, valid=False), limit, 18.0) is spec
    assert crab_speeds(spec, None, limit, 18.0) is spec
    with pytest.raises(GuidanceError, match="max_crab"):
        crab_speeds(spec, wind(0.0, 8.0), 0.0, 18.0)


def test_the_crab_limit_reaches_the_plan_and_the_window_reference(spec: LandingSpec) -> None:
    f = WindFeatures(max_crab_rad=math.radians(40.0))
    cfg = make_config(spec, LIMITS, PatternMode.LL, features=f, wind=wind(0.0, 8.0))
    g = cfg.pattern.legs[cfg.pattern.gate_index].primitive
    assert g.airspeed_mps == pytest.approx(8.0 / math.sin(math.radians(40.0)))
    assert cfg.pattern.spec.wp("G").airspeed_mps == pytest.approx(g.airspeed_mps)
    calm = make_config(spec, LIMITS, PatternMode.LL, features=f, wind=wind(0.0, 2.0))
    assert calm.pattern == make_config(spec, LIMITS, PatternMode.LL).pattern


def test_the_plan_summary_says_what_the_planning_wind_chose(spec: LandingSpec) -> None:
    # The eighth-round set: shallow final from 4.5 m/s across, balk slope below 1.5 m/s.
    f = WindFeatures(max_final_glide_rad=math.radians(4.0), glide_min_crosswind_mps=4.5,
                     balk_roll_rad=math.radians(4.0), balk_roll_per_m=math.radians(0.5),
                     balk_slope_max_crosswind_mps=1.5)

    def summary(w: WindEstimate | None) -> str:
        c = make_config(spec, LIMITS, PatternMode.LL, features=f, wind=w)
        return plan_summary(c.features, c.planning_crosswind_mps, c.shallow_final)

    # Blowing east across the north runway: from the left (west).
    assert summary(wind(0.0, 1.0)) == ("planning crosswind 1.0 m/s from the left, the configured "
                                       "final (glide limit not applied), balk limit 4.0 deg + "
                                       "0.5 deg/m")
    assert summary(wind(0.0, -5.0)) == ("planning crosswind 5.0 m/s from the right, final no "
                                        "steeper than 4.0 deg, balk limit 4.0 deg flat")
    assert summary(wind(0.0, 1.0, valid=False)) == (
        "no valid wind estimate at planning, the configured final (glide limit not applied), "
        "balk limit 4.0 deg flat")
    paper = make_config(spec, LIMITS, PatternMode.LL)
    assert plan_summary(paper.features, paper.planning_crosswind_mps, paper.shallow_final) == \
        "no valid wind estimate at planning"
    # The trochoidal entry needs the valid estimate too.
    air = WindFeatures(trochoidal=True)
    assert plan_summary(air, 2.0, False) == ("planning crosswind 2.0 m/s from the left, entry "
                                             "and go-around in the air mass")
    assert plan_summary(air, None, False) == ("no valid wind estimate at planning, entry and "
                                              "go-around over the ground")
