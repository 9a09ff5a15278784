"""Daemon protocol: discovery, engagement on GUIDED entry, wire values, dead-band and keep-alive,
passivity after someone else's mode change, parameters during a landing, STATUSTEXT chunks.

Each test runs the real Daemon (session, codec, parameter server, engagement machine, landing
controller) against the scripted ArduPlane of test_daemon_fakes.py over a FakeTransport, on a
fake clock stepped at 8 Hz (0.125 s, exact in binary so keep-alive instants are exact). The
aircraft starts at A (north 0, east 0, 30 m above the runway = 580 m AMSL) heading north, the
course of the first pattern leg A-B', and the autopilot's home is 2 m above the runway datum.
"""

from __future__ import annotations

import asyncio
import json
import math
from collections.abc import Awaitable, Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest
from test_daemon_fakes import (
    ACCEPTED,
    AIRSPEED_MAX,
    AIRSPEED_MIN,
    BANK_MAX_RAD,
    CHANGE_ALTITUDE,
    CHANGE_HEADING,
    CHANGE_SPEED,
    FBWA,
    GUIDED,
    LOITER,
    Airframe,
    Flight,
    G,
    pattern_radius_m,
)

from crosswind.guidance.follow import VFGains
from crosswind.mavlink.codec import dialect
from crosswind.mavlink.session import LinkState
from crosswind.service.config import EngagePolicy
from crosswind.service.engagement import Engagement
from crosswind.service.statustext import statustext_chunks

ACCEL_LIMIT = G * math.tan(BANK_MAX_RAD)  # 3.569 m/s^2 for 20 deg: param3 of CHANGE_HEADING


def run(scenario: Callable[[], Awaitable[None]]) -> None:
    asyncio.run(scenario())  # type: ignore[arg-type]


def at_a() -> Airframe:
    return Airframe(north=0.0, east=0.0, height=30.0, heading=0.0, airspeed=13.0)


def phase(f: Flight) -> Engagement:
    """The engagement phase now (a call, so mypy does not narrow it across awaits)."""
    return f.daemon.engagement.phase


async def engage(f: Flight) -> None:
    """Discovery in FBWA, then the pilot selects GUIDED; the next heartbeat engages."""
    await f.start()
    await f.fly(1.0)
    assert f.daemon.engagement.phase is Engagement.PASSIVE
    f.plane.set_mode(GUIDED)
    await f.fly(0.125)
    assert phase(f) is Engagement.ACTIVE


def by_command(f: Flight, command: int) -> list[Any]:
    return [m for m in f.plane.setpoints() if m.command == command]


def test_discovery_heartbeats_as_the_companion_and_requests_the_telemetry_rates(
        tmp_path: Path) -> None:
    async def scenario() -> None:
        f = Flight(tmp_path, autopilot_system=7)
        await f.start()
        await f.fly(1.0)
        session = f.daemon.session
        assert session is not None
        await session.wait_rate_requests()
        # 20 Hz -> 50 ms, 2 Hz -> 500 ms, 0.5 Hz -> 2 s (daemon._open's message_rates)
        assert f.plane.intervals_us == {
            dialect.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 50_000.0,
            dialect.MAVLINK_MSG_ID_ATTITUDE: 50_000.0,
            dialect.MAVLINK_MSG_ID_VFR_HUD: 50_000.0,
            dialect.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 500_000.0,
            dialect.MAVLINK_MSG_ID_WIND: 500_000.0,
            dialect.MAVLINK_MSG_ID_HOME_POSITION: 2_000_000.0,
            dialect.MAVLINK_MSG_ID_SYSTEM_TIME: 1_000_000.0,
            dialect.MAVLINK_MSG_ID_DISTANCE_SENSOR: 50_000.0,
        }
        await f.fly(1.0)
        await f.wait_for(lambda: len(f.plane.of_type("HEARTBEAT")) >= 2, "a second heartbeat")
        first, *later = f.plane.of_type("HEARTBEAT")
        # Before discovery it must already speak (udpout), from the provisional system id 1;
        # afterwards it uses the autopilot's system id, as a companion computer does.
        assert (first.get_srcSystem(), first.get_srcComponent()) == (1, 191)
        assert {(m.get_srcSystem(), m.get_srcComponent(), m.type) for m in later} == {
            (7, 191, dialect.MAV_TYPE_ONBOARD_CONTROLLER)}
        assert session.target == (7, 1)
        assert f.daemon.engagement.phase is Engagement.PASSIVE
        assert await f.stop() == 0

    run(scenario)


