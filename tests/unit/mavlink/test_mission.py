"""Mission download against a fake autopilot, DO_LAND_START split, QGC WPL 110 files."""

from __future__ import annotations

import asyncio
from collections.abc import Awaitable, Callable
from typing import Any

import pytest

from crosswind.mavlink.codec import dialect
from crosswind.mavlink.mission import (
    MissionClient,
    MissionError,
    MissionItem,
    WplError,
    format_wpl,
    items_after_land_start,
    parse_wpl,
)
from crosswind.mavlink.session import MavlinkSession

from . import FakeAutopilot, FakeClock, FakeTransport

WAYPOINT, LAND, LAND_START = 16, 21, 189
REL = dialect.MAV_FRAME_GLOBAL_RELATIVE_ALT
MISSION = [
    MissionItem(0, 0, WAYPOINT, x=-35.363261, y=149.16523, z=584.0),  # home
    MissionItem(1, REL, WAYPOINT, x=-35.36, y=149.165, z=50.0, current=True),
    MissionItem(2, 0, LAND_START, x=-35.3625, y=149.1652),
    MissionItem(3, REL, WAYPOINT, param2=25.0, x=-35.365, y=149.166, z=30.0),
    MissionItem(4, REL, LAND, param1=0.0, x=-35.3632, y=149.1652, z=0.0),
    MissionItem(5, dialect.MAV_FRAME_LOCAL_NED, WAYPOINT, x=123.4567, y=-8.5, z=-20.0),
]


def run(scenario: Callable[[], Awaitable[None]]) -> None:
    asyncio.run(scenario())  # type: ignore[arg-type]


def connected() -> tuple[MavlinkSession, FakeAutopilot]:
    transport = FakeTransport()
    autopilot = FakeAutopilot(transport, mission=list(MISSION))
    session = MavlinkSession(transport, now=FakeClock())
    autopilot.heartbeat()
    return session, autopilot


def test_download_round_trip_and_final_ack() -> None:
    async def scenario() -> None:
        session, autopilot = connected()
        items = await MissionClient(session).download()
        assert items == MISSION
        kinds = [m.get_type() for m in autopilot.received if m.get_type().startswith("MISSION")]
        assert kinds == ["MISSION_REQUEST_LIST"] + ["MISSION_REQUEST_INT"] * 6 + ["MISSION_ACK"]
        (ack,) = autopilot.of_type("MISSION_ACK")
        assert (ack.target_system, ack.target_component, ack.type) == (1, 1, 0)
        await session.close()

    run(scenario)


def test_lost_requests_are_resent() -> None:
    async def scenario() -> None:
        session, autopilot = connected()
        autopilot.drop_once = {("MISSION_REQUEST_LIST", -1), ("MISSION_REQUEST_INT", 2)}
        client = MissionClient(session, timeout=0.02, retries=2)
        assert await client.download() == MISSION
        assert [m.seq for m in autopilot.of_type("MISSION_REQUEST_INT")] == [0, 1, 2, 2, 3, 4, 5]
        assert client.requests_sent == 2 + 7 + 1  # and the count asked again after the gap
        assert [m.type for m in autopilot.of_type("MISSION_ACK")] == [0]
        await session.close()

    run(scenario)


def test_silent_autopilot_gives_an_error_naming_the_stage() -> None:
    async def scenario() -> None:
        session, autopilot = connected()
        autopilot.drop_once = {("MISSION_REQUEST_INT", 0)}
        client = MissionClient(session, timeout=0.02, retries=0)
        with pytest.raises(MissionError, match="MISSION_REQUEST_INT seq 0: no answer after 1"):
            await client.download()
        await session.close()

    run(scenario)


def test_error_ack_instead_of_count_aborts() -> None:
    async def scenario() -> None:
        session, autopilot = connected()
        autopilot.transport.on_send = None  # answer by hand
        download = asyncio.ensure_future(MissionClient(session, timeout=1.0).download())
        await asyncio.sleep(0)
        autopilot.say(
            dialect.MAVLink_mission_ack_message(1, 191, dialect.MAV_MISSION_UNSUPPORTED, 0)
        )
        with pytest.raises(MissionError, match="autopilot answered MAV_MISSION_UNSUPPORTED"):
            await download
        await session.close()

    run(scenario)


def test_empty_mission_is_acknowledged_immediately() -> None:
    async def scenario() -> None:
        session, autopilot = connected()
        autopilot.mission = []
        assert await MissionClient(session).download() == []
        assert autopilot.of_type("MISSION_REQUEST_INT") == []
        assert len(autopilot.of_type("MISSION_ACK")) == 1
        await session.close()

    run(scenario)


GCS = (255, 190)  # another client on a link that fans the autopilot's replies out to it
DENIED = dialect.MAV_MISSION_DENIED
CANCELLED = dialect.MAV_MISSION_OPERATION_CANCELLED
NEW_MISSION = [MissionItem(0, 0, WAYPOINT, x=-35.0, y=149.0, z=500.0),
               MissionItem(1, REL, LAND, x=-35.1, y=149.1, z=0.0)]


