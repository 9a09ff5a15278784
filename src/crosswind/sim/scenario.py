"""Scenario files (config/scenarios/*.yaml) -> a validated ``Scenario``.

A scenario is everything one closed-loop flight needs: the landing pattern and aircraft files
(the daemon's own), the pattern mode, the wind (steady, Dryden turbulence as W20, an optional
1-cosine gust), sensor noise on or off, the seed, the airborne initial state, the time limit,
and optionally another site altitude with scaled pattern airspeeds (the Gansu field failure:
3,840 m, 15 m/s command airspeed, 5.5 m/s crosswind; paper section 2). Paths are relative to
the scenario file. ``parameters`` sets crosswind's CW_* tunables over their defaults (the
daemon's parameter schema; ranges are checked when the flight is set up). Every error names
the file, the field, the value and the rule.
"""

from __future__ import annotations

import dataclasses
import math
import operator
import pathlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import yaml

from crosswind.guidance.landing.pattern import PatternMode
from crosswind.guidance.landing.spec import FlareSpec, LandingSpec, Waypoint
from crosswind.yamlfile import safe_load_strict

MODES = tuple(m.value for m in PatternMode)  # straight, helix, ll, auto


class ScenarioError(ValueError):
    """A scenario file that cannot be flown: ``file: field: value: why``."""


@dataclass(frozen=True)
class Gust:
    """One 1-cosine pulse (the plant's gust model): start, duration, NED peak (m/s)."""

    start_s: float
    duration_s: float
    north_mps: float = 0.0
    east_mps: float = 0.0
    down_mps: float = 0.0


@dataclass(frozen=True)
class Wind:
    """Steady wind (speed, direction it blows FROM, degrees clockwise from north), Dryden
    turbulence as W20 (wind at 20 ft, m/s; None = off) and an optional gust."""

    speed_mps: float = 0.0
    direction_from_deg: float = 270.0
    turbulence_w20_mps: float | None = None
    gust: Gust | None = None


@dataclass(frozen=True)
class InitialState:
    """Airborne, trimmed start: local NED about the pattern origin, height above the runway."""

    north_m: float = 0.0
    east_m: float = 0.0
    altitude_m: float = 30.0
    course_deg: float = 0.0
    airspeed_mps: float = 13.0


@dataclass(frozen=True)
class Site:
    """Move the runway (and home) to ``alt_amsl_m``; multiply every pattern airspeed (and the
    touchdown airspeed) by ``airspeed_scale``. Heights above the runway are kept."""

    alt_amsl_m: float | None = None
    airspeed_scale: float = 1.0


@dataclass(frozen=True)
class Scenario:
    source: pathlib.Path
    name: str
    landing_file: pathlib.Path
    aircraft_file: pathlib.Path
    plant_dir: pathlib.Path
    mode: PatternMode = PatternMode.AUTO
    wind: Wind = field(default_factory=Wind)
    sensor_noise: bool = True
    seed: int = 0
    initial: InitialState = field(default_factory=InitialState)
    duration_s: float = 165.0
    telemetry_rate_hz: float = 20.0
    site: Site = field(default_factory=Site)
    description: str = ""
    parameters: Mapping[str, float] = field(default_factory=dict)  # CW_* over the defaults
    # Plant configuration over the plant directory's, as nested mappings (plant_overrides:),
    # e.g. {"autopilot": {"params": {"DIFF_THR_MAX": 0.4}}}: an airframe or sensitivity variant.
    plant_overrides: Mapping[str, Any] = field(default_factory=dict)

    def with_overrides(self, *, mode: str | None = None, seed: int | None = None,
                       wind_mps: float | None = None) -> Scenario:
        """The command line's --mode / --seed / --wind applied (validated like the file)."""
        out = self
        if mode is not None:
            if mode not in MODES:
                raise ScenarioError(f"--mode: {mode!r}: must be one of {', '.join(MODES)}")
            out = dataclasses.replace(out, mode=PatternMode(mode))
        if seed is not None:
            try:
                value = -1 if isinstance(seed, bool) else operator.index(seed)  # numpy's too
            except TypeError:
                value = -1
            if value < 0:  # numpy refuses a negative seed, with a traceback after the setup
                raise ScenarioError(f"--seed: {seed!r}: must be an integer >= 0")
            out = dataclasses.replace(out, seed=value)
        if wind_mps is not None:
            if not (math.isfinite(wind_mps) and 0.0 <= wind_mps <= 40.0):
                raise ScenarioError(f"--wind: {wind_mps!r}: must be within [0, 40] m/s")
            out = dataclasses.replace(out, wind=dataclasses.replace(out.wind,
                                                                    speed_mps=wind_mps))
        return out