@pytest.mark.parametrize("pinned", [7, 3])
def test_a_pinned_autopilot_system_id_is_the_only_one_adopted(tmp_path: Path, pinned: int
                                                              ) -> None:
    """mavlink.autopilot_system_id reaches the session: with the aircraft's id the daemon
    discovers it; with another it never adopts the one it hears (another vehicle)."""

    async def scenario() -> None:
        f = Flight(tmp_path, autopilot_system=7)
        cfg = f.daemon.config
        f.daemon.config = replace(cfg, mavlink=replace(cfg.mavlink, autopilot_system_id=pinned))
        await f.start()
        await f.fly(2.0)
        session = f.daemon.session
        assert session is not None
        assert session.target == ((7, 1) if pinned == 7 else None)
        assert await f.stop() == 0

    run(scenario)


def test_no_command_and_no_mode_request_while_the_pilot_flies_fbwa(tmp_path: Path) -> None:
    async def scenario() -> None:
        f = Flight(tmp_path, air=at_a())
        await f.start()
        await f.fly(10.0)
        assert f.plane.setpoints() == []
        assert f.plane.mode_requests == []  # on_guided: only the pilot selects GUIDED
        assert await f.stop() == 0
        assert f.plane.mode_requests == []  # nothing to hand back: it never commanded

    run(scenario)


def test_request_guided_policy_asks_once_and_engages_when_the_autopilot_is_in_guided(
        tmp_path: Path) -> None:
    async def scenario() -> None:
        f = Flight(tmp_path, air=at_a(), engage=EngagePolicy.REQUEST_GUIDED)
        await f.start()
        await f.fly(2.0)
        assert f.plane.mode_requests == [GUIDED]
        assert f.daemon.engagement.phase is Engagement.ACTIVE
        assert len(by_command(f, CHANGE_HEADING)) >= 1
        await f.stop()

    run(scenario)


@pytest.mark.parametrize(("home_amsl", "z"), [
    (552.0, 28.0),  # 30 m above the runway, home 2 m above it: 28 m relative
    (580.0, 0.01),  # exactly 0 relative would be DENIED ("dangerous"): nudged by 1 cm
    (581.0, -0.99),  # exactly -1 is ArduPlane's "default" marker, DENIED: nudged by 1 cm
])
def test_entering_guided_sends_the_three_changes_with_arduplane_wire_values(
        tmp_path: Path, home_amsl: float, z: float) -> None:
    async def scenario() -> None:
        f = Flight(tmp_path, air=at_a())
        f.plane.frozen, f.plane.home_amsl_m = True, home_amsl
        await engage(f)
        sent = f.plane.setpoints()
        assert [m.command for m in sent] == [CHANGE_HEADING, CHANGE_ALTITUDE, CHANGE_SPEED]
        heading, altitude, speed = sent
        assert all((m.target_system, m.target_component) == (1, 1) for m in sent)
        assert all(m.get_srcComponent() == 191 for m in sent)
        # On the A-B' line, on course: chi_c = chi_q = 0 (eq. 6 with e_py = 0).
        assert heading.param1 == 0  # course over ground
        assert heading.param2 == pytest.approx(0.0, abs=1e-6) and 0.0 <= heading.param2 < 360.0
        assert heading.param3 == pytest.approx(ACCEL_LIMIT, rel=1e-6) and heading.param3 > 0
        assert altitude.frame == dialect.MAV_FRAME_GLOBAL_RELATIVE_ALT
        assert altitude.z == pytest.approx(z, abs=1e-4) and altitude.z not in (0.0, -1.0)
        assert altitude.param3 == 0.0  # no climb rate: ArduPlane's slew would be 30x slow
        assert speed.param1 == 0 and speed.param2 == 13.0  # A's airspeed
        assert AIRSPEED_MIN <= speed.param2 <= AIRSPEED_MAX
        assert [r for _, r in f.plane.setpoint_acks] == [ACCEPTED] * 3
        await f.stop()

    run(scenario)


