"""Landing pattern and aircraft YAML files -> LandingSpec / AircraftLimits (the I/O edge).

Three frames for a landing file (``frame:``):
- ``local``: waypoints as north/east metres about the origin (config/landing/paper_table6.yaml).
- ``geodetic``: waypoints and the runway threshold as lat_deg/lon_deg; converted here to local
  NED about ``origin`` (WGS-84, service/geodesy.py), then validated as a local file.
- ``runway``: only the runway is given (threshold north/east or lat/lon, heading); the pattern is
  the paper's Table 6 shape placed by crosswind.guidance.landing.spec.spec_from_runway, on the
  ``side`` (right/left) asked for.
Every error names the file, the field, the value and the rule. A key no reader knows is an
error too (a typo would leave a default in force), all of them reported at once, one line
each, with the keys the section may hold (spec.LANDING_FIELDS and its frame variants here).
"""

from __future__ import annotations

import math
import pathlib
from collections.abc import Mapping
from typing import Any

import yaml

from crosswind.guidance.geometry import GuidanceError
from crosswind.guidance.landing.spec import (
    AircraftLimits,
    LandingSpec,
    spec_from_runway,
)
from crosswind.guidance.landing.spec_mapping import (
    LANDING_FIELDS,
    limits_from_mapping,
    name_of,
    options_from_mapping,
    spec_from_mapping,
    unknown_fields,
)
from crosswind.service.geodesy import GeodesyError, LocalFrame
from crosswind.yamlfile import safe_load_strict


class LandingConfigError(ValueError):
    """A landing or aircraft file that cannot be used: ``file: field: rule, got value``, one
    line per problem (every unknown key is reported at once)."""


_THRESHOLD_LL = ("threshold_lat_deg", "threshold_lon_deg")
_GEODETIC_FIELDS = {**LANDING_FIELDS, "runway": (*LANDING_FIELDS["runway"], *_THRESHOLD_LL),
                    "waypoints.*": (*LANDING_FIELDS["waypoints.*"], "lat_deg", "lon_deg")}
_RUNWAY_FIELDS = {**{k: v for k, v in _GEODETIC_FIELDS.items() if not k.startswith("waypoints")},
                  "": (*(k for k in LANDING_FIELDS[""] if k != "waypoints"), "side")}


def _error(path: pathlib.Path, exc: Exception) -> LandingConfigError:
    return LandingConfigError("\n".join(f"{path}: {line}" for line in str(exc).splitlines()))


def _refuse_unknown(data: Mapping[str, Any], known: Mapping[str, tuple[str, ...]]) -> None:
    lines = unknown_fields(data, known)
    if lines:
        raise GuidanceError("\n".join(lines))


def _geodetic(m: Mapping[str, Any], path: str, ll: tuple[str, str], ne: tuple[str, str]) -> bool:
    """True when ``m`` gives its position as lat/lon; both ways at once is an error (one of
    them would be ignored)."""
    geo = any(k in m for k in ll)
    if geo and any(k in m for k in ne):
        raise GuidanceError(f"{path}: give {ll[0]}/{ll[1]} or {ne[0]}/{ne[1]}, not both")
    return geo


_RUNWAY_LL_NE = (_THRESHOLD_LL, ("threshold_north_m", "threshold_east_m"))


def _local_heading_deg(frame: LocalFrame, lat_deg: float, lon_deg: float,
                       heading_deg: float) -> float:
    """A runway given by its threshold's lat/lon has its true heading there; the local frame's
    north is the origin's meridian. Meridians converge by about delta_lon sin(lat) (0.17 deg
    at 8 km east of the origin at lat 67, 0.74 m off the centreline 250 m from the
    threshold), so the heading is turned into the local course of the same ground line."""
    at = LocalFrame(lat_deg, lon_deg, frame.alt_m)
    h = math.radians(heading_deg)
    lat1, lon1, _ = at.to_geodetic(1000.0 * math.cos(h), 1000.0 * math.sin(h), 0.0)
    n0, e0, _ = frame.to_ned(lat_deg, lon_deg, frame.alt_m)
    n1, e1, _ = frame.to_ned(lat1, lon1, frame.alt_m)
    return heading_deg + math.degrees(math.remainder(math.atan2(e1 - e0, n1 - n0) - h,
                                                     2.0 * math.pi))


def _read(path: pathlib.Path) -> Mapping[str, Any]:
    try:
        data = safe_load_strict(path.read_text())
    except OSError as exc:
        raise LandingConfigError(f"{path}: cannot read: {exc.strerror or exc}") from None
    except yaml.YAMLError as exc:
        raise LandingConfigError(f"{path}: not valid YAML: {exc}") from None
    if not isinstance(data, Mapping):
        raise LandingConfigError(f"{path}: must contain a mapping at the top, got {data!r}")
    return data


def _num(m: Mapping[str, Any], path: str) -> float:
    key = path.rsplit(".", 1)[-1]
    if key not in m:
        raise GuidanceError(f"{path}: required field is missing")
    v = m[key]
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise GuidanceError(f"{path}: must be finite, got {v!r}")
    return float(v)