def answering(autopilot: FakeAutopilot, answer: Callable[[Any], Any]) -> list[str]:
    """Route the fake's replies through ``answer(msg)``: it returns a reply, None to stay
    silent, or ``DEFAULT`` for the fake's own. Returns the log of request kinds seen."""
    seen: list[str] = []
    default = autopilot._answer

    def wrapped(msg: Any) -> Any:
        seen.append(msg.get_type())
        reply = answer(msg)
        return default(msg) if reply is DEFAULT else reply

    autopilot._answer = wrapped  # type: ignore[method-assign]
    return seen


DEFAULT = object()


def later(autopilot: FakeAutopilot, msg: Any) -> None:
    asyncio.get_running_loop().call_soon(autopilot.say, msg)


def denied(msg: Any) -> Any:
    return dialect.MAVLink_mission_ack_message(msg.get_srcSystem(), msg.get_srcComponent(),
                                               DENIED, 0)


def test_replies_addressed_to_another_client_are_not_ours() -> None:
    async def scenario() -> None:
        session, autopilot = connected()

        def answer(msg: Any) -> Any:
            if msg.get_type() == "MISSION_REQUEST_INT" and msg.seq == 1:
                # the GCS's transfer failed: its error ACK must not end ours
                later(autopilot, dialect.MAVLink_mission_ack_message(
                    *GCS, dialect.MAV_MISSION_INVALID_SEQUENCE, 0))
            if msg.get_type() == "MISSION_REQUEST_INT" and msg.seq == 2 and not resent:
                resent.append(True)  # our request is lost; the GCS's seq 2 comes back
                later(autopilot, MissionItem(2, REL, WAYPOINT, x=10.0, y=20.0,
                                             z=999.0).to_mission_item_int(*GCS))
                return None
            return DEFAULT

        resent: list[bool] = []
        answering(autopilot, answer)
        client = MissionClient(session, timeout=0.05, retries=1)
        assert await client.download() == MISSION
        assert [m.seq for m in autopilot.of_type("MISSION_REQUEST_INT")] == [0, 1, 2, 2, 3, 4, 5]
        await session.close()

    run(scenario)


def test_count_addressed_to_another_client_is_not_ours() -> None:
    async def scenario() -> None:
        session, autopilot = connected()

        def answer(msg: Any) -> Any:
            if msg.get_type() == "MISSION_REQUEST_LIST" and not autopilot.of_type("MISSION_ACK"):
                later(autopilot, dialect.MAVLink_mission_count_message(*GCS, 2, 0))
            return DEFAULT

        answering(autopilot, answer)
        assert await MissionClient(session, timeout=0.05).download() == MISSION
        await session.close()

    run(scenario)


def test_denied_while_another_client_uploads_is_retried_after_a_pause() -> None:
    async def scenario() -> None:
        session, autopilot = connected()
        busy = [True]

        def answer(msg: Any) -> Any:
            if msg.get_type() == "MISSION_REQUEST_LIST" and busy:
                busy.clear()
                return denied(msg)
            return DEFAULT

        seen = answering(autopilot, answer)
        client = MissionClient(session, timeout=0.02, retries=2)
        assert await client.download() == MISSION
        assert seen.count("MISSION_REQUEST_LIST") == 2
        await session.close()

    run(scenario)


def test_mission_replaced_during_the_download_is_downloaded_again_not_mixed() -> None:
    async def scenario() -> None:
        session, autopilot = connected()

        def answer(msg: Any) -> Any:
            if msg.get_type() == "MISSION_REQUEST_INT" and msg.seq == 1 and (
                    autopilot.mission is not NEW_MISSION):
                autopilot.mission = NEW_MISSION  # a GCS uploads: busy, then another mission
                return denied(msg)
            return DEFAULT

        seen = answering(autopilot, answer)
        client = MissionClient(session, timeout=0.02, retries=2)
        assert await client.download() == NEW_MISSION
        assert seen.count("MISSION_REQUEST_LIST") == 2  # first, then the restart
        await session.close()

    run(scenario)


def test_mission_replaced_while_an_item_was_resent_is_caught_by_the_count() -> None:
    async def scenario() -> None:
        session, autopilot = connected()
        extra = MissionItem(6, REL, WAYPOINT, x=-35.2, y=149.2, z=40.0)

        def answer(msg: Any) -> Any:
            if msg.get_type() == "MISSION_REQUEST_INT" and msg.seq == 2 and (
                    len(autopilot.mission) == len(MISSION)):
                autopilot.mission = [*MISSION, extra]  # uploaded unseen while we waited
                return None
            return DEFAULT

        seen = answering(autopilot, answer)
        client = MissionClient(session, timeout=0.02, retries=2)
        assert await client.download() == [*MISSION, extra]
        assert seen.count("MISSION_REQUEST_LIST") == 3  # first, the count check, the restart
        assert [m.type for m in autopilot.of_type("MISSION_ACK")] == [0]
        await session.close()

    run(scenario)


