"""Landing and aircraft files with a fault (audit h3): a clear error, exit 2, no traceback.

Each file is the shipped one (config/landing/paper_table6.yaml, config/aircraft.yaml) or the
documented runway-frame example (docs/operations.md section 4) with one change, run through
``crosswind plan``; the error must name the file, the field path and the value.
"""

from __future__ import annotations

import copy
import pathlib
from typing import Any

import pytest
import yaml

from crosswind.service.cli import main

ROOT = pathlib.Path(__file__).resolve().parents[2]
TABLE6 = ROOT / "config" / "landing" / "paper_table6.yaml"
AIRCRAFT = ROOT / "config" / "aircraft.yaml"
RUNWAY: dict[str, Any] = {  # docs/operations.md, "A runway-frame example"
    "name": "my-field-rwy36", "frame": "runway",
    "origin": {"lat_deg": 40.0, "lon_deg": 100.0, "alt_amsl_m": 550.0},
    "runway": {"threshold_lat_deg": 40.00135, "threshold_lon_deg": 100.0, "heading_deg": 0.0,
               "length_m": 300.0, "width_m": 50.0, "alt_amsl_m": 550.0},
    "side": "right",
}
GEODETIC: dict[str, Any] = {
    "name": "geo", "frame": "geodetic",
    "origin": {"lat_deg": 40.0, "lon_deg": 100.0, "alt_amsl_m": 550.0},
    "runway": {"threshold_lat_deg": 40.00135, "threshold_lon_deg": 100.0, "heading_deg": 0.0,
               "length_m": 300.0, "width_m": 50.0, "alt_amsl_m": 550.0},
}


def _plan(tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str], data: dict[str, Any],
          *, aircraft: dict[str, Any] | None = None) -> tuple[int, pathlib.Path, str]:
    landing = tmp_path / "landing.yaml"
    landing.write_text(yaml.safe_dump(data, sort_keys=False))
    args = ["plan", "--config", str(landing)]
    culprit = landing
    if aircraft is not None:
        culprit = tmp_path / "aircraft.yaml"
        culprit.write_text(yaml.safe_dump(aircraft, sort_keys=False))
        args = ["plan", "--config", str(TABLE6), "--aircraft", str(culprit)]
    code = main(args)
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return code, culprit, err


def _with(base: dict[str, Any], **changes: Any) -> dict[str, Any]:
    data = copy.deepcopy(base)
    data.update(changes)
    return data


def test_the_documented_runway_example_plans(tmp_path: pathlib.Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    assert _plan(tmp_path, capsys, RUNWAY)[0] == 0


# -- sections of the wrong shape --------------------------------------------------------------


SHAPE_CASES: list[tuple[str, dict[str, Any], str]] = [
    ("runway frame, flare an int", _with(RUNWAY, flare=5), "flare: must be a mapping, got 5"),
    ("runway frame, window a string", _with(RUNWAY, window="lateral_m"),
     "window: must be a mapping, got 'lateral_m'"),
    ("runway frame, window a list", _with(RUNWAY, window=[1, 2]),
     "window: must be a mapping, got [1, 2]"),
    ("runway frame, runway an int", _with(RUNWAY, runway=5), "runway: must be a mapping, got 5"),
    ("geodetic, waypoints a list", _with(GEODETIC, waypoints=[1]),
     "waypoints: must be a mapping, got [1]"),
    ("geodetic, runway an int", _with(GEODETIC, runway=5, waypoints=[1]),
     "runway: must be a mapping, got 5"),
    ("geodetic, runway missing", {k: v for k, v in GEODETIC.items() if k != "runway"},
     "runway: required field is missing"),
    ("geodetic, a waypoint a number", _with(GEODETIC, waypoints={"A": 3}),
     "waypoints.A: must be a mapping, got 3"),
]


@pytest.mark.parametrize(("kind", "data", "problem"), SHAPE_CASES,
                         ids=[c[0] for c in SHAPE_CASES])
def test_a_section_of_the_wrong_shape_is_named(
        tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str], kind: str,
        data: dict[str, Any], problem: str) -> None:
    code, path, err = _plan(tmp_path, capsys, data)
    assert code == 2, err
    assert err == f"crosswind plan: {path}: {problem}\n"
