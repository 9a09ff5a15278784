"""Pattern generator (section 4.2, Fig. 18) and flare (eq. 22) on the paper's Table 6."""

from __future__ import annotations

import itertools
import math

import pytest

from crosswind.guidance.dubins import Pose2D, shortest_path
from crosswind.guidance.landing.entry import entry_legs
from crosswind.guidance.landing.flare import FlareError, flare_path_angle, make_flare
from crosswind.guidance.landing.pattern import (
    LandingPattern,
    PatternCase,
    PatternError,
    PatternMode,
    build_pattern,
    d_ef,
    min_radius,
    radius_ranges,
)
from crosswind.guidance.landing.sample import sample_pattern
from crosswind.guidance.landing.spec import AircraftLimits, LandingSpec
from crosswind.guidance.primitives import Helix, Line, Orbit, Primitive
from crosswind.guidance.state import AircraftState

LIMITS = AircraftLimits()  # config/aircraft.yaml: 20 deg bank, 8 m/s wind, 40 m floor
TAN20 = math.tan(math.radians(20.0))


# --- eq. (12), (14), (21) ------------------------------------------------------------------


def test_min_radius_eq12_at_worst_ground_speed(spec: LandingSpec) -> None:
    r = min_radius(spec, LIMITS)
    # V_g = 13 m/s (fastest pattern airspeed) + 8 m/s wind = 21 m/s.
    assert r.ground_speed_mps == pytest.approx(21.0)
    assert r.radius_m == pytest.approx(21.0**2 / (9.80665 * TAN20))
    assert r.radius_m == pytest.approx(123.55, abs=0.01)


def test_min_radius_floor_binds_in_calm_air(spec: LandingSpec) -> None:
    r = min_radius(spec, AircraftLimits(max_wind_mps=0.0, min_turn_radius_m=60.0))
    assert r.eq12_m == pytest.approx(13.0**2 / (9.80665 * TAN20))  # 47.3 m
    assert r.radius_m == 60.0


def test_case1_range_eq14_on_table6(spec: LandingSpec) -> None:
    case1, _ = radius_ranges(spec, LIMITS)
    labels = {b.label: b.value_m for b in case1.upper}
    assert labels["sqrt(l_DE^2 + h_EF^2)"] == pytest.approx(math.hypot(250.0, 20.0))  # 250.8
    assert case1.low.value_m == pytest.approx(125.0)  # l_DE / 2
    # The 90 deg helix at E is tangent to DE R before E: D' stays on DE while R <= 250 m.
    assert case1.high.value_m == pytest.approx(250.0)
    assert case1.feasible


def test_case2_range_eq21_on_table6(spec: LandingSpec) -> None:
    _, case2 = radius_ranges(spec, LIMITS)
    assert case2.high.value_m == pytest.approx(125.0)  # l_DE / 2 (B-C is 250 m too)
    assert case2.low.label == "R_min"
    assert case2.low.value_m == pytest.approx(123.55, abs=0.01)
    assert case2.feasible


def test_d_ef_is_the_radius_where_the_helix_reaches_the_glide_limit(spec: LandingSpec) -> None:
    # Helix over a quarter turn from h_E = 50 m to the F-G line at R past E:
    # 20 - (150 - R) * 15/130 <= R * (pi/2) tan(10 deg)  =>  R >= 2.692 / 0.1616.
    s = 15.0 / 130.0
    expected = (20.0 - 150.0 * s) / (0.5 * math.pi * math.tan(math.radians(10.0)) - s)
    assert d_ef(spec, LIMITS) == pytest.approx(expected)
    assert d_ef(spec, LIMITS) == pytest.approx(16.66, abs=0.01)
    agile = AircraftLimits(max_wind_mps=0.0, min_turn_radius_m=0.0,
                           max_bank_rad=math.radians(60.0))  # R_min 9.9 m: d_EF binds
    p = build_pattern(spec, agile, PatternMode.LL, radius_m=expected)
    helix = p.legs[p.approach_index].primitive
    assert isinstance(helix, Helix)
    assert helix.path_angle_rad == pytest.approx(-math.radians(10.0))


def test_auto_picks_ll_at_r_min_when_it_fits(spec: LandingSpec) -> None:
    p = build_pattern(spec, LIMITS, PatternMode.AUTO)
    assert p.case is PatternCase.LL
    assert p.radius_m == pytest.approx(123.55, abs=0.01)


