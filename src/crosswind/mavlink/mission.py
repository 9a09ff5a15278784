"""Mission download client (MAVLink mission protocol) and the QGC WPL 110 file format.

Download (mavlink.io mission protocol, as ArduPilot's GCS_MAVLink answers it):
MISSION_REQUEST_LIST -> MISSION_COUNT -> for each seq MISSION_REQUEST_INT -> MISSION_ITEM_INT
-> finally MISSION_ACK(ACCEPTED). A request that is not answered within `timeout` is resent, at
most `retries` times; an item with another seq is ignored (a late duplicate). Only replies
addressed to us count (target system and component ours, or 0): ArduPilot addresses every reply
to the requester, and a link may fan them out to a GCS as well (MAVProxy --out). A MISSION_ACK
with an error ends the transfer with MissionError, except MAV_MISSION_DENIED, which ArduPilot
answers while another client uploads: after a pause (`timeout`) the request is sent again
within the same budget, and a DENIED for an item restarts the download from the count (the
upload is replacing the mission under us). When an item had to be resent (a gap in which an
upload could have happened unseen), the count is asked again at the end: changed, the download
starts over, so items of two missions are never mixed (the same count with other items cannot
be told apart). A download cancelled or given up sends MISSION_ACK(OPERATION_CANCELLED) (the
devguide's "Canceling Operations"). In ArduPilot, seq 0 is the home position.
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Protocol

from crosswind.mavlink.codec import MavMessage, dialect
from crosswind.mavlink.commands import NotConnectedError
from crosswind.mavlink.transport import FileLineError, MavlinkError

__all__ = [
    "MissionClient",
    "MissionError",
    "MissionItem",
    "WplError",
    "format_wpl",
    "items_after_land_start",
    "parse_wpl",
]

MAV_CMD_DO_LAND_START = dialect.MAV_CMD_DO_LAND_START  # 189
WPL_HEADER = "QGC WPL 110"

_GLOBAL_FRAMES = frozenset({0, 3, 5, 6, 10, 11})  # x, y are degrees * 1e7 in MISSION_ITEM_INT
_LOCAL_FRAMES = frozenset({1, 4, 7, 8, 9, 12, 20, 21})  # x, y are metres * 1e4
# MAV_FRAME_MISSION (2) and anything else: x, y are the raw int32 param5/param6.


class MissionError(MavlinkError):
    """A mission transfer that failed: names the stage, the sequence number and the cause."""


class WplError(FileLineError):
    """A QGC WPL 110 line that cannot be read: names line number, field and value."""


@dataclass(frozen=True)
class MissionItem:
    """One mission item in file units: x/y degrees for global frames, metres for local ones."""

    seq: int
    frame: int
    command: int
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    current: bool = False
    autocontinue: bool = True

    @staticmethod
    def _scale(frame: int) -> float:
        if frame in _GLOBAL_FRAMES:
            return 1e7
        if frame in _LOCAL_FRAMES:
            return 1e4
        return 1.0

    @classmethod
    def from_mission_item_int(cls, msg: MavMessage) -> MissionItem:
        scale = cls._scale(int(msg.frame))
        return cls(
            seq=int(msg.seq),
            frame=int(msg.frame),
            command=int(msg.command),
            param1=float(msg.param1),
            param2=float(msg.param2),
            param3=float(msg.param3),
            param4=float(msg.param4),
            x=msg.x / scale,
            y=msg.y / scale,
            z=float(msg.z),
            current=bool(msg.current),
            autocontinue=bool(msg.autocontinue),
        )

    def to_mission_item_int(
        self, target_system: int, target_component: int, mission_type: int = 0
    ) -> MavMessage:
        scale = self._scale(self.frame)
        return dialect.MAVLink_mission_item_int_message(
            target_system,
            target_component,
            self.seq,
            self.frame,
            self.command,
            int(self.current),
            int(self.autocontinue),
            self.param1,
            self.param2,
            self.param3,
            self.param4,
            round(self.x * scale),
            round(self.y * scale),
            self.z,
            mission_type,
        )


def items_after_land_start(items: Sequence[MissionItem]) -> list[MissionItem]:
    """The items after the first DO_LAND_START (189): ArduPilot's landing sequence.
    Empty if the mission has no DO_LAND_START."""
    for index, item in enumerate(items):
        if item.command == MAV_CMD_DO_LAND_START:
            return list(items[index + 1 :])
    return []


# -- download client -------------------------------------------------------------------------


class MissionLink(Protocol):
    @property
    def target(self) -> tuple[int, int] | None: ...

    @property
    def system_id(self) -> int: ...

    @property
    def component_id(self) -> int: ...

    async def send(self, msg: MavMessage) -> None: ...

    def subscribe(
        self, msg_type: str, callback: Callable[[MavMessage], None]
    ) -> Callable[[], None]: ...


class MissionClient:
    """Downloads the autopilot's mission (or fence/rally with another mission_type)."""

    def __init__(self, link: MissionLink, *, timeout: float = 1.5, retries: int = 5) -> None:
        if timeout <= 0 or retries < 0:
            raise ValueError(
                f"MissionClient: timeout {timeout} must be > 0, retries {retries} >= 0"
            )
        self._link = link
        self.timeout = timeout
        self.retries = retries
        self._lock = asyncio.Lock()
        self.requests_sent = 0

    async def download(
        self, mission_type: int = dialect.MAV_MISSION_TYPE_MISSION
    ) -> list[MissionItem]:
        target = self._link.target
        if target is None:
            raise NotConnectedError("mission download: no autopilot discovered yet")
        async with self._lock:
            inbox: asyncio.Queue[MavMessage] = asyncio.Queue()

            def collect(msg: MavMessage) -> None:
                if (
                    (msg.get_srcSystem(), msg.get_srcComponent()) == target
                    and msg.target_system in (0, self._link.system_id)
                    and msg.target_component in (0, self._link.component_id)
                    and getattr(msg, "mission_type", 0) == mission_type
                ):
                    inbox.put_nowait(msg)

            unsubscribe = [
                self._link.subscribe(kind, collect)
                for kind in ("MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ACK")
            ]
            transfer = _Transfer(self, target, mission_type, inbox)
            try:
                return await transfer.run()
            finally:
                for undo in unsubscribe:
                    undo()
                if not transfer.ended:  # cancelled or given up: tell the autopilot
                    await self._link.send(transfer.ack(dialect.MAV_MISSION_OPERATION_CANCELLED))


