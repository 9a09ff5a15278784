"""The endpoint's view of the in-process Simulator: the one place that knows its API.

The endpoint speaks MAVLink units; the plant speaks SI and radians. This adapter converts at
the boundary (degrees only here and in the message builders) and gives the protocol modules a
narrow, typed surface so that they can be tested against a small fake plant.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from crosswind_sitl.autopilot.mission import MissionItem
from crosswind_sitl.endpoint_mission import WireItem
from crosswind_sitl.endpoint_params import ParamEntry
from crosswind_sitl.geodesy import Home
from crosswind_sitl.types import EstimatedState, TruthState

_SEVERITY_CRITICAL = 2  # MAV_SEVERITY_CRITICAL (this module speaks no MAVLink itself)


class SimulatorLike(Protocol):
    """What the endpoint needs from ``crosswind_sitl.simulator.Simulator`` (duck-typed)."""

    time_s: float
    truth: TruthState
    estimate: EstimatedState
    autopilot: Any
    mission: Any

    def step(self) -> None: ...

    def set_wind(self, speed_mps: float, direction_from_deg: float,
                 turbulence: Any = None) -> None: ...


@dataclass(frozen=True, slots=True)
class NavOutput:
    """NAV_CONTROLLER_OUTPUT in the message's units (degrees, metres, m/s)."""

    nav_roll_deg: float
    nav_pitch_deg: float
    nav_bearing_deg: float
    target_bearing_deg: float
    wp_dist_m: float
    alt_error_m: float
    aspd_error_mps: float
    xtrack_error_m: float


def _num(obj: Any, name: str, default: float = 0.0) -> float:
    value = getattr(obj, name, default)
    return float(value) if value is not None else default


class PlantView:
    """Read the plant for telemetry and forward commands to its autopilot."""

    def __init__(self, sim: SimulatorLike, physics_dt_s: float,
                 elevator_max_rad: float = math.radians(20.0)) -> None:
        if not physics_dt_s > 0.0:
            raise ValueError(f"physics_dt_s={physics_dt_s}: must be > 0")
        self.sim = sim
        self.physics_dt_s = physics_dt_s
        self._elevator_max_rad = elevator_max_rad
        self._crash_told = False

    # --- state -----------------------------------------------------------------------------
    @property
    def time_s(self) -> float:
        return float(self.sim.time_s)

    @property
    def truth(self) -> TruthState:
        return self.sim.truth

    @property
    def estimate(self) -> EstimatedState:
        return self.sim.estimate

    @property
    def rangefinder(self) -> tuple[float, float, float] | None:
        """(slant range m, NaN without a return; min m; max m) of the plant's downward lidar,
        None when the plant has none (or it is switched off)."""
        params = getattr(getattr(self.sim, "sensors", None), "params", None)
        r = getattr(params, "rangefinder", None)
        readings = getattr(self.sim, "readings", None)
        if r is None or not r.enabled or readings is None:
            return None
        return float(readings.range_m), float(r.min_m), float(r.max_m)

    @property
    def mode(self) -> int:
        return int(self.sim.autopilot.mode)

    @property
    def armed(self) -> bool:
        return bool(self.sim.autopilot.armed)

    @property
    def nav_output(self) -> NavOutput | None:
        """The autopilot's navigation output; its angles are radians (SI inside the plant)."""
        nav = getattr(self.sim.autopilot, "nav_output", None)
        if nav is None:
            return None
        return NavOutput(
            math.degrees(_num(nav, "nav_roll")), math.degrees(_num(nav, "nav_pitch")),
            math.degrees(_num(nav, "nav_bearing")), math.degrees(_num(nav, "target_bearing")),
            _num(nav, "wp_dist"), _num(nav, "alt_error"), _num(nav, "aspd_error"),
            _num(nav, "xtrack_error"))

    @property
    def elevator_fraction(self) -> float:
        """Last elevator command as a fraction of full deflection (SERVO_OUTPUT_RAW)."""
        cmd = getattr(self.sim, "command", None) or getattr(self.sim, "last_command", None)
        if cmd is None:
            return 0.0
        return max(-1.0, min(1.0, float(cmd.elevator_rad) / self._elevator_max_rad))

    @property
    def mission_current_seq(self) -> int:
        return int(getattr(self.sim.autopilot, "current_seq", 0) or 0)

    @property
    def mission_count(self) -> int:
        """Items in the store, home included."""
        return len(self.sim.mission.items)

    # --- events ----------------------------------------------------------------------------
    def drain_statustext(self) -> list[tuple[int, str]]:
        """Autopilot messages since the last call (the list is drained, per the contract)."""
        out: list[tuple[int, str]] = []
        truth = self.sim.truth
        if truth.crashed and not self._crash_told:
            # what the heartbeat's EMERGENCY alone cannot say: why, for a ground station or test
            self._crash_told = True
            out.append((_SEVERITY_CRITICAL,
                        f"SIM: crashed: {truth.crash_reason or 'no reason given'}"))
        queue = getattr(self.sim.autopilot, "statustext", None)
        if queue:
            out += [(int(sev), str(text)) for sev, text in queue]
            queue.clear()
        return out

    def drain_reached(self) -> list[int]:
        """Mission items reached since the last call (MISSION_ITEM_REACHED)."""
        queue = getattr(self.sim.autopilot, "reached", None)
        if not queue:
            return []
        out = [int(seq) for seq in queue]
        queue.clear()
        return out

    # --- commands --------------------------------------------------------------------------
    def set_mode(self, custom_mode: int) -> bool:
        return bool(self.sim.autopilot.set_mode(int(custom_mode)))

    def handle_command(self, command: int, params: tuple[float, ...], frame: int | None,
                       x: float | None, y: float | None, z: float | None,
                       is_int: bool) -> int:
        return int(self.sim.autopilot.handle_command(command, params, frame, x, y, z, is_int))

    def step(self) -> None:
        self.sim.step()


