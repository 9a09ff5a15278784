"""Telemetry streams and routing: bytes in, bytes out, decoded with pymavlink."""

from __future__ import annotations

import math
from dataclasses import replace
from types import SimpleNamespace
from typing import Any

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from crosswind_sitl.sensors import RangefinderParams
from crosswind_sitl.types import ActuatorCommand

from .test_endpoint_fakes import HOME, Peer, make_endpoint, run_steps

M = mavlink2


def _cmd_long(command: int, *params: float, target: tuple[int, int] = (1, 1)) -> Any:
    p = [*params, *([0.0] * (7 - len(params)))]
    return M.MAVLink_command_long_message(target[0], target[1], command, 0, *p)


def test_heartbeat_is_arduplane_fixed_wing_with_mode_and_armed_flag() -> None:
    ep, sim = make_endpoint()
    gcs = Peer(ep, "gcs")
    run_steps(ep, sim, 1)
    hb = gcs.take("HEARTBEAT")[0]
    assert (hb.get_srcSystem(), hb.get_srcComponent()) == (1, 1)
    assert (hb.type, hb.autopilot) == (M.MAV_TYPE_FIXED_WING, M.MAV_AUTOPILOT_ARDUPILOTMEGA)
    # FBWA, disarmed: STABILIZE_ENABLED (16) | CUSTOM_MODE_ENABLED (1), custom_mode 5.
    assert (hb.base_mode, hb.custom_mode, hb.system_status) == (17, 5, M.MAV_STATE_STANDBY)
    sim.autopilot.mode, sim.autopilot.armed = 15, True
    run_steps(ep, sim, 50)
    hb = gcs.take("HEARTBEAT")[-1]
    # GUIDED, armed, flying: GUIDED (8) | STABILIZE (16) | CUSTOM (1) | SAFETY_ARMED (128).
    assert (hb.base_mode, hb.custom_mode, hb.system_status) == (153, 15, M.MAV_STATE_ACTIVE)


def test_default_rates_are_counted_in_simulated_time() -> None:
    ep, sim = make_endpoint()
    gcs = Peer(ep, "gcs")
    run_steps(ep, sim, 49)  # 0.02 .. 0.98 s
    assert len(gcs.take("ATTITUDE")) == 10  # 10 Hz
    assert len(gcs.take("GLOBAL_POSITION_INT")) == 4  # 4 Hz: 0, 0.25, 0.5, 0.75
    assert len(gcs.take("HEARTBEAT")) == 1


def test_set_message_interval_changes_one_stream_on_the_requesting_link_only() -> None:
    ep, sim = make_endpoint()
    gcs, other = Peer(ep, "gcs"), Peer(ep, "other")
    gcs.send(_cmd_long(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, 40_000))
    ack = gcs.take("COMMAND_ACK")
    assert [(a.command, a.result) for a in ack] == [(511, M.MAV_RESULT_ACCEPTED)]
    run_steps(ep, sim, 49)
    assert len(gcs.take("ATTITUDE")) == 25  # 25 Hz: 0.00, 0.04, ..., 0.96
    assert len(other.take("ATTITUDE")) == 10  # unchanged default
    gcs.send(_cmd_long(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, -1))
    run_steps(ep, sim, 50)
    assert gcs.take("ATTITUDE") == []
    gcs.send(_cmd_long(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, 0))
    run_steps(ep, sim, 49)
    assert len(gcs.take("ATTITUDE")) == 10  # 0 restores the default
    assert other.take("COMMAND_ACK") == []


def test_set_message_interval_for_a_message_we_cannot_send_fails() -> None:
    ep, _ = make_endpoint()
    gcs = Peer(ep, "gcs")
    gcs.send(_cmd_long(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_RAW_IMU, 100_000))
    assert gcs.take("COMMAND_ACK")[0].result == M.MAV_RESULT_FAILED


