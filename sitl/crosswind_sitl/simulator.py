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
import dataclasses
import functools
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from crosswind.yamlfile import safe_load_strict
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
    as_float,
    at,
    kind,
    load_aircraft_params,
    load_wind_params,
)
from crosswind_sitl.sensors import SensorParams, SensorReadings, Sensors, load_sensor_params
from crosswind_sitl.trim import TrimError, trim_level
from crosswind_sitl.types import ActuatorCommand, EstimatedState, TruthState
from crosswind_sitl.wind import WindInputs, WindModel

# The YAML files and the top-level key each one becomes in the merged configuration; sim.yaml and
# sensors.yaml (None) hold top-level keys themselves, those of _FILE_KEYS.
_FILES = {"sim.yaml": None, "aircraft.yaml": "aircraft", "wind.yaml": "wind",
          "sensors.yaml": None, "autopilot.yaml": "autopilot"}
_FILE_KEYS = {"sim.yaml": ("home", "physics_dt_s", "initial"),
              "sensors.yaml": ("sensors", "estimator")}
_TOP_KEYS = ("home", "physics_dt_s", "initial", "aircraft", "wind", "sensors", "estimator",
             "autopilot")
_HOME_KEYS = ("lat_deg", "lon_deg", "alt_amsl_m")

#: Where each top-level section's errors point: (file or other source, key path prefix inside
#: it). A document read from no file keeps the names the loaders always gave: aircraft.yaml and
#: wind.yaml for their sections, the key path from the top for the others.
Origins = Mapping[str, tuple[str, str]]
_UNFILED: dict[str, tuple[str, str]] = {
    key: (f"{key}.yaml", "") if key in ("aircraft", "wind") else ("", f"{key}.")
    for key in _TOP_KEYS}


def _where(origins: Origins, key: str, path: str = "") -> str:
    """The head of an error about ``path`` in the top-level section ``key``."""
    source, prefix = origins.get(key, _UNFILED[key])
    return at(source, prefix + path if path else prefix.rstrip("."))


def _origins(sources: Mapping[str, str]) -> dict[str, tuple[str, str]]:
    """Origins of the sections read from ``sources`` (top-level key -> file path): a section
    with a file of its own (aircraft, wind, autopilot) is the whole file, key paths inside it."""
    out = dict(_UNFILED)
    for key, path in sources.items():
        out[key] = (path, "" if key in _FILES.values() else f"{key}.")
    return out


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
    #: where each section came from, for the errors found only when a run starts (the
    #: Simulator's): not part of the configuration's value
    origins: Origins = field(default_factory=dict, compare=False, repr=False)

    def where(self, key: str, path: str = "") -> str:
        """``file: key path`` of ``path`` in the top-level section ``key``, for an error."""
        return _where(self.origins, key, path)

    @classmethod
    def load(cls, config_dir: str | Path = "config/sitl",
             overrides: Mapping[str, Any] | None = None, *,
             overrides_source: str = "overrides") -> SimConfig:
        """Read sim.yaml (home, physics_dt_s, initial), aircraft.yaml, wind.yaml, sensors.yaml
        (sensors, estimator) and autopilot.yaml, merge ``overrides`` over them (a nested mapping
        with the same top-level keys; a key that is in no file is an error naming its path),
        and validate every section.

        The files must be a valid configuration on their own, and their errors start with the
        file's path; an error the overrides cause starts with ``overrides_source``."""
        doc, sources = read_documents(Path(config_dir))
        config = cls.from_mapping(doc, sources)
        if not overrides:
            return config
        merged = merge_overrides(doc, overrides, source=overrides_source)
        try:
            result = cls.from_mapping(merged)
        except SitlConfigError as exc:
            raise SitlConfigError(f"{overrides_source}: {exc}") from None
        origins = {key: (at(overrides_source, _UNFILED[key][0]), _UNFILED[key][1])
                   if key in overrides else config.origins[key] for key in _TOP_KEYS}
        return dataclasses.replace(result, origins=origins)

    @classmethod
    def from_mapping(cls, doc: Mapping[str, Any],
                     sources: Mapping[str, str] | None = None) -> SimConfig:
        """The configuration of a merged document (``load_documents``' shape). ``sources``:
        the file each top-level key was read from (``read_documents``); its errors then start
        with that file's path and give the key path inside the file."""
        origins = _origins(sources or {})
        unknown = sorted(str(key) for key in doc if key not in _TOP_KEYS)
        if unknown:
            raise SitlConfigError(f"unknown top-level key(s) {', '.join(unknown)}; "
                                  f"known: {', '.join(_TOP_KEYS)}")

        def section(key: str) -> Any:
            value = doc.get(key, {})
            if value is None:  # present with every line commented out: not its defaults
                raise SitlConfigError(f"{_where(origins, key)}: must be a mapping, got null")
            return value

        if "home" not in doc:
            raise SitlConfigError(f"{_where(origins, 'home')}: missing "
                                  f"({', '.join(_HOME_KEYS)})")
        h = _load_home(doc["home"], functools.partial(_where, origins, "home"))
        dt = doc.get("physics_dt_s", 0.02)
        if isinstance(dt, bool) or not isinstance(dt, (int, float)) or not 0.001 <= dt <= 0.05:
            raise SitlConfigError(f"{_where(origins, 'physics_dt_s')}: must be a number in "
                                  f"[0.001, 0.05], got {dt!r}")
        return cls(
            home_lat_deg=h.lat_deg, home_lon_deg=h.lon_deg, home_alt_amsl_m=h.alt_amsl_m,
            physics_dt_s=float(dt),
            aircraft=load_aircraft_params(section("aircraft"), origins["aircraft"][0]),
            wind=load_wind_params(section("wind"), origins["wind"][0]),
            sensors=load_sensor_params(section("sensors"), _where(origins, "sensors")),
            estimator=load_estimator_params(section("estimator"), _where(origins, "estimator")),
            autopilot=_load_autopilot(section("autopilot"),
                                      functools.partial(_where, origins, "autopilot")),
            initial=_load_initial(section("initial"),
                                  functools.partial(_where, origins, "initial")),
            origins=origins,
        )


