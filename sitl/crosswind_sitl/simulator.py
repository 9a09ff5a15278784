"""The in-process simulator: the plant's blocks stepped in order, no sockets, no wall clock.

One ``step()`` advances ``physics_dt_s`` in this order (the block diagram, Fig. 19 bottom and
middle layers):

1. wind at the aircraft from the previous truth (altitude, airspeed, time);
2. aircraft: the previous step's actuator command and the wind -> new truth;
3. sensors sample the new truth;
4. estimator -> new estimate;
5. autopilot flies on the estimate -> the actuator command applied on the next step.

The one-step delay between the autopilot and the aircraft is the sample-and-hold of a real
autopilot's output. Wind and sensors take independent streams derived from the one seed, so a
run is reproduced exactly by its seed and its configuration.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from crosswind_sitl.autopilot import (
    Autopilot,
    AutopilotConfigError,
    AutopilotParams,
    MissionStore,
    Mode,
    load_autopilot_params,
)
from crosswind_sitl.dynamics import AircraftModel, InitialCondition
from crosswind_sitl.estimator import Estimator, EstimatorParams, load_estimator_params
from crosswind_sitl.geodesy import Home
from crosswind_sitl.ground import GroundModel
from crosswind_sitl.params import (
    AircraftParams,
    SitlConfigError,
    WindParams,
    load_aircraft_params,
    load_wind_params,
)
from crosswind_sitl.sensors import SensorParams, SensorReadings, Sensors, load_sensor_params
from crosswind_sitl.trim import TrimError, trim_level
from crosswind_sitl.types import ActuatorCommand, EstimatedState, TruthState
from crosswind_sitl.wind import WindInputs, WindModel

# The YAML files and the top-level key each one becomes in the merged configuration.
_FILES = {"sim.yaml": None, "aircraft.yaml": "aircraft", "wind.yaml": "wind",
          "sensors.yaml": None, "autopilot.yaml": "autopilot"}


@dataclass(frozen=True, slots=True)
class InitialSpec:
    """The start of a run as configured (sim.yaml ``initial``)."""

    on_ground: bool = False
    position_ned: tuple[float, float, float] = (0.0, 0.0, -30.0)
    course_deg: float = 0.0
    airspeed_mps: float = 13.0
    mode: str = "FBWA"


@dataclass(frozen=True)
class SimConfig:
    """Everything a run needs; ``load`` reads config/sitl/*.yaml and merges overrides."""

    home_lat_deg: float
    home_lon_deg: float
    home_alt_amsl_m: float
    physics_dt_s: float
    aircraft: AircraftParams
    wind: WindParams
    sensors: SensorParams
    estimator: EstimatorParams
    autopilot: AutopilotParams
    initial: InitialSpec

    @classmethod
    def load(cls, config_dir: str | Path = "config/sitl",
             overrides: Mapping[str, Any] | None = None) -> SimConfig:
        """Read sim.yaml (home, physics_dt_s, initial), aircraft.yaml, wind.yaml, sensors.yaml
        (sensors, estimator) and autopilot.yaml, merge ``overrides`` over them (a nested mapping
        with the same top-level keys; a key that is in no file is an error naming its path),
        and validate every section."""
        doc = load_documents(Path(config_dir))
        if overrides:
            doc = merge_overrides(doc, overrides)
        return cls.from_mapping(doc)

    @classmethod
    def from_mapping(cls, doc: Mapping[str, Any]) -> SimConfig:
        known = {"home", "physics_dt_s", "initial", "aircraft", "wind", "sensors", "estimator",
                 "autopilot"}
        for key in doc:
            if key not in known:
                raise SitlConfigError(f"{key}: unknown top-level key (known: {sorted(known)})")
        home = doc.get("home") or {}
        try:
            h = Home(float(home["lat_deg"]), float(home["lon_deg"]), float(home["alt_amsl_m"]))
        except KeyError as exc:
            raise SitlConfigError(f"home.{exc.args[0]}: missing") from None
        except (TypeError, ValueError) as exc:
            raise SitlConfigError(f"home: {exc}") from None
        dt = doc.get("physics_dt_s", 0.02)
        if isinstance(dt, bool) or not isinstance(dt, (int, float)) or not 0.001 <= dt <= 0.05:
            raise SitlConfigError(f"physics_dt_s: must be a number in [0.001, 0.05], got {dt!r}")
        return cls(
            home_lat_deg=h.lat_deg, home_lon_deg=h.lon_deg, home_alt_amsl_m=h.alt_amsl_m,
            physics_dt_s=float(dt),
            aircraft=load_aircraft_params(doc.get("aircraft") or {}),
            wind=load_wind_params(doc.get("wind") or {}),
            sensors=load_sensor_params(doc.get("sensors")),
            estimator=load_estimator_params(doc.get("estimator")),
            autopilot=_load_autopilot(doc.get("autopilot")),
            initial=_load_initial(doc.get("initial")),
        )


def load_documents(config_dir: Path) -> dict[str, Any]:
    """The merged mapping of the YAML files in ``config_dir`` (missing files are errors)."""
    doc: dict[str, Any] = {}
    for name, key in _FILES.items():
        path = config_dir / name
        try:
            data = yaml.safe_load(path.read_text()) or {}
        except OSError as exc:
            raise SitlConfigError(f"{path}: cannot read ({exc.strerror})") from None
        except yaml.YAMLError as exc:
            raise SitlConfigError(f"{path}: invalid YAML ({exc})") from None
        if not isinstance(data, dict):
            raise SitlConfigError(f"{path}: must hold a mapping, got {type(data).__name__}")
        if key is None:
            doc.update(data)
        else:
            doc[key] = data
    return doc


def merge_overrides(base: Mapping[str, Any], overrides: Mapping[str, Any],
                    path: str = "", *, new_keys: bool = False) -> dict[str, Any]:
    """``base`` with ``overrides`` merged in, mapping by mapping. Every override key must exist
    in ``base`` (a typo would otherwise be silently ignored): the error names the key path.
    ``new_keys`` lets an override add a key the files leave at its default (an autopilot
    parameter not in autopilot.yaml); the section loaders then check that it is known."""
    out = copy.deepcopy(dict(base))
    for key, value in overrides.items():
        where = f"{path}.{key}" if path else str(key)
        if key not in out:
            if not new_keys:
                raise SitlConfigError(f"overrides: {where}: unknown key")
            out[key] = {} if isinstance(value, Mapping) else None
        if isinstance(value, Mapping):
            if not isinstance(out[key], Mapping):
                raise SitlConfigError(f"overrides: {where}: is a value, not a mapping")
            out[key] = merge_overrides(out[key], value, where, new_keys=new_keys)
        else:
            if isinstance(out[key], Mapping):
                raise SitlConfigError(f"overrides: {where}: is a mapping, got {value!r}")
            out[key] = value
    return out


def _load_autopilot(mapping: Any) -> AutopilotParams:
    try:
        return load_autopilot_params(mapping or {})
    except AutopilotConfigError as exc:
        raise SitlConfigError(f"autopilot: {exc}") from None


def _load_initial(mapping: Any) -> InitialSpec:
    m = {} if mapping is None else mapping
    if not isinstance(m, Mapping):
        raise SitlConfigError(f"initial: must be a mapping, got {type(m).__name__}")
    allowed = {"on_ground", "position_ned", "course_deg", "airspeed_mps", "mode"}
    for key in m:
        if key not in allowed:
            raise SitlConfigError(f"initial.{key}: unknown key (known: {sorted(allowed)})")
    d = InitialSpec()
    pos = m.get("position_ned", d.position_ned)
    if (not isinstance(pos, (list, tuple)) or len(pos) != 3
            or not all(isinstance(v, (int, float)) and math.isfinite(v) for v in pos)):
        raise SitlConfigError(f"initial.position_ned: must be 3 finite numbers, got {pos!r}")
    on_ground = m.get("on_ground", d.on_ground)
    if not isinstance(on_ground, bool):
        raise SitlConfigError(f"initial.on_ground: must be true or false, got {on_ground!r}")
    spd = m.get("airspeed_mps", d.airspeed_mps)
    if not isinstance(spd, (int, float)) or not (on_ground or 5.0 <= spd <= 40.0):
        raise SitlConfigError(f"initial.airspeed_mps: must be in [5, 40] airborne, got {spd!r}")
    crs = m.get("course_deg", d.course_deg)
    if not isinstance(crs, (int, float)) or not math.isfinite(crs):
        raise SitlConfigError(f"initial.course_deg: must be a finite number, got {crs!r}")
    if not on_ground and pos[2] >= 0.0:
        raise SitlConfigError(f"initial.position_ned: down must be < 0 airborne, got {pos[2]!r}")
    mode = m.get("mode", d.mode)
    if not isinstance(mode, str) or mode.upper() not in Mode.__members__:
        raise SitlConfigError(f"initial.mode: unknown mode {mode!r} "
                              f"(known: {', '.join(Mode.__members__)})")
    return InitialSpec(on_ground, (float(pos[0]), float(pos[1]), float(pos[2])), float(crs),
                       float(spd), mode)


class Simulator:
    """The plant in process. ``step()`` advances one physics step (order in the module doc)."""

    def __init__(self, config: SimConfig, seed: int = 0) -> None:
        self.config = config
        self.seed = seed
        self.home = Home(config.home_lat_deg, config.home_lon_deg, config.home_alt_amsl_m)
        self.dt = config.physics_dt_s
        initial, self._trim_cmd = self._initial_condition(config)
        self.aircraft = AircraftModel(config.aircraft, config.home_alt_amsl_m, initial)
        # Independent streams: the wind's seed is offset so that it never equals the sensors'.
        self.wind = WindModel(config.wind, seed * 2 + 1, span_m=config.aircraft.span_m)
        self.sensors = Sensors(config.sensors, seed * 2 + 2, config.home_alt_amsl_m)
        self.truth: TruthState = self.aircraft.state
        self.estimate: EstimatedState = self._initial_estimate(config)
        self.estimator = Estimator(config.estimator, config.home_alt_amsl_m, self.estimate)
        self.mission = MissionStore()
        # A copy: the endpoint sets parameters live, and two runs of one config must not share.
        params = AutopilotParams(config.autopilot.as_dict())
        self.autopilot = Autopilot(params, self.mission, config.home_alt_amsl_m)
        self.command: ActuatorCommand = self._trim_cmd
        self.readings: SensorReadings | None = None
        self.time_s = self.truth.time_s
        self._steps = 0
        self._start_autopilot(config)

    def _initial_condition(self, config: SimConfig) -> tuple[InitialCondition, ActuatorCommand]:
        s = config.initial
        chi = math.radians(s.course_deg)
        if s.on_ground:
            if not GroundModel(config.aircraft).on_runway(s.position_ned[0], s.position_ned[1]):
                raise SitlConfigError(
                    f"initial.position_ned: a ground start must be on the runway, got N "
                    f"{s.position_ned[0]:g} m, E {s.position_ned[1]:g} m: off the runway "
                    f"(aircraft.yaml runway)")
            ic = InitialCondition(position_ned=(s.position_ned[0], s.position_ned[1], 0.0),
                                  velocity_ned=(0.0, 0.0, 0.0), euler_rad=(0.0, 0.0, chi),
                                  on_ground=True)
            return ic, ActuatorCommand(0.0, 0.0, 0.0)
        alt = config.home_alt_amsl_m - s.position_ned[2]
        try:
            trim = trim_level(config.aircraft, s.airspeed_mps, alt)
        except TrimError as exc:
            raise SitlConfigError(f"initial.airspeed_mps: no level trim at {s.airspeed_mps:g} "
                                  f"m/s, {alt:g} m AMSL ({exc})") from None
        w = config.wind
        wind = (-w.speed_mps * math.cos(w.direction_from_rad),
                -w.speed_mps * math.sin(w.direction_from_rad), 0.0)  # steady part, blowing TO
        ground = _ground_velocity(s.airspeed_mps, chi, wind)
        # Crab into the wind: the body x axis along the air velocity, so no sideslip at t = 0;
        # level flight, so pitch equals the trim alpha.
        psi = math.atan2(ground[1] - wind[1], ground[0] - wind[0])
        ic = InitialCondition(position_ned=s.position_ned, velocity_ned=ground,
                              euler_rad=(0.0, trim.alpha, psi), on_ground=False,
                              throttle=(trim.base_throttle, trim.base_throttle), wind_ned=wind)
        cmd = ActuatorCommand(trim.base_throttle, trim.base_throttle, trim.elevator)
        return ic, cmd

    def _initial_estimate(self, config: SimConfig) -> EstimatedState:
        """The estimator's converged start (as after an EKF alignment): the initial truth,
        with the configured airspeed and steady wind (the aircraft model computes its air data
        against the wind only from its first update on)."""
        tr = self.truth
        airborne = not config.initial.on_ground
        return EstimatedState(
            time_s=tr.time_s, position_ned=tr.position_ned, velocity_ned=tr.velocity_ned,
            euler_rad=tr.euler_rad, omega_body=tr.omega_body,
            airspeed_mps=config.initial.airspeed_mps if airborne else 0.0,
            wind_ned=self.wind.steady_ned, on_ground=tr.on_ground, gps_ok=True)

    def _start_autopilot(self, config: SimConfig) -> None:
        """Airborne starts are armed in ``initial.mode``; ground starts stay disarmed in
        MANUAL, as ArduPlane boots."""
        if config.initial.on_ground:
            return
        self.autopilot.arm()
        # Before the first estimate the mode entry is deferred to the first update.
        self.autopilot.set_mode(Mode[config.initial.mode.upper()])

    def step(self) -> None:
        """One physics step: wind -> aircraft -> sensors -> estimator -> autopilot."""
        dt = self.dt
        tr = self.truth
        wind = self.wind.update(WindInputs(-tr.position_ned[2], tr.airspeed_mps, tr.time_s), dt)
        tr = self.aircraft.update(self.command, wind, dt)
        self.truth = tr
        self.readings = self.sensors.update(tr, dt)
        self.estimate = self.estimator.update(self.readings, dt)
        self.command = self.autopilot.update(self.estimate, dt)
        self._steps += 1
        self.time_s = tr.time_s

    def run_for(self, seconds: float) -> None:
        """Step for ``seconds`` of simulated time (rounded to whole steps)."""
        if not seconds >= 0.0:
            raise ValueError(f"seconds: must be >= 0, got {seconds!r}")
        for _ in range(round(seconds / self.dt)):
            self.step()

    def set_wind(self, speed_mps: float, direction_from_deg: float,
                 turbulence: float | None = None) -> None:
        """Steady wind (speed, direction it blows FROM, degrees clockwise from north) and,
        when given, the Dryden turbulence as W20 (wind at 20 ft, m/s; 0 switches it off)."""
        self.wind.set_steady(speed_mps, math.radians(direction_from_deg))
        if turbulence is not None:
            self.wind.set_turbulence(turbulence)

    def set_gps_enabled(self, enabled: bool) -> None:
        """GPS loss switch (the estimator dead-reckons while it is off)."""
        self.sensors.set_gps_enabled(enabled)

    def geodetic(self, truth: bool = False) -> tuple[float, float, float]:
        """(lat_deg, lon_deg, alt_amsl_m) of the estimate, or of the truth with ``truth``."""
        n, e, d = (self.truth if truth else self.estimate).position_ned
        return self.home.to_geodetic(n, e, d)


def _ground_velocity(airspeed: float, course: float,
                     wind: tuple[float, float, float]) -> tuple[float, float, float]:
    """Ground velocity along ``course`` whose horizontal air-relative speed is ``airspeed``
    (the wind triangle: |g - w| = V_a with g parallel to the course)."""
    cn, ce = math.cos(course), math.sin(course)
    along = cn * wind[0] + ce * wind[1]
    disc = along * along - (wind[0] ** 2 + wind[1] ** 2) + airspeed * airspeed
    if disc < 0.0:
        raise SitlConfigError(f"initial.airspeed_mps: {airspeed:g} cannot hold course "
                              f"{math.degrees(course):.1f} deg in a {math.hypot(*wind[:2]):g} "
                              f"m/s wind")
    g = along + math.sqrt(disc)
    return g * cn, g * ce, 0.0




