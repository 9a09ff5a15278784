"""Command sender: ACK matching, retries with confirmation, timeout, fire-and-forget counts."""

from __future__ import annotations

import asyncio
from collections.abc import Awaitable, Callable

import pytest

from crosswind.mavlink.codec import dialect
from crosswind.mavlink.commands import CommandResult, NotConnectedError
from crosswind.mavlink.session import MavlinkSession

from . import FakeAutopilot, FakeClock, FakeTransport

HEADING = dialect.MAV_CMD_GUIDED_CHANGE_HEADING  # 43002, ArduPlane GUIDED course setpoint
ALT = dialect.MAV_CMD_GUIDED_CHANGE_ALTITUDE
ARM = dialect.MAV_CMD_COMPONENT_ARM_DISARM


def run(scenario: Callable[[], Awaitable[None]]) -> None:
    asyncio.run(scenario())  # type: ignore[arg-type]


def connected() -> tuple[MavlinkSession, FakeAutopilot]:
    transport = FakeTransport()
    autopilot = FakeAutopilot(transport)
    session = MavlinkSession(transport, now=FakeClock())
    session.commands.timeout = 0.02  # only the unanswered attempts wait this long
    autopilot.heartbeat()
    return session, autopilot


def test_command_long_accepted_on_first_try() -> None:
    async def scenario() -> None:
        session, autopilot = connected()
        autopilot.command_results[ARM] = [dialect.MAV_RESULT_ACCEPTED]
        assert await session.commands.send_command_long(ARM, 1.0) is CommandResult.ACCEPTED
        (cmd,) = autopilot.of_type("COMMAND_LONG")
        assert (cmd.target_system, cmd.target_component, cmd.param1) == (1, 1, 1.0)
        assert cmd.confirmation == 0
        assert session.commands.results == {CommandResult.ACCEPTED: 1}
        await session.close()

    run(scenario)


def test_denied_is_returned_without_retrying() -> None:
    async def scenario() -> None:
        session, autopilot = connected()
        autopilot.command_results[ARM] = [dialect.MAV_RESULT_DENIED, dialect.MAV_RESULT_ACCEPTED]
        assert await session.commands.send_command_long(ARM, 1.0) is CommandResult.DENIED
        assert len(autopilot.of_type("COMMAND_LONG")) == 1
        await session.close()

    run(scenario)


def test_lost_attempts_are_retried_with_confirmation_incremented() -> None:
    async def scenario() -> None:
        session, autopilot = connected()
        autopilot.command_results[ARM] = [None, None, dialect.MAV_RESULT_ACCEPTED]
        assert await session.commands.send_command_long(ARM, 1.0) is CommandResult.ACCEPTED
        assert [c.confirmation for c in autopilot.of_type("COMMAND_LONG")] == [0, 1, 2]
        await session.close()

    run(scenario)


def test_timeout_after_all_retries() -> None:
    async def scenario() -> None:
        session, autopilot = connected()
        result = await session.commands.send_command_long(ARM, 1.0, retries=2)
        assert result is CommandResult.TIMEOUT
        assert len(autopilot.of_type("COMMAND_LONG")) == 3  # 1 + 2 retries
        assert session.commands.results == {CommandResult.TIMEOUT: 1}
        await session.close()

    run(scenario)


def test_in_progress_keeps_waiting_for_the_final_ack_without_resending() -> None:
    async def scenario() -> None:
        session, autopilot = connected()
        ack = dialect.MAVLink_command_ack_message
        pending = asyncio.ensure_future(session.commands.send_command_long(ARM, 1.0))
        await asyncio.sleep(0)  # the command is sent
        autopilot.say(ack(ARM, dialect.MAV_RESULT_IN_PROGRESS, 50, 0, 1, 191))
        await asyncio.sleep(0.05)  # longer than the ACK timeout: must not resend
        autopilot.say(ack(ARM, dialect.MAV_RESULT_FAILED, 0, 0, 1, 191))
        assert await pending is CommandResult.FAILED
        assert len(autopilot.of_type("COMMAND_LONG")) == 1
        await session.close()

    run(scenario)


def test_ack_from_another_system_or_for_another_command_is_ignored() -> None:
    async def scenario() -> None:
        session, autopilot = connected()
        pending = asyncio.ensure_future(session.commands.send_command_long(ARM, 1.0, retries=0))
        await asyncio.sleep(0)
        stranger = FakeAutopilot(FakeTransport(), system_id=9)
        stranger.transport.receiver = session.handle_bytes
        stranger.say(dialect.MAVLink_command_ack_message(ARM, 0, 0, 0, 1, 191))
        autopilot.say(dialect.MAVLink_command_ack_message(HEADING, 0, 0, 0, 1, 191))
        assert await pending is CommandResult.TIMEOUT
        await session.close()

    run(scenario)