def read_documents(config_dir: Path) -> tuple[dict[str, Any], dict[str, str]]:
    """The merged mapping of the YAML files in ``config_dir`` and the file each of its top-level
    keys comes from. A missing, unreadable, empty or non-mapping file is an error naming it, as
    is a key of sim.yaml or sensors.yaml that is not theirs (another file's would be replaced)."""
    doc: dict[str, Any] = {}
    sources: dict[str, str] = {}
    for name, key in _FILES.items():
        path = config_dir / name
        try:
            data = safe_load_strict(path.read_text())  # a key given twice: an error
        except OSError as exc:
            raise SitlConfigError(f"{path}: cannot read ({exc.strerror or exc})") from None
        except UnicodeDecodeError:
            raise SitlConfigError(f"{path}: not UTF-8 text") from None
        except yaml.YAMLError as exc:
            raise SitlConfigError(f"{path}: invalid YAML ({exc})") from None
        if data is None:  # an empty file would silently be all defaults
            raise SitlConfigError(f"{path}: is empty: it must hold a mapping of its settings")
        if not isinstance(data, dict):
            raise SitlConfigError(f"{path}: must hold a mapping, got {type(data).__name__}")
        if key is not None:
            doc[key] = data
            sources[key] = str(path)
            continue
        own = _FILE_KEYS[name]
        unknown = sorted(str(k) for k in data if k not in own)
        if unknown:
            raise SitlConfigError(f"{path}: unknown key(s) {', '.join(unknown)}; "
                                  f"known: {', '.join(own)}")
        doc.update(data)
        sources.update(dict.fromkeys(own, str(path)))
    return doc, sources


def load_documents(config_dir: str | Path) -> dict[str, Any]:
    """The merged mapping of the YAML files in ``config_dir``, checked: every file must be
    a valid plant configuration on its own, and an error starts with the file's path."""
    doc, sources = read_documents(Path(config_dir))
    SimConfig.from_mapping(doc, sources)
    return doc


