"""Landing files for real airfields: a runway whose threshold is given in lat/lon far from
the origin of the local frame, at high latitude, where the origin's north is not the runway's.

The local frame's north is the origin's meridian; the meridians converge by about
delta_lon sin(lat), so a true heading at a threshold kilometres east of the origin is a
different course in the local frame (0.17 deg at 8 km east, lat 67).
"""

from __future__ import annotations

import math
import pathlib
from typing import Any

import pytest
import yaml

from crosswind.service.geodesy import LocalFrame
from crosswind.service.landing_config import load_landing_spec

ROOT = pathlib.Path(__file__).resolve().parents[2]
TABLE6 = ROOT / "config" / "landing" / "paper_table6.yaml"
ORIGIN = LocalFrame(67.0, 20.0, 300.0)
THRESHOLD_NE = (0.0, 8000.0)  # the runway 8 km east of the frame's origin


def _threshold_frame() -> LocalFrame:
    lat, lon, _ = ORIGIN.to_geodetic(*THRESHOLD_NE, 0.0)
    return LocalFrame(lat, lon, ORIGIN.alt_m)


def _true_offsets(spec_ne: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Local-frame points -> north/east metres in the frame at the threshold (true north)."""
    at = _threshold_frame()
    out = []
    for n, e in spec_ne:
        lat, lon, _ = ORIGIN.to_geodetic(n, e, 0.0)
        tn, te, _ = at.to_ned(lat, lon, ORIGIN.alt_m)
        out.append((tn, te))
    return out


def _write(tmp_path: pathlib.Path, data: dict[str, Any]) -> pathlib.Path:
    p = tmp_path / "site.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


def _origin() -> dict[str, float]:
    return {"lat_deg": ORIGIN.lat_deg, "lon_deg": ORIGIN.lon_deg, "alt_amsl_m": ORIGIN.alt_m}


def test_runway_frame_threshold_8km_east_at_lat_67_lies_along_its_true_heading(
        tmp_path: pathlib.Path) -> None:
    at = _threshold_frame()
    data = {"frame": "runway", "name": "north-field", "origin": _origin(),
            "runway": {"threshold_lat_deg": at.lat_deg, "threshold_lon_deg": at.lon_deg,
                       "heading_deg": 0.0, "length_m": 300.0, "width_m": 50.0,
                       "alt_amsl_m": 300.0}}
    spec = load_landing_spec(_write(tmp_path, data))
    true = _true_offsets([w.ne for w in spec.waypoints])
    # E..J on the true centreline (true north from the threshold), J 250 m along it.
    for name, (_, te) in zip("ABCDEFGHIJ", true, strict=True):
        if name in "EFGHIJ":
            assert te == pytest.approx(0.0, abs=0.05), name
    assert true[-1][0] == pytest.approx(250.0, abs=0.05)


def test_geodetic_file_8km_east_at_lat_67_with_its_true_heading_loads(
        tmp_path: pathlib.Path) -> None:
    data: dict[str, Any] = yaml.safe_load(TABLE6.read_text())
    at = _threshold_frame()
    t_n, t_e = data["runway"].pop("threshold_north_m"), data["runway"].pop("threshold_east_m")
    data["runway"]["threshold_lat_deg"], data["runway"]["threshold_lon_deg"] = at.lat_deg, \
        at.lon_deg
    for w in data["waypoints"].values():
        # Surveyed in true north/east about the threshold.
        lat, lon, _ = at.to_geodetic(w.pop("north_m") - t_n, w.pop("east_m") - t_e, 0.0)
        w["lat_deg"], w["lon_deg"] = lat, lon
        w["alt_amsl_m"] = w["alt_amsl_m"] - 550.0 + 300.0
    data.update(frame="geodetic", origin=_origin())
    data["runway"]["alt_amsl_m"] = 300.0
    spec = load_landing_spec(_write(tmp_path, data))  # E..J on the centreline of the heading
    # The local course of true north there: the convergence, -dlon sin(lat) (west of north).
    dlon = 8000.0 / (6.39e6 * math.cos(math.radians(67.0)))
    assert spec.runway.heading_rad == pytest.approx(-dlon * math.sin(math.radians(67.0)),
                                                    rel=0.01)
    assert max(abs(spec.runway.right_m(spec.wp(n).position_ned)) for n in "EFGHIJ") < 0.05