def test_get_message_interval_reports_microseconds_after_the_ack() -> None:
    ep, _ = make_endpoint()
    gcs = Peer(ep, "gcs")
    gcs.send(_cmd_long(M.MAV_CMD_GET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_VFR_HUD))
    assert [m.get_type() for m in gcs.received] == ["COMMAND_ACK", "MESSAGE_INTERVAL"]
    assert gcs.received[1].interval_us == 250_000


def test_legacy_request_data_stream_sets_the_group_rate() -> None:
    ep, sim = make_endpoint()
    gcs = Peer(ep, "gcs")
    gcs.send(M.MAVLink_request_data_stream_message(1, 1, M.MAV_DATA_STREAM_EXTRA1, 2, 1))
    run_steps(ep, sim, 49)
    assert len(gcs.take("ATTITUDE")) == 2  # EXTRA1 holds ATTITUDE and SIMSTATE (ArduPlane)
    assert len(gcs.take("SIMSTATE")) == 2
    gcs.send(M.MAVLink_request_data_stream_message(1, 1, M.MAV_DATA_STREAM_ALL, 0, 0))
    gcs.received.clear()
    run_steps(ep, sim, 50)
    names = {m.get_type() for m in gcs.received}
    assert "ATTITUDE" not in names and "VFR_HUD" not in names
    assert "HEARTBEAT" in names


def test_telemetry_reports_the_estimate_and_simstate_the_truth() -> None:
    ep, sim = make_endpoint()
    gcs = Peer(ep, "gcs")
    sim.estimate = replace(sim.estimate, position_ned=(1000.0, 0.0, -40.0),
                           velocity_ned=(3.0, 4.0, -1.0), wind_ned=(0.0, 3.0, 0.0),
                           euler_rad=(0.1, 0.05, math.radians(90.0)))
    sim.truth = replace(sim.truth, position_ned=(0.0, 0.0, -30.0), euler_rad=(0.2, 0.0, 0.0))
    run_steps(ep, sim, 1)
    pos = gcs.take("GLOBAL_POSITION_INT")[0]
    # 1000 m north at 34.2466 deg = +0.0090150 deg; altitudes in mm.
    assert pos.lat == round((HOME.lat_deg + 0.0090150) * 1e7) or abs(
        pos.lat - (HOME.lat_deg + 0.0090150) * 1e7) <= 2
    assert (pos.alt, pos.relative_alt) == (590_000, 40_000)
    assert (pos.vx, pos.vy, pos.vz, pos.hdg) == (300, 400, -100, 9000)
    sim_state = gcs.take("SIMSTATE")[0]
    assert sim_state.lat == round(HOME.lat_deg * 1e7) and sim_state.roll == pytest.approx(0.2)
    hud = gcs.take("VFR_HUD")[0]
    assert (hud.groundspeed, hud.heading, hud.alt, hud.climb) == pytest.approx((5.0, 90, 590.0,
                                                                                1.0))
    wind = gcs.take("WIND")[0]
    # Air moving east (+E 3 m/s) comes FROM the west: 270 deg.
    assert (wind.direction, wind.speed) == pytest.approx((270.0, 3.0))
    att = gcs.take("ATTITUDE")[0]
    assert att.roll == pytest.approx(0.1)


def test_servo_output_raw_maps_motors_and_elevator_to_pwm() -> None:
    ep, sim = make_endpoint()
    gcs = Peer(ep, "gcs")
    sim.truth = replace(sim.truth, throttle=(0.25, 0.75))
    sim.command = ActuatorCommand(0.25, 0.75, math.radians(10.0))  # half of ELEV_MAX_DEG 20
    run_steps(ep, sim, 1)
    s = gcs.take("SERVO_OUTPUT_RAW")[0]
    assert (s.servo1_raw, s.servo2_raw, s.servo3_raw) == (1250, 1750, 1750)


