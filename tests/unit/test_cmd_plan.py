"""``crosswind plan`` and the landing YAML loader (service edge)."""

from __future__ import annotations

import json
import math
import pathlib
from typing import Any

import pytest
import yaml

from crosswind.service.cli import main
from crosswind.service.geodesy import LocalFrame
from crosswind.service.landing_config import (
    LandingConfigError,
    load_aircraft_limits,
    load_landing_spec,
)

ROOT = pathlib.Path(__file__).resolve().parents[2]
TABLE6 = ROOT / "config" / "landing" / "paper_table6.yaml"
AIRCRAFT = ROOT / "config" / "aircraft.yaml"


def _table6() -> dict[str, Any]:
    data: dict[str, Any] = yaml.safe_load(TABLE6.read_text())
    return data


def _write(tmp_path: pathlib.Path, data: dict[str, Any], name: str = "p.yaml") -> pathlib.Path:
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data))
    return p


def test_plan_prints_case_ranges_and_legs(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plan", "--config", str(TABLE6), "--aircraft", str(AIRCRAFT)]) == 0
    out = capsys.readouterr().out
    assert "CASE 2 (ll), radius 123.6 m" in out
    assert "CASE 1 range: [125.0 (l_DE/2), 250.0" in out
    assert "CASE 2 range: [123.6 (R_min), 125.0 (l_DE/2)] m, feasible" in out
    assert "gamma_app 6.58 deg, gamma_sapp 4.09 deg" in out
    for leg in ("A-B", "arc B", "helix E-F", "approach F-G", "short approach G-H"):
        assert leg in out


def test_plan_json_is_machine_readable(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plan", "--config", str(TABLE6), "--mode", "helix", "--radius", "150",
                 "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["case"] == 1 and d["radius_m"] == 150.0
    assert d["gate_leg"] == "approach F-G"
    names = [leg["name"] for leg in d["legs"]]
    assert names[:5] == ["A-B", "B-C", "C-D", "D-E", "helix E-F"]
    helix = d["legs"][4]
    # R = l_EF: the helix ends exactly at F (50, 0, 30 m above the runway).
    assert helix["end_ned"] == pytest.approx([50.0, 0.0, -30.0])
    assert helix["radius_m"] == 150.0
    assert d["length_m"] == pytest.approx(sum(leg["length_m"] for leg in d["legs"]))
    assert d["r_min"]["radius_m"] == pytest.approx(123.55, abs=0.01)


def test_plan_straight_mode(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plan", "--config", str(TABLE6), "--mode", "straight", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["case"] == 0 and d["radius_m"] is None
    assert [leg["kind"] for leg in d["legs"]] == ["line"] * 9


def test_plan_writes_a_png(tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "pattern.png"
    assert main(["plan", "--config", str(TABLE6), "--plot", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert f"plot written to {out}" in capsys.readouterr().out


def test_bad_value_names_file_field_value_and_rule(
    tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data = _table6()
    data["waypoints"]["G"]["alt_amsl_m"] = "abc"
    path = _write(tmp_path, data)
    assert main(["plan", "--config", str(path)]) == 2
    err = capsys.readouterr().err
    assert f"{path}: waypoints.G.alt_amsl_m: must be finite, got 'abc'" in err


def test_infeasible_radius_exits_2_with_the_constraint(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["plan", "--config", str(TABLE6), "--mode", "ll", "--radius", "130"]) == 2
    assert "CASE 2 needs R <= l_DE/2 = 125.0 m, got R = 130.0 m: over by 5.0 m" in \
        capsys.readouterr().err


def test_bad_aircraft_file_and_missing_file(
    tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = _write(tmp_path, {"max_bank_deg": "steep"}, "aircraft.yaml")
    assert main(["plan", "--config", str(TABLE6), "--aircraft", str(bad)]) == 2
    assert f"{bad}: max_bank_deg: must be finite, got 'steep'" in capsys.readouterr().err
    missing = tmp_path / "nope.yaml"
    assert main(["plan", "--config", str(missing)]) == 2
    assert f"{missing}: cannot read" in capsys.readouterr().err


def test_not_yaml_mapping_is_refused(tmp_path: pathlib.Path) -> None:
    p = tmp_path / "list.yaml"
    p.write_text("- 1\n- 2\n")
    with pytest.raises(LandingConfigError, match="must contain a mapping at the top"):
        load_landing_spec(p)


def test_aircraft_file_loads() -> None:
    assert load_aircraft_limits(AIRCRAFT).max_bank_rad == pytest.approx(math.radians(20.0))


def test_geodetic_waypoints_are_converted_about_the_origin(tmp_path: pathlib.Path) -> None:
    data = _table6()
    frame = LocalFrame(40.0, 100.0, 550.0)
    for w in data["waypoints"].values():
        lat, lon, _ = frame.to_geodetic(w.pop("north_m"), w.pop("east_m"), 0.0)
        w["lat_deg"], w["lon_deg"] = lat, lon
    lat, lon, _ = frame.to_geodetic(data["runway"].pop("threshold_north_m"),
                                    data["runway"].pop("threshold_east_m"), 0.0)
    data["runway"]["threshold_lat_deg"], data["runway"]["threshold_lon_deg"] = lat, lon
    data["frame"] = "geodetic"
    spec = load_landing_spec(_write(tmp_path, data))
    local = load_landing_spec(TABLE6)
    for a, b in zip(spec.waypoints, local.waypoints, strict=True):
        assert a.position_ned == pytest.approx(b.position_ned, abs=0.01)


def test_runway_frame_places_the_paper_pattern(tmp_path: pathlib.Path) -> None:
    data = {"frame": "runway", "name": "east-runway", "side": "left",
            "runway": {"threshold_north_m": 0.0, "threshold_east_m": 0.0, "heading_deg": 90.0,
                       "length_m": 300.0, "width_m": 50.0, "alt_amsl_m": 1200.0}}
    spec = load_landing_spec(_write(tmp_path, data))
    # Heading east, pattern on the left (north) side: C is 150 m along and 250 m left.
    assert spec.wp("C").position_ned[:2] == pytest.approx((250.0, 150.0))
    assert spec.runway_alt_amsl_m == 1200.0


def test_unknown_frame(tmp_path: pathlib.Path) -> None:
    data = _table6()
    data["frame"] = "ecef"
    with pytest.raises(LandingConfigError, match=r"frame: must be local, geodetic or runway, "
                                                 r"got 'ecef'"):
        load_landing_spec(_write(tmp_path, data))
