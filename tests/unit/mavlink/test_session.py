"""Session: discovery, our heartbeat, link state, reboot detection, rates, mode tracking."""

from __future__ import annotations

import asyncio
from collections.abc import Awaitable, Callable
from typing import Any

import pytest

from crosswind.mavlink.codec import MavCodec, dialect
from crosswind.mavlink.commands import CommandResult
from crosswind.mavlink.session import LinkState, MavlinkSession, SessionConfig

from . import ARDUPLANE_GUIDED, ARDUPLANE_MANUAL, FakeAutopilot, FakeClock, FakeTransport

RATES = {"ATTITUDE": 10.0, "GLOBAL_POSITION_INT": 4.0}


def run(scenario: Callable[[], Awaitable[None]]) -> None:
    asyncio.run(scenario())  # type: ignore[arg-type]


def make(config: SessionConfig | None = None) -> tuple[MavlinkSession, FakeAutopilot, FakeClock]:
    clock = FakeClock()
    transport = FakeTransport()
    autopilot = FakeAutopilot(transport)
    return MavlinkSession(transport, config, now=clock), autopilot, clock


def sent_heartbeats(autopilot: FakeAutopilot) -> list[Any]:
    return autopilot.of_type("HEARTBEAT")


def test_discovery_ignores_gcs_and_onboard_heartbeats_and_adopts_the_autopilot_system_id() -> None:
    async def scenario() -> None:
        session, autopilot, _ = make()
        transitions: list[tuple[LinkState, LinkState]] = []
        session.on_link_state(lambda old, new: transitions.append((old, new)))
        gcs = MavCodec(255, 190)
        for kind, ap in (
            (dialect.MAV_TYPE_GCS, dialect.MAV_AUTOPILOT_INVALID),
            (dialect.MAV_TYPE_ONBOARD_CONTROLLER, dialect.MAV_AUTOPILOT_INVALID),
        ):
            session.handle_bytes(
                gcs.encode(dialect.MAVLink_heartbeat_message(kind, ap, 0, 0, 4, 3))
            )
        assert session.target is None and session.link_state is LinkState.DISCONNECTED
        autopilot.heartbeat()
        assert session.target == (1, 1)
        assert session.system_id == 1  # a companion computer uses its autopilot's system id
        assert transitions == [(LinkState.DISCONNECTED, LinkState.CONNECTED)]
        await session.close()

    run(scenario)


def test_antenna_tracker_running_ardupilot_is_not_the_autopilot() -> None:
    async def scenario() -> None:
        session, autopilot, _ = make()
        tracker = MavCodec(2, 1)
        session.handle_bytes(
            tracker.encode(
                dialect.MAVLink_heartbeat_message(
                    dialect.MAV_TYPE_ANTENNA_TRACKER,
                    dialect.MAV_AUTOPILOT_ARDUPILOTMEGA,
                    0,
                    0,
                    4,
                    3,
                )
            )
        )
        assert session.target is None
        autopilot.heartbeat()
        assert session.target == (1, 1)
        await session.close()

    run(scenario)


def test_pinned_autopilot_system_id_skips_other_vehicles() -> None:
    async def scenario() -> None:
        session, autopilot, _ = make(SessionConfig(autopilot_system_id=3))
        autopilot.heartbeat()  # system 1
        assert session.target is None
        other = FakeAutopilot(FakeTransport(), system_id=3)
        other.transport.receiver = session.handle_bytes
        other.heartbeat()
        assert session.target == (3, 1) and session.system_id == 3
        await session.close()

    run(scenario)


def test_heartbeat_sent_at_1hz_as_onboard_controller_before_and_after_discovery() -> None:
    async def scenario() -> None:
        session, autopilot, clock = make(SessionConfig(provisional_system_id=42))
        await session.tick()  # t = 100.0: due, before discovery (a udpout peer must hear us)
        (first,) = sent_heartbeats(autopilot)
        assert (first.get_srcSystem(), first.get_srcComponent()) == (42, 191)
        autopilot.heartbeat()
        clock.advance(0.5)
        await session.tick()  # t = 100.5: not due
        clock.advance(0.5)
        await session.tick()  # t = 101.0: due, now as the autopilot's system
        clock.advance(1.0)
        await session.tick()  # t = 102.0: due
        beats = sent_heartbeats(autopilot)[1:]
        assert len(beats) == 2
        assert beats[0].type == dialect.MAV_TYPE_ONBOARD_CONTROLLER
        assert beats[0].autopilot == dialect.MAV_AUTOPILOT_INVALID
        assert (beats[0].get_srcSystem(), beats[0].get_srcComponent()) == (1, 191)
        await session.close()

    run(scenario)


def test_configured_ids_are_used_from_the_start() -> None:
    async def scenario() -> None:
        session, autopilot, _ = make(SessionConfig(system_id=7, component_id=158))
        await session.tick()
        (beat,) = sent_heartbeats(autopilot)
        assert (beat.get_srcSystem(), beat.get_srcComponent()) == (7, 158)
        await session.close()

    run(scenario)