def merge_overrides(base: Mapping[str, Any], overrides: Mapping[str, Any],
                    path: str = "", *, new_keys: bool = False,
                    source: str = "overrides") -> dict[str, Any]:
    """``base`` with ``overrides`` merged in, mapping by mapping. Every override key must exist
    in ``base`` (a typo would otherwise be silently ignored): the error names ``source`` and the
    key path. ``new_keys`` lets an override add a key the files leave at its default (an
    autopilot parameter not in autopilot.yaml); the section loaders then check that it is known."""
    out = copy.deepcopy(dict(base))
    for key, value in overrides.items():
        where = f"{path}.{key}" if path else str(key)
        if key not in out:
            if not new_keys:
                raise SitlConfigError(f"{source}: {where}: unknown key")
            out[key] = {} if isinstance(value, Mapping) else None
        if isinstance(value, Mapping):
            if not isinstance(out[key], Mapping):
                raise SitlConfigError(f"{source}: {where}: is a value, not a mapping")
            out[key] = merge_overrides(out[key], value, where, new_keys=new_keys, source=source)
        else:
            if isinstance(out[key], Mapping):
                raise SitlConfigError(f"{source}: {where}: is a mapping, got {value!r}")
            out[key] = value
    return out


def _finite(value: Any) -> bool:
    x = as_float(value)
    return x is not None and math.isfinite(x)


def _load_home(m: Any, where: Callable[..., str]) -> Home:
    if not isinstance(m, Mapping):
        raise SitlConfigError(f"{where()}: must be a mapping, got {kind(m)}")
    unknown = sorted(str(k) for k in m if k not in _HOME_KEYS)
    if unknown:
        raise SitlConfigError(f"{where()}: unknown key(s) {', '.join(unknown)}; "
                              f"known: {', '.join(_HOME_KEYS)}")
    values: list[float] = []
    for key in _HOME_KEYS:
        if key not in m:
            raise SitlConfigError(f"{where(key)}: missing")
        x = as_float(m[key])
        if x is None or not math.isfinite(x):
            rule = "a number" if x is None else "finite"
            raise SitlConfigError(f"{where(key)}: must be {rule}, got {m[key]!r}")
        values.append(x)
    lat, lon, alt = values
    if not -90.0 < lat < 90.0:
        raise SitlConfigError(f"{where('lat_deg')}: must be within (-90, 90), "
                              f"got {m['lat_deg']!r}")
    if not -180.0 <= lon <= 180.0:
        raise SitlConfigError(f"{where('lon_deg')}: must be within [-180, 180], "
                              f"got {m['lon_deg']!r}")
    return Home(lat, lon, alt)


def _load_autopilot(mapping: Any, where: Callable[..., str]) -> AutopilotParams:
    """AutopilotParams from autopilot.yaml's ``params: {NAME: value}`` (or a flat mapping of
    names), each name's error naming its key path."""
    if not isinstance(mapping, Mapping):
        raise SitlConfigError(f"{where()}: must be a mapping, got {kind(mapping)}")
    table: Any = mapping
    prefix = ""
    if "params" in mapping:
        extra = sorted(str(k) for k in mapping if k != "params")
        if extra:  # the loader would read params: alone and silently drop these
            raise SitlConfigError(f"{where()}: unknown key(s) {', '.join(extra)}; known: params")
        table, prefix = mapping["params"], "params."
        if not isinstance(table, Mapping):
            raise SitlConfigError(f"{where('params')}: must be a mapping, got {kind(table)}")
    check = AutopilotParams()
    for name, value in table.items():
        here = where(f"{prefix}{name}")
        x = as_float(value)
        if x is None:
            raise SitlConfigError(f"{here}: must be a number, got {value!r}")
        reason = check.explain(str(name), x)
        if reason is not None:
            raise SitlConfigError(f"{here}: {reason}")
    try:
        return load_autopilot_params(mapping)
    except AutopilotConfigError as exc:  # a rule between parameters (the airspeed envelope)
        raise SitlConfigError(f"{where(prefix.rstrip('.'))}: {exc}") from None