class _Denied(MissionError):
    """MAV_MISSION_DENIED for an item: another client is uploading, start over."""


class _Transfer:
    """One download's state: its inbox, whether a resend left a gap, whether it ended (our
    final ACK sent, or the autopilot ended it with an error ACK)."""

    def __init__(
        self,
        client: MissionClient,
        target: tuple[int, int],
        mission_type: int,
        inbox: asyncio.Queue[MavMessage],
    ) -> None:
        self.client = client
        self.target = target
        self.mission_type = mission_type
        self.inbox = inbox
        self.resent = False
        self.ended = False

    def ack(self, result: int) -> MavMessage:
        return dialect.MAVLink_mission_ack_message(*self.target, result, self.mission_type)

    async def run(self) -> list[MissionItem]:
        starts = 1 + self.client.retries
        for _start in range(starts):
            try:
                items = await self._once()
            except _Denied:
                continue
            if items is not None:
                await self.client._link.send(self.ack(dialect.MAV_MISSION_ACCEPTED))
                self.ended = True
                return items
        raise MissionError(
            f"mission download: the mission changed during all {starts} downloads (another "
            "client uploading?)"
        )

    async def _count(self) -> int:
        msg = await self._exchange(
            dialect.MAVLink_mission_request_list_message(*self.target, self.mission_type),
            lambda m: m.get_type() == "MISSION_COUNT",
            "MISSION_REQUEST_LIST",
        )
        return int(msg.count)

    async def _once(self) -> list[MissionItem] | None:
        """The items, or None if the count changed during the download (start over)."""
        count = await self._count()
        self.resent = False  # only a gap between the count and the last item matters
        items: list[MissionItem] = []
        for seq in range(count):
            msg = await self._exchange(
                dialect.MAVLink_mission_request_int_message(*self.target, seq, self.mission_type),
                lambda m, s=seq: m.get_type() == "MISSION_ITEM_INT" and m.seq == s,  # type: ignore[misc]
                f"MISSION_REQUEST_INT seq {seq}",
                restart_on_denied=True,
            )
            items.append(MissionItem.from_mission_item_int(msg))
        if self.resent and count and await self._count() != count:
            return None
        return items

    async def _exchange(
        self,
        request: MavMessage,
        accept: Callable[[MavMessage], bool],
        stage: str,
        *,
        restart_on_denied: bool = False,
    ) -> MavMessage:
        """Send `request` until a message passing `accept` arrives; MISSION_ACK errors abort,
        DENIED pauses and resends (or, for an item, restarts the download)."""
        client = self.client
        loop = asyncio.get_running_loop()
        tries = 1 + client.retries
        denials = 0
        for attempt in range(tries):
            if attempt:
                self.resent = True
            await client._link.send(request)
            client.requests_sent += 1
            deadline = loop.time() + client.timeout
            while (left := deadline - loop.time()) > 0:
                try:
                    msg = await asyncio.wait_for(self.inbox.get(), left)
                except TimeoutError:
                    break
                if msg.get_type() == "MISSION_ACK" and msg.type == dialect.MAV_MISSION_DENIED:
                    denials += 1
                    await asyncio.sleep(client.timeout)  # let the other client's upload finish
                    if restart_on_denied:
                        raise _Denied(stage)
                    break
                if msg.get_type() == "MISSION_ACK" and msg.type != dialect.MAV_MISSION_ACCEPTED:
                    self.ended = True
                    raise MissionError(f"mission download {stage}: autopilot answered {_ack(msg)}")
                if accept(msg):
                    return msg
        if denials == tries:
            raise MissionError(
                f"mission download {stage}: autopilot answered MAV_MISSION_DENIED on all "
                f"{tries} tries (another client uploading?)"
            )
        raise MissionError(f"mission download {stage}: no answer after {tries} tries")


