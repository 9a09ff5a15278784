"""Landing specs from plain mappings: the YAML structure of config/landing/*.yaml and of the
aircraft file, read strictly (every unknown key named, every value's field path in the error).
Pure: the caller reads the file (crosswind.service.landing_config)."""

from __future__ import annotations

import math
from collections.abc import Mapping

from crosswind.guidance.landing.spec import (
    WAYPOINT_NAMES,
    AircraftLimits,
    FlareSpec,
    LandingSpec,
    Runway,
    SpecError,
    Waypoint,
    WindowLimits,
    _finite,
    _positive,
)


def _get(data: Mapping[str, object], path: str, key: str) -> object:
    if key not in data:
        raise SpecError(f"{path}{key}: required field is missing")
    return data[key]


def _num(data: Mapping[str, object], path: str, key: str, default: float | None = None) -> float:
    if key not in data and default is not None:
        return default
    v = _get(data, path, key)
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise SpecError(f"{path}{key}: must be finite, got {v!r}")
    return _finite(f"{path}{key}", float(v))


def _section(data: Mapping[str, object], key: str, required: bool = True) -> Mapping[str, object]:
    if key not in data and not required:
        return {}
    v = _get(data, "", key)
    if not isinstance(v, Mapping):
        raise SpecError(f"{key}: must be a mapping, got {v!r}")
    return v


LANDING_FIELDS: Mapping[str, tuple[str, ...]] = {
    "": ("name", "frame", "origin", "runway", "waypoints", "window", "flare", "max_attempts"),
    "origin": ("lat_deg", "lon_deg", "alt_amsl_m"),
    "runway": ("threshold_north_m", "threshold_east_m", "heading_deg", "length_m", "width_m",
               "alt_amsl_m"),
    "waypoints": WAYPOINT_NAMES,
    "waypoints.*": ("north_m", "east_m", "alt_amsl_m", "airspeed_mps"),
    "window": ("lateral_m", "height_m", "airspeed_mps"),
    "flare": ("gain", "touchdown_airspeed_mps"),
}
"""The keys of a local-frame landing file per section ("" the top, "waypoints.*" each one)."""

AIRCRAFT_FIELDS = ("name", "airspeed_min_mps", "airspeed_max_mps", "cruise_airspeed_mps",
                   "approach_airspeed_mps", "max_bank_deg", "min_turn_radius_m", "max_wind_mps",
                   "max_glide_deg")
"""The keys of an aircraft file; name, cruise_ and approach_airspeed_mps are informational."""


def _unknown(data: Mapping[str, object], path: str, known: tuple[str, ...]) -> list[str]:
    what = "waypoint" if path == "waypoints" else "field"
    got = {k: repr(v) if len(repr(v)) <= 60 else repr(v)[:56] + " ..." for k, v in data.items()}
    return [f"{path}{'.' if path else ''}{k}: unknown {what}, got {got[k]} (known: "
            f"{', '.join(sorted(known))})" for k in data if k not in known]


def unknown_fields(data: Mapping[str, object],
                   known: Mapping[str, tuple[str, ...]] = LANDING_FIELDS) -> list[str]:
    """One line per key of a landing file that no reader knows (a typo would leave a default
    in force); ``known`` is LANDING_FIELDS or a frame's variant of it. Sections that are not
    mappings are left for the readers to report."""
    out = _unknown(data, "", known[""])
    for key in (k for k in known if k not in ("", "waypoints.*")):
        section = data.get(key)
        if isinstance(section, Mapping):
            out += _unknown(section, key, known[key])
            if key == "waypoints":
                out += [line for n, w in section.items() if isinstance(w, Mapping)
                        for line in _unknown(w, f"waypoints.{n}", known["waypoints.*"])]
    return out