def test_amsl_altitude_frame_sends_the_height_above_mean_sea_level(tmp_path: Path) -> None:
    async def scenario() -> None:
        f = Flight(tmp_path, air=at_a(), altitude_frame="amsl")
        f.plane.frozen = True
        await engage(f)
        (altitude,) = by_command(f, CHANGE_ALTITUDE)
        assert altitude.frame == dialect.MAV_FRAME_GLOBAL and altitude.z == 580.0
        await f.stop()

    run(scenario)


def test_relative_frame_waits_for_home_position_before_the_first_setpoint(
        tmp_path: Path) -> None:
    async def scenario() -> None:
        f = Flight(tmp_path, air=at_a())
        f.plane.frozen, f.plane.send_home = True, False
        await engage(f)
        await f.fly(2.0)
        assert f.plane.setpoints() == []  # a relative z without the home would be a guess
        f.plane.home()
        await f.fly(0.125)
        assert by_command(f, CHANGE_ALTITUDE)[0].z == 28.0
        await f.stop()

    run(scenario)


def test_steady_setpoint_is_sent_once_then_refreshed_every_keepalive(tmp_path: Path) -> None:
    async def scenario() -> None:
        f = Flight(tmp_path, air=at_a())
        f.plane.frozen = True  # same state every update: the setpoint never changes
        await engage(f)
        first = [(m.command, m.param2, m.z) for m in f.plane.setpoints()]
        await f.fly(3.0)  # 24 updates at 8 Hz; CW_KEEPALIVE 1 s -> resent at +1, +2, +3 s
        sent = f.plane.setpoints()
        assert len(sent) == 4 * 3
        assert [(m.command, m.param2, m.z) for m in sent] == first * 4
        await f.stop()

    run(scenario)


def test_keepalive_counts_the_autopilots_time_not_the_wall_clock(tmp_path: Path) -> None:
    # A SITL at 10x: 3 s of autopilot time (time_boot_ms) pass in 0.3 s of the daemon's wall
    # clock. The refresh still comes every flown second, as on the aircraft; on the wall clock
    # it came every 10 flown seconds, and the demo's final runway target waited that long.
    async def scenario() -> None:
        f = Flight(tmp_path, air=at_a())
        f.plane.frozen = True
        await engage(f)
        first = [(m.command, m.param2, m.z) for m in f.plane.setpoints()]
        wall = f.clock.advance
        f.clock.advance = lambda seconds: wall(seconds / 10.0)  # type: ignore[method-assign]
        await f.fly(3.0)
        sent = f.plane.setpoints()
        assert [(m.command, m.param2, m.z) for m in sent] == first * 4
        await f.stop()

    run(scenario)


def test_keepalive_parameter_takes_effect_during_the_landing(tmp_path: Path) -> None:
    # CW_KEEPALIVE is LIVE ("immediately"): a shorter period applies to the running stream.
    async def scenario() -> None:
        f = Flight(tmp_path, air=at_a())
        f.plane.frozen = True
        await engage(f)
        f.param_set("CW_KEEPALIVE", 0.5)
        await f.fly(2.0)  # resent at +0.5, +1.0, +1.5, +2.0 s
        assert f.param_values("CW_KEEPALIVE") == [0.5]
        assert len(by_command(f, CHANGE_HEADING)) == 1 + 4
        await f.stop()

    run(scenario)


def vf_course_deg(east_m: float) -> float:
    """Eq. (6) on the north line through A: chi_c = -chi_inf (2/pi) atan(k e_py), e_py = east,
    k = kbar / max(V_a, V_min) (eq. 7) with the default gains and V_a = 13 m/s."""
    g = VFGains()
    k = g.kbar_line / max(13.0, g.v_min_mps)
    return -math.degrees(g.chi_inf_rad * 2 / math.pi * math.atan(k * east_m))


