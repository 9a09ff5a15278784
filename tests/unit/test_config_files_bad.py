"""Landing and aircraft files with a fault (audit h3): a clear error, exit 2, no traceback.

Each file is the shipped one (config/landing/paper_table6.yaml, config/aircraft.yaml) or the
documented runway-frame example (docs/operations.md section 4) with one change, run through
``crosswind plan``; the error must name the file, the field path and the value.
"""

from __future__ import annotations

import copy
import pathlib
import re
from typing import Any

import pytest
import yaml

from crosswind.service.cli import main

ROOT = pathlib.Path(__file__).resolve().parents[2]
TABLE6 = ROOT / "config" / "landing" / "paper_table6.yaml"
AIRCRAFT = ROOT / "config" / "aircraft.yaml"
TABLE6_DATA: dict[str, Any] = yaml.safe_load(TABLE6.read_text())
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
    ("runway frame, name a list", _with(RUNWAY, name=["a", "b"]),
     "name: must be a non-empty string, got ['a', 'b']"),
    ("local frame, name a mapping", _with(TABLE6_DATA, name={"a": 1}),
     "name: must be a non-empty string, got {'a': 1}"),
]


@pytest.mark.parametrize(("kind", "data", "problem"), SHAPE_CASES,
                         ids=[c[0] for c in SHAPE_CASES])
def test_a_section_of_the_wrong_shape_is_named(
        tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str], kind: str,
        data: dict[str, Any], problem: str) -> None:
    code, path, err = _plan(tmp_path, capsys, data)
    assert code == 2, err
    assert err == f"crosswind plan: {path}: {problem}\n"


# -- unknown keys: every one reported, with its section path and the known keys ----------------


def _table6(**edit: Any) -> dict[str, Any]:
    """paper_table6.yaml with ``edit`` applied: {"window.lateral": 1.0} sets one key."""
    data: dict[str, Any] = yaml.safe_load(TABLE6.read_text())
    for path, value in edit.items():
        *head, key = path.split(".")
        section = data
        for part in head:
            section = section[part]
        section[key] = value
    return data


LOCAL_TOP = "flare, frame, max_attempts, name, origin, runway, waypoints, window"
RUNWAY_TOP = "flare, frame, max_attempts, name, origin, runway, side, window"
RUNWAY_KEYS = "alt_amsl_m, heading_deg, length_m, threshold_east_m, threshold_north_m, width_m"
WAYPOINT_KEYS = "airspeed_mps, alt_amsl_m, east_m, north_m"
AIRCRAFT_KEYS = ("airspeed_max_mps, airspeed_min_mps, approach_airspeed_mps, cruise_airspeed_mps, "
                 "max_bank_deg, max_glide_deg, max_wind_mps, min_turn_radius_m, name")

UNKNOWN_CASES: list[tuple[str, dict[str, Any], list[str]]] = [
    ("top-level typo", _table6(windw={"lateral_m": 1.0}),
     [f"windw: unknown field, got {{'lateral_m': 1.0}} (known: {LOCAL_TOP})"]),
    ("window typo", _table6(**{"window.lateral": 1.0}),
     ["window.lateral: unknown field, got 1.0 (known: airspeed_mps, height_m, lateral_m)"]),
    ("flare typo", _table6(**{"flare.gian": 0.9}),
     ["flare.gian: unknown field, got 0.9 (known: gain, touchdown_airspeed_mps)"]),
    ("runway typo", _table6(**{"runway.widht_m": 5.0}),
     [f"runway.widht_m: unknown field, got 5.0 (known: {RUNWAY_KEYS})"]),
    ("origin typo", _table6(**{"origin.alt_m": 550.0}),
     ["origin.alt_m: unknown field, got 550.0 (known: alt_amsl_m, lat_deg, lon_deg)"]),
    ("extra key in a waypoint", _table6(**{"waypoints.G.airspeed": 3}),
     [f"waypoints.G.airspeed: unknown field, got 3 (known: {WAYPOINT_KEYS})"]),
    ("unknown waypoint", _table6(**{"waypoints.K": {"north_m": 0.0}}),
     ["waypoints.K: unknown waypoint, got {'north_m': 0.0} (known: A, B, C, D, E, F, G, H, I, "
      "J)"]),
    ("several at once", _table6(**{"window.lateral": 1.0, "flare.gian": 0.9, "colour": "red"}),
     [f"colour: unknown field, got 'red' (known: {LOCAL_TOP})",
      "window.lateral: unknown field, got 1.0 (known: airspeed_mps, height_m, lateral_m)",
      "flare.gian: unknown field, got 0.9 (known: gain, touchdown_airspeed_mps)"]),
    ("runway frame with waypoints", _with(RUNWAY, waypoints={"A": {"north_m": 1}}),
     [f"waypoints: unknown field, got {{'A': {{'north_m': 1}}}} (known: {RUNWAY_TOP})"]),
    ("runway frame, window typo", _with(RUNWAY, window={"lateral": 1.0}),
     ["window.lateral: unknown field, got 1.0 (known: airspeed_mps, height_m, lateral_m)"]),
    ("runway frame, runway typo", _with(RUNWAY, runway={**RUNWAY["runway"], "widht_m": 5.0}),
     ["runway.widht_m: unknown field, got 5.0 (known: alt_amsl_m, heading_deg, length_m, "
      "threshold_east_m, threshold_lat_deg, threshold_lon_deg, threshold_north_m, width_m)"]),
    ("geodetic, extra key in a waypoint",
     _with(GEODETIC, waypoints={"A": {"lat_deg": 40.0, "lon_deg": 100.0, "speed": 13.0}}),
     ["waypoints.A.speed: unknown field, got 13.0 (known: airspeed_mps, alt_amsl_m, east_m, "
      "lat_deg, lon_deg, north_m)"]),
]