def _ack(msg: MavMessage) -> str:
    entry = dialect.enums["MAV_MISSION_RESULT"].get(msg.type)
    return entry.name if entry is not None else f"MISSION_ACK type {msg.type}"


# -- QGC WPL 110 -----------------------------------------------------------------------------

_WPL_FIELDS = (
    "index", "current", "frame", "command", "param1", "param2", "param3", "param4",
    "x/lat", "y/lon", "z/alt", "autocontinue",
)  # fmt: skip


def _wpl_int(source: str, line: int, field: str, text: str, lo: int, hi: int) -> int:
    try:
        value = int(text)
    except ValueError:
        raise WplError(source, line, field, text, "not an integer") from None
    if not lo <= value <= hi:
        raise WplError(source, line, field, text, f"outside [{lo}, {hi}]")
    return value


def _wpl_float(source: str, line: int, field: str, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise WplError(source, line, field, text, "not a number") from None
    if value != value:  # NaN: not meaningful in a mission file
        raise WplError(source, line, field, text, "NaN is not allowed")
    return value


def parse_wpl(text: str, source: str = "<wpl>") -> list[MissionItem]:
    """Read QGC WPL 110 text (tab- or space-separated, 12 fields a line)."""
    lines = text.splitlines()
    if not lines or lines[0].strip() != WPL_HEADER:
        first = lines[0].strip() if lines else ""
        raise WplError(source, 1, "header", first, f"expected {WPL_HEADER!r}")
    items: list[MissionItem] = []
    for number, raw in enumerate(lines[1:], start=2):
        if not raw.strip():
            continue
        parts = raw.split()
        if len(parts) != len(_WPL_FIELDS):
            raise WplError(
                source, number, "line", raw, f"expected {len(_WPL_FIELDS)} fields, got {len(parts)}"
            )
        seq = _wpl_int(source, number, "index", parts[0], 0, 65535)
        if seq != len(items):
            raise WplError(source, number, "index", parts[0], f"expected {len(items)} (in order)")
        current = _wpl_int(source, number, "current", parts[1], 0, 1)
        frame = _wpl_int(source, number, "frame", parts[2], 0, 255)
        command = _wpl_int(source, number, "command", parts[3], 0, 65535)
        p = [_wpl_float(source, number, _WPL_FIELDS[i], parts[i]) for i in range(4, 11)]
        autocontinue = _wpl_int(source, number, "autocontinue", parts[11], 0, 1)
        items.append(
            MissionItem(
                seq,
                frame,
                command,
                p[0],
                p[1],
                p[2],
                p[3],
                p[4],
                p[5],
                p[6],
                current=bool(current),
                autocontinue=bool(autocontinue),
            )
        )
    return items


def _wpl_number(value: float) -> str:
    return repr(float(value))


def format_wpl(items: Iterable[MissionItem]) -> str:
    """Write QGC WPL 110 text, tab-separated; floats in shortest round-trip form."""
    out = [WPL_HEADER]
    for item in items:
        fields = [
            str(item.seq),
            str(int(item.current)),
            str(item.frame),
            str(item.command),
            *(
                _wpl_number(v)
                for v in (
                    item.param1,
                    item.param2,
                    item.param3,
                    item.param4,
                    item.x,
                    item.y,
                    item.z,
                )
            ),
            str(int(item.autocontinue)),
        ]
        out.append("\t".join(fields))
    return "\n".join(out) + "\n"
