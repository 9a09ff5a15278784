"""Test doubles for the MAVLink layers: a fake transport, a fake clock and a fake autopilot.

The fake autopilot speaks through its own MavCodec, so every test exercises real framing in
both directions; its replies are scheduled with call_soon, as a socket would deliver them.
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from crosswind.mavlink.codec import MavCodec, dialect
from crosswind.mavlink.mission import MissionItem

AUTOPILOT = (1, 1)
ARDUPLANE_GUIDED = 15
ARDUPLANE_MANUAL = 0


class FakeClock:
    """A monotonic clock the test moves by hand."""

    def __init__(self, start: float = 100.0) -> None:
        self.t = start

    def __call__(self) -> float:
        return self.t

    def advance(self, seconds: float) -> None:
        self.t += seconds


class FakeTransport:
    """Records what is sent; `inject` hands bytes to the receiver as if they arrived."""

    def __init__(self) -> None:
        self.sent: list[bytes] = []
        self.receiver: Callable[[bytes], None] | None = None
        self.on_send: Callable[[bytes], None] | None = None
        self.close_calls = 0

    def set_receiver(self, receiver: Callable[[bytes], None]) -> None:
        self.receiver = receiver

    async def send(self, data: bytes) -> None:
        self.sent.append(data)
        if self.on_send is not None:
            self.on_send(data)

    async def close(self) -> None:
        self.close_calls += 1

    def inject(self, data: bytes) -> None:
        assert self.receiver is not None, "no receiver installed"
        self.receiver(data)


@dataclass
class FakeAutopilot:
    """An ArduPlane stand-in on the other end of a FakeTransport."""

    transport: FakeTransport
    system_id: int = AUTOPILOT[0]
    component_id: int = AUTOPILOT[1]
    #: command id -> results to answer with, one per received attempt; missing: no answer.
    command_results: dict[int, list[int | None]] = field(default_factory=dict)
    mission: list[MissionItem] = field(default_factory=list)
    #: (message type, seq) requests to ignore once (simulated loss).
    drop_once: set[tuple[str, int]] = field(default_factory=set)
    received: list[Any] = field(default_factory=list)
    #: parameters a PARAM_REQUEST_READ by id gets (an unknown id: no answer, as ArduPilot)
    params: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.codec = MavCodec(self.system_id, self.component_id)
        self.transport.on_send = self._on_bytes

    # what the autopilot says unprompted
    def heartbeat(self, custom_mode: int = ARDUPLANE_GUIDED, armed: bool = False) -> None:
        base = dialect.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if armed:
            base |= dialect.MAV_MODE_FLAG_SAFETY_ARMED
        self.say(
            dialect.MAVLink_heartbeat_message(
                dialect.MAV_TYPE_FIXED_WING,
                dialect.MAV_AUTOPILOT_ARDUPILOTMEGA,
                base,
                custom_mode,
                dialect.MAV_STATE_ACTIVE,
                3,
            )
        )

    def system_time(self, boot_ms: int) -> None:
        self.say(dialect.MAVLink_system_time_message(0, boot_ms))

    def say(self, msg: Any) -> None:
        self.transport.inject(self.codec.encode(msg))

    def of_type(self, kind: str) -> list[Any]:
        return [m for m in self.received if m.get_type() == kind]

    # what it answers
    def _on_bytes(self, data: bytes) -> None:
        for msg in self.codec.feed(data):
            self.received.append(msg)
            reply = self._answer(msg)
            if reply is not None:
                asyncio.get_running_loop().call_soon(self.say, reply)

    def _answer(self, msg: Any) -> Any:
        kind = msg.get_type()
        if kind in ("COMMAND_LONG", "COMMAND_INT"):
            queue = self.command_results.get(msg.command)
            if not queue:
                return None
            result = queue.pop(0)
            if result is None:
                return None
            return dialect.MAVLink_command_ack_message(
                msg.command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()
            )
        if kind == "PARAM_REQUEST_READ" and msg.param_index == -1:
            name = msg.param_id
            if name not in self.params:
                return None
            return dialect.MAVLink_param_value_message(
                name.encode("ascii"), self.params[name], dialect.MAV_PARAM_TYPE_INT16,
                len(self.params), list(self.params).index(name))
        if kind in ("MISSION_REQUEST_LIST", "MISSION_REQUEST_INT"):
            seq = msg.seq if kind == "MISSION_REQUEST_INT" else -1
            if (kind, seq) in self.drop_once:
                self.drop_once.discard((kind, seq))
                return None
            sysid, compid = msg.get_srcSystem(), msg.get_srcComponent()
            if kind == "MISSION_REQUEST_LIST":
                return dialect.MAVLink_mission_count_message(sysid, compid, len(self.mission))
            return self.mission[seq].to_mission_item_int(sysid, compid)
        return None
