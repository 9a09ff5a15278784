"""Modes, arming, mission commands and the parameter table (ArduPlane semantics)."""

from __future__ import annotations

import math

import pytest

from crosswind_sitl.autopilot import (
    Autopilot,
    AutopilotConfigError,
    AutopilotParams,
    MissionItem,
    MissionStore,
    Mode,
    load_autopilot_params,
)
from crosswind_sitl.types import EstimatedState

ACCEPTED, DENIED, UNSUPPORTED, FAILED = 0, 2, 3, 4


def est(alt: float = 30.0, on_ground: bool = False, north: float = 0.0) -> EstimatedState:
    return EstimatedState(
        time_s=0.0, position_ned=(north, 0.0, -alt), velocity_ned=(13.0, 0.0, 0.0),
        euler_rad=(0.0, 0.0, 0.0), omega_body=(0.0, 0.0, 0.0), airspeed_mps=13.0,
        wind_ned=(0.0, 0.0, 0.0), on_ground=on_ground,
    )


def p7(*values: float) -> tuple[float, ...]:
    return tuple(values) + (0.0,) * (7 - len(values))


def landing_mission() -> MissionStore:
    return MissionStore.from_items(
        [
            MissionItem(16, 300.0, 0.0, 50.0),
            MissionItem(189),
            MissionItem(16, 100.0, 0.0, 20.0),
            MissionItem(21, 400.0, 0.0, 0.0),
        ]
    )


def autopilot(mission: MissionStore | None = None, **kw: object) -> Autopilot:
    ap = Autopilot(AutopilotParams(), mission, **kw)  # type: ignore[arg-type]
    return ap


def test_mode_numbers_are_arduplanes() -> None:
    assert [int(m) for m in Mode] == [0, 5, 10, 11, 12, 15]


def test_disarmed_outputs_nothing_whatever_the_mode() -> None:
    ap = autopilot(mode=Mode.FBWA)
    cmd = ap.update(est(), 0.02)
    assert (cmd.throttle_left, cmd.throttle_right, cmd.elevator_rad) == (0.0, 0.0, 0.0)


def test_arm_then_disarm_in_flight_needs_force() -> None:
    ap = autopilot(mode=Mode.FBWA)
    ap.update(est(), 0.02)
    assert ap.handle_command(400, p7(1.0)) == ACCEPTED and ap.armed
    assert ap.handle_command(400, p7(0.0)) == FAILED and ap.armed
    assert ap.handle_command(400, p7(0.0, 21196.0)) == ACCEPTED and not ap.armed
    ap.update(est(alt=0.0, on_ground=True), 0.02)
    ap.arm()
    assert ap.handle_command(400, p7(0.0)) == ACCEPTED  # on the ground: allowed
    assert ap.handle_command(400, p7(3.0)) == UNSUPPORTED


def test_set_mode_refuses_unknown_numbers() -> None:
    ap = autopilot()
    assert not ap.set_mode(7)
    assert ap.set_mode(12) and ap.mode is Mode.LOITER


def test_do_set_mode_needs_the_custom_mode_flag() -> None:
    ap = autopilot()
    assert ap.handle_command(176, p7(1.0, 15.0)) == ACCEPTED and ap.mode is Mode.GUIDED
    assert ap.handle_command(176, p7(1.0, 99.0)) == FAILED
    assert ap.handle_command(176, p7(0.0, 10.0)) == UNSUPPORTED


def test_do_land_start_jumps_to_the_landing_sequence_in_auto() -> None:
    ap = autopilot(landing_mission(), armed=True)
    ap.update(est(), 0.02)
    assert ap.handle_command(189, p7()) == ACCEPTED
    assert ap.mode is Mode.AUTO
    assert ap.current_seq == 3  # the first NAV item after DO_LAND_START (seq 2)


def test_do_land_start_without_one_in_the_mission_fails() -> None:
    ap = autopilot(MissionStore.from_items([MissionItem(16, 100.0, 0.0, 30.0)]))
    assert ap.handle_command(189, p7()) == FAILED
    assert ap.mode is Mode.MANUAL


def test_mission_start_rtl_and_loiter_commands_switch_modes() -> None:
    ap = autopilot(landing_mission(), armed=True)
    ap.update(est(), 0.02)
    assert ap.handle_command(300, p7(2.0)) == DENIED  # first/last item: not supported
    assert ap.handle_command(300, p7()) == ACCEPTED and ap.mode is Mode.AUTO
    assert ap.current_seq == 1
    assert ap.handle_command(20, p7()) == ACCEPTED
    assert ap.mode in (Mode.RTL,)
    assert ap.handle_command(17, p7()) == ACCEPTED
    assert ap.mode in (Mode.LOITER,)