def test_denied_on_every_try_names_the_refusal() -> None:
    async def scenario() -> None:
        session, autopilot = connected()
        answering(autopilot, denied)
        client = MissionClient(session, timeout=0.02, retries=2)
        with pytest.raises(MissionError, match="MISSION_REQUEST_LIST: autopilot answered "
                           "MAV_MISSION_DENIED on all 3 tries"):
            await client.download()
        await session.close()

    run(scenario)


def test_cancelled_download_tells_the_autopilot() -> None:
    async def scenario() -> None:
        session, autopilot = connected()
        autopilot.drop_once = {("MISSION_REQUEST_INT", 1)}
        task = asyncio.ensure_future(MissionClient(session, timeout=1.0).download())
        await asyncio.sleep(0.01)
        task.cancel()
        with pytest.raises(asyncio.CancelledError):
            await task
        (ack,) = autopilot.of_type("MISSION_ACK")
        assert (ack.target_system, ack.target_component, ack.type, ack.mission_type) == (
            1, 1, CANCELLED, 0)
        await session.close()

    run(scenario)


def test_timed_out_download_tells_the_autopilot_an_error_ack_does_not() -> None:
    async def scenario() -> None:
        session, autopilot = connected()
        autopilot.drop_once = {("MISSION_REQUEST_INT", 1)}
        with pytest.raises(MissionError, match="no answer"):
            await MissionClient(session, timeout=0.02, retries=0).download()
        assert [a.type for a in autopilot.of_type("MISSION_ACK")] == [CANCELLED]
        answering(autopilot, lambda msg: dialect.MAVLink_mission_ack_message(
            1, 191, dialect.MAV_MISSION_UNSUPPORTED, 0))
        with pytest.raises(MissionError, match="MAV_MISSION_UNSUPPORTED"):
            await MissionClient(session, timeout=0.02).download()
        assert [a.type for a in autopilot.of_type("MISSION_ACK")] == [CANCELLED]
        await session.close()

    run(scenario)


def test_items_after_land_start() -> None:
    assert items_after_land_start(MISSION) == MISSION[3:]
    assert items_after_land_start(MISSION[:2]) == []


# -- QGC WPL 110 ----------------------------------------------------------------------------

QGC_SAMPLE = """QGC WPL 110
0\t1\t0\t16\t0\t0\t0\t0\t-35.363262\t149.165237\t584.090000\t1
1\t0\t3\t22\t15.000000\t0.000000\t0.000000\t0.000000\t0.000000\t0.000000\t40.000000\t1
2\t0\t3\t16 0 0 0 0 -35.3624 149.1622 60 1
"""


def test_wpl_reads_a_qgc_file_with_tabs_or_spaces() -> None:
    items = parse_wpl(QGC_SAMPLE)
    assert [(i.seq, i.command, i.frame) for i in items] == [(0, 16, 0), (1, 22, 3), (2, 16, 3)]
    assert items[0].current and not items[1].current
    assert items[1].param1 == 15.0 and items[1].z == 40.0
    assert (items[2].x, items[2].y, items[2].z) == (-35.3624, 149.1622, 60.0)


def test_wpl_round_trip_is_exact() -> None:
    text = format_wpl(MISSION)
    assert text.splitlines()[0] == "QGC WPL 110"
    assert text.splitlines()[2] == "1\t1\t3\t16\t0.0\t0.0\t0.0\t0.0\t-35.36\t149.165\t50.0\t1"
    assert parse_wpl(text) == MISSION


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("QGC WPL 100\n", "m.txt:1: header 'QGC WPL 100': expected 'QGC WPL 110'"),
        ("QGC WPL 110\n0\t1\t0\t16\n", "m.txt:2: line '0\\t1\\t0\\t16': expected 12 fields, got 4"),
        (
            "QGC WPL 110\n0 0 0 16 0 0 0 0 -35.1 abc 10 1\n",
            "m.txt:2: y/lon 'abc': not a number",
        ),
        ("QGC WPL 110\n0 2 0 16 0 0 0 0 1 2 3 1\n", "m.txt:2: current '2': outside [0, 1]"),
        (
            "QGC WPL 110\n0 0 0 16 0 0 0 0 1 2 3 1\n2 0 0 16 0 0 0 0 1 2 3 1\n",
            "m.txt:3: index '2': expected 1 (in order)",
        ),
        ("QGC WPL 110\n0 0 0 16.5 0 0 0 0 1 2 3 1\n", "m.txt:2: command '16.5': not an integer"),
        ("QGC WPL 110\n0 0 0 16 nan 0 0 0 1 2 3 1\n", "m.txt:2: param1 'nan': NaN is not allowed"),
    ],
)
def test_wpl_errors_name_line_field_and_value(text: str, message: str) -> None:
    with pytest.raises(WplError) as info:
        parse_wpl(text, "m.txt")
    assert str(info.value) == message