MODE = dialect.MAV_CMD_DO_SET_MODE
OTHER_COMPONENT = 240  # e.g. MAVROS on the same companion, sharing the autopilot's system id


def test_ack_addressed_to_another_component_of_our_system_is_not_ours() -> None:
    async def scenario() -> None:
        session, autopilot = connected()
        assert session.component_id == 191
        pending = asyncio.ensure_future(session.commands.send_command_long(MODE, 1.0, 10.0,
                                                                           retries=0))
        await asyncio.sleep(0)
        autopilot.say(dialect.MAVLink_command_ack_message(MODE, 0, 0, 0, 1, OTHER_COMPONENT))
        assert await pending is CommandResult.TIMEOUT
        await session.close()

    run(scenario)


def test_refusal_addressed_to_another_component_is_not_counted_as_ours() -> None:
    async def scenario() -> None:
        session, autopilot = connected()
        await session.commands.send_command_int_nowait(HEADING, 0.0, 90.0, 5.0)
        ack, failed = dialect.MAVLink_command_ack_message, dialect.MAV_RESULT_FAILED
        autopilot.say(ack(HEADING, failed, 0, 0, 1, OTHER_COMPONENT))
        assert session.commands.refusals == 0
        autopilot.say(ack(HEADING, failed, 0, 0, 0, 0))
        assert session.commands.refusals == 1  # older firmware: target left 0, still ours
        await session.close()

    run(scenario)


def test_late_ack_of_a_timed_out_call_does_not_answer_the_next_call() -> None:
    async def scenario() -> None:
        session, autopilot = connected()
        transport = autopilot.transport
        assert await session.commands.send_command_long(MODE, 1.0, 10.0, retries=0) is (
            CommandResult.TIMEOUT)
        autopilot.command_results[MODE] = [dialect.MAV_RESULT_ACCEPTED]
        send = transport.send

        async def slow_send(data: bytes) -> None:
            # the first call's FAILED arrives while the next call's packet is being written
            autopilot.say(dialect.MAVLink_command_ack_message(MODE, 4, 0, 0, 1, 191))
            await asyncio.sleep(0)
            await send(data)

        transport.send = slow_send  # type: ignore[method-assign]
        result = await session.commands.send_command_long(MODE, 1.0, 11.0, retries=0)
        assert result is CommandResult.ACCEPTED
        await session.close()

    run(scenario)


def test_command_int_carries_frame_and_scaled_position() -> None:
    async def scenario() -> None:
        session, autopilot = connected()
        autopilot.command_results[dialect.MAV_CMD_DO_REPOSITION] = [None, 0]
        result = await session.commands.send_command_int(
            dialect.MAV_CMD_DO_REPOSITION, -1.0, x=-353_632_610, y=1_491_652_300, z=580.0
        )
        assert result is CommandResult.ACCEPTED
        first, second = autopilot.of_type("COMMAND_INT")
        assert (first.frame, first.x, first.y, first.z) == (6, -353_632_610, 1_491_652_300, 580.0)
        assert second.x == first.x  # COMMAND_INT has no confirmation field: resent unchanged
        with pytest.raises(ValueError, match=r"x=2147483648 must be an int32"):
            await session.commands.send_command_int(HEADING, x=2**31)
        await session.close()

    run(scenario)


def test_fire_and_forget_counts_refusals_as_acks_arrive() -> None:
    async def scenario() -> None:
        session, autopilot = connected()
        accepted, denied = dialect.MAV_RESULT_ACCEPTED, dialect.MAV_RESULT_TEMPORARILY_REJECTED
        autopilot.command_results[HEADING] = [accepted, denied, accepted, denied]
        for course_deg in (10, 20, 30, 40):
            await session.commands.send_command_int_nowait(HEADING, 0.0, float(course_deg), 5.0)
        await asyncio.sleep(0)  # the fake's replies are scheduled with call_soon
        commands = session.commands
        assert commands.nowait_sent == 4
        assert commands.async_results == {
            CommandResult.ACCEPTED: 2,
            CommandResult.TEMPORARILY_REJECTED: 2,
        }
        assert commands.refusals == 2
        assert commands.results == {}  # nothing waited
        await session.close()

    run(scenario)


def test_unsolicited_ack_is_not_counted() -> None:
    async def scenario() -> None:
        session, autopilot = connected()
        autopilot.say(dialect.MAVLink_command_ack_message(HEADING, 4, 0, 0, 1, 191))
        assert session.commands.async_results == {}
        await session.close()

    run(scenario)


def test_sending_before_discovery_raises_not_connected() -> None:
    async def scenario() -> None:
        session = MavlinkSession(FakeTransport(), now=FakeClock())
        with pytest.raises(NotConnectedError, match="no autopilot discovered"):
            await session.commands.send_command_long(ARM, 1.0)
        await session.close()

    run(scenario)
