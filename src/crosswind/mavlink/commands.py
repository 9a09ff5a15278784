"""MAVLink command protocol: COMMAND_LONG / COMMAND_INT with COMMAND_ACK wait and retries.

Rules followed (MAVLink command protocol; ArduPilot GCS_MAVLink):
- one command of a given id in flight at a time (a per-id lock); the ACK is matched by command
  id, by its source being the target autopilot and by its target being us, system AND
  component (0 accepted: older firmware leaves it unset). ArduPilot addresses every ACK to the
  sender; by default we share the autopilot's system id, so an ACK for another onboard
  component (MAVROS at 1/240, say) differs from ours only in target_component;
- a retry of COMMAND_LONG increments `confirmation` so the receiver can tell a resend from a
  new command; COMMAND_INT has no such field and is resent unchanged;
- MAV_RESULT_IN_PROGRESS is not final: keep waiting (without resending) for the final ACK;
- a waited call listens only once its first attempt is sent, so the late ACK of a call that
  timed out, arriving before then, is dropped instead of answering the next call. COMMAND_ACK
  carries no sequence number: one arriving after that send cannot be told from the answer.
The fire-and-forget mode is for high-rate setpoints (GUIDED_CHANGE_HEADING etc.): no waiting,
but ACKs that come back are still counted, so refusals are visible.
"""

from __future__ import annotations

import asyncio
import enum
from collections import Counter, defaultdict
from collections.abc import Callable
from typing import Protocol

from crosswind.mavlink.codec import MavMessage, dialect
from crosswind.mavlink.transport import MavlinkError

__all__ = ["CommandLink", "CommandResult", "CommandSender", "NotConnectedError"]


class NotConnectedError(MavlinkError):
    """A command was sent before an autopilot (target system/component) was discovered."""


class CommandResult(enum.Enum):
    """MAV_RESULT values plus TIMEOUT (no final ACK after every retry)."""

    ACCEPTED = dialect.MAV_RESULT_ACCEPTED
    TEMPORARILY_REJECTED = dialect.MAV_RESULT_TEMPORARILY_REJECTED
    DENIED = dialect.MAV_RESULT_DENIED
    UNSUPPORTED = dialect.MAV_RESULT_UNSUPPORTED
    FAILED = dialect.MAV_RESULT_FAILED
    IN_PROGRESS = dialect.MAV_RESULT_IN_PROGRESS
    CANCELLED = 6  # MAV_RESULT_CANCELLED of common.xml; absent from pymavlink 2.4.50's copy
    COMMAND_LONG_ONLY = dialect.MAV_RESULT_COMMAND_LONG_ONLY
    COMMAND_INT_ONLY = dialect.MAV_RESULT_COMMAND_INT_ONLY
    UNKNOWN = -2  # a result value this dialect does not define
    TIMEOUT = -1

    @classmethod
    def from_ack(cls, value: int) -> CommandResult:
        try:
            return cls(value)
        except ValueError:
            return cls.UNKNOWN


class CommandLink(Protocol):
    """What the command sender needs from a session."""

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


_INT32 = (-(2**31), 2**31 - 1)