@pytest.mark.parametrize(("kind", "data", "problems"), UNKNOWN_CASES,
                         ids=[c[0] for c in UNKNOWN_CASES])
def test_unknown_keys_in_a_landing_file_are_all_named(
        tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str], kind: str,
        data: dict[str, Any], problems: list[str]) -> None:
    code, path, err = _plan(tmp_path, capsys, data)
    assert code == 2, err
    assert err.removeprefix("crosswind plan: ").splitlines() == [f"{path}: {p}" for p in problems]


BOTH_CASES: list[tuple[str, dict[str, Any], str]] = [
    ("runway frame", _with(RUNWAY, runway={**RUNWAY["runway"], "threshold_north_m": 0.0}),
     "runway: give threshold_lat_deg/threshold_lon_deg or threshold_north_m/threshold_east_m, "
     "not both"),
    ("geodetic runway", _with(GEODETIC, runway={**GEODETIC["runway"], "threshold_east_m": 0.0},
                              waypoints={}),
     "runway: give threshold_lat_deg/threshold_lon_deg or threshold_north_m/threshold_east_m, "
     "not both"),
    ("geodetic waypoint", _with(GEODETIC, waypoints={"A": {"lat_deg": 40.0, "lon_deg": 100.0,
                                                           "north_m": 0.0}}),
     "waypoints.A: give lat_deg/lon_deg or north_m/east_m, not both"),
]


@pytest.mark.parametrize(("kind", "data", "problem"), BOTH_CASES, ids=[c[0] for c in BOTH_CASES])
def test_a_position_given_both_ways_is_refused(
        tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str], kind: str,
        data: dict[str, Any], problem: str) -> None:
    # One of the two would be silently ignored.
    code, path, err = _plan(tmp_path, capsys, data)
    assert code == 2, err
    assert err == f"crosswind plan: {path}: {problem}\n"


def _aircraft(**changes: Any) -> dict[str, Any]:
    data: dict[str, Any] = yaml.safe_load(AIRCRAFT.read_text())
    data.update(changes)
    return data


AIRCRAFT_CASES: list[tuple[str, dict[str, Any], str]] = [
    ("bank typo", _aircraft(max_bank_dg=45.0),
     f"max_bank_dg: unknown field, got 45.0 (known: {AIRCRAFT_KEYS})"),
    ("informational airspeed not a number", _aircraft(cruise_airspeed_mps="fast"),
     "cruise_airspeed_mps: must be finite, got 'fast'"),
    ("name a list", _aircraft(name=["wing"]), "name: must be a non-empty string, got ['wing']"),
]


@pytest.mark.parametrize(("kind", "data", "problem"), AIRCRAFT_CASES,
                         ids=[c[0] for c in AIRCRAFT_CASES])
def test_aircraft_file_faults_are_named(
        tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str], kind: str,
        data: dict[str, Any], problem: str) -> None:
    code, path, err = _plan(tmp_path, capsys, TABLE6_DATA, aircraft=data)
    assert code == 2, err
    assert err == f"crosswind plan: {path}: {problem}\n"


# -- what ships and what the docs show must still load ----------------------------------------


def _doc_landing_examples() -> list[dict[str, Any]]:
    found = []
    for doc in [*sorted((ROOT / "docs").glob("*.md")), ROOT / "README.md"]:
        for block in re.findall(r"```ya?ml\n(.*?)```", doc.read_text(), re.S):
            data = yaml.safe_load(block)
            if isinstance(data, dict) and "frame" in data:
                found.append(data)
    return found


def test_shipped_and_documented_files_still_load(tmp_path: pathlib.Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    examples = _doc_landing_examples()
    assert examples, "docs/operations.md has a runway-frame example"
    landings = [yaml.safe_load(p.read_text()) for p in sorted(
        (ROOT / "config" / "landing").glob("*.yaml"))]
    for data in [*landings, *examples]:
        assert _plan(tmp_path, capsys, data)[0] == 0, data.get("name")
    assert _plan(tmp_path, capsys, TABLE6_DATA,
                 aircraft=yaml.safe_load(AIRCRAFT.read_text()))[0] == 0
    assert main(["check-config", "--config", str(ROOT / "config" / "crosswind.yaml")]) == 0


def test_a_landing_typo_fails_check_config(tmp_path: pathlib.Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    landing = tmp_path / "landing.yaml"
    landing.write_text(yaml.safe_dump(_table6(**{"flare.gian": 0.9})))
    config = tmp_path / "crosswind.yaml"
    config.write_text(yaml.safe_dump({"landing": {"pattern": str(landing),
                                                  "aircraft": str(AIRCRAFT)},
                                      "state_dir": str(tmp_path / "state")}))
    assert main(["check-config", "--config", str(config)]) == 2
    assert capsys.readouterr().err == (
        f"crosswind: {landing}: flare.gian: unknown field, got 0.9 "
        "(known: gain, touchdown_airspeed_mps)\n")