def test_auto_with_a_radius_follows_the_l_de_half_rule(spec: LandingSpec) -> None:
    assert build_pattern(spec, LIMITS, PatternMode.AUTO, 124.0).case is PatternCase.LL
    assert build_pattern(spec, LIMITS, PatternMode.AUTO, 125.0).case is PatternCase.HELIX
    assert build_pattern(spec, LIMITS, PatternMode.AUTO, 200.0).case is PatternCase.HELIX


def test_ll_infeasible_message_names_constraint_and_shortfall(spec: LandingSpec) -> None:
    windy = AircraftLimits(max_wind_mps=12.0)  # V_g 25 m/s: R_min = 625 / (g tan 20) = 175.1 m
    with pytest.raises(PatternError) as err:
        build_pattern(spec, windy, PatternMode.LL)
    assert str(err.value) == ("CASE 2 needs R <= l_DE/2 = 125.0 m but R_min = 175.1 m at ground "
                              "speed 25.0 m/s, bank 20 deg: short by 50.1 m")
    # AUTO falls back to the single helix, whose range starts at R_min.
    p = build_pattern(spec, windy, PatternMode.AUTO)
    assert p.case is PatternCase.HELIX
    assert p.radius_m == pytest.approx(625.0 / (9.80665 * TAN20))


def test_radius_outside_the_requested_case_is_refused(spec: LandingSpec) -> None:
    with pytest.raises(PatternError, match=r"CASE 1 needs R >= l_DE/2 = 125.0 m, got R = 100.0 m:"
                                           r" short by 25.0 m"):
        build_pattern(spec, LIMITS, PatternMode.HELIX, 100.0)
    with pytest.raises(PatternError, match=r"CASE 2 needs R <= .* = 125.0 m, got R = 130.0 m: "
                                           r"over by 5.0 m"):
        build_pattern(spec, LIMITS, PatternMode.LL, 130.0)
    with pytest.raises(PatternError, match=r"CASE 1 needs R <= .*D' on DE.* = 250.0 m"):
        build_pattern(spec, LIMITS, PatternMode.HELIX, 250.5)


def test_no_feasible_pattern_at_all(spec: LandingSpec) -> None:
    with pytest.raises(PatternError, match=r"no feasible pattern: CASE 2 needs .*; CASE 1 needs"):
        build_pattern(spec, AircraftLimits(max_wind_mps=25.0), PatternMode.AUTO)


# --- leg geometry ---------------------------------------------------------------------------


def _course_at(prim: Primitive, p: tuple[float, float, float]) -> float:
    """Path course of a primitive at a point on it, from the primitive alone."""
    if isinstance(prim, Line):
        return prim.course_rad
    c = (prim.centre[0], prim.centre[1]) if isinstance(prim, Orbit) else prim.centre_ne
    return math.atan2(p[1] - c[1], p[0] - c[0]) + prim.direction * 0.5 * math.pi


def _off_path(prim: Primitive, p: tuple[float, float, float]) -> float:
    """Horizontal distance of p from the primitive's path."""
    if isinstance(prim, Line):
        q = prim.direction
        h = math.hypot(q[0], q[1])
        return abs(-q[1] / h * (p[0] - prim.origin[0]) + q[0] / h * (p[1] - prim.origin[1]))
    c = (prim.centre[0], prim.centre[1]) if isinstance(prim, Orbit) else prim.centre_ne
    return abs(math.hypot(p[0] - c[0], p[1] - c[1]) - prim.radius_m)


def _altitude_of(prim: Primitive, p: tuple[float, float, float], at_start: bool) -> float:
    if isinstance(prim, Line):  # eq. (4): the line's height at p's along-track position
        q = prim.direction
        h = math.hypot(q[0], q[1])
        s = ((p[0] - prim.origin[0]) * q[0] + (p[1] - prim.origin[1]) * q[1]) / h
        return -prim.origin[2] + s * (-q[2] / h)
    if isinstance(prim, Orbit):
        return prim.altitude_m
    return prim.altitude_at(0.0) if at_start else prim.altitude_at(0.5 * math.pi)