def test_link_lost_after_timeout_then_regained_with_a_reboot_event() -> None:
    async def scenario() -> None:
        session, autopilot, clock = make()
        transitions: list[tuple[LinkState, LinkState]] = []
        reboots: list[str] = []
        session.on_link_state(lambda old, new: transitions.append((old, new)))
        session.on_rebooted(reboots.append)
        autopilot.heartbeat()
        clock.advance(3.0)  # exactly the timeout: not yet lost
        await session.tick()
        assert transitions[-1] == (LinkState.DISCONNECTED, LinkState.CONNECTED)
        clock.advance(0.01)
        await session.tick()
        assert session.link_state is LinkState.LOST
        clock.advance(5.0)
        autopilot.heartbeat()
        assert transitions == [
            (LinkState.DISCONNECTED, LinkState.CONNECTED),
            (LinkState.CONNECTED, LinkState.LOST),
            (LinkState.LOST, LinkState.CONNECTED),
        ]
        assert reboots == ["heartbeat gap of 8.0 s"]
        await session.close()
        assert transitions[-1] == (LinkState.CONNECTED, LinkState.DISCONNECTED)

    run(scenario)


def test_gap_noticed_on_the_next_heartbeat_when_no_tick_ran() -> None:
    async def scenario() -> None:
        session, autopilot, clock = make()
        transitions: list[tuple[LinkState, LinkState]] = []
        reboots: list[str] = []
        session.on_link_state(lambda old, new: transitions.append((old, new)))
        session.on_rebooted(reboots.append)
        autopilot.heartbeat()
        clock.advance(4.0)  # no tick() in between
        autopilot.heartbeat()
        assert transitions[1:] == [
            (LinkState.CONNECTED, LinkState.LOST),
            (LinkState.LOST, LinkState.CONNECTED),
        ]
        assert reboots == ["heartbeat gap of 4.0 s"]
        await session.close()

    run(scenario)


def test_heartbeats_from_another_vehicle_do_not_keep_the_link_alive() -> None:
    async def scenario() -> None:
        session, autopilot, clock = make()
        autopilot.heartbeat()
        other = FakeAutopilot(FakeTransport(), system_id=2)
        other.transport.receiver = session.handle_bytes
        clock.advance(2.0)
        other.heartbeat()
        clock.advance(1.5)
        await session.tick()
        assert session.target == (1, 1)
        assert session.link_state is LinkState.LOST
        await session.close()

    run(scenario)


def test_rates_requested_on_connect_and_again_after_boot_time_goes_back() -> None:
    async def scenario() -> None:
        session, autopilot, _ = make(SessionConfig(message_rates=RATES))
        autopilot.command_results[dialect.MAV_CMD_SET_MESSAGE_INTERVAL] = [0] * 4
        reboots: list[str] = []
        session.on_rebooted(reboots.append)
        autopilot.heartbeat()
        await session.wait_rate_requests()
        first = autopilot.of_type("COMMAND_LONG")
        assert [(c.command, c.param1, c.param2) for c in first] == [
            (511, dialect.MAVLINK_MSG_ID_ATTITUDE, 100_000.0),  # 10 Hz -> 100 000 us
            (511, dialect.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 250_000.0),
        ]
        assert session.rate_results == {n: CommandResult.ACCEPTED for n in RATES}
        autopilot.system_time(60_000)
        autopilot.system_time(60_500)  # forward: nothing
        autopilot.system_time(59_800)  # back 700 ms: jitter within the 1 s tolerance
        assert reboots == []
        autopilot.system_time(1_200)
        assert reboots == ["time_boot_ms went back from 59800 to 1200"]
        await session.wait_rate_requests()
        assert len(autopilot.of_type("COMMAND_LONG")) == 4
        assert session.reboot_count == 1
        await session.close()

    run(scenario)


def test_reboot_during_rate_requests_restarts_them_and_the_waiter_survives() -> None:
    async def scenario() -> None:
        session, autopilot, _ = make(SessionConfig(message_rates={"ATTITUDE": 10.0}))
        session.commands.timeout = 0.05
        # First request unanswered (the autopilot is rebooting), the second one accepted.
        autopilot.command_results[dialect.MAV_CMD_SET_MESSAGE_INTERVAL] = [None, 0]
        autopilot.heartbeat()
        autopilot.system_time(90_000)
        await asyncio.sleep(0)  # the first request is out, its ACK wait running
        autopilot.system_time(500)  # reboot: the round is cancelled and started again
        await session.wait_rate_requests()
        assert session.rate_results == {"ATTITUDE": CommandResult.ACCEPTED}
        # Two first attempts (confirmation 0), not one attempt and its retry (confirmation 1).
        assert [c.confirmation for c in autopilot.of_type("COMMAND_LONG")] == [0, 0]
        await session.close()

    run(scenario)