def test_course_dead_band_holds_back_a_change_below_half_a_degree(tmp_path: Path) -> None:
    async def scenario() -> None:
        f = Flight(tmp_path, air=at_a())
        f.plane.frozen = True
        await engage(f)
        assert abs(vf_course_deg(2.0)) < 0.5 < abs(vf_course_deg(5.0))  # 0.29 and 0.73 deg
        f.plane.air.east = 2.0
        await f.fly(0.5)
        assert len(f.plane.setpoints()) == 3  # within every dead-band: nothing new
        f.plane.air.east = 5.0
        await f.fly(0.125)
        new = f.plane.setpoints()[3:]
        # Only the course moved (h_c of eq. 4 depends on the along-track distance only).
        assert [m.command for m in new] == [CHANGE_HEADING]
        assert new[0].param2 == pytest.approx(360.0 + vf_course_deg(5.0), abs=1e-3)
        await f.stop()

    run(scenario)


def test_mode_change_by_the_pilot_makes_it_passive_until_guided_is_entered_again(
        tmp_path: Path) -> None:
    async def scenario() -> None:
        f = Flight(tmp_path, air=at_a(), wind_ned=(0.0, 3.0))
        await engage(f)
        await f.fly(5.0)
        f.plane.set_mode(FBWA)
        await f.fly(0.125)
        assert f.daemon.engagement.phase is Engagement.PASSIVE
        count = len(f.plane.setpoints())
        await f.fly(5.0)
        f.plane.set_mode(LOITER)
        await f.fly(5.0)
        assert len(f.plane.setpoints()) == count  # passive in FBWA and LOITER
        assert f.plane.mode_requests == []  # it never takes the aircraft back on its own
        f.plane.set_mode(GUIDED)
        await f.fly(0.5)
        assert len(f.plane.setpoints()) > count  # re-engaged by the GUIDED entry
        engaged = [t for t in f.plane.statustexts() if "landing engaged" in t]
        assert len(engaged) == 2  # a fresh plan from the new position
        await f.stop()

    run(scenario)