PATTERNS = {
    "straight": (PatternMode.STRAIGHT, None),
    "helix R=125": (PatternMode.HELIX, 125.0),
    "helix R=200": (PatternMode.HELIX, 200.0),
    "ll R=R_min": (PatternMode.LL, None),
    "ll R=125": (PatternMode.LL, 125.0),
}
# Junctions where the pattern keeps the paper's sharp corner (the turn is 90 deg there).
SHARP = {
    "straight": {("A-B", "B-C"), ("B-C", "C-D"), ("C-D", "D-E"), ("D-E", "E-F")},
    "helix R=125": {("A-B", "B-C"), ("B-C", "C-D"), ("C-D", "D-E")},
    "helix R=200": {("A-B", "B-C"), ("B-C", "C-D"), ("C-D", "D-E")},
    "ll R=R_min": set(),
    "ll R=125": set(),
}


@pytest.mark.parametrize("key", sorted(PATTERNS))
def test_every_leg_pair_is_continuous_and_tangent_where_filleted(
    spec: LandingSpec, key: str
) -> None:
    mode, radius = PATTERNS[key]
    p = build_pattern(spec, LIMITS, mode, radius)
    assert p.segments[0].start == spec.wp("A").position_ned
    for (l0, s0), (l1, s1) in zip(zip(p.legs, p.segments, strict=True),
                                  zip(p.legs[1:], p.segments[1:], strict=True), strict=False):
        j = s0.end
        assert s1.start == pytest.approx(j, abs=1e-9), (l0.name, l1.name)
        # The junction lies on both primitives (horizontally), at the same height.
        assert _off_path(l0.primitive, j) == pytest.approx(0.0, abs=1e-6), l0.name
        assert _off_path(l1.primitive, j) == pytest.approx(0.0, abs=1e-6), l1.name
        if l1.name != "flare I-J":  # the flare leg's height comes from the flare curve
            assert _altitude_of(l0.primitive, j, False) == pytest.approx(
                _altitude_of(l1.primitive, j, True), abs=1e-6), (l0.name, l1.name)
        jump = abs(math.remainder(_course_at(l1.primitive, j) - _course_at(l0.primitive, j),
                                  2 * math.pi))
        if (l0.name, l1.name) in SHARP[key]:
            assert jump == pytest.approx(0.5 * math.pi), (l0.name, l1.name)
        else:
            assert jump == pytest.approx(0.0, abs=1e-9), (l0.name, l1.name)
        # The exit plane of each leg passes through its end point.
        assert l0.exit_plane is not None
        assert l0.exit_plane.signed_distance(j) == pytest.approx(0.0, abs=1e-9)


def test_ll_arcs_are_quarter_circles_tangent_to_both_legs(spec: LandingSpec) -> None:
    r = 120.0
    p = build_pattern(spec, AircraftLimits(max_wind_mps=0.0), PatternMode.LL, r)
    arcs = {leg.name: leg.primitive for leg in p.legs if isinstance(leg.primitive, Orbit)}
    # Right-hand (clockwise) turns: centres inside the rectangle, R from both adjacent legs.
    expected = {"arc B": (300.0 - r, r), "arc C": (300.0 - r, 250.0 - r),
                "arc D": (-100.0 + r, 250.0 - r)}
    assert sorted(arcs) == sorted(expected)
    for name, centre in expected.items():
        arc = arcs[name]
        assert (arc.centre[0], arc.centre[1]) == pytest.approx(centre)
        assert arc.radius_m == r
        assert arc.direction == 1
        assert arc.altitude_m == pytest.approx(50.0)
    seg = {s.name: s for s in p.segments}
    assert seg["arc B"].length_m == pytest.approx(0.5 * math.pi * r)
    assert seg["arc B"].start[:2] == pytest.approx((300.0 - r, 0.0))
    assert seg["arc B"].end[:2] == pytest.approx((300.0, r))


def test_helix_is_tangent_to_de_at_d_prime_and_to_the_approach_at_f_prime(
    spec: LandingSpec,
) -> None:
    r = 125.0
    p = build_pattern(spec, LIMITS, PatternMode.HELIX, r)
    leg = p.legs[p.approach_index]
    assert leg.name == "helix E-F"
    helix = leg.primitive
    assert isinstance(helix, Helix)
    assert helix.centre_ne == pytest.approx((-100.0 + r, r))
    # D' on DE, R before E; F' on EF, R past E; the helix meets the F-G line there.
    h_f_prime = 30.0 + (150.0 - r) * 15.0 / 130.0
    assert helix.point_at(0.0) == pytest.approx((-100.0, r, -50.0))
    assert helix.point_at(0.5 * math.pi) == pytest.approx((-100.0 + r, 0.0, -h_f_prime))
    assert helix.path_angle_rad == pytest.approx(-math.atan((50.0 - h_f_prime) / (0.5 * math.pi
                                                                                  * r)))
    assert p.segments[p.approach_index].length_m == pytest.approx(
        math.hypot(0.5 * math.pi * r, 50.0 - h_f_prime))