def test_mode_and_armed_changes_are_reported_once_each() -> None:
    async def scenario() -> None:
        session, autopilot, _ = make()
        modes: list[tuple[int | None, int]] = []
        armed: list[tuple[bool | None, bool]] = []
        session.on_mode(lambda old, new: modes.append((old, new)))
        session.on_armed(lambda old, new: armed.append((old, new)))
        autopilot.heartbeat(ARDUPLANE_MANUAL, armed=False)
        autopilot.heartbeat(ARDUPLANE_MANUAL, armed=False)
        autopilot.heartbeat(ARDUPLANE_GUIDED, armed=True)
        assert modes == [(None, ARDUPLANE_MANUAL), (ARDUPLANE_MANUAL, ARDUPLANE_GUIDED)]
        assert armed == [(None, False), (False, True)]
        assert session.custom_mode == ARDUPLANE_GUIDED and session.armed is True
        await session.close()

    run(scenario)


def test_subscribers_by_type_and_a_faulty_one_does_not_starve_the_rest() -> None:
    async def scenario() -> None:
        session, autopilot, _ = make()
        seen: list[int] = []

        def broken(_msg: Any) -> None:
            raise RuntimeError("subscriber bug")

        session.subscribe("ATTITUDE", broken)
        unsubscribe = session.subscribe("ATTITUDE", lambda m: seen.append(m.time_boot_ms))
        everything: list[str] = []
        session.subscribe("*", lambda m: everything.append(m.get_type()))
        autopilot.say(dialect.MAVLink_attitude_message(10, 0, 0, 0, 0, 0, 0))
        unsubscribe()
        autopilot.say(dialect.MAVLink_attitude_message(20, 0, 0, 0, 0, 0, 0))
        assert seen == [10]
        assert everything == ["ATTITUDE", "ATTITUDE"]
        await session.close()

    run(scenario)


def test_a_raising_link_listener_does_not_break_mode_tracking() -> None:
    async def scenario() -> None:
        session, autopilot, _ = make()

        def broken(_old: LinkState, _new: LinkState) -> None:
            raise RuntimeError("listener bug")

        session.on_link_state(broken)
        autopilot.heartbeat(ARDUPLANE_GUIDED)
        assert session.link_state is LinkState.CONNECTED
        assert session.custom_mode == ARDUPLANE_GUIDED
        await session.close()

    run(scenario)


def test_close_is_idempotent_and_closes_the_transport_once() -> None:
    async def scenario() -> None:
        transport = FakeTransport()
        session = MavlinkSession(transport, SessionConfig(system_id=1, tick_interval=0.001))
        await session.start()
        await asyncio.sleep(0.01)  # let the background task send at least one heartbeat
        await session.close()
        await session.close()
        assert transport.close_calls == 1
        assert len(transport.sent) >= 1

    run(scenario)


def test_config_rejects_unknown_message_and_bad_timeout() -> None:
    with pytest.raises(ValueError, match="'ATTITUDES' is not a message"):
        SessionConfig(message_rates={"ATTITUDES": 1.0})
    with pytest.raises(ValueError, match=r"message_rates\['ATTITUDE'\] = -1.0 Hz"):
        SessionConfig(message_rates={"ATTITUDE": -1.0})
    with pytest.raises(ValueError, match=r"heartbeat_timeout 1\.0 s must exceed"):
        SessionConfig(heartbeat_timeout=1.0)


def test_an_autopilot_back_under_a_new_system_id_is_warned_about_not_adopted(
    caplog: pytest.LogCaptureFixture,
) -> None:
    """SYSID_THISMAV changed and rebooted, or a second aircraft on the radio: either way the
    session keeps its target (commanding another aircraft is the worse failure) and says why
    the link stays lost, once per source."""

    async def scenario() -> None:
        session, autopilot, clock = make()
        autopilot.heartbeat()
        clock.advance(3.5)
        await session.tick()
        assert session.link_state is LinkState.LOST
        renamed = FakeAutopilot(FakeTransport(), system_id=7)
        renamed.transport.receiver = session.handle_bytes
        gcs = MavCodec(255, 190)
        with caplog.at_level("WARNING", logger="crosswind.mavlink.session"):
            for _ in range(3):
                renamed.heartbeat()
                session.handle_bytes(gcs.encode(dialect.MAVLink_heartbeat_message(
                    dialect.MAV_TYPE_GCS, dialect.MAV_AUTOPILOT_INVALID, 0, 0, 4, 3)))
                clock.advance(1.0)
        assert session.target == (1, 1)
        assert session.link_state is LinkState.LOST
        assert session.other_autopilots == {(7, 1)}
        warnings = [r.getMessage() for r in caplog.records if "heard while ours" in r.getMessage()]
        assert len(warnings) == 1 and "system 7" in warnings[0] and "SYSID_THISMAV" in warnings[0]
        autopilot.heartbeat()  # ours comes back: the link is regained as before
        assert session.link_state is LinkState.CONNECTED
        await session.close()

    run(scenario)