def _load_initial(m: Any, where: Callable[..., str]) -> InitialSpec:
    if not isinstance(m, Mapping):
        raise SitlConfigError(f"{where()}: must be a mapping, got {kind(m)}")
    allowed = {"on_ground", "position_ned", "course_deg", "airspeed_mps", "mode"}
    for key in m:
        if key not in allowed:
            raise SitlConfigError(f"{where(str(key))}: unknown key (known: {sorted(allowed)})")
    d = InitialSpec()
    pos = m.get("position_ned", d.position_ned)
    if (not isinstance(pos, (list, tuple)) or len(pos) != 3
            or not all(_finite(v) for v in pos)):
        raise SitlConfigError(f"{where('position_ned')}: must be 3 finite numbers, got {pos!r}")
    on_ground = m.get("on_ground", d.on_ground)
    if not isinstance(on_ground, bool):
        raise SitlConfigError(f"{where('on_ground')}: must be true or false, got {on_ground!r}")
    spd = m.get("airspeed_mps", d.airspeed_mps)
    if not _finite(spd) or not (on_ground or 5.0 <= spd <= 40.0):
        raise SitlConfigError(f"{where('airspeed_mps')}: must be in [5, 40] airborne, "
                              f"got {spd!r}")
    crs = m.get("course_deg", d.course_deg)
    if not _finite(crs):
        raise SitlConfigError(f"{where('course_deg')}: must be a finite number, got {crs!r}")
    if not on_ground and pos[2] >= 0.0:
        raise SitlConfigError(f"{where('position_ned')}: down must be < 0 airborne, "
                              f"got {pos[2]!r}")
    mode = m.get("mode", d.mode)
    if not isinstance(mode, str) or mode.upper() not in Mode.__members__:
        raise SitlConfigError(f"{where('mode')}: unknown mode {mode!r} "
                              f"(known: {', '.join(Mode.__members__)})")
    return InitialSpec(on_ground, (float(pos[0]), float(pos[1]), float(pos[2])), float(crs),
                       float(spd), mode)


class Simulator:
    """The plant in process. ``step()`` advances one physics step (order in the module doc)."""

    def __init__(self, config: SimConfig, seed: int = 0) -> None:
        if not seed >= 0:  # the noise streams' SeedSequence takes no negative seed
            raise ValueError(f"seed: must be an integer >= 0, got {seed!r}")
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
                    f"{config.where('initial', 'position_ned')}: a ground start must be on the "
                    f"runway, got N {s.position_ned[0]:g} m, E {s.position_ned[1]:g} m: off the "
                    f"runway ({config.where('aircraft', 'runway')})")
            ic = InitialCondition(position_ned=(s.position_ned[0], s.position_ned[1], 0.0),
                                  velocity_ned=(0.0, 0.0, 0.0), euler_rad=(0.0, 0.0, chi),
                                  on_ground=True)
            return ic, ActuatorCommand(0.0, 0.0, 0.0)
        alt = config.home_alt_amsl_m - s.position_ned[2]
        try:
            trim = trim_level(config.aircraft, s.airspeed_mps, alt)
        except TrimError as exc:
            raise SitlConfigError(f"{config.where('initial', 'airspeed_mps')}: no level trim at "
                                  f"{s.airspeed_mps:g} m/s, {alt:g} m AMSL ({exc})") from None
        w = config.wind
        wind = (-w.speed_mps * math.cos(w.direction_from_rad),
                -w.speed_mps * math.sin(w.direction_from_rad), 0.0)  # steady part, blowing TO
        ground = _ground_velocity(s.airspeed_mps, chi, wind,
                                  config.where("initial", "airspeed_mps"))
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


def _ground_velocity(airspeed: float, course: float, wind: tuple[float, float, float],
                     where: str = "initial.airspeed_mps") -> tuple[float, float, float]:
    """Ground velocity along ``course`` whose horizontal air-relative speed is ``airspeed``
    (the wind triangle: |g - w| = V_a with g parallel to the course)."""
    cn, ce = math.cos(course), math.sin(course)
    along = cn * wind[0] + ce * wind[1]
    disc = along * along - (wind[0] ** 2 + wind[1] ** 2) + airspeed * airspeed
    if disc < 0.0:
        raise SitlConfigError(f"{where}: {airspeed:g} cannot hold course "
                              f"{math.degrees(course):.1f} deg in a {math.hypot(*wind[:2]):g} "
                              f"m/s wind")
    g = along + math.sqrt(disc)
    return g * cn, g * ce, 0.0
