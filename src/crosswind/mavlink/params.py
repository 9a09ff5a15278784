"""Parameter server for our own component (MAVLink parameter protocol) and its store.

Protocol (mavlink.io parameter protocol): PARAM_REQUEST_LIST -> every parameter as PARAM_VALUE
with param_index / param_count, paced so a radio link is not flooded; PARAM_REQUEST_READ by id
(param_index -1) or by index; PARAM_SET -> PARAM_VALUE with the value now in force, which is the
old value when the set is rejected. A rejection is also reported to the requester with
PARAM_ERROR (id 345, in pymavlink 2.4.50's common.xml but marked work-in-progress there, with a
code but no text) and, because ground stations display it, a STATUSTEXT naming the parameter
and the rule. If a future dialect drops PARAM_ERROR, only the STATUSTEXT is sent.
All our parameters are REAL32, the only type every ground station handles without bytewise
encoding.
"""

from __future__ import annotations

import asyncio
import enum
import json
import logging
import math
import os
import re
import struct
from collections.abc import Awaitable, Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from crosswind.aiotasks import cancel_and_wait
from crosswind.atomicfile import atomic_write_text
from crosswind.mavlink.codec import MavMessage, dialect

__all__ = [
    "ApplyDecision",
    "ApplyOutcome",
    "ParamServer",
    "ParamSpec",
    "ParamStore",
    "float32",
]

_log = logging.getLogger(__name__)

PARAM_ID_LEN = 16
_NAME_RULE = re.compile(r"^[A-Z][A-Z0-9_]{0,15}$")
_REAL32 = dialect.MAV_PARAM_TYPE_REAL32
_STATUSTEXT_LEN = 50
# MAV_PARAM_ERROR codes (common.xml); literal because the enum is work-in-progress upstream.
_DOES_NOT_EXIST = 1
_OUT_OF_RANGE = 2
_PERMISSION_DENIED = 3


def float32(value: float) -> float:
    """The value as the nearest IEEE single, the precision PARAM_VALUE carries."""
    return float(struct.unpack("<f", struct.pack("<f", value))[0])


@dataclass(frozen=True)
class ParamSpec:
    """One tunable: name <= 16 chars (upper case, digits, '_'), REAL32, range [min, max]."""

    name: str
    default: float
    min: float
    max: float
    unit: str = ""
    description: str = ""
    reboot_required: bool = False
    when_effective: str = "immediately"

    def __post_init__(self) -> None:
        if not _NAME_RULE.match(self.name):
            raise ValueError(
                f"ParamSpec name {self.name!r}: the rule is 1-{PARAM_ID_LEN} characters of "
                "A-Z, 0-9 and '_', starting with a letter"
            )
        for field_name in ("default", "min", "max"):
            value = getattr(self, field_name)
            if not math.isfinite(value):
                raise ValueError(f"ParamSpec {self.name}: {field_name} {value} is not finite")
        if not self.min <= self.default <= self.max:
            raise ValueError(
                f"ParamSpec {self.name}: default {self.default} is outside [{self.min}, {self.max}]"
            )

    def check(self, value: float) -> str | None:
        """None if value is acceptable, else the broken rule (bounds compared as float32)."""
        if not math.isfinite(value):
            return f"{self.name}: {value} is not finite"
        if not float32(self.min) <= value <= float32(self.max):
            return f"{self.name}: {value:g} outside [{self.min:g}, {self.max:g}]"
        return None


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


# -- persistence -----------------------------------------------------------------------------

_FORMAT = "crosswind-params"