class CommandSender:
    """Sends commands to the session's target and waits for their COMMAND_ACK."""

    def __init__(
        self,
        link: CommandLink,
        *,
        timeout: float = 1.0,
        retries: int = 3,
        in_progress_timeout: float = 5.0,
    ) -> None:
        if timeout <= 0:
            raise ValueError(f"CommandSender: timeout {timeout} s must be > 0")
        if retries < 0:
            raise ValueError(f"CommandSender: retries {retries} must be >= 0")
        self._link = link
        self.timeout = timeout
        self.retries = retries
        self.in_progress_timeout = in_progress_timeout
        self._locks: defaultdict[int, asyncio.Lock] = defaultdict(asyncio.Lock)
        self._pending: dict[int, asyncio.Future[CommandResult]] = {}
        self._unacked: Counter[int] = Counter()
        #: final results of waited commands (TIMEOUT included).
        self.results: Counter[CommandResult] = Counter()
        #: ACK results of fire-and-forget commands, as they arrive.
        self.async_results: Counter[CommandResult] = Counter()
        self.nowait_sent = 0
        self._unsubscribe = link.subscribe("COMMAND_ACK", self._on_ack)

    @property
    def refusals(self) -> int:
        """Fire-and-forget commands the autopilot answered with anything but ACCEPTED."""
        return sum(n for r, n in self.async_results.items() if r is not CommandResult.ACCEPTED)

    def close(self) -> None:
        self._unsubscribe()
        for fut in self._pending.values():
            if not fut.done():
                fut.cancel()

    def _target(self) -> tuple[int, int]:
        target = self._link.target
        if target is None:
            raise NotConnectedError("no autopilot discovered yet (no HEARTBEAT from one)")
        return target

    def _on_ack(self, msg: MavMessage) -> None:
        target = self._link.target
        if target is None or (msg.get_srcSystem(), msg.get_srcComponent()) != target:
            return
        # Older firmware leaves the target 0; newer fills in the requester's ids.
        if msg.target_system not in (0, self._link.system_id):
            return
        if msg.target_component not in (0, self._link.component_id):
            return
        result = CommandResult.from_ack(msg.result)
        fut = self._pending.get(msg.command)
        if fut is not None and not fut.done():
            fut.set_result(result)
        elif self._unacked[msg.command] > 0 and result is not CommandResult.IN_PROGRESS:
            self._unacked[msg.command] -= 1
            self.async_results[result] += 1

    async def send_command_long(
        self,
        command: int,
        p1: float = 0.0,
        p2: float = 0.0,
        p3: float = 0.0,
        p4: float = 0.0,
        p5: float = 0.0,
        p6: float = 0.0,
        p7: float = 0.0,
        *,
        timeout: float | None = None,
        retries: int | None = None,
    ) -> CommandResult:
        """COMMAND_LONG with ACK wait; retry n carries confirmation = n."""
        sysid, compid = self._target()

        def build(attempt: int) -> MavMessage:
            return dialect.MAVLink_command_long_message(
                sysid, compid, command, min(attempt, 255), p1, p2, p3, p4, p5, p6, p7
            )

        return await self._run(command, build, timeout, retries)

    async def send_command_int(
        self,
        command: int,
        p1: float = 0.0,
        p2: float = 0.0,
        p3: float = 0.0,
        p4: float = 0.0,
        *,
        frame: int = dialect.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        x: int = 0,
        y: int = 0,
        z: float = 0.0,
        timeout: float | None = None,
        retries: int | None = None,
    ) -> CommandResult:
        """COMMAND_INT with ACK wait (x, y: int32, degrees * 1e7 in global frames)."""
        msg = self._command_int(command, p1, p2, p3, p4, frame, x, y, z)
        return await self._run(command, lambda _attempt: msg, timeout, retries)

    async def send_command_int_nowait(
        self,
        command: int,
        p1: float = 0.0,
        p2: float = 0.0,
        p3: float = 0.0,
        p4: float = 0.0,
        *,
        frame: int = dialect.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        x: int = 0,
        y: int = 0,
        z: float = 0.0,
    ) -> None:
        """Fire-and-forget COMMAND_INT (setpoints); the ACK is counted when it arrives.

        Do not mix with a waited call of the same command id: its ACK would go to the waiter.
        """
        await self._link.send(self._command_int(command, p1, p2, p3, p4, frame, x, y, z))
        self._unacked[command] += 1
        self.nowait_sent += 1

    def _command_int(
        self,
        command: int,
        p1: float,
        p2: float,
        p3: float,
        p4: float,
        frame: int,
        x: int,
        y: int,
        z: float,
    ) -> MavMessage:
        for name, value in (("x", x), ("y", y)):
            if not isinstance(value, int) or not _INT32[0] <= value <= _INT32[1]:
                raise ValueError(f"COMMAND_INT {command}: {name}={value!r} must be an int32")
        sysid, compid = self._target()
        return dialect.MAVLink_command_int_message(
            sysid, compid, frame, command, 0, 0, p1, p2, p3, p4, x, y, z
        )

    async def _run(
        self,
        command: int,
        build: Callable[[int], MavMessage],
        timeout: float | None,
        retries: int | None,
    ) -> CommandResult:
        wait = self.timeout if timeout is None else timeout
        tries = 1 + (self.retries if retries is None else retries)
        loop = asyncio.get_running_loop()
        async with self._locks[command]:
            try:
                for attempt in range(tries):
                    fut: asyncio.Future[CommandResult] = loop.create_future()
                    if attempt:  # a late ACK of this call's earlier attempt answers it
                        self._pending[command] = fut
                    await self._link.send(build(attempt))
                    self._pending[command] = fut  # first attempt: only ACKs after its send
                    try:
                        result = await asyncio.wait_for(fut, wait)
                    except TimeoutError:
                        continue
                    while result is CommandResult.IN_PROGRESS:
                        fut = loop.create_future()
                        self._pending[command] = fut
                        try:
                            result = await asyncio.wait_for(fut, self.in_progress_timeout)
                        except TimeoutError:
                            result = CommandResult.TIMEOUT
                    self.results[result] += 1
                    return result
                self.results[CommandResult.TIMEOUT] += 1
                return CommandResult.TIMEOUT
            finally:
                self._pending.pop(command, None)