def spec_from_mapping(data: Mapping[str, object]) -> LandingSpec:
    """Build a LandingSpec from the structure of config/landing/paper_table6.yaml (frame local).

    Geodetic waypoints are converted to local metres at the service edge before this call.
    Every unknown key is reported at once, one line each.
    """
    frame = data.get("frame", "local")
    if frame != "local":
        raise SpecError(f"frame: must be 'local' here (convert geodetic first), got {frame!r}")
    unknown = unknown_fields(data)
    if unknown:
        raise SpecError("\n".join(unknown))
    rw = _section(data, "runway")
    runway_alt = _num(rw, "runway.", "alt_amsl_m")
    origin = _section(data, "origin", required=False)
    if origin and "alt_amsl_m" in origin:
        o_alt = _num(origin, "origin.", "alt_amsl_m")
        if abs(o_alt - runway_alt) > 0.01:
            raise SpecError(f"origin.alt_amsl_m: must equal runway.alt_amsl_m = {runway_alt!r} "
                            f"(the local datum is the runway), got {o_alt!r}")
    runway = Runway(
        threshold_ne=(_num(rw, "runway.", "threshold_north_m"),
                      _num(rw, "runway.", "threshold_east_m")),
        heading_rad=math.radians(_num(rw, "runway.", "heading_deg")),
        length_m=_positive("runway.length_m", _num(rw, "runway.", "length_m")),
        width_m=_positive("runway.width_m", _num(rw, "runway.", "width_m")),
    )
    wsec = _section(data, "waypoints")
    waypoints = []
    for name in WAYPOINT_NAMES:
        w = _get(wsec, "waypoints.", name)
        if not isinstance(w, Mapping):
            raise SpecError(f"waypoints.{name}: must be a mapping, got {w!r}")
        p = f"waypoints.{name}."
        alt = _num(w, p, "alt_amsl_m")
        waypoints.append(Waypoint(name, (_num(w, p, "north_m"), _num(w, p, "east_m"),
                                         -(alt - runway_alt)), _num(w, p, "airspeed_mps")))
    window, flare, attempts = options_from_mapping(data)
    return LandingSpec(name=name_of(data, "landing"), waypoints=tuple(waypoints),
                       runway=runway, runway_alt_amsl_m=runway_alt, window=window, flare=flare,
                       max_attempts=attempts)


def options_from_mapping(data: Mapping[str, object]) -> tuple[WindowLimits, FlareSpec, int]:
    """``window``, ``flare`` and ``max_attempts`` of a landing file of any frame (the
    dataclass defaults where absent); a section that is not a mapping is an error."""
    win = _section(data, "window", required=False)
    fl = _section(data, "flare", required=False)
    attempts = data.get("max_attempts", 3)
    if isinstance(attempts, bool) or not isinstance(attempts, int):
        raise SpecError(f"max_attempts: must be an integer >= 1, got {attempts!r}")
    w, f = WindowLimits(), FlareSpec()
    return (WindowLimits(_num(win, "window.", "lateral_m", w.lateral_m),
                         _num(win, "window.", "height_m", w.height_m),
                         _num(win, "window.", "airspeed_mps", w.airspeed_mps)),
            FlareSpec(_num(fl, "flare.", "gain", f.gain),
                      _num(fl, "flare.", "touchdown_airspeed_mps", f.touchdown_airspeed_mps)),
            attempts)


def name_of(data: Mapping[str, object], default: str) -> str:
    """The file's ``name:``, a string (shown in reports and plots): a list or a mapping
    there is a slip, not a name."""
    name = data.get("name", default)
    if not isinstance(name, str | int | float) or isinstance(name, bool) or name == "":
        raise SpecError(f"name: must be a non-empty string, got {name!r}")
    return str(name)


def limits_from_mapping(data: Mapping[str, object]) -> AircraftLimits:
    """AircraftLimits from the structure of config/aircraft.yaml (degrees there, radians here);
    every unknown key is reported at once, one line each."""
    unknown = _unknown(data, "", AIRCRAFT_FIELDS)
    if unknown:
        raise SpecError("\n".join(unknown))
    for key in ("cruise_airspeed_mps", "approach_airspeed_mps"):
        if key in data:
            _num(data, "", key)
    name_of(data, "aircraft")  # informational, but a list there is a slip all the same
    d = AircraftLimits()
    return AircraftLimits(
        airspeed_min_mps=_num(data, "", "airspeed_min_mps", d.airspeed_min_mps),
        airspeed_max_mps=_num(data, "", "airspeed_max_mps", d.airspeed_max_mps),
        max_bank_rad=math.radians(_num(data, "", "max_bank_deg", math.degrees(d.max_bank_rad))),
        min_turn_radius_m=_num(data, "", "min_turn_radius_m", d.min_turn_radius_m),
        max_wind_mps=_num(data, "", "max_wind_mps", d.max_wind_mps),
        max_glide_rad=math.radians(_num(data, "", "max_glide_deg",
                                        math.degrees(d.max_glide_rad))),
    )