class ParamStore:
    """JSON file of {name: value}; written atomically, a corrupted file is moved aside."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self.last_error: str | None = None

    def load(self) -> dict[str, float]:
        """The stored values ({} if there is no file). A file that cannot be read is renamed to
        `<name>.corrupt-N` (never overwritten) and reported in `last_error`; {} is returned so
        the defaults are used."""
        self.last_error = None
        try:
            text = self.path.read_text(encoding="utf-8")
        except FileNotFoundError:
            return {}
        try:
            doc = json.loads(text)
            if not isinstance(doc, dict) or doc.get("format") != _FORMAT:
                raise ValueError(f"'format' is not {_FORMAT!r}")
            values = doc.get("values")
            if not isinstance(values, dict):
                raise ValueError("'values' is not an object")
            out: dict[str, float] = {}
            for name, value in values.items():
                if isinstance(value, bool) or not isinstance(value, int | float):
                    raise ValueError(f"value of {name!r} is {value!r}, not a number")
                out[str(name)] = float(value)
            return out
        except ValueError as exc:  # json.JSONDecodeError is a ValueError
            aside = self._move_aside()
            self.last_error = f"{self.path}: unreadable ({exc}); kept as {aside}; using defaults"
            _log.error("%s", self.last_error)
            return {}

    def _move_aside(self) -> Path:
        n = 0
        while True:
            aside = self.path.with_name(f"{self.path.name}.corrupt-{n}")
            if not aside.exists():
                os.replace(self.path, aside)
                return aside
            n += 1

    def save(self, values: Mapping[str, float]) -> None:
        """Write temp file in the same directory, fsync, rename over, fsync the directory:
        a crash at any point leaves either the old or the new file, never a mix."""
        text = json.dumps({"format": _FORMAT, "values": dict(values)}, indent=1, sort_keys=True)
        atomic_write_text(self.path, text + "\n")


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
        for name, value in stored.items():
            spec = self.specs.get(name)
            problem = "unknown parameter" if spec is None else spec.check(float32(value))
            if problem:
                self.load_warnings.append(f"{store.path}: {name}={value}: {problem}; default used")
                continue
            self.values[name] = float32(value)
            self._stored.add(name)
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
        self.values[name] = float32(value)
        self._stored.add(name)
        self._persist()
        await self._send_value(name)

    # -- message handlers (called from the session's receive path) --------------------------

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
                self._spawn(self._report(who, name, -1, "unknown parameter", _DOES_NOT_EXIST))
                return
        elif 0 <= msg.param_index < len(self._order):
            name = self._order[msg.param_index]
        else:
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
            self._spawn(self._report(who, name, -1, "unknown parameter", _DOES_NOT_EXIST))
            return
        self._spawn(self._handle_set(who, spec, float(msg.param_value), int(msg.param_type)))

    async def _handle_set(
        self, who: tuple[int, int], spec: ParamSpec, value: float, param_type: int
    ) -> None:
        name = spec.name
        old = self.values[name]
        if param_type != _REAL32:
            problem: str | None = f"{name}: type {param_type}, the rule is REAL32 ({_REAL32})"
        else:
            problem = spec.check(value)
        if problem is not None:
            await self._report(who, name, -1, problem, _OUT_OF_RANGE, echo=True)
            return
        decision = self._decide(spec, old, value)
        if decision.outcome is ApplyOutcome.REFUSED:
            text = f"{name} refused: {decision.reason}"
            await self._report(who, name, -1, text, _PERMISSION_DENIED, echo=True)
            return
        self.values[name] = float32(value)
        self._stored.add(name)
        if decision.outcome is ApplyOutcome.DEFERRED:
            self.deferred[name] = decision.reason
        else:
            self.deferred.pop(name, None)
        self._persist()
        await self._send_value(name)
        if decision.outcome is ApplyOutcome.DEFERRED:
            await self._statustext(f"{name} set, effective {decision.reason}")

    def _decide(self, spec: ParamSpec, old: float, new: float) -> ApplyDecision:
        if self._on_set is None:
            return _default_apply(spec)
        try:
            return self._on_set(spec.name, old, new)
        except Exception as exc:
            _log.exception("apply callback failed for %s", spec.name)
            return ApplyDecision(ApplyOutcome.REFUSED, f"apply failed: {exc}")

    def _persist(self) -> None:
        """Save only what was set (by a ground station, an import or an earlier run): the
        others keep following the configuration files' defaults."""
        if self._store is None:
            return
        try:
            self._store.save({n: self.values[n] for n in self._order if n in self._stored})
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