def test_extended_sys_state_and_gps_follow_the_estimate() -> None:
    ep, sim = make_endpoint()
    gcs = Peer(ep, "gcs")
    sim.estimate = replace(sim.estimate, on_ground=True, gps_ok=False)
    run_steps(ep, sim, 1)
    assert gcs.take("EXTENDED_SYS_STATE")[0].landed_state == M.MAV_LANDED_STATE_ON_GROUND
    gps = gcs.take("GPS_RAW_INT")[0]
    assert (gps.fix_type, gps.satellites_visible) == (M.GPS_FIX_TYPE_NO_FIX, 0)


def test_streams_go_to_every_link() -> None:
    ep, sim = make_endpoint()
    a, b = Peer(ep, "a"), Peer(ep, "b", sysid=1, compid=191)
    run_steps(ep, sim, 1)
    assert len(a.take("HEARTBEAT")) == 1 and len(b.take("HEARTBEAT")) == 1


def test_commands_for_another_system_or_component_are_ignored() -> None:
    ep, sim = make_endpoint()
    gcs = Peer(ep, "gcs")
    gcs.send(_cmd_long(400, 1.0, target=(2, 1)))
    gcs.send(_cmd_long(400, 1.0, target=(1, 191)))
    assert gcs.take("COMMAND_ACK") == []
    assert sim.autopilot.calls == [] and not sim.autopilot.armed
    gcs.send(_cmd_long(400, 1.0, target=(0, 0)))  # broadcast is ours too
    assert gcs.take("COMMAND_ACK")[0].result == M.MAV_RESULT_ACCEPTED


def test_messages_for_the_companion_are_forwarded_to_its_link_only() -> None:
    ep, _ = make_endpoint()
    gcs = Peer(ep, "gcs")
    companion = Peer(ep, "companion", sysid=1, compid=191)
    bystander = Peer(ep, "bystander", sysid=250, compid=190)
    companion.send(M.MAVLink_heartbeat_message(M.MAV_TYPE_ONBOARD_CONTROLLER,
                                               M.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3))
    bystander.send(M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID,
                                               0, 0, 0, 3))
    # The companion's heartbeat (a broadcast) reached the GCS with its own ids.
    hb = [m for m in gcs.take("HEARTBEAT") if m.get_srcComponent() == 191]
    assert len(hb) == 1
    companion.received.clear()
    bystander.received.clear()
    gcs.send(M.MAVLink_param_request_read_message(1, 191, b"XW_APPROACH", -1))
    got = companion.take("PARAM_REQUEST_READ")
    assert len(got) == 1 and got[0].get_srcSystem() == 255
    assert bystander.received == []
    assert gcs.take("PARAM_VALUE") == []  # not answered by the autopilot


def test_distance_sensor_forwards_the_downward_lidar_in_centimetres() -> None:
    ep, sim = make_endpoint()
    gcs = Peer(ep, "gcs")
    run_steps(ep, sim, 60)
    assert gcs.take("DISTANCE_SENSOR") == []  # a plant without a rangefinder sends none
    sim.sensors = SimpleNamespace(params=SimpleNamespace(rangefinder=RangefinderParams()))
    sim.readings = SimpleNamespace(range_m=7.456)
    gcs.send(_cmd_long(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_DISTANCE_SENSOR, 100_000))
    run_steps(ep, sim, 49)
    got = gcs.take("DISTANCE_SENSOR")
    assert len(got) == 10
    d = got[-1]
    assert (d.min_distance, d.max_distance, d.current_distance) == (10, 2000, 746)
    assert (d.orientation, d.type, d.signal_quality) == (
        M.MAV_SENSOR_ROTATION_PITCH_270, M.MAV_DISTANCE_SENSOR_LASER, 0)
    assert 0 <= sim.time_s * 1000 - d.time_boot_ms < 100  # stamped when sent, at 10 Hz
    sim.readings = SimpleNamespace(range_m=math.nan)  # no return: beyond max, flagged invalid
    run_steps(ep, sim, 5)
    d = gcs.take("DISTANCE_SENSOR")[-1]
    assert (d.current_distance, d.signal_quality) == (2001, 1)