def test_do_change_speed_only_in_guided_or_auto_and_within_the_envelope() -> None:
    ap = autopilot(landing_mission(), armed=True)
    ap.update(est(), 0.02)
    ap.set_mode(Mode.LOITER)
    assert ap.handle_command(178, p7(0.0, 11.0)) == FAILED
    ap.set_mode(Mode.AUTO)
    assert ap.handle_command(178, p7(0.0, 11.0)) == ACCEPTED and ap.speed_cmd == 11.0
    assert ap.handle_command(178, p7(0.0, 40.0)) == FAILED and ap.speed_cmd == 11.0
    assert ap.handle_command(178, p7(0.0, -2.0)) == ACCEPTED and ap.speed_cmd is None


def test_auto_with_an_empty_mission_completes_to_rtl() -> None:
    ap = autopilot(MissionStore(), armed=True)
    ap.update(est(), 0.02)
    ap.set_mode(Mode.AUTO)
    ap.update(est(), 0.02)
    assert ap.mode is Mode.RTL
    assert any("Mission complete" in text for _, text in ap.statustext)


def test_mode_set_before_the_first_estimate_is_entered_on_the_first_update() -> None:
    """LOITER set before any estimate circles where the first estimate puts the aircraft."""
    ap = autopilot(armed=True)
    ap.set_mode(Mode.LOITER)
    ap.update(est(north=500.0, alt=40.0), 0.02)
    assert ap._loiter_center == (500.0, 0.0)
    assert ap.nav_output.alt_error == pytest.approx(0.0)


def test_reached_events_and_current_seq_follow_the_mission() -> None:
    ap = autopilot(landing_mission(), armed=True)
    ap.update(est(), 0.02)
    ap.set_mode(Mode.AUTO)
    ap.update(est(north=301.0, alt=50.0), 0.02)  # past item 1's finish line
    assert ap.reached == [1]
    assert ap.current_seq == 3


def test_params_set_refuses_out_of_range_and_unknown_names() -> None:
    params = AutopilotParams()
    assert params["DIFF_THR_MAX"] == 0.25
    assert params["GUIDED_P"] == 5000.0
    assert not params.set("DIFF_THR_MAX", 0.6)
    assert not params.set("NO_SUCH_PARAM", 1.0)
    assert not params.set("NAVL1_PERIOD", float("nan"))
    assert params.set("NAVL1_PERIOD", 20.0) and params["NAVL1_PERIOD"] == 20.0
    assert params.version == 1
    assert all(len(name) <= 16 for name in params.names())
    assert params.explain("DIFF_THR_MAX", 0.6) == (
        "DIFF_THR_MAX must be within [0.0, 0.5], got 0.6"
    )


def test_load_autopilot_params_names_the_field_and_rule() -> None:
    assert load_autopilot_params({"params": {"WP_RADIUS": 30}})["WP_RADIUS"] == 30.0
    with pytest.raises(AutopilotConfigError, match="unknown autopilot parameter 'WP_RADUIS'"):
        load_autopilot_params({"params": {"WP_RADUIS": 30}})
    with pytest.raises(AutopilotConfigError, match=r"ROLL_LIMIT_DEG must be within \[5.0, 60.0\]"):
        load_autopilot_params({"params": {"ROLL_LIMIT_DEG": 90}})
    with pytest.raises(AutopilotConfigError, match="must be a number"):
        load_autopilot_params({"params": {"WP_RADIUS": "far"}})
    with pytest.raises(AutopilotConfigError, match="AIRSPEED_CRUISE must be within"):
        load_autopilot_params({"params": {"AIRSPEED_CRUISE": 20.0}})


def test_config_file_loads() -> None:
    import pathlib

    import yaml

    path = pathlib.Path(__file__).parents[2] / "config" / "sitl" / "autopilot.yaml"
    params = load_autopilot_params(yaml.safe_load(path.read_text()))
    assert params["AIRSPEED_MIN"] == 9.0


def test_mission_store_keeps_home_at_zero_and_finds_land_start() -> None:
    store = landing_mission()
    assert len(store) == 5
    assert store.land_start_index() == 2
    assert store.next_nav_index(2) == 3
    store.clear()
    assert len(store) == 1 and store.land_start_index() is None