def test_helix_larger_than_l_ef_ends_past_f_on_the_approach_line(spec: LandingSpec) -> None:
    p = build_pattern(spec, LIMITS, PatternMode.HELIX, 200.0)
    end = p.segments[p.approach_index].end
    assert end == pytest.approx((100.0, 0.0, -(30.0 - 50.0 * 15.0 / 130.0)))


def test_straight_pattern_is_the_acceptance_distance_baseline(spec: LandingSpec) -> None:
    p = build_pattern(spec, LIMITS, PatternMode.STRAIGHT, acceptance_radius_m=25.0)
    assert p.case is PatternCase.STRAIGHT and p.radius_m is None
    names = [leg.name for leg in p.legs]
    assert names == ["A-B", "B-C", "C-D", "D-E", "E-F", "approach F-G", "short approach G-H",
                     "final H-I", "flare I-J"]
    for leg in p.legs[:5]:
        assert leg.acceptance_radius_m == 25.0
    for leg in p.legs[5:]:
        assert leg.target is None  # the window gate and the glides switch by half-plane only
    hand = (math.hypot(300, 20) + 250 + 400 + 250 + math.hypot(150, 20) + math.hypot(130, 15)
            + math.hypot(70, 5) + math.hypot(50, 7) + math.hypot(100, 3))
    assert p.length_m == pytest.approx(hand)


def test_gate_and_phase_indices(spec: LandingSpec) -> None:
    for mode in (PatternMode.STRAIGHT, PatternMode.HELIX, PatternMode.LL):
        p = build_pattern(spec, LIMITS, mode)
        assert p.legs[p.gate_index].name == "approach F-G"
        gate = p.legs[p.gate_index].exit_plane
        assert gate is not None
        assert gate.point == spec.wp("G").position_ned
        assert p.legs[p.approach_index].name in ("E-F", "helix E-F")
        assert p.legs[p.flare_index].name == "flare I-J"
    ll = build_pattern(spec, LIMITS, PatternMode.LL)
    assert [leg.name for leg in ll.legs][:8] == ["A-B", "arc B", "B-C", "arc C", "C-D", "arc D",
                                                 "D-E", "helix E-F"]


def test_airspeed_per_leg_comes_from_the_waypoints(spec: LandingSpec) -> None:
    p = build_pattern(spec, LIMITS, PatternMode.LL)
    v = {leg.name: leg.primitive.airspeed_mps for leg in p.legs}
    assert v["approach F-G"] == 11.0 and v["short approach G-H"] == 9.5
    assert v["flare I-J"] == 7.0 and v["arc B"] == 13.0 and v["helix E-F"] == 12.0


def test_sampled_path_starts_at_a_and_ends_at_j(spec: LandingSpec) -> None:
    p = build_pattern(spec, LIMITS, PatternMode.LL)
    pts = sample_pattern(p, 10.0)
    assert (pts[0].north, pts[0].east, pts[0].altitude_m) == pytest.approx((0.0, 0.0, 30.0))
    assert (pts[-1].north, pts[-1].east, pts[-1].altitude_m) == pytest.approx((400.0, 0.0, 0.0))
    steps = [math.hypot(b.north - a.north, b.east - a.east) for a, b in itertools.pairwise(pts)]
    assert max(steps) <= 10.0 + 1e-9


def test_summary_lists_case_ranges_and_legs(spec: LandingSpec) -> None:
    text = build_pattern(spec, LIMITS, PatternMode.LL).summary()
    assert "CASE 2 (ll), radius 123.6 m" in text
    assert "R_min (eq. 12) = 123.6 m at ground speed 21.0 m/s, bank 20 deg" in text
    assert "helix E-F" in text and "CASE 1 range: [125.0" in text


# --- entry (Dubins) ------------------------------------------------------------------------


def _state(n: float, e: float, course: float) -> AircraftState:
    return AircraftState(0.0, (n, e, -40.0), (13 * math.cos(course), 13 * math.sin(course), 0.0),
                         13.0)


