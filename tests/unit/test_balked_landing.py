"""Balked landing (CW_BALK_ROLL, beyond the paper): wings not level near the runway between G
and touchdown go around, climbing straight ahead before any turn."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from crosswind.guidance.controller import (
    BALK_CLIMB_OUT_M,
    DEFAULT_FLARE_BANK_RAD,
    LandingController,
    WindFeatures,
    make_config,
)
from crosswind.guidance.geometry import GuidanceError
from crosswind.guidance.landing.machine import (
    EventKind,
    LandingPhase,
    MachineInputs,
    MachineState,
    transition,
)
from crosswind.guidance.landing.pattern import PatternMode
from crosswind.guidance.landing.spec import AircraftLimits, LandingSpec
from crosswind.guidance.primitives import Line
from crosswind.guidance.state import AircraftState
from crosswind.guidance.wind import WindEstimate, WindSource

P = LandingPhase
WHY = "roll +6.0 deg beyond 4.0 deg at 1.2 m"


@pytest.mark.parametrize("phase", [P.SHORT_APPROACH, P.FLARING])
def test_a_balk_between_g_and_touchdown_goes_around_with_its_reason(phase: P) -> None:
    new, (ev,) = transition(MachineState(phase, 1, 3), MachineInputs(5.0, balk=WHY))
    assert new.phase is P.GO_AROUND and new.attempt == 1
    assert ev.kind is EventKind.BALKED_LANDING and ev.window is None
    assert ev.reason == f"balked landing ({WHY}): climb straight ahead, go around to A"


def test_a_balk_on_the_last_attempt_hands_back() -> None:
    new, (ev,) = transition(MachineState(P.FLARING, 3, 3), MachineInputs(5.0, balk=WHY))
    assert new.phase is P.HAND_BACK and ev.kind is EventKind.HAND_BACK
    assert "balked landing" in ev.reason and "attempt 3 of 3" in ev.reason


def test_touchdown_wins_over_a_balk_and_other_phases_ignore_it() -> None:
    s, (ev,) = transition(MachineState(P.FLARING, 1, 3),
                          MachineInputs(5.0, on_ground=True, balk=WHY))
    assert s.phase is P.TAXI and ev.kind is EventKind.TOUCHDOWN
    for phase in (P.PATTERN, P.TAXI, P.GO_AROUND):
        state = MachineState(phase, 1, 3)
        assert transition(state, MachineInputs(5.0, balk=WHY)) == (state, ())


def _to_flare(ctrl: LandingController, phase: P = P.FLARING) -> AircraftState:
    """Fly the reference states to the flare start (I), or to ``phase``, and return the last
    one."""
    from crosswind.guidance.landing.sample import sample_pattern

    st = None
    t = 0.0
    for q in sample_pattern(ctrl.pattern, 2.0):
        t += 0.2
        v = q.airspeed_mps
        st = AircraftState(t, (q.north, q.east, -q.altitude_m),
                           (v * math.cos(q.course_rad), v * math.sin(q.course_rad), 0.0), v,
                           heading_rad=q.course_rad)
        ctrl.update(st)
        if ctrl.phase is phase:
            return st
    raise AssertionError(f"the reference flight never reached {phase}")


def _controller(spec: LandingSpec, balk_deg: float, unstable_deg: float = 0.0
                ) -> LandingController:
    features = WindFeatures(balk_roll_rad=math.radians(balk_deg),
                            unstable_roll_rad=math.radians(unstable_deg))
    return LandingController(make_config(spec, AircraftLimits(), PatternMode.LL,
                                         features=features))


def test_rolled_in_the_flare_climbs_straight_ahead_to_a_height_then_turns(
        spec: LandingSpec) -> None:
    ctrl = _controller(spec, 4.0)
    st = _to_flare(ctrl)
    level = ctrl.update(replace(st, time_s=st.time_s + 0.05, roll_rad=math.radians(3.9)))
    assert ctrl.phase is P.FLARING and not level.events  # within the limit: keep landing
    out = ctrl.update(replace(st, time_s=st.time_s + 0.1, roll_rad=math.radians(-4.5)))
    assert ctrl.phase is P.GO_AROUND
    (ev,) = out.events
    assert ev.kind is EventKind.BALKED_LANDING and "roll -4.5 deg beyond 4.0 deg" in ev.reason
    cs = ctrl.state
    assert cs is not None
    climb = cs.route[0]
    a = spec.wp("A")
    assert climb.name == "balk climb-out" and isinstance(climb.primitive, Line)
    assert climb.exit_plane is not None
    # Along the runway heading (north), to A's height at the speed it has (not A's: the height
    # loop would dive for it), BALK_CLIMB_OUT_M long.
    assert climb.primitive.direction == pytest.approx((1.0, 0.0, 0.0))
    assert climb.primitive.origin[2] == pytest.approx(-a.altitude_m)
    assert climb.exit_plane.point[0] - st.position_ned[0] == pytest.approx(BALK_CLIMB_OUT_M)
    sp = out.setpoints
    v = max(st.airspeed_mps, spec.flare.touchdown_airspeed_mps)
    assert sp.altitude_m == pytest.approx(a.altitude_m) and sp.airspeed_mps == pytest.approx(v)
    assert v < a.airspeed_mps
    assert abs(sp.course_rad) < math.radians(2.0)  # no turn yet: straight ahead
    # Wings level (the flare's bank limit) until back above the flare height, then the normal.
    assert sp.max_bank_rad == pytest.approx(DEFAULT_FLARE_BANK_RAD)
    h_flare = ctrl.pattern.flare.start_altitude_m
    higher = ctrl.update(replace(st, time_s=st.time_s + 2.0, roll_rad=0.0,
                                 position_ned=(st.position_ned[0] + 20.0, st.position_ned[1],
                                               -(h_flare + 1.0))))
    assert higher.setpoints.leg == "balk climb-out"
    assert higher.setpoints.max_bank_rad == pytest.approx(AircraftLimits().max_bank_rad)
    # The turn back to A starts only after the climb-out.
    assert cs.route[1].name.startswith("go-around")


def test_off_by_default_never_balks(spec: LandingSpec) -> None:
    ctrl = _controller(spec, 0.0)
    st = _to_flare(ctrl)
    ctrl.update(replace(st, time_s=st.time_s + 0.1, roll_rad=math.radians(20.0)))
    assert ctrl.phase is P.FLARING
    assert WindFeatures().balk_roll_rad == 0.0


@pytest.mark.parametrize("name", ["balk_roll_rad", "unstable_roll_rad"])
@pytest.mark.parametrize("bad", [-1.0, math.nan, math.radians(45.0)])
def test_a_bad_limit_is_refused_with_its_name(name: str, bad: float) -> None:
    with pytest.raises(GuidanceError, match=name):
        WindFeatures(**{name: bad})


def test_a_rolling_short_approach_goes_around_above_the_flare_height(spec: LandingSpec) -> None:
    # CW_UNSTAB_ROLL: between G and the flare, above the flare height, where the 4 deg flare
    # limit does not apply, a bank beyond 15 deg is an unstable approach.
    ctrl = _controller(spec, 4.0, 15.0)
    st = _to_flare(ctrl, P.SHORT_APPROACH)
    h = st.altitude_m
    assert h > ctrl.pattern.flare.start_altitude_m + 5.0
    calm = ctrl.update(replace(st, time_s=st.time_s + 0.05, roll_rad=math.radians(12.0)))
    assert ctrl.phase is P.SHORT_APPROACH and not calm.events  # 12 deg: beyond 4, within 15
    out = ctrl.update(replace(st, time_s=st.time_s + 0.1, roll_rad=math.radians(-16.0)))
    assert ctrl.phase is P.GO_AROUND
    (ev,) = out.events
    assert ev.kind is EventKind.BALKED_LANDING
    assert f"roll -16.0 deg beyond 15.0 deg on the short approach at {h:.1f} m" in ev.reason
    assert ctrl.state is not None and ctrl.state.route[0].name == "balk climb-out"


def test_without_the_unstable_limit_the_short_approach_is_not_checked_above_the_flare(
        spec: LandingSpec) -> None:
    ctrl = _controller(spec, 4.0)
    st = _to_flare(ctrl, P.SHORT_APPROACH)
    out = ctrl.update(replace(st, time_s=st.time_s + 0.1, roll_rad=math.radians(30.0)))
    assert ctrl.phase is P.SHORT_APPROACH and not out.events
    assert WindFeatures().unstable_roll_rad == 0.0


def test_closed_loop_a_gust_rolled_flare_goes_around_instead_of_striking_a_tip() -> None:
    """Campaign run x4/helix/0 (4 m/s crosswind, W20 4 m/s): the paper's guidance lands with
    the wings rolled past the tip clearance; with CW_BALK_ROLL 4 deg the same draws climb away
    straight ahead and nothing touches the runway."""
    from crosswind.sim.campaign import CampaignSpec, build_scenario
    from crosswind.sim.report import build_report
    from crosswind.sim.runner import run_scenario

    (task,) = CampaignSpec(modes=("helix",), crosswinds_mps=(4.0,), runs=1,
                           duration_s=200.0).tasks()
    before, _ = build_scenario(task)
    flown = run_scenario(before)
    assert flown.crash_reason is not None and "wing-tip strike" in flown.crash_reason
    after = replace(before, parameters={**before.parameters, "CW_BALK_ROLL": 4.0})
    balked = run_scenario(after)
    rep = build_report(balked)
    assert balked.crash_reason is None
    assert rep.windows and rep.windows[0].passed  # the window at G was met: same approach
    assert rep.balked == 1 and rep.touchdown is None
    (ev,) = [e for e in balked.events if e.kind is EventKind.BALKED_LANDING]
    after_balk = balked.series["t"] > ev.time_s + 20.0
    assert balked.series["truth_h"][after_balk].min() > 10.0  # climbed away, stayed up


def test_a_wing_down_in_the_flare_balks_even_while_still_above_the_flare_height(
        spec: LandingSpec) -> None:
    # The flare starts at I along the track: an aircraft still high there (the height loop
    # trails the glide) must not wait to sink to the flare height with a wing going down.
    ctrl = _controller(spec, 4.0)
    st = _to_flare(ctrl)
    h_flare = ctrl.pattern.flare.start_altitude_m
    high = replace(st, time_s=st.time_s + 0.1, roll_rad=math.radians(6.0),
                   position_ned=(st.position_ned[0], st.position_ned[1], -(h_flare + 2.5)))
    out = ctrl.update(high)
    assert ctrl.phase is P.GO_AROUND
    assert [e.kind for e in out.events] == [EventKind.BALKED_LANDING]


def test_closed_loop_a_growing_bank_oscillation_goes_around_before_it_reaches_the_runway(
) -> None:
    """Campaign run x7/ll/86 (7 m/s crosswind, turbulence) with the tuned set: on the short
    approach the bank swings past 16 deg at 12 m and grows; the flare limit (CW_BALK_ROLL 4)
    only balks at 2.6 m, already rolled 36 deg, and a tip strikes. With CW_UNSTAB_ROLL 15 the
    same draw goes around from the short approach, well above the runway, and nothing
    touches it."""
    from crosswind.sim.campaign import CampaignSpec, build_scenario
    from crosswind.sim.runner import run_scenario

    tasks = CampaignSpec(modes=("ll",), crosswinds_mps=(7.0,), runs=87,
                         duration_s=230.0).tasks()
    (task,) = [t for t in tasks if t.key == "x7/ll/86"]
    base, _ = build_scenario(task)
    tuned = {"CW_VF_KLINE": 0.5, "CW_WIND_SRC": 1.0, "CW_FEAS_ENABLE": 1.0,
             "CW_ALT_LEAD": 2.0, "CW_BALK_ROLL": 4.0}
    before = run_scenario(replace(base, parameters={**base.parameters, **tuned}))
    assert before.crash_reason is not None and "wing-tip strike" in before.crash_reason
    after = run_scenario(replace(base, parameters={**base.parameters, **tuned,
                                                   "CW_UNSTAB_ROLL": 15.0}))
    assert after.crash_reason is None
    (ev,) = [e for e in after.events if e.kind is EventKind.BALKED_LANDING]
    assert "on the short approach" in ev.reason
    t = after.series["t"]
    at_balk = int((t >= ev.time_s).argmax())
    assert after.series["truth_h"][at_balk] > 8.0
    later = t > ev.time_s + 20.0
    assert later.any() and after.series["truth_h"][later].min() > 10.0  # climbed away


def test_the_balk_limit_grows_with_the_height_to_its_cap() -> None:
    f = WindFeatures(balk_roll_rad=math.radians(4.0), balk_roll_per_m=math.radians(2.0))
    assert math.degrees(f.balk_limit_rad(0.0)) == pytest.approx(4.0)
    assert math.degrees(f.balk_limit_rad(-0.3)) == pytest.approx(4.0)  # below the datum
    assert math.degrees(f.balk_limit_rad(2.5)) == pytest.approx(9.0)
    assert math.degrees(f.balk_limit_rad(30.0)) == pytest.approx(15.0)  # BALK_ROLL_CAP_RAD
    flat = WindFeatures(balk_roll_rad=math.radians(4.0))
    assert flat.balk_limit_rad(30.0) == flat.balk_roll_rad
    with pytest.raises(GuidanceError, match="balk_roll_per_m"):
        WindFeatures(balk_roll_per_m=-0.1)


def test_with_the_slope_a_wing_down_high_in_the_flare_keeps_landing_and_low_balks(
        spec: LandingSpec) -> None:
    # 6 deg at 2.5 m above the flare height: within 4 + 2 * 5.5 deg; the same roll at 0.5 m
    # is beyond 4 + 2 * 0.5 = 5 deg and goes around.
    ctrl = LandingController(make_config(spec, AircraftLimits(), PatternMode.LL,
                                         features=WindFeatures(balk_roll_rad=math.radians(4.0),
                                                               balk_roll_per_m=math.radians(2.0))))
    st = _to_flare(ctrl)
    h_flare = ctrl.pattern.flare.start_altitude_m
    high = replace(st, time_s=st.time_s + 0.1, roll_rad=math.radians(6.0),
                   position_ned=(st.position_ned[0], st.position_ned[1], -(h_flare + 2.5)))
    assert not ctrl.update(high).events and ctrl.phase is P.FLARING
    low = replace(high, time_s=st.time_s + 0.2,
                  position_ned=(st.position_ned[0] + 5.0, st.position_ned[1], -0.5))
    out = ctrl.update(low)
    assert ctrl.phase is P.GO_AROUND
    assert "roll +6.0 deg beyond 5.0 deg at 0.5 m" in out.events[0].reason


@pytest.mark.parametrize(("wind", "slope_applies"), [
    (WindEstimate(0.0, 1.0, True, WindSource.AUTOPILOT), True),    # 1 m/s across: light
    (WindEstimate(0.0, -1.4, True, WindSource.AUTOPILOT), True),   # either side
    (WindEstimate(5.0, 0.0, True, WindSource.AUTOPILOT), True),    # a headwind is no crosswind
    (WindEstimate(0.0, 2.0, True, WindSource.AUTOPILOT), False),   # 2 m/s across: flat limit
    (WindEstimate(0.0, -1.5, True, WindSource.AUTOPILOT), False),  # the threshold: flat
    (WindEstimate(0.0, 1.0, False, WindSource.ESTIMATOR), False),  # invalid: unknown wind
    (None, False),
])
def test_the_balk_slope_with_a_crosswind_threshold_grows_only_in_light_known_wind(
        spec: LandingSpec, wind: WindEstimate | None, slope_applies: bool) -> None:
    # CW_BALK_SLP_XW 1.5 m/s: 6 deg at 2.5 m above the flare height keeps landing where the
    # slope applies (limit 4 + 2 * 5.5 deg) and balks on the flat 4 deg limit where it does not.
    f = WindFeatures(balk_roll_rad=math.radians(4.0), balk_roll_per_m=math.radians(2.0),
                     balk_slope_max_crosswind_mps=1.5)
    ctrl = LandingController(make_config(spec, AircraftLimits(), PatternMode.LL, features=f,
                                         wind=wind))
    st = _to_flare(ctrl)
    h_flare = ctrl.pattern.flare.start_altitude_m
    high = replace(st, time_s=st.time_s + 0.1, roll_rad=math.radians(6.0),
                   position_ned=(st.position_ned[0], st.position_ned[1], -(h_flare + 2.5)))
    out = ctrl.update(high)
    if slope_applies:
        assert not out.events and ctrl.phase is P.FLARING
    else:
        assert ctrl.phase is P.GO_AROUND
        assert "beyond 4.0 deg" in out.events[0].reason
    with pytest.raises(GuidanceError, match="balk_slope_max_crosswind_mps"):
        WindFeatures(balk_slope_max_crosswind_mps=-1.0)


def test_the_slope_alone_is_no_balk() -> None:
    assert WindFeatures(balk_roll_per_m=math.radians(2.0)).balk_limit_rad(3.0) == 0.0


def test_bearing_feasibility_acts_in_the_circuit_but_not_on_the_final_nor_on_a_balk(
        spec: LandingSpec) -> None:
    """A 14 m/s wind across the runway at 9.5-13 m/s of airspeed: in the circuit the course is
    limited to the downwind cone; from E to touchdown, and on a balk's climb-out, the runway
    track is the only one and the command is the plain follower's."""
    strong = WindEstimate(0.0, 14.0, True, WindSource.AUTOPILOT)
    features = WindFeatures(feasibility=True, balk_roll_rad=math.radians(4.0))

    def pair() -> tuple[LandingController, LandingController]:
        return tuple(LandingController(make_config(spec, AircraftLimits(), PatternMode.LL,
                                                   features=features)) for _ in range(2))

    def courses(phase: P, balk: bool = False) -> tuple[float, float]:
        windy, calm = pair()
        st = _to_flare(windy, phase)
        assert _to_flare(calm, phase) == st
        if balk:
            st = replace(st, time_s=st.time_s + 0.05, roll_rad=math.radians(-6.0))
            windy.update(st), calm.update(st)
            assert windy.phase is calm.phase is P.GO_AROUND
            st = replace(st, time_s=st.time_s + 0.05, roll_rad=0.0)
        return windy.update(st, strong).setpoints.course_rad, calm.update(st).setpoints.course_rad

    limited, plain = courses(P.PATTERN)
    assert abs(math.remainder(limited - plain, 2 * math.pi)) > math.radians(20.0)
    for phase in (P.APPROACH, P.SHORT_APPROACH, P.FLARING):
        assert courses(phase)[0] == pytest.approx(courses(phase)[1])
    windy, calm = courses(P.FLARING, balk=True)
    assert windy == pytest.approx(calm)