def _origin(data: Mapping[str, Any]) -> LocalFrame:
    o = data.get("origin")
    if not isinstance(o, Mapping):
        raise GuidanceError(f"origin: must be a mapping with lat_deg, lon_deg, alt_amsl_m, "
                            f"got {o!r}")
    try:
        return LocalFrame(_num(o, "origin.lat_deg"), _num(o, "origin.lon_deg"),
                          _num(o, "origin.alt_amsl_m"))
    except GeodesyError as exc:
        raise GuidanceError(f"origin: {exc}") from None


def _geodetic_to_local(data: Mapping[str, Any]) -> dict[str, Any]:
    """The same file with lat/lon converted to north/east metres about the origin. Sections
    of the wrong shape are passed on unchanged for spec_from_mapping to report."""
    frame = _origin(data)
    out = dict(data)
    rw = data.get("runway")
    if isinstance(rw, Mapping) and _geodetic(rw, "runway", *_RUNWAY_LL_NE):
        lat, lon = _num(rw, "runway.threshold_lat_deg"), _num(rw, "runway.threshold_lon_deg")
        n, e, _ = frame.to_ned(lat, lon, frame.alt_m)
        out["runway"] = {**{k: v for k, v in rw.items() if k not in _THRESHOLD_LL},
                         "threshold_north_m": n, "threshold_east_m": e,
                         "heading_deg": _local_heading_deg(frame, lat, lon,
                                                           _num(rw, "runway.heading_deg"))}
    wsec = data.get("waypoints")
    if isinstance(wsec, Mapping):
        wps: dict[str, Any] = {}
        for name, w in wsec.items():
            if not isinstance(w, Mapping):
                raise GuidanceError(f"waypoints.{name}: must be a mapping, got {w!r}")
            w = dict(w)
            if _geodetic(w, f"waypoints.{name}", ("lat_deg", "lon_deg"), ("north_m", "east_m")):
                n, e, _ = frame.to_ned(_num(w, f"waypoints.{name}.lat_deg"),
                                       _num(w, f"waypoints.{name}.lon_deg"), frame.alt_m)
                del w["lat_deg"], w["lon_deg"]
                w["north_m"], w["east_m"] = n, e
            wps[name] = w
        out["waypoints"] = wps
    out["frame"] = "local"
    return out


def _from_runway(data: Mapping[str, Any]) -> LandingSpec:
    _refuse_unknown(data, _RUNWAY_FIELDS)  # waypoints, for one: the pattern is placed here
    rw = data.get("runway")
    if not isinstance(rw, Mapping):
        raise GuidanceError(f"runway: must be a mapping, got {rw!r}")
    heading_deg = _num(rw, "runway.heading_deg")
    if _geodetic(rw, "runway", *_RUNWAY_LL_NE):
        frame = _origin(data)
        lat, lon = _num(rw, "runway.threshold_lat_deg"), _num(rw, "runway.threshold_lon_deg")
        n, e, _ = frame.to_ned(lat, lon, _num(rw, "runway.alt_amsl_m"))
        heading_deg = _local_heading_deg(frame, lat, lon, heading_deg)
    else:
        n, e = _num(rw, "runway.threshold_north_m"), _num(rw, "runway.threshold_east_m")
    side = data.get("side", "right")
    if side not in ("right", "left"):
        raise GuidanceError(f"side: must be 'right' or 'left', got {side!r}")
    window, flare, attempts = options_from_mapping(data)
    return spec_from_runway(
        (n, e), math.radians(heading_deg),
        length_m=_num(rw, "runway.length_m"), width_m=_num(rw, "runway.width_m"),
        runway_alt_amsl_m=_num(rw, "runway.alt_amsl_m"), side=1 if side == "right" else -1,
        name=name_of(data, "runway-pattern"), window=window, flare=flare,
        max_attempts=attempts,
    )


def load_landing_spec(path: str | pathlib.Path) -> LandingSpec:
    """Read and validate a landing pattern file (see the module docstring for the frames)."""
    p = pathlib.Path(path)
    data = _read(p)
    try:
        frame = data.get("frame", "local")
        if frame == "geodetic":
            _refuse_unknown(data, _GEODETIC_FIELDS)
            return spec_from_mapping(_geodetic_to_local(data))
        if frame == "runway":
            return _from_runway(data)
        if frame != "local":
            raise GuidanceError(f"frame: must be local, geodetic or runway, got {frame!r}")
        return spec_from_mapping(data)
    except GuidanceError as exc:
        raise _error(p, exc) from None


def load_landing_frame(path: str | pathlib.Path) -> LocalFrame:
    """The geodetic anchor (``origin``) of a landing file's local frame; the daemon needs it
    to turn telemetry lat/lon into the pattern's NED."""
    p = pathlib.Path(path)
    try:
        return _origin(_read(p))
    except GuidanceError as exc:
        raise _error(p, exc) from None


def load_aircraft_limits(path: str | pathlib.Path) -> AircraftLimits:
    """Read config/aircraft.yaml-style limits (degrees in the file)."""
    p = pathlib.Path(path)
    data = _read(p)
    try:
        return limits_from_mapping(data)
    except GuidanceError as exc:
        raise _error(p, exc) from None
