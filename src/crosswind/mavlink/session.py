"""MAVLink session: our heartbeat, autopilot discovery, link state, reboot detection, rates.

Layering (as in aioesphomeapi): the transport moves bytes, the codec frames them, the session
owns the link's meaning. The clock is injected (`now()`), and all periodic work happens in
`tick()`, which the background task calls every `tick_interval`; tests call `tick()` directly
after moving a fake clock, so nothing depends on wall time.
"""

from __future__ import annotations

import asyncio
import contextlib
import enum
import logging
import time
from collections import defaultdict
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from crosswind.aiotasks import cancel_and_wait
from crosswind.mavlink.codec import MavCodec, MavMessage, dialect
from crosswind.mavlink.commands import CommandResult, CommandSender
from crosswind.mavlink.transport import Transport

__all__ = ["LinkState", "MavlinkSession", "SessionConfig", "message_id"]

_log = logging.getLogger(__name__)

#: Heartbeat types that are never the vehicle's autopilot (an ArduPilot antenna tracker reports
#: MAV_AUTOPILOT_ARDUPILOTMEGA too, and peripherals may report a real autopilot field).
_NOT_AUTOPILOT_TYPES = frozenset(
    {
        dialect.MAV_TYPE_GCS,
        dialect.MAV_TYPE_ONBOARD_CONTROLLER,
        dialect.MAV_TYPE_ANTENNA_TRACKER,
        dialect.MAV_TYPE_GIMBAL,
        dialect.MAV_TYPE_ADSB,
        dialect.MAV_TYPE_CAMERA,
        dialect.MAV_TYPE_CHARGING_STATION,
        dialect.MAV_TYPE_FLARM,
        dialect.MAV_TYPE_SERVO,
        dialect.MAV_TYPE_ODID,
        dialect.MAV_TYPE_BATTERY,
        dialect.MAV_TYPE_PARACHUTE,
        dialect.MAV_TYPE_LOG,
        dialect.MAV_TYPE_OSD,
        dialect.MAV_TYPE_IMU,
        dialect.MAV_TYPE_GPS,
        dialect.MAV_TYPE_WINCH,
    }
)


class LinkState(enum.Enum):
    DISCONNECTED = "disconnected"  # no autopilot heard yet (or session closed)
    CONNECTED = "connected"  # autopilot heartbeats arriving
    LOST = "lost"  # no autopilot heartbeat for heartbeat_timeout


def message_id(name: str) -> int:
    """The dialect's id for a message name such as "ATTITUDE"; ValueError if unknown."""
    value = getattr(dialect, f"MAVLINK_MSG_ID_{name.upper()}", None)
    if not isinstance(value, int) or value < 0:
        raise ValueError(f"message_rates: {name!r} is not a message of the ardupilotmega dialect")
    return value


@dataclass(frozen=True)
class SessionConfig:
    """system_id None: use the autopilot's (the usual companion-computer setup).
    autopilot_system_id: only discover an autopilot with this system id (None: the first).
    provisional_system_id: what we send as before discovery when system_id is None. We must
    send before we hear anything: on a udpout link the autopilot learns our address only from
    our packets, so staying silent until discovery would deadlock."""

    system_id: int | None = None
    autopilot_system_id: int | None = None
    component_id: int = dialect.MAV_COMP_ID_ONBOARD_COMPUTER
    heartbeat_interval: float = 1.0
    heartbeat_timeout: float = 3.0
    provisional_system_id: int = 1
    #: {message name: Hz}; 0 Hz disables the stream (interval -1 in MAV_CMD_SET_MESSAGE_INTERVAL).
    message_rates: Mapping[str, float] = field(default_factory=dict)
    #: SYSTEM_TIME.time_boot_ms may jitter; a step back larger than this is a reboot.
    boot_time_tolerance_ms: int = 1000
    tick_interval: float = 0.1

    def __post_init__(self) -> None:
        if self.system_id is not None and not 1 <= self.system_id <= 255:
            raise ValueError(f"SessionConfig.system_id {self.system_id} is outside [1, 255]")
        if self.autopilot_system_id is not None and not 1 <= self.autopilot_system_id <= 255:
            raise ValueError(
                f"SessionConfig.autopilot_system_id {self.autopilot_system_id} is outside [1, 255]"
            )
        if not 1 <= self.component_id <= 255:
            raise ValueError(f"SessionConfig.component_id {self.component_id} is outside [1, 255]")
        if self.heartbeat_timeout <= self.heartbeat_interval:
            raise ValueError(
                f"SessionConfig.heartbeat_timeout {self.heartbeat_timeout} s must exceed "
                f"heartbeat_interval {self.heartbeat_interval} s"
            )
        for name, hz in self.message_rates.items():
            message_id(name)
            if not hz >= 0:
                raise ValueError(f"message_rates[{name!r}] = {hz} Hz; the rule is >= 0")


