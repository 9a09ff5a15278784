"""COMMAND_LONG / COMMAND_INT / SET_MODE and STATUSTEXT through the endpoint."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from .test_endpoint_fakes import Peer, make_endpoint, run_steps

M = mavlink2


def _cmd_long(command: int, *params: float) -> Any:
    p = [*params, *([0.0] * (7 - len(params)))]
    return M.MAVLink_command_long_message(1, 1, command, 0, *p)


def test_arm_command_is_acked_to_the_sender_only() -> None:
    ep, sim = make_endpoint()
    gcs, companion = Peer(ep, "gcs"), Peer(ep, "companion", sysid=1, compid=191)
    gcs.send(_cmd_long(M.MAV_CMD_COMPONENT_ARM_DISARM, 1.0))
    acks = gcs.take("COMMAND_ACK")
    assert [(a.command, a.result, a.target_system, a.target_component) for a in acks] == [
        (400, M.MAV_RESULT_ACCEPTED, 255, 190)]
    assert companion.take("COMMAND_ACK") == []
    assert sim.autopilot.armed


def test_command_long_hands_params_5_to_7_as_x_y_z_floats() -> None:
    ep, sim = make_endpoint()
    gcs = Peer(ep, "gcs")
    gcs.send(_cmd_long(43001, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 620.0))
    assert sim.autopilot.calls[-1] == (43001, (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 620.0), None,
                                       0.0, 0.0, 620.0, False)
    # The fake autopilot does not know 43001: its UNSUPPORTED comes back unchanged.
    assert gcs.take("COMMAND_ACK")[0].result == M.MAV_RESULT_UNSUPPORTED


def test_command_int_hands_frame_and_integer_x_y() -> None:
    ep, sim = make_endpoint()
    gcs = Peer(ep, "gcs")
    gcs.send(M.MAVLink_command_int_message(
        1, 1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 43001, 0, 0, 0.0, 0.0, 0.0, 0.0,
        342466000, 1089100000, 25.0))
    command, params, frame, x, y, z, is_int = sim.autopilot.calls[-1]
    assert (command, frame, x, y, z, is_int) == (43001, 6, 342466000, 1089100000, 25.0, True)
    assert params[4:] == (342466000.0, 1089100000.0, 25.0)
    assert gcs.take("COMMAND_ACK")[0].command == 43001


def test_set_mode_message_is_acked_with_command_11_like_arduplane() -> None:
    ep, sim = make_endpoint()
    gcs = Peer(ep, "gcs")
    gcs.send(M.MAVLink_set_mode_message(1, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 15))
    ack = gcs.take("COMMAND_ACK")[0]
    assert (ack.command, ack.result) == (M.MAVLINK_MSG_ID_SET_MODE, M.MAV_RESULT_ACCEPTED)
    run_steps(ep, sim, 1)
    assert gcs.take("HEARTBEAT")[0].custom_mode == 15


def test_do_set_mode_accepts_known_modes_and_refuses_others() -> None:
    ep, sim = make_endpoint()
    gcs = Peer(ep, "gcs")
    gcs.send(_cmd_long(M.MAV_CMD_DO_SET_MODE, 1.0, 10.0))
    gcs.send(_cmd_long(M.MAV_CMD_DO_SET_MODE, 1.0, 99.0))  # not an ArduPlane mode here
    gcs.send(_cmd_long(M.MAV_CMD_DO_SET_MODE, 0.0, 15.0))  # no CUSTOM_MODE_ENABLED flag
    results = [a.result for a in gcs.take("COMMAND_ACK")]
    assert results == [M.MAV_RESULT_ACCEPTED, M.MAV_RESULT_FAILED, M.MAV_RESULT_UNSUPPORTED]
    assert sim.autopilot.mode == 10


def test_request_message_acks_first_then_sends_autopilot_version() -> None:
    ep, _ = make_endpoint()
    gcs = Peer(ep, "gcs")
    gcs.send(_cmd_long(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION))
    assert [m.get_type() for m in gcs.received] == ["COMMAND_ACK", "AUTOPILOT_VERSION"]
    version = gcs.received[1]
    assert version.capabilities & M.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    assert version.capabilities & M.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    assert version.flight_sw_version >> 24 == 4


def test_request_message_for_home_and_unknown_ids() -> None:
    ep, _ = make_endpoint()
    gcs = Peer(ep, "gcs")
    gcs.send(_cmd_long(M.MAV_CMD_GET_HOME_POSITION))
    home = gcs.take("HOME_POSITION")
    assert len(home) == 1 and home[0].latitude == 342466000 and home[0].altitude == 550_000
    gcs.send(_cmd_long(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_RAW_IMU))
    assert gcs.take("COMMAND_ACK")[-1].result == M.MAV_RESULT_FAILED


def test_autopilot_statustext_is_drained_and_broadcast() -> None:
    ep, sim = make_endpoint()
    a, b = Peer(ep, "a"), Peer(ep, "b")
    sim.autopilot.statustext.append((M.MAV_SEVERITY_INFO, "Mode GUIDED"))
    run_steps(ep, sim, 1)
    for peer in (a, b):
        texts = peer.take("STATUSTEXT")
        assert [(t.severity, t.text) for t in texts] == [(M.MAV_SEVERITY_INFO, "Mode GUIDED")]
    assert sim.autopilot.statustext == []


def test_a_crash_is_announced_once_with_its_reason() -> None:
    # the heartbeat's MAV_STATE_EMERGENCY says that, the STATUSTEXT says why (and where it
    # lands in a ground station's or a failing test's log)
    ep, sim = make_endpoint()
    gcs = Peer(ep, "gcs")
    run_steps(ep, sim, 2)
    assert gcs.take("STATUSTEXT") == []
    sim.truth = replace(sim.truth, crashed=True, crash_reason="tip strike, roll 5.3 deg")
    run_steps(ep, sim, 5)
    texts = gcs.take("STATUSTEXT")
    assert [(t.severity, t.text) for t in texts] == [
        (M.MAV_SEVERITY_CRITICAL, "SIM: crashed: tip strike, roll 5.3 deg")]


def test_long_statustext_is_sent_in_50_character_chunks() -> None:
    ep, sim = make_endpoint()
    gcs = Peer(ep, "gcs")
    text = "x" * 60 + "END"
    sim.autopilot.statustext.append((M.MAV_SEVERITY_WARNING, text))
    run_steps(ep, sim, 1)
    chunks = gcs.take("STATUSTEXT")
    assert [(c.chunk_seq, len(c.text)) for c in chunks] == [(0, 50), (1, 13)]
    assert chunks[0].id == chunks[1].id != 0
    assert "".join(c.text for c in chunks) == text


def test_timesync_request_is_answered_with_simulated_nanoseconds() -> None:
    ep, sim = make_endpoint()
    gcs = Peer(ep, "gcs")
    run_steps(ep, sim, 50)  # t = 1.0 s
    gcs.send(M.MAVLink_timesync_message(0, 123456789))
    gcs.send(M.MAVLink_timesync_message(5, 42))  # a reply, not a request: ignored
    sync = gcs.take("TIMESYNC")
    assert [(t.tc1, t.ts1) for t in sync] == [(1_000_000_000, 123456789)]
