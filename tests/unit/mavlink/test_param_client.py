"""read_param: one of the autopilot's parameters by id; no answer (an unknown id, as
ArduPilot does) is None after the attempts; a value from anyone else does not count."""

from __future__ import annotations

import asyncio

from crosswind.mavlink.codec import MavCodec, dialect
from crosswind.mavlink.param_client import read_param
from crosswind.mavlink.session import MavlinkSession

from . import FakeAutopilot, FakeClock, FakeTransport


def connected() -> tuple[MavlinkSession, FakeAutopilot, FakeTransport]:
    transport = FakeTransport()
    autopilot = FakeAutopilot(transport, params={"AIRSPEED_MIN": 10.0, "AIRSPEED_MAX": 22.0})
    session = MavlinkSession(transport, now=FakeClock())
    autopilot.heartbeat()
    return session, autopilot, transport


def test_a_parameter_is_read_from_the_autopilot_by_id() -> None:
    async def scenario() -> None:
        session, autopilot, _ = connected()
        assert await read_param(session, "AIRSPEED_MIN") == 10.0
        (req,) = autopilot.of_type("PARAM_REQUEST_READ")
        assert (req.target_system, req.target_component, req.param_id, req.param_index) == (
            1, 1, "AIRSPEED_MIN", -1)

    asyncio.run(scenario())


def test_an_unknown_parameter_is_none_after_every_attempt() -> None:
    async def scenario() -> None:
        session, autopilot, _ = connected()
        assert await read_param(session, "ARSPD_FBW_MIN", timeout_s=0.02, attempts=3) is None
        assert len(autopilot.of_type("PARAM_REQUEST_READ")) == 3

    asyncio.run(scenario())


def test_a_value_from_another_system_is_not_the_autopilots() -> None:
    async def scenario() -> None:
        session, autopilot, transport = connected()
        autopilot.params.clear()  # the autopilot stays silent...
        other = MavCodec(7, 1)  # ...while another vehicle on the link answers
        task = asyncio.create_task(read_param(session, "AIRSPEED_MIN", timeout_s=0.05,
                                              attempts=1))
        await asyncio.sleep(0)
        transport.inject(other.encode(dialect.MAVLink_param_value_message(
            b"AIRSPEED_MIN", 5.0, dialect.MAV_PARAM_TYPE_INT16, 1, 0)))
        assert await task is None

    asyncio.run(scenario())


def test_no_autopilot_discovered_reads_nothing() -> None:
    async def scenario() -> None:
        transport = FakeTransport()
        FakeAutopilot(transport)  # silent: no heartbeat yet
        session = MavlinkSession(transport, now=FakeClock())
        assert await read_param(session, "AIRSPEED_MIN") is None
        assert transport.sent == []

    asyncio.run(scenario())