Listener = Callable[[MavMessage], None]


def _emit(listeners: list[Callable[..., None]], *args: object) -> None:
    """Call every listener; one that raises is logged and does not stop the link logic."""
    for callback in list(listeners):
        try:
            callback(*args)
        except Exception:
            _log.exception("listener %r raised", callback)


class MavlinkSession:
    """One link to one autopilot. Use `async with` or call `start()` / `close()`."""

    def __init__(
        self,
        transport: Transport,
        config: SessionConfig | None = None,
        *,
        now: Callable[[], float] = time.monotonic,
        codec: MavCodec | None = None,
    ) -> None:
        self.config = config or SessionConfig()
        self._transport = transport
        self._now = now
        self.codec = codec or MavCodec(
            self.config.system_id or self.config.provisional_system_id, self.config.component_id
        )
        self._listeners: defaultdict[str, list[Listener]] = defaultdict(list)
        self._link_listeners: list[Callable[[LinkState, LinkState], None]] = []
        self._reboot_listeners: list[Callable[[str], None]] = []
        self._mode_listeners: list[Callable[[int | None, int], None]] = []
        self._armed_listeners: list[Callable[[bool | None, bool], None]] = []
        self.link_state = LinkState.DISCONNECTED
        self.target: tuple[int, int] | None = None
        self.custom_mode: int | None = None
        self.armed: bool | None = None
        self.reboot_count = 0
        #: other autopilots heard while ours was lost (warned once each; never adopted)
        self.other_autopilots: set[tuple[int, int]] = set()
        self.rate_results: dict[str, CommandResult] = {}
        self._last_heartbeat: float | None = None
        self._lost_at: float | None = None
        self._boot_ms: int | None = None
        self._next_heartbeat = now()
        self._task: asyncio.Task[None] | None = None
        self._rates_task: asyncio.Task[None] | None = None
        self._closed = False
        self.commands = CommandSender(self)
        transport.set_receiver(self.handle_bytes)

    # -- public surface ---------------------------------------------------------------------

    @property
    def system_id(self) -> int:
        """Our system id (0 until discovery when the config leaves it to the autopilot)."""
        return self.codec.system_id

    @property
    def component_id(self) -> int:
        return self.codec.component_id

    def subscribe(self, msg_type: str, callback: Listener) -> Callable[[], None]:
        """Call `callback(msg)` for each message of that type ("*" for all); returns unsubscribe."""
        self._listeners[msg_type].append(callback)

        def unsubscribe() -> None:
            with contextlib.suppress(ValueError):
                self._listeners[msg_type].remove(callback)

        return unsubscribe

    def on_link_state(self, callback: Callable[[LinkState, LinkState], None]) -> None:
        self._link_listeners.append(callback)

    def on_rebooted(self, callback: Callable[[str], None]) -> None:
        """callback(reason) when the autopilot is thought to have rebooted."""
        self._reboot_listeners.append(callback)

    def clock_restarted(self, reason: str) -> None:
        """Another layer saw the autopilot's time_boot_ms restart (its 20 Hz positions, ahead
        of the 1 Hz SYSTEM_TIME, which a rebooted autopilot may not stream at all): the same
        as a reboot found here."""
        self._rebooted(reason)

    def on_mode(self, callback: Callable[[int | None, int], None]) -> None:
        """callback(old custom_mode or None, new custom_mode)."""
        self._mode_listeners.append(callback)

    def on_armed(self, callback: Callable[[bool | None, bool], None]) -> None:
        self._armed_listeners.append(callback)

    async def send(self, msg: MavMessage) -> None:
        await self._transport.send(self.codec.encode(msg))

    async def start(self) -> None:
        if self._task is None and not self._closed:
            self._task = asyncio.create_task(self._run(), name="mavlink session")

    async def close(self) -> None:
        """Idempotent: stop the tasks, the command sender and the transport."""
        if self._closed:
            return
        self._closed = True
        for error in await cancel_and_wait([self._task, self._rates_task]):
            _log.error("session task had failed", exc_info=error)
        self.commands.close()
        await self._transport.close()
        self._set_link_state(LinkState.DISCONNECTED, "closed")

    async def __aenter__(self) -> MavlinkSession:
        await self.start()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.close()

    async def wait_rate_requests(self) -> None:
        """Wait until the current round of SET_MESSAGE_INTERVAL requests has finished."""
        # A reboot may replace the task while we wait; asyncio.wait never raises its result.
        while self._rates_task is not None and not self._rates_task.done():
            await asyncio.wait({self._rates_task})

    # -- periodic work ----------------------------------------------------------------------

    async def _run(self) -> None:
        while True:
            try:
                await self.tick()
            except Exception:
                # A failing send must not stop the heartbeat or the timeout check for good.
                _log.exception("session tick failed")
            await asyncio.sleep(self.config.tick_interval)

    async def tick(self) -> None:
        """Send our heartbeat when due and check the autopilot heartbeat timeout."""
        now = self._now()
        if (
            self.link_state is LinkState.CONNECTED
            and self._last_heartbeat is not None
            and now - self._last_heartbeat > self.config.heartbeat_timeout
        ):
            self._lost_at = self._last_heartbeat
            silence = now - self._last_heartbeat
            self._set_link_state(LinkState.LOST, f"no heartbeat for {silence:.1f} s")
        if now >= self._next_heartbeat:
            await self.send(
                dialect.MAVLink_heartbeat_message(
                    dialect.MAV_TYPE_ONBOARD_CONTROLLER,
                    dialect.MAV_AUTOPILOT_INVALID,
                    0,
                    0,
                    dialect.MAV_STATE_ACTIVE,
                    3,
                )
            )
            # If we fell far behind (a stalled loop), do not burst: resynchronise on now.
            self._next_heartbeat = max(self._next_heartbeat + self.config.heartbeat_interval, now)

    # -- receive path -----------------------------------------------------------------------

    def handle_bytes(self, data: bytes) -> None:
        """Transport receiver: frame the bytes and dispatch every message."""
        for msg in self.codec.feed(data):
            self._dispatch(msg)

    def _dispatch(self, msg: MavMessage) -> None:
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            self._on_heartbeat(msg)
        elif kind == "SYSTEM_TIME" and self._from_target(msg):
            self._on_system_time(msg)
        for callback in (*self._listeners.get(kind, ()), *self._listeners.get("*", ())):
            try:
                callback(msg)
            except Exception:
                # One faulty subscriber must not starve the others or the link logic.
                _log.exception("subscriber of %s raised", kind)

    def _from_target(self, msg: MavMessage) -> bool:
        return self.target == (msg.get_srcSystem(), msg.get_srcComponent())

    def _on_heartbeat(self, msg: MavMessage) -> None:
        source = (msg.get_srcSystem(), msg.get_srcComponent())
        if self.target is None:
            if not self._is_candidate(msg, source):
                return
            self.target = source
            if self.config.system_id is None:
                self.codec.system_id = source[0]
            _log.info("autopilot discovered: system %d component %d", *source)
        elif source != self.target:
            self._other_autopilot(msg, source)
            return
        now = self._now()
        last = self._last_heartbeat
        if (
            self.link_state is LinkState.CONNECTED
            and last is not None
            and now - last > self.config.heartbeat_timeout
        ):
            # The gap happened while tick() did not run (a stalled loop): same meaning.
            self._lost_at = last
            self._set_link_state(LinkState.LOST, f"no heartbeat for {now - last:.1f} s")
        self._last_heartbeat = now
        previous = self.link_state
        self._set_link_state(LinkState.CONNECTED, "heartbeat")
        if previous is LinkState.DISCONNECTED:
            self._request_rates()
        elif previous is LinkState.LOST:
            gap = now - (self._lost_at if self._lost_at is not None else now)
            self._rebooted(f"heartbeat gap of {gap:.1f} s")
        self._track_mode(msg)

    def _is_candidate(self, msg: MavMessage, source: tuple[int, int]) -> bool:
        """Whether this heartbeat's sender may be adopted as the autopilot."""
        if msg.autopilot == dialect.MAV_AUTOPILOT_INVALID or msg.type in _NOT_AUTOPILOT_TYPES:
            return False
        wanted = self.config.autopilot_system_id
        return wanted is None or source[0] == wanted

    def _other_autopilot(self, msg: MavMessage, source: tuple[int, int]) -> None:
        """An autopilot that is not our target, heard while the target is lost.

        The target is never switched: on a shared radio network the other one may be another
        aircraft, and commanding it would be far worse than commanding none. But an autopilot
        whose SYSID_THISMAV was changed comes back under a new id after its reboot, and the
        operator must learn why the link stays LOST: one warning per source.
        """
        if self.link_state is not LinkState.LOST or source in self.other_autopilots:
            return
        if not self._is_candidate(msg, source):
            return
        self.other_autopilots.add(source)
        assert self.target is not None
        _log.warning(
            "autopilot system %d component %d heard while ours (system %d component %d) is "
            "lost; not switching to it: if the autopilot's SYSID_THISMAV changed, restart "
            "crosswind (or set autopilot_system_id)", *source, *self.target)

    def _on_system_time(self, msg: MavMessage) -> None:
        boot_ms = int(msg.time_boot_ms)
        last = self._boot_ms
        self._boot_ms = boot_ms
        if last is not None and boot_ms + self.config.boot_time_tolerance_ms < last:
            self._rebooted(f"time_boot_ms went back from {last} to {boot_ms}")

    def _track_mode(self, msg: MavMessage) -> None:
        mode = int(msg.custom_mode)
        armed = bool(msg.base_mode & dialect.MAV_MODE_FLAG_SAFETY_ARMED)
        if mode != self.custom_mode:
            old_mode, self.custom_mode = self.custom_mode, mode
            _emit(self._mode_listeners, old_mode, mode)
        if armed != self.armed:
            old_armed, self.armed = self.armed, armed
            _emit(self._armed_listeners, old_armed, armed)

    def _set_link_state(self, new: LinkState, reason: str) -> None:
        """The one place the link state changes; emits (old, new) to the listeners."""
        old = self.link_state
        if new is old:
            return
        self.link_state = new
        _log.info("link %s -> %s (%s)", old.value, new.value, reason)
        _emit(self._link_listeners, old, new)

    def _rebooted(self, reason: str) -> None:
        self.reboot_count += 1
        self._boot_ms = None
        _log.warning("autopilot reboot suspected: %s", reason)
        _emit(self._reboot_listeners, reason)
        self._request_rates()  # a rebooted autopilot has forgotten our intervals

    def _request_rates(self) -> None:
        if not self.config.message_rates or self._closed:
            return
        if self._rates_task is not None and not self._rates_task.done():
            self._rates_task.cancel()
        self._rates_task = asyncio.get_running_loop().create_task(
            self._send_rates(dict(self.config.message_rates)), name="mavlink rates"
        )

    async def _send_rates(self, rates: dict[str, float]) -> None:
        for name, hz in rates.items():
            interval_us = 1e6 / hz if hz > 0 else -1.0
            result = await self.commands.send_command_long(
                dialect.MAV_CMD_SET_MESSAGE_INTERVAL, float(message_id(name)), interval_us
            )
            self.rate_results[name] = result
            if result is not CommandResult.ACCEPTED:
                _log.warning("SET_MESSAGE_INTERVAL %s %.1f Hz: %s", name, hz, result.name)