# --- mission store adapter ------------------------------------------------------------------
_MAV_FRAME_GLOBAL = 0
_MAV_FRAME_MISSION = 2
_MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
_MAV_FRAME_GLOBAL_INT = 5
_MAV_FRAME_GLOBAL_RELATIVE_ALT_INT = 6
_MAV_FRAME_GLOBAL_TERRAIN_ALT = 10
_MAV_FRAME_GLOBAL_TERRAIN_ALT_INT = 11
_AMSL_FRAMES = frozenset({_MAV_FRAME_GLOBAL, _MAV_FRAME_GLOBAL_INT})
# Terrain-relative altitude is taken as above home: the plant's terrain is flat at home.
_RELATIVE_FRAMES = frozenset({_MAV_FRAME_GLOBAL_RELATIVE_ALT, _MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                              _MAV_FRAME_GLOBAL_TERRAIN_ALT, _MAV_FRAME_GLOBAL_TERRAIN_ALT_INT})
_MISSION_ACCEPTED = 0
_MISSION_UNSUPPORTED_FRAME = 2
_MISSION_INVALID_PARAM5_X = 10
_MISSION_INVALID_PARAM6_Y = 11


class SimMissionBackend:
    """Wire items <-> the autopilot's MissionStore (NED metres, altitude above home)."""

    def __init__(self, store: Any, home: Home, autopilot: Any = None) -> None:
        self._store = store
        self._home = home
        self._autopilot = autopilot

    def check(self, item: WireItem) -> int:
        """ArduPilot's AP_Mission frame and position checks (mavlink_int_to_mission_cmd)."""
        if item.frame not in _AMSL_FRAMES | _RELATIVE_FRAMES | {_MAV_FRAME_MISSION}:
            return _MISSION_UNSUPPORTED_FRAME
        if item.frame != _MAV_FRAME_MISSION:
            if not -900_000_000 <= item.x <= 900_000_000:
                return _MISSION_INVALID_PARAM5_X
            if not -1_800_000_000 <= item.y <= 1_800_000_000:
                return _MISSION_INVALID_PARAM6_Y
        return _MISSION_ACCEPTED

    def _to_store(self, item: WireItem) -> MissionItem:
        north = east = 0.0
        alt = float(item.z)
        if item.frame != _MAV_FRAME_MISSION:
            north, east, _ = self._home.to_ned(item.x * 1e-7, item.y * 1e-7, 0.0)
            if item.frame in _AMSL_FRAMES:
                alt = float(item.z) - self._home.alt_amsl_m
        return MissionItem(item.command, north, east, alt, item.param1, item.param2,
                           item.param3, item.param4, item.frame, bool(item.autocontinue))

    def load(self, items: Sequence[WireItem]) -> int:
        if not items:
            self._store.clear()
        else:
            # Item 0 is home: the store keeps its own home item (ArduPilot ignores the upload's).
            self._store.set_items([self._store.items[0], *(self._to_store(i) for i in items[1:])])
        return _MISSION_ACCEPTED

    def set_current(self, seq: int) -> bool:
        """The autopilot owns the mission cursor (``Autopilot.set_current``)."""
        setter = getattr(self._autopilot, "set_current", None)
        return bool(setter(seq)) if setter is not None else False

    def revision(self) -> int:
        return int(self._store.revision)

    def export(self) -> list[WireItem]:
        out: list[WireItem] = []
        for seq, it in enumerate(self._store.items):
            frame = int(it.frame)
            if frame == _MAV_FRAME_MISSION:
                x = y = 0
            else:
                lat, lon, _ = self._home.to_geodetic(it.north_m, it.east_m, 0.0)
                x, y = round(lat * 1e7), round(lon * 1e7)
            z = it.alt_m + self._home.alt_amsl_m if frame in _AMSL_FRAMES else it.alt_m
            out.append(WireItem(seq, frame, int(it.command), 0, int(bool(it.autocontinue)),
                                it.param1, it.param2, it.param3, it.param4, x, y, z))
        return out