def test_the_engagement_log_says_which_wind_scheduled_limits_the_landing_flies(
        tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    # The balk limit set from a ground station; no wind source (CW_WIND_SRC 0): no valid
    # wind at planning, so the slope scheduled for light wind is not flown.
    async def scenario() -> None:
        f = Flight(tmp_path, air=at_a())
        await f.start()
        for name, value in (("CW_BALK_ROLL", 4.0), ("CW_BALK_SLOPE", 0.5),
                            ("CW_BALK_SLP_XW", 1.5)):
            f.param_set(name, value)
        await f.fly(1.0)
        f.plane.set_mode(GUIDED)
        await f.fly(0.125)
        assert phase(f) is Engagement.ACTIVE
        await f.stop()

    with caplog.at_level("INFO", logger="crosswind"):
        run(scenario)
    (line,) = [r.getMessage() for r in caplog.records if "landing engaged" in r.getMessage()]
    assert line.endswith("; no valid wind estimate at planning, balk limit 4.0 deg flat"), line


def test_geometry_parameter_set_mid_landing_is_stored_and_used_by_the_next_pattern(
        tmp_path: Path) -> None:
    # CW_WIND_MAX 5 m/s: R = (13 + 5)^2 / (g tan 20 deg) = 90.8 m (eq. 12) instead of
    # (13 + 8)^2 / (g tan 20 deg) = 123.6 m with the shipped limits.
    async def scenario() -> None:
        f = Flight(tmp_path, air=at_a())
        await engage(f)
        await f.fly(3.0)
        f.param_set("CW_WIND_MAX", 5.0)
        await f.fly(1.0)
        assert f.param_values("CW_WIND_MAX") == [5.0]  # PARAM_VALUE echoes the new value
        assert any(t == "CW_WIND_MAX set, effective at the next pattern" for t in
                   f.plane.statustexts())
        assert f.daemon.controller is not None
        assert f.daemon.controller.pattern.radius_m == pytest.approx(pattern_radius_m())
        assert f.daemon.params is not None
        await f.daemon.params.drain()  # the save runs off the event loop, after the reply
        stored = json.loads((tmp_path / "params.json").read_text())["values"]
        assert stored["CW_WIND_MAX"] == 5.0
        f.plane.set_mode(FBWA)
        await f.fly(1.0)
        f.plane.set_mode(GUIDED)
        await f.fly(0.5)
        engaged = [t for t in f.plane.statustexts() if "landing engaged" in t]
        assert engaged == [f"crosswind: landing engaged, CASE 2, R {pattern_radius_m():.0f} m",
                           f"crosswind: landing engaged, CASE 2, R {pattern_radius_m(5.0):.0f} m"]
        await f.stop()

    run(scenario)


def test_cw_enable_cleared_while_landing_hands_back_and_blocks_the_next_guided_entry(
        tmp_path: Path) -> None:
    async def scenario() -> None:
        f = Flight(tmp_path, air=at_a())
        await engage(f)
        await f.fly(2.0)
        f.param_set("CW_ENABLE", 0.0)
        await f.fly(0.5)
        assert f.param_values("CW_ENABLE") == [0.0]
        assert f.plane.mode_requests == [LOITER]  # the configured hand-back
        assert f.plane.mode == LOITER
        count = len(f.plane.setpoints())
        f.plane.set_mode(GUIDED)
        await f.fly(2.0)
        assert len(f.plane.setpoints()) == count  # disabled: GUIDED does not engage
        f.param_set("CW_ENABLE", 1.0)
        f.plane.set_mode(LOITER)
        await f.fly(0.5)
        f.plane.set_mode(GUIDED)
        await f.fly(0.5)
        assert len(f.plane.setpoints()) > count
        await f.stop()

    run(scenario)


def test_long_statustext_is_chunked_and_a_full_last_chunk_is_followed_by_an_empty_one() -> None:
    # MAVLink: a NUL (a chunk shorter than 50 bytes) ends a chunked text; 100 bytes need 3.
    chunks = statustext_chunks("x" * 100, 7)
    assert [(m.id, m.chunk_seq, len(m.text)) for m in chunks] == [(7, 0, 50), (7, 1, 50),
                                                                   (7, 2, 0)]
    assert [(m.id, len(m.text)) for m in statustext_chunks("y" * 50, 7)] == [(0, 50)]


def test_a_downward_rangefinder_reaches_the_state_the_guidance_sees(tmp_path: Path) -> None:
    async def scenario() -> None:
        f = Flight(tmp_path, air=Airframe(height=12.0, turn_rate=0.1))
        f.plane.rangefinder = True
        await f.start()
        await f.fly(1.0)
        last = f.daemon.assembler.last
        assert last is not None and last.range_height_m == pytest.approx(12.0, abs=0.02)
        f.plane.air.height = 25.0  # beyond the sensor's 20 m: no return, no height
        await f.fly(0.5)
        assert f.daemon.assembler.last.range_height_m is None
        assert await f.stop() == 0

    asyncio.run(scenario())


def test_a_cancelled_daemon_still_hands_back_and_closes_every_layer(tmp_path: Path) -> None:
    # asyncio.run cancels the main task on an unhandled Ctrl-C: the cleanup then runs with the
    # task's cancel count already 1, and must not stop at the first close() that awaits a task
    async def scenario() -> None:
        f = Flight(tmp_path, air=at_a())
        await engage(f)
        await f.fly(2.0)
        assert f.task is not None
        f.task.cancel()
        with pytest.raises(asyncio.CancelledError):
            await asyncio.wait_for(f.task, 10.0)
        assert f.plane.mode_requests == [LOITER]  # the configured hand-back
        assert f.daemon.session is not None
        assert f.daemon.session.link_state is LinkState.DISCONNECTED  # session.close() ran
        others = [t for t in asyncio.all_tasks() if t is not asyncio.current_task()]
        assert [t.get_name() for t in others if not t.done()] == []  # no supervisor left

    run(scenario)


def test_a_shutdown_whose_hand_back_goes_unanswered_says_so_and_still_closes(
        tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    async def scenario() -> None:
        f = Flight(tmp_path, air=at_a())
        await engage(f)
        await f.fly(2.0)
        f.plane.command_results[dialect.MAV_CMD_DO_SET_MODE] = [None] * 20  # never answered
        assert await f.stop() == 0
        assert f.plane.mode_requests == []  # the fake heard nothing it answered
        assert f.daemon.session is not None
        assert f.daemon.session.link_state is LinkState.DISCONNECTED

    run(scenario)
    assert any("hand-back" in r.getMessage() and "not answered" in r.getMessage()
               for r in caplog.records if r.levelname == "ERROR"), caplog.text
