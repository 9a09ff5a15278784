"""Parameter server for our own component (MAVLink parameter protocol); the spec of one
parameter is param_spec.py, the file the values persist in param_store.py.

Protocol (mavlink.io parameter protocol): PARAM_REQUEST_LIST -> every parameter as PARAM_VALUE
with param_index / param_count, paced so a radio link is not flooded; PARAM_REQUEST_READ by id
(param_index -1) or by index; PARAM_SET -> PARAM_VALUE with the value now in force, which is the
old value when the set is rejected. A rejection is also reported to the requester with
PARAM_ERROR (id 345, in pymavlink 2.4.50's common.xml but marked work-in-progress there, with a
code but no text) and, because ground stations display it, a STATUSTEXT naming the parameter
and the rule. If a future dialect drops PARAM_ERROR, only the STATUSTEXT is sent.
A request broadcast to component 0 (MAVProxy's and pymavlink's default for the autopilot's
parameters) for an id or an index we do not have is someone else's and is ignored silently,
as ArduPilot and MAVSDK do; a set of the wrong type is TYPE_MISMATCH (code 7).
All our parameters are REAL32, the only type every ground station handles without bytewise
encoding.
"""

from __future__ import annotations

import asyncio
import enum
import logging
from collections.abc import Awaitable, Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

from crosswind.aiotasks import cancel_and_wait
from crosswind.mavlink.codec import MavMessage, dialect
from crosswind.mavlink.param_spec import PARAM_ID_LEN, ParamSpec, float32
from crosswind.mavlink.param_store import (
    ParamStore,
    ParamStoreCorrupt,
    ParamStoreError,
    accept_stored,
)

__all__ = [
    "ApplyDecision",
    "ApplyOutcome",
    "ParamServer",
    "ParamSpec",
    "ParamStore",
    "ParamStoreCorrupt",
    "ParamStoreError",
    "accept_stored",
    "float32",
]

_log = logging.getLogger(__name__)

_REAL32 = dialect.MAV_PARAM_TYPE_REAL32
_STATUSTEXT_LEN = 50
# MAV_PARAM_ERROR codes (common.xml); literal because the enum is work-in-progress upstream.
_DOES_NOT_EXIST = 1
_OUT_OF_RANGE = 2
_PERMISSION_DENIED = 3
_TYPE_MISMATCH = 7  # common.xml master; pymavlink 2.4.50 names only 1..5


class ApplyOutcome(enum.Enum):
    APPLIED = "applied"  # in force now
    DEFERRED = "deferred"  # stored, takes effect later (reason says when)
    REFUSED = "refused"  # not stored; the old value stays (reason says why)


@dataclass(frozen=True)
class ApplyDecision:
    outcome: ApplyOutcome
    reason: str = ""


#: apply(name, old, new) -> decision; e.g. REFUSED("not during an approach").
ApplyCallback = Callable[[str, float, float], ApplyDecision]


# -- the server ------------------------------------------------------------------------------


class ParamLink(Protocol):
    @property
    def system_id(self) -> int: ...

    @property
    def component_id(self) -> int: ...

    async def send(self, msg: MavMessage) -> None: ...

    def subscribe(
        self, msg_type: str, callback: Callable[[MavMessage], None]
    ) -> Callable[[], None]: ...


def _requester(msg: MavMessage) -> tuple[int, int]:
    return int(msg.get_srcSystem()), int(msg.get_srcComponent())


def _default_apply(spec: ParamSpec) -> ApplyDecision:
    if spec.reboot_required:
        return ApplyDecision(ApplyOutcome.DEFERRED, "after restart")
    return ApplyDecision(ApplyOutcome.APPLIED)