def test_entry_from_far_away_ends_at_a_with_the_course_to_b(spec: LandingSpec) -> None:
    p: LandingPattern = build_pattern(spec, LIMITS, PatternMode.LL)
    st = _state(-600.0, 900.0, math.radians(200.0))
    legs = entry_legs(p, st)
    assert legs
    last = legs[-1].exit_plane
    assert last is not None
    assert last.point == pytest.approx((0.0, 0.0, -30.0))
    assert last.normal == pytest.approx((1.0, 0.0, 0.0))  # course 0: towards B
    dubins = shortest_path(Pose2D(-600.0, 900.0, math.radians(200.0)), Pose2D(0.0, 0.0, 0.0),
                           p.radius_m or 0.0)
    assert len(legs) == sum(1 for s in dubins.segments if s.length_m >= 0.5)
    for leg in legs:
        assert leg.primitive.airspeed_mps == 13.0


def test_entry_near_a_on_course_joins_directly(spec: LandingSpec) -> None:
    p = build_pattern(spec, LIMITS, PatternMode.LL)
    assert entry_legs(p, _state(5.0, -3.0, math.radians(13.0))) == ()
    # A go-around always flies back to A, even from near it.
    assert entry_legs(p, _state(5.0, -3.0, math.radians(13.0)), allow_direct_join=False)
    # Near A but flying the wrong way: a real entry path.
    assert entry_legs(p, _state(5.0, -3.0, math.radians(180.0)))


# --- flare, eq. (22) -----------------------------------------------------------------------


def test_eq22_at_its_limits() -> None:
    eta = math.radians(6.0)
    # h_I = (1 - eps) h_H: numerator zero, level touchdown.
    assert flare_path_angle(10.0, 5.0, eta, 0.5) == pytest.approx(0.0)
    # h_I = 0, eps = 1/2: (0.5 h_H) tan(eta) / (0.5 h_H) = tan(eta): no flare at all.
    assert flare_path_angle(10.0, 0.0, eta, 0.5) == pytest.approx(eta)
    # eps = 1: -h_I tan(eta) / h_H, a climb (negative descent angle).
    assert flare_path_angle(10.0, 3.0, eta, 1.0) == pytest.approx(math.atan(-0.3 * math.tan(eta)))
    with pytest.raises(FlareError, match="flare gain must be within"):
        flare_path_angle(10.0, 3.0, eta, 0.0)


def test_table6_flare_starts_at_i_tangent_and_touches_down_on_the_runway(
    spec: LandingSpec,
) -> None:
    f = spec.flare_profile()
    eta = math.atan(7.0 / 50.0)  # reference glide H (10 m) -> I (3 m) over 50 m
    assert f.eta_rad == pytest.approx(eta)
    # eq. (22) with eps 0.5, h_H 10, h_I 3: atan(2 tan(eta) / 5) = atan(0.056).
    assert f.gamma_rad == pytest.approx(math.atan(0.056))
    assert f.altitude_at(0.0) == pytest.approx(3.0)
    assert f.slope_at(0.0) == pytest.approx(math.tan(eta))
    # tau = 3 / (0.14 - 0.056), h_a = -tau 0.056 = -2 m, x_TD = tau ln(5 / 2).
    tau = 3.0 / 0.084
    assert f.touchdown_distance_m == pytest.approx(tau * math.log(2.5))
    assert f.altitude_at(f.touchdown_distance_m - 1e-9) == pytest.approx(0.0, abs=1e-6)
    assert f.slope_at(f.touchdown_distance_m) == pytest.approx(0.056)
    assert f.touchdown_ned == pytest.approx((300.0 + tau * math.log(2.5), 0.0, 0.0))
    assert spec.runway.contains(f.touchdown_ned)
    # Monotonic descent between I and touchdown.
    hs = [f.altitude_at(x) for x in range(0, 33)]
    assert all(a > b for a, b in itertools.pairwise(hs))


def test_flare_that_is_no_flare_is_refused() -> None:
    # eps 0.2: (0.8 * 10 - 3) / 2 = 2.5 > 1: steeper than the glide itself.
    with pytest.raises(FlareError, match=r"that is no flare"):
        make_flare((0.0, 0.0, -3.0), 0.0, 10.0, math.radians(8.0), 0.2)