def adapt_spec(spec: LandingSpec, site: Site) -> LandingSpec:
    """The landing spec at the scenario's site: runway datum moved, airspeeds scaled."""
    k = site.airspeed_scale
    wps = tuple(Waypoint(w.name, w.position_ned, w.airspeed_mps * k) for w in spec.waypoints)
    alt = spec.runway_alt_amsl_m if site.alt_amsl_m is None else site.alt_amsl_m
    flare = FlareSpec(spec.flare.gain, spec.flare.touchdown_airspeed_mps * k)
    return dataclasses.replace(spec, waypoints=wps, runway_alt_amsl_m=alt, flare=flare)


# --- reading -----------------------------------------------------------------------------------


class _Reader:
    def __init__(self, path: pathlib.Path) -> None:
        self.path = path

    def fail(self, where: str, value: object, why: str) -> ScenarioError:
        return ScenarioError(f"{self.path}: {where}: {value!r}: {why}")

    def section(self, data: Mapping[str, Any], key: str, allowed: set[str],
                required: bool = False, where: str = "") -> Mapping[str, Any]:
        """``data[key]``, a mapping of ``allowed`` keys; ``where``: the dotted path of
        ``data`` in the file ("wind." for wind.gust)."""
        if key not in data:
            if required:
                raise self.fail(f"{where}{key}", None, "required section is missing")
            return {}
        raw = data[key]
        if not isinstance(raw, Mapping):
            raise self.fail(f"{where}{key}", raw, "must be a mapping")
        self.known(raw, allowed, f"{where}{key}.")
        return raw

    def known(self, data: Mapping[str, Any], allowed: set[str], prefix: str = "") -> None:
        for k in data:
            if k not in allowed:
                raise self.fail(f"{prefix}{k}", data[k],
                                f"unknown field (known: {', '.join(sorted(allowed))})")

    def number(self, data: Mapping[str, Any], where: str, key: str, default: float | None,
               lo: float = -math.inf, hi: float = math.inf) -> float:
        if key not in data:
            if default is None:
                raise self.fail(f"{where}{key}", None, "required field is missing")
            return default
        v = data[key]
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise self.fail(f"{where}{key}", v, "must be a finite number")
        if not lo <= v <= hi:
            raise self.fail(f"{where}{key}", v, f"must be within [{lo:g}, {hi:g}]")
        return float(v)

    def file(self, data: Mapping[str, Any], key: str, default: str | None,
             directory: bool = False) -> pathlib.Path:
        v = data.get(key, default)
        if v is None:
            raise self.fail(key, None, "required field is missing")
        if not isinstance(v, str) or not v:
            raise self.fail(key, v, "must be a path")
        p = pathlib.Path(v)
        p = (p if p.is_absolute() else self.path.parent / p).resolve()
        ok = p.is_dir() if directory else p.is_file()
        if not ok:
            kind = "directory" if directory else "file"
            raise self.fail(key, v, f"{kind} not found (looked at {p})")
        return p


TOP_KEYS = {"name", "description", "landing", "aircraft", "plant", "mode", "wind",
            "sensor_noise", "seed", "initial", "duration_s", "telemetry_rate_hz", "site",
            "parameters", "plant_overrides"}


