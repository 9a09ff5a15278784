"""MAVLink endpoint of the SITL plant: makes the in-process Simulator look like ArduPlane SITL.

Layers (each testable by feeding bytes, no sockets needed):
- ``Link`` (endpoint_link): one peer, its parser, sequence numbers and stream rates.
- ``MavlinkEndpoint`` (here): routing by system/component id, dispatch to the protocol
  handlers (endpoint_commands, endpoint_mission, endpoint_params), telemetry streams
  (endpoint_streams), and ``update()`` after every physics step.
- sockets (endpoint_transport) and real-time pacing (``run_paced`` here).

Routing follows ArduPilot's MAVLink_routing: a message addressed to system 1 / component 1 (or
broadcast, 0) is handled here; a message addressed to another (system, component) that has
been heard on some link is forwarded there, so a GCS and the companion computer reach each
other through the plant as they would through a real autopilot; broadcasts (heartbeats, ...)
are forwarded to every other link. Replies go to the requesting link only; streams go to every link.
"""

from __future__ import annotations

import asyncio
import math
import time
from collections.abc import Awaitable, Callable
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from crosswind_sitl.endpoint_commands import CommandHandler
from crosswind_sitl.endpoint_link import COMPONENT_ID, SYSTEM_ID, Link
from crosswind_sitl.endpoint_mission import MissionBackend, MissionServer
from crosswind_sitl.endpoint_params import ParamEntry, ParamServer
from crosswind_sitl.endpoint_sim import (
    PlantView,
    SimMissionBackend,
    SimulatorLike,
    WindSetting,
    autopilot_param_entries,
    plant_param_entries,
)
from crosswind_sitl.endpoint_streams import TelemetryBuilder
from crosswind_sitl.geodesy import Home

M = mavlink2
STATUSTEXT_LEN = 50

__all__ = ["COMPONENT_ID", "SYSTEM_ID", "Link", "MavlinkEndpoint"]