# --- parameters -----------------------------------------------------------------------------
_REAL32 = 9


@dataclass
class WindSetting:
    """The live wind behind SIM_WIND_SPD / SIM_WIND_DIR / SIM_WIND_TURB (ArduPilot SITL)."""

    speed_mps: float
    direction_from_deg: float
    turbulence: float  # W20 of the Dryden model, m/s; 0 is off


def plant_param_entries(sim: SimulatorLike, wind: WindSetting,
                        speedup: float) -> list[ParamEntry]:
    """SIM_* parameters: live wind (applied at once, like ArduPilot SITL) and SIM_SPEEDUP,
    which is read-only here because the pacing is fixed at start-up."""

    def setter(field: str, lo: float, hi: float) -> Callable[[float], str | None]:
        def set_value(v: float) -> str | None:
            if not lo <= v <= hi:
                return f"must be within [{lo:g}, {hi:g}], got {v:g}"
            setattr(wind, field, v)
            sim.set_wind(wind.speed_mps, wind.direction_from_deg, wind.turbulence)
            return None
        return set_value

    return [
        ParamEntry("SIM_WIND_SPD", _REAL32, lambda: wind.speed_mps,
                   setter("speed_mps", 0.0, 40.0)),
        ParamEntry("SIM_WIND_DIR", _REAL32, lambda: wind.direction_from_deg,
                   setter("direction_from_deg", -360.0, 360.0)),
        ParamEntry("SIM_WIND_TURB", _REAL32, lambda: wind.turbulence,
                   setter("turbulence", 0.0, 30.0)),
        ParamEntry("SIM_SPEEDUP", _REAL32, lambda: speedup, None),
    ]


def autopilot_param_entries(params: Any) -> list[ParamEntry]:
    """The autopilot's table (``names``, ``get``, ``set`` -> bool, ``explain`` -> reason)."""

    def entry(name: str) -> ParamEntry:
        def set_value(v: float) -> str | None:
            if params.set(name, v):
                return None
            explain = getattr(params, "explain", None)
            reason = explain(name, v) if explain is not None else None
            return str(reason) if reason else "refused"
        return ParamEntry(name, _REAL32, lambda: float(params.get(name)), set_value)

    return [entry(n) for n in params.names()]
