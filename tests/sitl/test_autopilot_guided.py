"""GUIDED_CHANGE_* commands: ArduPlane's result codes, targets held, mode changes clear them.

Synthetic estimates only (no plant): the expectations are ArduPlane's rules as read in
GCS_Mavlink.cpp / mode_guided.cpp and restated in crosswind_sitl.autopilot.guided.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import pytest

from crosswind_sitl.autopilot import Autopilot, AutopilotParams, Mode
from crosswind_sitl.autopilot import guided as g
from crosswind_sitl.types import EstimatedState

ACCEPTED, DENIED, UNSUPPORTED, FAILED = 0, 2, 3, 4
SPEED, ALT, HEADING = 43000, 43001, 43002
HOME_AMSL = 550.0


def est(
    north: float = 0.0, east: float = 0.0, alt: float = 30.0, vn: float = 13.0,
    ve: float = 0.0, vd: float = 0.0, yaw: float = 0.0, roll: float = 0.0,
    airspeed: float = 13.0, on_ground: bool = False, t: float = 0.0,
) -> EstimatedState:
    return EstimatedState(
        time_s=t, position_ned=(north, east, -alt), velocity_ned=(vn, ve, vd),
        euler_rad=(roll, 0.0, yaw), omega_body=(0.0, 0.0, 0.0), airspeed_mps=airspeed,
        wind_ned=(0.0, 0.0, 0.0), on_ground=on_ground,
    )


def p7(*values: float) -> tuple[float, ...]:
    return tuple(values) + (0.0,) * (7 - len(values))


def guided_autopilot(**est_kw: Any) -> Autopilot:
    ap = Autopilot(AutopilotParams(), home_alt_amsl_m=HOME_AMSL, armed=True, mode=Mode.FBWA)
    ap.update(est(**est_kw), 0.02)
    assert ap.set_mode(Mode.GUIDED)
    return ap


def cmd_long(ap: Autopilot, command: int, *params: float) -> int:
    return ap.handle_command(command, p7(*params), None, None, None, None, False)


def cmd_int(ap: Autopilot, command: int, params: tuple[float, ...], frame: int, z: float) -> int:
    return ap.handle_command(command, p7(*params), frame, 0, 0, z, True)


@pytest.mark.parametrize("command", [SPEED, ALT, HEADING])
@pytest.mark.parametrize("mode", [Mode.MANUAL, Mode.FBWA, Mode.AUTO, Mode.RTL, Mode.LOITER])
def test_slew_commands_fail_outside_guided(command: int, mode: Mode) -> None:
    ap = Autopilot(AutopilotParams(), home_alt_amsl_m=HOME_AMSL, armed=True)
    ap.update(est(), 0.02)
    ap.set_mode(mode)
    assert cmd_int(ap, command, (0.0, 12.0, 0.0), 3, 40.0) == FAILED
    assert cmd_long(ap, command, 0.0, 12.0, 0.0, 0.0, 0.0, 0.0, 40.0) == FAILED


def test_change_speed_accepts_the_envelope_and_denies_outside_it() -> None:
    ap = guided_autopilot()
    assert cmd_long(ap, SPEED, 0.0, 9.0) == ACCEPTED  # AIRSPEED_MIN itself
    assert cmd_long(ap, SPEED, 0.0, 18.0) == ACCEPTED  # AIRSPEED_MAX itself
    assert cmd_long(ap, SPEED, 0.0, 8.99) == DENIED
    assert cmd_long(ap, SPEED, 0.0, 18.01) == DENIED
    assert cmd_long(ap, SPEED, 0.0, 7.0) == DENIED  # the paper's touchdown speed
    assert cmd_long(ap, SPEED, 1.0, 12.0) == DENIED  # ground speed type is not supported
    assert ap.guided.targets.airspeed_mps == 18.0  # the denied ones changed nothing


def test_change_speed_with_acceleration_slews_and_zero_steps_at_once() -> None:
    ap = guided_autopilot(airspeed=13.0)
    assert cmd_long(ap, SPEED, 0.0, 11.0, 0.5) == ACCEPTED
    for _ in range(100):  # 2 s at 0.5 m/s^2: 13 -> 12
        ap.update(est(airspeed=13.0), 0.02)
    assert ap.guided.airspeed_dem == pytest.approx(12.0, abs=1e-6)
    assert cmd_long(ap, SPEED, 0.0, 10.0, 0.0) == ACCEPTED
    ap.update(est(airspeed=13.0), 0.02)
    assert ap.guided.airspeed_dem == pytest.approx(10.0)


@pytest.mark.parametrize("frame", [0, 3, 5, 6, 10, 11, 1, 2])
def test_change_altitude_frames(frame: int) -> None:
    ap = guided_autopilot()
    result = cmd_int(ap, ALT, (0.0, 0.0, 0.0), frame, 590.0 if frame in (0, 5) else 40.0)
    if frame in (0, 3, 5, 6):
        assert result == ACCEPTED
        assert ap.guided.targets.alt_m == pytest.approx(40.0)  # 590 AMSL = 40 above home
    else:
        assert result == DENIED
        assert ap.guided.targets.alt_m is None


@pytest.mark.parametrize("z", [0.0, -1.0])
@pytest.mark.parametrize("frame", [0, 3, 6])
def test_change_altitude_denies_zero_and_minus_one_in_every_frame(z: float, frame: int) -> None:
    ap = guided_autopilot()
    assert cmd_int(ap, ALT, (0.0, 0.0, 0.0), frame, z) == DENIED


def test_change_altitude_below_the_runway_is_accepted_as_in_arduplane() -> None:
    ap = guided_autopilot()
    assert cmd_int(ap, ALT, (0.0, 0.0, 0.0), 3, -0.5) == ACCEPTED
    assert ap.guided.targets.alt_m == -0.5
    assert cmd_int(ap, ALT, (0.0, 0.0, 0.0), 0, HOME_AMSL) == ACCEPTED  # runway AMSL
    assert ap.guided.targets.alt_m == 0.0


def test_command_long_carries_the_altitude_in_param7_above_home() -> None:
    ap = guided_autopilot()
    assert cmd_long(ap, ALT, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 42.0) == ACCEPTED
    assert ap.guided.targets.alt_m == 42.0
    assert cmd_long(ap, ALT, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0) == DENIED


def test_altitude_rate_zero_demands_the_target_at_once() -> None:
    ap = guided_autopilot(alt=30.0)
    cmd_int(ap, ALT, (0.0, 0.0, 0.0), 3, 60.0)
    assert ap.guided.altitude_demand(30.0, 0.02) == 60.0


def test_nonzero_altitude_rate_moves_the_demand_30_times_slower() -> None:
    """ArduPlane 4.6 (issue #33846): param3 3 m/s climbs at about 0.1 m/s. The demand starts at
    the altitude where the command arrived and moves 3 / 30 m/s, wherever the aircraft is."""
    ap = guided_autopilot(alt=30.0)
    cmd_int(ap, ALT, (0.0, 0.0, 3.0), 3, 60.0)
    demands = [ap.guided.altitude_demand(30.0, 0.02) for _ in range(100)]  # 2 s
    assert demands[0] == pytest.approx(30.002)
    assert demands[-1] == pytest.approx(30.2)
    assert ap.guided.altitude_demand(35.0, 400.0) == 60.0  # never beyond the target
    cmd_int(ap, ALT, (0.0, 0.0, 3.0), 3, 10.0)
    assert ap.guided.altitude_demand(50.0, 1.0) == pytest.approx(49.9)


@pytest.mark.parametrize(
    ("kind", "deg", "expected"),
    [
        (0, 0.0, ACCEPTED), (1, 359.9, ACCEPTED), (0, 360.0, DENIED), (0, -0.1, DENIED),
        (2, 90.0, DENIED), (3, 90.0, DENIED), (1, 180.0, ACCEPTED), (4, 360.0, DENIED),
    ],
)
def test_change_heading_rules(kind: int, deg: float, expected: int) -> None:
    ap = guided_autopilot()
    assert cmd_long(ap, HEADING, float(kind), deg, 2.0) == expected


def test_change_heading_wraps_to_pi_and_floors_the_accel_limit() -> None:
    ap = guided_autopilot()
    assert cmd_long(ap, HEADING, 1.0, 270.0, 0.0) == ACCEPTED
    t = ap.guided.targets
    assert t.heading_rad == pytest.approx(-math.pi / 2)
    assert not t.heading_is_course
    assert t.heading_accel_limit == 0.05


def test_heading_type_default_cancels_the_heading_target() -> None:
    """ArduPlane master: HEADING_TYPE_DEFAULT (4) clears the heading target -> loiter."""
    ap = guided_autopilot()
    assert cmd_long(ap, HEADING, 0.0, 90.0, 3.0) == ACCEPTED
    assert cmd_long(ap, HEADING, 4.0, 0.0, 0.0) == ACCEPTED
    assert ap.guided.targets.heading_rad is None


def test_targets_never_time_out_and_a_command_replaces_only_its_own_target() -> None:
    ap = guided_autopilot()
    assert cmd_long(ap, HEADING, 0.0, 90.0, 3.0) == ACCEPTED
    assert cmd_int(ap, ALT, (0.0, 0.0, 0.0), 3, 45.0) == ACCEPTED
    assert cmd_long(ap, SPEED, 0.0, 11.0) == ACCEPTED
    for i in range(30_000):  # 10 simulated minutes without a new command
        ap.update(est(t=i * 0.02), 0.02)
    t = ap.guided.targets
    assert t.heading_rad == pytest.approx(math.pi / 2)
    assert (t.alt_m, t.airspeed_mps) == (45.0, 11.0)
    assert cmd_long(ap, HEADING, 0.0, 180.0, 3.0) == ACCEPTED
    assert (t.alt_m, t.airspeed_mps) == (45.0, 11.0)


def test_entering_guided_clears_targets_and_sets_the_guided_point_here() -> None:
    ap = guided_autopilot()
    cmd_long(ap, HEADING, 0.0, 90.0, 3.0)
    cmd_int(ap, ALT, (0.0, 0.0, 0.0), 3, 45.0)
    cmd_long(ap, SPEED, 0.0, 11.0)
    ap.set_mode(Mode.LOITER)
    ap.update(est(north=120.0, east=-40.0, alt=33.0), 0.02)
    ap.set_mode(Mode.GUIDED)
    t = ap.guided.targets
    assert (t.heading_rad, t.alt_m, t.airspeed_mps) == (None, None, None)
    assert ap.guided.guided_point == (120.0, -40.0)
    assert ap.guided.guided_alt_m == 33.0


def test_heading_to_bank_is_guided_p_times_error_within_accel_and_roll_limits() -> None:
    """bank = 5000 cdeg/rad * error: 0.1 rad -> 5 deg; limited by atan(a/g) and 25 deg."""
    ap = guided_autopilot(yaw=0.0)
    cmd_long(ap, HEADING, 1.0, math.degrees(0.1), 9.80665)  # atan(1) = 45 deg: not binding
    ap.update(est(yaw=0.0), 0.02)
    assert math.degrees(ap.nav_output.nav_roll) == pytest.approx(5.0, abs=1e-6)
    cmd_long(ap, HEADING, 1.0, 90.0, 9.80665 * math.tan(math.radians(10.0)))
    ap.update(est(yaw=0.0), 0.02)
    assert math.degrees(ap.nav_output.nav_roll) == pytest.approx(10.0, abs=1e-6)
    cmd_long(ap, HEADING, 1.0, 270.0, 50.0)  # left turn, roll limit 25 deg binds
    ap.update(est(yaw=0.0), 0.02)
    assert math.degrees(ap.nav_output.nav_roll) == pytest.approx(-25.0, abs=1e-6)


def test_course_target_uses_the_ground_track_not_the_heading() -> None:
    """Crabbing: yaw 0 but the ground velocity points 10 deg right; a 10 deg course target
    needs no bank while a 10 deg heading target needs 0.1745 rad * 5000 cdeg/rad."""
    ve = 13.0 * math.tan(math.radians(10.0))
    ap = guided_autopilot()
    cmd_long(ap, HEADING, 0.0, 10.0, 9.0)
    ap.update(est(vn=13.0, ve=ve, yaw=0.0), 0.02)
    assert ap.nav_output.nav_roll == pytest.approx(0.0, abs=1e-9)
    cmd_long(ap, HEADING, 1.0, 10.0, 9.0)
    ap.update(est(vn=13.0, ve=ve, yaw=0.0), 0.02)
    assert math.degrees(ap.nav_output.nav_roll) == pytest.approx(
        math.radians(10.0) * 5000.0 / 100.0, rel=1e-6
    )


def test_guided_without_heading_target_loiters_about_the_guided_point() -> None:
    """Entered at (0, 0) flying north: the point is the circle's centre, so L1 turns the
    aircraft (right, clockwise WP_LOITER_RAD > 0) rather than flying straight."""
    ap = guided_autopilot()
    ap.update(est(north=30.0), 0.02)
    assert ap.nav_output.nav_roll > math.radians(5.0)


def test_on_ground_in_guided_idles_holds_land_pitch_and_steers_the_course() -> None:
    ap = guided_autopilot()
    cmd_long(ap, HEADING, 1.0, 10.0, 2.0)
    cmd = ap.update(est(alt=0.0, vn=8.0, on_ground=True, yaw=0.0), 0.02)
    # Level on the runway, LAND_PITCH_DEG (3 by default) above: trailing edge up.
    assert ap.nav_output.nav_pitch == pytest.approx(math.radians(ap.params["LAND_PITCH_DEG"]))
    assert cmd.elevator_rad < 0.0
    # base 0: the right-turn differential d shows as left = d, right = 0 (clipped).
    d = ap.params["DTHR_STEER_P"] * math.radians(10.0)
    assert cmd.throttle_left == pytest.approx(d)
    assert cmd.throttle_right == 0.0
    stopped = ap.update(est(alt=0.0, vn=0.1, on_ground=True), 0.02)
    assert (stopped.throttle_left, stopped.throttle_right, stopped.elevator_rad) == (0.0, 0.0,
                                                                                   0.0)


def test_unknown_command_is_unsupported() -> None:
    ap = guided_autopilot()
    assert cmd_long(ap, 31000) == UNSUPPORTED
    assert g.MAV_RESULT_UNSUPPORTED == UNSUPPORTED


def test_nan_rates_mean_at_once_instead_of_poisoning_the_demands() -> None:
    ap = guided_autopilot(alt=30.0, airspeed=13.0)
    assert cmd_long(ap, SPEED, 0.0, 11.0, math.nan) == ACCEPTED
    assert cmd_int(ap, ALT, (0.0, 0.0, math.nan), 3, 50.0) == ACCEPTED
    ap.update(est(alt=30.0, airspeed=13.0), 0.02)
    assert ap.guided.airspeed_dem == 11.0
    assert ap.guided.altitude_demand(30.0, 0.02) == 50.0
    assert cmd_long(ap, HEADING, 0.0, math.nan, 1.0) == DENIED
    assert cmd_long(ap, SPEED, 0.0, math.nan) == DENIED


def test_guided_set_before_the_first_estimate_keeps_the_commands_sent_with_it() -> None:
    # A plant started in GUIDED (or switched before any estimate) enters GUIDED again on the
    # first estimate to place the guided point; a course command accepted meanwhile stays.
    ap = Autopilot(AutopilotParams(), home_alt_amsl_m=HOME_AMSL, armed=True, mode=Mode.FBWA)
    assert ap.set_mode(Mode.GUIDED)
    assert cmd_long(ap, HEADING, 0.0, 90.0, 3.0) == ACCEPTED
    ap.update(est(north=50.0, alt=30.0), 0.02)
    assert ap.guided.targets.heading_rad == pytest.approx(math.pi / 2)
    assert ap.guided.guided_point == (50.0, 0.0)


def _final(target_m: float, alt: float, vd: float, steps: int = 50) -> tuple[Autopilot, float]:
    """GUIDED at 11 m/s with an altitude target; returns the autopilot and the last base."""
    ap = guided_autopilot(alt=alt, vd=vd, airspeed=11.0, vn=11.0)
    assert ap.params.set("THR_MIN", 20.0)
    assert cmd_long(ap, HEADING, 0.0, 0.0, 3.0) == ACCEPTED  # on course: no differential
    assert cmd_int(ap, ALT, (0.0, 0.0, 0.0), 3, target_m) == ACCEPTED
    base = 1.0
    for _ in range(steps):
        c = ap.update(est(alt=alt, vd=vd, airspeed=11.0, vn=11.0), 0.02)
        base = 0.5 * (c.throttle_left + c.throttle_right)
    return ap, base


def test_a_target_above_the_flare_height_keeps_the_throttle_floor() -> None:
    # 10 m above a 5 m target: a descent like any other, flown at THR_MIN 20 %
    _, base = _final(5.0, 10.0, 1.0)
    assert base == pytest.approx(0.20, abs=1e-9)


def test_a_target_below_the_flare_height_is_the_final_descent_at_idle() -> None:
    # 2 m < LAND_FLARE_ALT 3 m: the companion asks for a touchdown; TECS may go below THR_MIN
    ap, base = _final(2.0, 10.0, 1.0, steps=250)
    assert base < 0.05
    assert ap._guided_landing(10.0) == (True, True, False)  # landing, idle, not yet the flare


def test_the_runway_target_within_the_flare_height_holds_the_land_sink_at_idle() -> None:
    # +0.01 m (the companion's nudge of ArduPlane's refused 0) at 2 m: the flare. Sinking at
    # 1.5 m/s against TECS_LAND_SINK, pitch rises step by step at zero throttle.
    ap = guided_autopilot(alt=2.0, vd=1.5, airspeed=10.0, vn=10.0)
    assert cmd_long(ap, HEADING, 0.0, 0.0, 3.0) == ACCEPTED  # on course: no differential
    assert cmd_int(ap, ALT, (0.0, 0.0, 0.0), 3, 0.01) == ACCEPTED
    assert ap._guided_landing(2.0) == (True, True, True)
    assert ap._guided_landing(4.0) == (True, True, False)  # above LAND_FLARE_ALT: no flare yet
    pitches = []
    for _ in range(25):
        c = ap.update(est(alt=2.0, vd=1.5, airspeed=10.0, vn=10.0), 0.02)
        assert (c.throttle_left, c.throttle_right) == (0.0, 0.0)
        pitches.append(ap.nav_output.nav_pitch)
    assert all(b > a for a, b in itertools.pairwise(pitches))


def test_land_options_bit0_holds_thr_min_in_the_final_descent_and_the_flare() -> None:
    # ArduPlane's LAND_OPTIONS bit 0: THR_MIN instead of idle once the companion asks for the
    # touchdown, so both motors keep running and a roll correction can push on either side.
    ap = guided_autopilot(alt=2.0, vd=1.5, airspeed=10.0, vn=10.0)
    assert ap.params.set("THR_MIN", 20.0) and ap.params.set("LAND_OPTIONS", 1.0)
    assert not ap.params.set("LAND_OPTIONS", 2.0)  # only bit 0 is modelled
    assert ap.params.explain("LAND_OPTIONS", 0.5) == (
        "LAND_OPTIONS is a bitmask: must be a whole number, got 0.5")
    assert cmd_long(ap, HEADING, 0.0, 0.0, 3.0) == ACCEPTED
    assert cmd_int(ap, ALT, (0.0, 0.0, 0.0), 3, 0.01) == ACCEPTED
    assert ap._guided_landing(2.0) == (True, True, True)
    for _ in range(25):
        c = ap.update(est(alt=2.0, vd=1.5, airspeed=10.0, vn=10.0), 0.02)
        assert (c.throttle_left, c.throttle_right) == pytest.approx((0.20, 0.20))
    ap2, base = _final(2.0, 10.0, 1.0, steps=5)
    assert ap2.params.set("LAND_OPTIONS", 1.0)
    for _ in range(250):
        c = ap2.update(est(alt=10.0, vd=1.0, airspeed=11.0, vn=11.0), 0.02)
        base = 0.5 * (c.throttle_left + c.throttle_right)
    assert base >= 0.20 - 1e-9  # the final descent keeps the floor too