def load_scenario(path: str | pathlib.Path) -> Scenario:
    """Read and validate a scenario file; raise ScenarioError naming file, field, value, why."""
    p = pathlib.Path(path)
    r = _Reader(p)
    try:
        data = safe_load_strict(p.read_text())
    except OSError as exc:
        raise ScenarioError(f"{p}: cannot read: {exc.strerror or exc}") from None
    except yaml.YAMLError as exc:
        raise ScenarioError(f"{p}: not valid YAML: {exc}") from None
    if not isinstance(data, Mapping):
        raise ScenarioError(f"{p}: top level must be a mapping, got {data!r}")
    r.known(data, TOP_KEYS)

    mode = data.get("mode", "auto")
    if mode not in MODES:
        raise r.fail("mode", mode, f"must be one of {', '.join(MODES)}")
    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise r.fail("seed", seed, "must be an integer >= 0")
    noise = data.get("sensor_noise", True)
    if not isinstance(noise, bool):
        raise r.fail("sensor_noise", noise, "must be true or false")

    w = r.section(data, "wind", {"speed_mps", "direction_from_deg", "turbulence_w20_mps",
                                 "gust"})
    w20 = w.get("turbulence_w20_mps", "off")
    turbulence: float | None = None
    if w20 not in ("off", None, False):
        turbulence = r.number(w, "wind.", "turbulence_w20_mps", None, 0.0, 30.0)
        turbulence = turbulence or None  # 0 is off, as the plant's SIM_WIND_TURB
    gust = None
    if w.get("gust") is not None:
        g = r.section(w, "gust", {"start_s", "duration_s", "north_mps", "east_mps", "down_mps"},
                      where="wind.")
        gust = Gust(r.number(g, "wind.gust.", "start_s", None, 0.0),
                    r.number(g, "wind.gust.", "duration_s", None, 0.01, 600.0),
                    *(r.number(g, "wind.gust.", k, 0.0, -30.0, 30.0)
                      for k in ("north_mps", "east_mps", "down_mps")))
    wind = Wind(r.number(w, "wind.", "speed_mps", 0.0, 0.0, 40.0),
                r.number(w, "wind.", "direction_from_deg", 270.0, -360.0, 360.0),
                turbulence, gust)

    i = r.section(data, "initial", {"north_m", "east_m", "altitude_m", "course_deg",
                                    "airspeed_mps"}, required=True)
    d = InitialState()
    initial = InitialState(
        r.number(i, "initial.", "north_m", d.north_m, -20000.0, 20000.0),
        r.number(i, "initial.", "east_m", d.east_m, -20000.0, 20000.0),
        # Airborne only: the plant trims level flight at the start, it cannot start rolling.
        r.number(i, "initial.", "altitude_m", d.altitude_m, 1.0, 3000.0),
        r.number(i, "initial.", "course_deg", d.course_deg, -360.0, 360.0),
        r.number(i, "initial.", "airspeed_mps", d.airspeed_mps, 5.0, 40.0),
    )
    s = r.section(data, "site", {"alt_amsl_m", "airspeed_scale"})
    site = Site(r.number(s, "site.", "alt_amsl_m", math.nan, -400.0, 8000.0)
                if "alt_amsl_m" in s else None,
                r.number(s, "site.", "airspeed_scale", 1.0, 0.5, 2.0))
    raw_params = data.get("parameters") or {}
    if not isinstance(raw_params, Mapping):
        raise r.fail("parameters", raw_params, "must be a mapping of CW_* names to numbers")
    params: dict[str, float] = {}
    for key in raw_params:
        if not (isinstance(key, str) and key.startswith("CW_")):
            raise r.fail(f"parameters.{key}", raw_params[key],
                         "not a crosswind parameter (CW_*; see docs/parameters.md)")
        # CW_PAT_MODE is the scenario's mode: one source for it.
        if key == "CW_PAT_MODE":
            raise r.fail("parameters.CW_PAT_MODE", raw_params[key], "set mode: instead")
        params[key] = r.number(raw_params, "parameters.", key, None)
    overrides = data.get("plant_overrides") or {}
    if not isinstance(overrides, Mapping):
        raise r.fail("plant_overrides", overrides, "must be a mapping over the plant's files "
                     "(aircraft, wind, autopilot, sensors, estimator, ...)")
    try:
        check_plant_overrides(overrides)
    except ScenarioError as exc:
        raise ScenarioError(f"{p}: plant_overrides: {exc}") from None
    name = data.get("name", p.stem)
    if not isinstance(name, str) or not name:
        raise r.fail("name", name, "must be a non-empty string")
    return Scenario(
        source=p,
        name=name,
        landing_file=r.file(data, "landing", None),
        aircraft_file=r.file(data, "aircraft", None),
        plant_dir=r.file(data, "plant", None, directory=True),
        mode=PatternMode(mode),
        wind=wind,
        sensor_noise=noise,
        seed=seed,
        initial=initial,
        duration_s=r.number(data, "", "duration_s", 165.0, 1.0, 7200.0),
        telemetry_rate_hz=r.number(data, "", "telemetry_rate_hz", 20.0, 1.0, 50.0),
        site=site,
        description=str(data.get("description", "")),
        parameters=params,
        plant_overrides=dict(overrides),
    )


# The plant configuration a scenario owns (plant_documents writes it from the scenario's own
# fields): an override would silently lose to, or silently change, what the scenario says.
SCENARIO_OWNED = {
    "home": "the landing file's origin", "initial": "the scenario's initial:",
    "wind.speed_mps": "wind.speed_mps", "wind.direction_from_deg": "wind.direction_from_deg",
    "wind.turbulence": "wind.turbulence_w20_mps", "wind.w20_mps": "wind.turbulence_w20_mps",
    "aircraft.runway": "the landing file's runway",
}


def check_plant_overrides(overrides: Mapping[str, Any], path: str = "") -> None:
    """Plant overrides must be mappings of names down to values and leave alone what the
    scenario owns (SCENARIO_OWNED, and the wind's gust_*: wind.gust); whether a name exists
    is the plant's loader's check."""
    for key, value in overrides.items():
        if not isinstance(key, str) or not key:
            raise ScenarioError(f"{path or '(top)'}: {key!r}: a key must be a name")
        where = f"{path}.{key}" if path else key
        owner = SCENARIO_OWNED.get(where) or (
            "wind.gust" if path == "wind" and key.startswith("gust") else None)
        if owner is not None:
            raise ScenarioError(f"{where}: set by the scenario ({owner}), not a plant override")
        if isinstance(value, Mapping):
            check_plant_overrides(value, where)


__all__ = ["MODES", "SCENARIO_OWNED", "Gust", "InitialState", "Scenario", "ScenarioError",
           "Site", "Wind", "adapt_spec", "check_plant_overrides", "load_scenario"]