class MavlinkEndpoint:
    """All MAVLink behaviour of the plant; transports call ``add_link`` and ``receive``."""

    def __init__(self, sim: SimulatorLike, *, physics_dt_s: float, home: Home,
                 mission_backend: MissionBackend, params: list[ParamEntry],
                 clock: Callable[[], float] = time.monotonic,
                 unix_epoch_s: float | None = None,
                 elevator_max_rad: float = math.radians(20.0)) -> None:
        self.plant = PlantView(sim, physics_dt_s, elevator_max_rad)
        self.home = home
        epoch = time.time() - self.plant.time_s if unix_epoch_s is None else unix_epoch_s
        self.telemetry = TelemetryBuilder(self.plant, home, epoch)
        self.links: list[Link] = []
        self.commands = CommandHandler(self)
        self.mission = MissionServer(mission_backend, home, self, clock)
        self.params = ParamServer(params, self)
        self.deferred: list[tuple[Link, mavlink2.MAVLink_message]] = []
        self._routes: dict[tuple[int, int], Link] = {}
        self._statustext_id = 0
        self._last_mission_seq = self.plant.mission_current_seq
        self._handlers: dict[str, Callable[[Link, Any], None]] = {
            "COMMAND_LONG": self.commands.handle_command_long,
            "COMMAND_INT": self.commands.handle_command_int,
            "SET_MODE": self.commands.handle_set_mode,
            "REQUEST_DATA_STREAM": self._handle_request_data_stream,
            "PARAM_REQUEST_LIST": lambda link, msg: self.params.handle_request_list(link),
            "PARAM_REQUEST_READ": self.params.handle_request_read,
            "PARAM_SET": self.params.handle_set,
            "MISSION_COUNT": self.mission.handle_count,
            "MISSION_ITEM_INT": self.mission.handle_item,
            "MISSION_ITEM": self.mission.handle_item,
            "MISSION_REQUEST_LIST": self.mission.handle_request_list,
            "MISSION_REQUEST_INT": self.mission.handle_request,
            "MISSION_REQUEST": self.mission.handle_request,
            "MISSION_CLEAR_ALL": self.mission.handle_clear_all,
            "MISSION_WRITE_PARTIAL_LIST": self.mission.handle_write_partial_list,
            "MISSION_SET_CURRENT": self._handle_mission_set_current,
            "TIMESYNC": self._handle_timesync,
        }

    @classmethod
    def for_simulator(cls, sim: Any, *, speedup: float = 1.0, wind: WindSetting | None = None,
                      clock: Callable[[], float] = time.monotonic,
                      unix_epoch_s: float | None = None) -> MavlinkEndpoint:
        """The endpoint of a ``crosswind_sitl.simulator.Simulator``; ``wind`` is the live wind
        behind SIM_WIND_* (default: the configured wind), applied to the plant here."""
        cfg = sim.config
        if wind is None:
            w = cfg.wind
            wind = WindSetting(w.speed_mps, w.direction_from_deg,
                               w.w20_mps if w.turbulence else 0.0)
        sim.set_wind(wind.speed_mps, wind.direction_from_deg, wind.turbulence)
        ap_params = sim.autopilot.params
        elev_max = ap_params.get("ELEV_MAX_DEG")
        return cls(sim, physics_dt_s=cfg.physics_dt_s, home=sim.home,
                   mission_backend=SimMissionBackend(sim.mission, sim.home, sim.autopilot),
                   params=plant_param_entries(sim, wind, speedup)
                   + autopilot_param_entries(ap_params),
                   clock=clock, unix_epoch_s=unix_epoch_s,
                   elevator_max_rad=math.radians(elev_max) if elev_max else math.radians(20.0))

    # --- links -----------------------------------------------------------------------------
    def add_link(self, name: str, send_bytes: Callable[[bytes], None]) -> Link:
        link = Link(name, send_bytes, self.plant.time_s)
        self.links.append(link)
        return link

    def remove_link(self, link: Link) -> None:
        link.closed = True
        if link in self.links:
            self.links.remove(link)
        self._routes = {k: v for k, v in self._routes.items() if v is not link}
        self.mission.link_closed(link)

    def send(self, link: Link, msg: mavlink2.MAVLink_message) -> None:
        link.send(msg)

    def broadcast(self, msg: mavlink2.MAVLink_message) -> None:
        for link in self.links:
            link.send(msg)

    def statustext(self, link: Link | None, severity: int, text: str) -> None:
        """STATUSTEXT to one link (None: all); longer texts in 50-char chunks (MAVLink 2)."""
        data = text.encode("ascii", errors="replace")
        if len(data) <= STATUSTEXT_LEN:
            chunks, msg_id = [data], 0
        else:
            self._statustext_id = self._statustext_id % 65535 + 1
            msg_id = self._statustext_id
            chunks = [data[i:i + STATUSTEXT_LEN] for i in range(0, len(data), STATUSTEXT_LEN)]
        for seq, chunk in enumerate(chunks):
            msg = M.MAVLink_statustext_message(severity, chunk, msg_id, seq)
            if link is None:
                self.broadcast(msg)
            else:
                link.send(msg)

    # --- receive and route -----------------------------------------------------------------
    def receive(self, link: Link, data: bytes) -> None:
        """Bytes from a peer: decode, route, handle."""
        for msg in link.parse(data):
            self.handle_message(link, msg)

    def handle_message(self, link: Link, msg: mavlink2.MAVLink_message) -> None:
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        if src != (SYSTEM_ID, COMPONENT_ID):  # never learn a route to ourselves
            self._routes[src] = link
        target_sys = getattr(msg, "target_system", 0) or 0
        target_comp = getattr(msg, "target_component", 0) or 0
        self._forward(link, msg, target_sys, target_comp)
        if target_sys not in (0, SYSTEM_ID) or target_comp not in (0, COMPONENT_ID):
            return  # addressed to another system or component: not ours to answer
        handler = self._handlers.get(msg.get_type())
        if handler is not None:
            handler(link, msg)
            self._flush_deferred()

    def _forward(self, source: Link, msg: mavlink2.MAVLink_message, target_sys: int,
                 target_comp: int) -> None:
        if len(self.links) < 2:
            return
        if target_sys == 0:
            out = {lk for lk in self.links if lk is not source}
        elif (target_sys, target_comp) == (SYSTEM_ID, COMPONENT_ID):
            return
        else:
            out = {lk for (s, c), lk in self._routes.items()
                   if s == target_sys and target_comp in (0, c) and lk is not source}
        raw = msg.get_msgbuf()
        for lk in out:
            lk.write(bytes(raw))

    def _flush_deferred(self) -> None:
        while self.deferred:
            link, msg = self.deferred.pop(0)
            link.send(msg)

    def _handle_request_data_stream(self, link: Link, msg: mavlink2.MAVLink_message) -> None:
        """Legacy REQUEST_DATA_STREAM: start_stop 1 sets the group rate, 0 stops it."""
        if msg.start_stop not in (0, 1):
            return
        rate = float(msg.req_message_rate) if msg.start_stop == 1 else 0.0
        link.streams.set_legacy_rate(msg.req_stream_id, rate, self.plant.time_s)

    def _handle_timesync(self, link: Link, msg: mavlink2.MAVLink_message) -> None:
        """A TIMESYNC request (tc1 == 0) is answered with our clock in ns, as ArduPilot does;
        our clock is simulated time (ArduPilot SITL's micros64 is too)."""
        if msg.tc1 == 0:
            link.send(M.MAVLink_timesync_message(int(self.plant.time_s * 1e9), msg.ts1))

    def _handle_mission_set_current(self, link: Link, msg: mavlink2.MAVLink_message) -> None:
        if self.mission.set_current(msg.seq):
            self._last_mission_seq = self.plant.mission_current_seq
        # ArduPilot answers with MISSION_CURRENT either way: the client sees what is current.
        self.broadcast(self.telemetry.mission_current())

    # --- after every physics step ------------------------------------------------------------
    def update(self) -> None:
        """Events and due streams at the current simulated time; protocol timers."""
        for severity, text in self.plant.drain_statustext():
            self.statustext(None, severity, text)
        for seq in self.plant.drain_reached():
            self.broadcast(M.MAVLink_mission_item_reached_message(seq))
        seq = self.plant.mission_current_seq
        if seq != self._last_mission_seq:
            self._last_mission_seq = seq
            self.broadcast(self.telemetry.mission_current())
        now = self.plant.time_s
        for link in self.links:
            if link.streams.next_due_s <= now + 1e-9:
                for msg_id in link.streams.due(now):
                    msg = self.telemetry.build(msg_id)
                    if msg is not None:
                        link.send(msg)
        self.params.update(self.links)
        self.mission.update()

    async def run_paced(self, stop: asyncio.Event, speedup: float,
                        max_batch_wall_s: float = 0.02,
                        clock: Callable[[], float] = time.monotonic,
                        sleep: Callable[[float], Awaitable[None]] = asyncio.sleep) -> None:
        """Step the plant so that simulated time runs ``speedup`` x wall time.

        Steps are scheduled against one monotonic anchor (step k is due at wall0 + k dt /
        speedup), so late wake-ups and rounding never accumulate into drift: a late step is
        caught up, not lost. A batch of overdue steps yields to the event loop every
        ``max_batch_wall_s`` so that sockets stay served; if the machine cannot keep up the
        plant simply runs as fast as it can (the achieved factor is in bench/).
        """
        if not (speedup > 0.0 and math.isfinite(speedup)):  # inf: a zero step interval
            raise ValueError(f"speedup={speedup}: must be a finite number > 0")
        dt_wall = self.plant.physics_dt_s / speedup
        wall0 = clock()
        steps = 0
        while not stop.is_set():
            now = clock()
            # The epsilon: waking exactly on a step's due time must count that step as due
            # (float division could give k - 1e-16 and spin on zero-length sleeps).
            due = int((now - wall0) / dt_wall + 1e-9)
            batch_end = now + max_batch_wall_s
            while steps < due:
                self.plant.step()
                steps += 1
                self.update()
                if steps % 16 == 0 and clock() > batch_end:
                    break
            delay = wall0 + (steps + 1) * dt_wall - clock()
            await sleep(max(0.0, delay))