class ParamServer:
    """Serves `specs` for the link's component; values persist in `store` if given."""

    def __init__(
        self,
        link: ParamLink,
        specs: Sequence[ParamSpec],
        store: ParamStore | None = None,
        *,
        on_set: ApplyCallback | None = None,
        list_interval: float = 0.01,
        sleep: Callable[[float], Awaitable[None]] = asyncio.sleep,
    ) -> None:
        names = [s.name for s in specs]
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise ValueError(f"ParamServer: duplicate parameter names {duplicates}")
        self._link = link
        self.specs: dict[str, ParamSpec] = {s.name: s for s in specs}
        self._order = names
        self._store = store
        self._on_set = on_set
        self._list_interval = list_interval
        self._sleep = sleep
        self.values: dict[str, float] = {s.name: float32(s.default) for s in specs}
        self.deferred: dict[str, str] = {}
        self._stored: set[str] = set()
        #: entries of the file not taken (another version's names, values out of range): kept
        #: in it, so a downgrade and upgrade loses nothing, until that name is set here
        self._kept: dict[str, float] = {}
        self._save_lock = asyncio.Lock()
        self.load_warnings: list[str] = []
        self._list_task: asyncio.Task[None] | None = None
        self._tasks: set[asyncio.Task[None]] = set()
        if store is not None:
            self._load(store)
        self._unsubscribe = [
            link.subscribe("PARAM_REQUEST_LIST", self._on_request_list),
            link.subscribe("PARAM_REQUEST_READ", self._on_request_read),
            link.subscribe("PARAM_SET", self._on_set_msg),
        ]

    def _load(self, store: ParamStore) -> None:
        stored = store.load()
        if store.last_error:
            self.load_warnings.append(store.last_error)
        accepted, warnings = accept_stored(self.specs, stored, store.path)
        self.values.update(accepted)
        self._stored.update(accepted)
        self._kept = {n: v for n, v in stored.items() if n not in accepted}
        self.load_warnings += warnings
        for warning in self.load_warnings:
            _log.warning("%s", warning)

    async def close(self) -> None:
        for unsubscribe in self._unsubscribe:
            unsubscribe()
        await cancel_and_wait(list(self._tasks))  # _finished has logged their failures

    async def drain(self) -> None:
        """Wait for the replies already started (tests and orderly shutdown)."""
        while self._tasks:
            await asyncio.wait(set(self._tasks))  # never raises a task's outcome

    def __getitem__(self, name: str) -> float:
        return self.values[name]

    async def set_value(self, name: str, value: float) -> None:
        """Set from our own side (config file, CLI, .param import): validated like PARAM_SET,
        persisted, and broadcast as PARAM_VALUE so ground stations stay in step."""
        spec = self.specs.get(name)
        if spec is None:
            raise ValueError(f"parameter {name!r}: unknown (known: {', '.join(self._order)})")
        problem = spec.check(value)
        if problem is not None:
            raise ValueError(problem)
        decision = self._decide(spec, self.values[name], value)  # as a PARAM_SET would be
        if decision.outcome is ApplyOutcome.REFUSED:
            raise ValueError(f"{name} refused: {decision.reason}")
        self._apply(spec, value, decision)
        await self._send_value(name)
        await self._persist()

    # -- message handlers (called from the session's receive path) --------------------------

    def _to_us_alone(self, msg: MavMessage) -> bool:
        """Addressed to this component, not broadcast. MAVProxy and pymavlink address the
        autopilot's parameters to component 0: an id or index we do not have is then someone
        else's, and is ignored silently as ArduPilot and MAVSDK do (no PARAM_ERROR, no
        STATUSTEXT warning for every autopilot parameter a ground station touches)."""
        return int(msg.target_component) == self._link.component_id

    def _for_us(self, msg: MavMessage) -> bool:
        # Component 0 is MAV_COMP_ID_ALL: a broadcast request every component answers.
        return msg.target_system in (0, self._link.system_id) and msg.target_component in (
            0,
            self._link.component_id,
        )

    def _spawn(self, coro: Awaitable[None]) -> asyncio.Task[None]:
        async def run() -> None:
            await coro

        task = asyncio.get_running_loop().create_task(run())
        self._tasks.add(task)
        task.add_done_callback(self._finished)
        return task

    def _finished(self, task: asyncio.Task[None]) -> None:
        self._tasks.discard(task)
        if not task.cancelled() and task.exception() is not None:
            _log.error("parameter reply failed", exc_info=task.exception())

    def _on_request_list(self, msg: MavMessage) -> None:
        if not self._for_us(msg):
            return
        # A new request restarts the listing: the GCS has given up on the previous one.
        if self._list_task is not None and not self._list_task.done():
            self._list_task.cancel()
        self._list_task = self._spawn(self._send_all())

    async def _send_all(self) -> None:
        for index, name in enumerate(self._order):
            if index:
                await self._sleep(self._list_interval)
            await self._send_value(name)

    def _on_request_read(self, msg: MavMessage) -> None:
        if not self._for_us(msg):
            return
        who = _requester(msg)
        if msg.param_index == -1:
            name = msg.param_id
            if name not in self.specs:
                if self._to_us_alone(msg):
                    self._spawn(self._report(who, name, -1, "unknown parameter",
                                             _DOES_NOT_EXIST))
                return
        elif 0 <= msg.param_index < len(self._order):
            name = self._order[msg.param_index]
        else:
            if self._to_us_alone(msg):
                text = f"index {msg.param_index} out of range"
                self._spawn(self._report(who, "", msg.param_index, text, _DOES_NOT_EXIST))
            return
        self._spawn(self._send_value(name))

    def _on_set_msg(self, msg: MavMessage) -> None:
        if not self._for_us(msg):
            return
        name = msg.param_id
        spec = self.specs.get(name)
        who = _requester(msg)
        if spec is None:
            if self._to_us_alone(msg):
                self._spawn(self._report(who, name, -1, "unknown parameter", _DOES_NOT_EXIST))
            return
        self._spawn(self._handle_set(who, spec, float(msg.param_value), int(msg.param_type)))

    async def _handle_set(
        self, who: tuple[int, int], spec: ParamSpec, value: float, param_type: int
    ) -> None:
        name = spec.name
        old = self.values[name]
        index = self._order.index(name)
        if param_type != _REAL32:
            text = f"{name}: type {param_type}, the rule is REAL32 ({_REAL32})"
            await self._report(who, name, index, text, _TYPE_MISMATCH, echo=True)
            return
        problem = spec.check(value)
        if problem is not None:
            await self._report(who, name, index, problem, _OUT_OF_RANGE, echo=True)
            return
        decision = self._decide(spec, old, value)
        if decision.outcome is ApplyOutcome.REFUSED:
            text = f"{name} refused: {decision.reason}"
            await self._report(who, name, index, text, _PERMISSION_DENIED, echo=True)
            return
        self._apply(spec, value, decision)
        # answered at once, as ArduPilot does; the write to storage follows
        await self._send_value(name)
        if decision.outcome is ApplyOutcome.DEFERRED:
            await self._statustext(f"{name} set, effective {decision.reason}")
        await self._persist()

    def _apply(self, spec: ParamSpec, value: float, decision: ApplyDecision) -> None:
        self.values[spec.name] = float32(value)
        self._stored.add(spec.name)
        self._kept.pop(spec.name, None)
        if decision.outcome is ApplyOutcome.DEFERRED:
            self.deferred[spec.name] = decision.reason
        else:
            self.deferred.pop(spec.name, None)

    def _decide(self, spec: ParamSpec, old: float, new: float) -> ApplyDecision:
        if self._on_set is None:
            return _default_apply(spec)
        try:
            return self._on_set(spec.name, old, new)
        except Exception as exc:
            _log.exception("apply callback failed for %s", spec.name)
            return ApplyDecision(ApplyOutcome.REFUSED, f"apply failed: {exc}")

    async def _persist(self) -> None:
        """Save only what was set (by a ground station, an import or an earlier run): the
        others keep following the configuration files' defaults. The two fsyncs run off the
        event loop (an SD card can take tens of ms), one save at a time so the last one
        written is the newest."""
        if self._store is None:
            return
        async with self._save_lock:
            values = {**self._kept,
                      **{n: self.values[n] for n in self._order if n in self._stored}}
            try:
                await asyncio.to_thread(self._store.save, values)
            except OSError as exc:
                # The value is in force but would not survive a restart: say so loudly.
                _log.error("saving parameters to %s failed: %s", self._store.path, exc)

    # -- senders ----------------------------------------------------------------------------

    async def _send_value(self, name: str) -> None:
        await self._link.send(
            dialect.MAVLink_param_value_message(
                name.encode("ascii"),
                self.values[name],
                _REAL32,
                len(self._order),
                self._order.index(name),
            )
        )

    async def _report(
        self, who: tuple[int, int], name: str, index: int, text: str, error: int,
        echo: bool = False,
    ) -> None:
        """PARAM_ERROR to the requester (if the dialect has it), with ``echo`` the value still
        in force as PARAM_VALUE, and a STATUSTEXT for humans.

        The error goes before the echo: MAVSDK completes a set on PARAM_ERROR, but takes an
        unchanged PARAM_VALUE that arrives first for a stale reply and sends the PARAM_SET
        again; the answer to that retransmission then lands on the client's next request
        for the same parameter (a get failing VALUE_OUT_OF_RANGE, seen in CI)."""
        _log.warning("parameter %s: %s", name or "?", text)
        param_error = getattr(dialect, "MAVLink_param_error_message", None)
        if param_error is not None:
            raw_id = name.encode("ascii", "replace")[:PARAM_ID_LEN]
            await self._link.send(param_error(who[0], who[1], raw_id, index, error))
        if echo:
            await self._send_value(name)
        await self._statustext(text if name in text else f"{name}: {text}")

    async def _statustext(self, text: str) -> None:
        data = text.encode("ascii", "replace")[:_STATUSTEXT_LEN]
        await self._link.send(
            dialect.MAVLink_statustext_message(dialect.MAV_SEVERITY_WARNING, data)
        )