def ground_est(north: float, speed: float, t: float, pitch_deg: float = 0.0) -> EstimatedState:
    return EstimatedState(
        time_s=t, position_ned=(north, 2.0, 0.0), velocity_ned=(speed, 0.0, 0.0),
        euler_rad=(0.0, math.radians(pitch_deg), math.radians(5.0)), omega_body=(0.0, 0.0, 0.0),
        airspeed_mps=speed, wind_ned=(0.0, 0.0, 0.0), on_ground=True,
    )


def test_auto_landing_rollout_idles_steers_the_line_then_disarms_after_the_delay() -> None:
    mission = MissionStore.from_items([MissionItem(21, 400.0, 0.0, 0.0)])
    ap = autopilot(mission, armed=True)
    ap.update(est(north=200.0, alt=10.0), 0.02)
    ap.set_mode(Mode.AUTO)
    cmd = ap.update(ground_est(300.0, 9.0, 1.0), 0.02)
    # Yaw 5 deg right of the line: steer left (right motor), base idle.
    assert cmd.throttle_left == 0.0 and cmd.throttle_right > 0.0
    stopped = ap.update(ground_est(380.0, 0.1, 30.0), 0.02)
    assert (stopped.throttle_left, stopped.throttle_right) == (0.0, 0.0)
    assert stopped.elevator_rad == 0.0  # stopped: the pitch hold lets go
    assert any(text == "Landed" for _, text in ap.statustext)
    ap.update(ground_est(380.0, 0.0, 49.0), 0.02)
    assert ap.armed  # LAND_DISARMDELAY 20 s not yet over
    ap.update(ground_est(380.0, 0.0, 50.0), 0.02)
    assert not ap.armed


@pytest.mark.parametrize("mode", [Mode.AUTO, Mode.GUIDED])
def test_rollout_elevator_holds_land_pitch_nose_up_against_a_nose_down_pitch(mode: Mode) -> None:
    # ArduPlane stays in the flare through touchdown (pitch demand >= LAND_PITCH_CD): the
    # elevator keeps working while the wing still flies, instead of going neutral, which at
    # 8-10 m/s put the aircraft on its nose wheel (the wing needs trailing edge up there).
    mission = MissionStore.from_items([MissionItem(21, 400.0, 0.0, 0.0)])
    ap = autopilot(mission, armed=True)
    assert ap.params.set("LAND_PITCH_DEG", 0.0)
    ap.update(est(north=200.0, alt=10.0), 0.02)
    ap.set_mode(mode)
    level = ap.update(ground_est(300.0, 9.0, 1.0), 0.02)
    assert ap.nav_output.nav_pitch == 0.0
    assert level.elevator_rad == pytest.approx(math.radians(ap.params["ELEV_TRIM_DEG"]),
                                               abs=1e-3)
    nose_down = [ap.update(ground_est(300.0 + 0.2 * i, 9.0, 1.02 + 0.02 * i, -3.0), 0.02)
                 for i in range(50)]
    # Nose down: trailing edge up (negative), growing with the integrator.
    assert nose_down[0].elevator_rad < level.elevator_rad - 0.03
    assert nose_down[-1].elevator_rad < nose_down[0].elevator_rad


def test_mission_upload_in_flight_keeps_the_index_or_ends_the_mission() -> None:
    ap = autopilot(landing_mission(), armed=True)
    ap.update(est(), 0.02)
    ap.set_mode(Mode.AUTO)
    ap.update(est(), 0.02)
    ap.mission.set_items([MissionItem(16, 900.0, 0.0, 60.0)], include_home=True)
    ap.update(est(), 0.02)  # item 1 still exists: fly the new item 1
    assert ap.mode is Mode.AUTO and ap.current_seq == 1
    assert ap.nav_output.wp_dist == pytest.approx(900.0)
    ap.set_current(1)
    ap.mission.set_items([], include_home=True)
    ap.update(est(), 0.02)  # nothing left: mission complete, RTL
    assert ap.mode in (Mode.RTL,)


@pytest.mark.parametrize("command", [176, 178, 43000, 43002, 400, 300])
def test_nan_params_are_refused_not_raised(command: int) -> None:
    ap = autopilot(landing_mission(), armed=True, mode=Mode.GUIDED)
    ap.update(est(), 0.02)
    nan = float("nan")
    assert ap.handle_command(command, (nan,) * 7) in (DENIED, UNSUPPORTED, FAILED)
