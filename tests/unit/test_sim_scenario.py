"""Scenario files: the shipped ones load as documented; bad ones name file, field, value, why."""

from __future__ import annotations

import json
import math
import pathlib
import subprocess
import sys

import pytest

from crosswind.guidance.landing.pattern import PatternMode
from crosswind.service.landing_source import load_landing
from crosswind.sim.scenario import ScenarioError, Site, adapt_spec, load_scenario

REPO = pathlib.Path(__file__).resolve().parents[2]
SCENARIOS = REPO / "config" / "scenarios"

GOOD = f"""
name: t
landing: {REPO}/config/landing/paper_table6.yaml
aircraft: {REPO}/config/aircraft.yaml
plant: {REPO}/config/sitl
mode: ll
seed: 3
wind: {{speed_mps: 3.0, direction_from_deg: 270.0}}
initial: {{north_m: 0.0, east_m: 0.0, altitude_m: 30.0, course_deg: 0.0, airspeed_mps: 13.0}}
"""


def _write(tmp_path: pathlib.Path, text: str) -> pathlib.Path:
    p = tmp_path / "s.yaml"
    p.write_text(text)
    return p


def test_paper_demo_scenario_is_table6_ll_in_3ms_crosswind_from_a() -> None:
    s = load_scenario(SCENARIOS / "demo_ll_3ms.yaml")
    assert s.mode is PatternMode.LL
    assert (s.wind.speed_mps, s.wind.direction_from_deg) == (3.0, 270.0)
    assert s.wind.turbulence_w20_mps is None and s.wind.gust is None
    assert (s.initial.north_m, s.initial.east_m, s.initial.altitude_m) == (0.0, 0.0, 30.0)
    assert (s.initial.course_deg, s.initial.airspeed_mps) == (0.0, 13.0)
    assert s.duration_s == 165.0
    assert s.landing_file.is_absolute() and s.landing_file.name == "paper_table6.yaml"


@pytest.mark.parametrize(("name", "mode"), [("straight_3ms.yaml", PatternMode.STRAIGHT),
                                            ("helix_3ms.yaml", PatternMode.HELIX),
                                            ("field_5p5ms.yaml", PatternMode.AUTO)])
def test_shipped_scenarios_load_with_their_mode(name: str, mode: PatternMode) -> None:
    assert load_scenario(SCENARIOS / name).mode is mode


def test_field_scenario_is_the_gansu_condition() -> None:
    s = load_scenario(SCENARIOS / "field_5p5ms.yaml")
    assert s.site.alt_amsl_m == 3840.0
    assert s.wind.speed_mps == 5.5 and s.wind.turbulence_w20_mps == 5.5
    spec = adapt_spec(load_landing(s.landing_file, s.aircraft_file).spec, s.site)
    assert spec.wp("A").airspeed_mps == pytest.approx(15.0, abs=1e-4)  # the command airspeed


def test_site_moves_the_datum_keeps_heights_and_scales_airspeeds() -> None:
    spec = load_landing(REPO / "config/landing/paper_table6.yaml",
                        REPO / "config/aircraft.yaml").spec
    moved = adapt_spec(spec, Site(alt_amsl_m=3840.0, airspeed_scale=1.5))
    assert moved.runway_alt_amsl_m == 3840.0
    for a, b in zip(spec.waypoints, moved.waypoints, strict=True):
        assert b.position_ned == a.position_ned  # 30 m above the runway stays 30 m
        assert b.airspeed_mps == pytest.approx(1.5 * a.airspeed_mps)
    assert moved.flare.touchdown_airspeed_mps == pytest.approx(1.5 * 7.0)


def test_turbulence_and_gust_are_read(tmp_path: pathlib.Path) -> None:
    text = GOOD.replace("direction_from_deg: 270.0}", "direction_from_deg: 270.0, "
                        "turbulence_w20_mps: 4.0, gust: {start_s: 10, duration_s: 2, "
                        "east_mps: 3}}")
    s = load_scenario(_write(tmp_path, text))
    assert s.wind.turbulence_w20_mps == 4.0
    assert s.wind.gust is not None and (s.wind.gust.start_s, s.wind.gust.east_mps) == (10, 3)


@pytest.mark.parametrize(("old", "new", "field", "why"), [
    ("mode: ll", "mode: spiral", "mode", "must be one of straight, helix, ll, auto"),
    ("seed: 3", "seed: -1", "seed", "must be an integer >= 0"),
    ("speed_mps: 3.0", "speed_mps: -2", "wind.speed_mps", "must be within [0, 40]"),
    ("altitude_m: 30.0", "altitude_m: high", "initial.altitude_m", "must be a finite number"),
    ("course_deg: 0.0,", "course_deg: 0.0, bank_deg: 3,", "initial.bank_deg", "unknown field"),
    ("name: t", "name: t\ncolour: red", "colour", "unknown field"),
    ("plant: ", "plant: /nonexistent", "plant", "directory not found"),
])
def test_bad_field_names_file_field_value_and_rule(
        tmp_path: pathlib.Path, old: str, new: str, field: str, why: str) -> None:
    assert old in GOOD
    p = _write(tmp_path, GOOD.replace(old, new, 1))
    with pytest.raises(ScenarioError) as err:
        load_scenario(p)
    msg = str(err.value)
    assert msg.startswith(f"{p}: {field}: ") and why in msg


def test_missing_initial_section_is_an_error(tmp_path: pathlib.Path) -> None:
    text = "\n".join(line for line in GOOD.splitlines() if not line.startswith("initial"))
    with pytest.raises(ScenarioError, match="initial: None: required section is missing"):
        load_scenario(_write(tmp_path, text))


def test_not_a_mapping_and_unreadable(tmp_path: pathlib.Path) -> None:
    with pytest.raises(ScenarioError, match="top level must be a mapping"):
        load_scenario(_write(tmp_path, "- 1\n- 2\n"))
    with pytest.raises(ScenarioError, match="cannot read"):
        load_scenario(tmp_path / "absent.yaml")


def test_overrides_are_validated_like_the_file(tmp_path: pathlib.Path) -> None:
    s = load_scenario(_write(tmp_path, GOOD))
    t = s.with_overrides(mode="helix", seed=9, wind_mps=5.5)
    assert (t.mode, t.seed, t.wind.speed_mps) == (PatternMode.HELIX, 9, 5.5)
    assert t.wind.direction_from_deg == 270.0
    with pytest.raises(ScenarioError, match="--mode: 'loop'"):
        s.with_overrides(mode="loop")
    with pytest.raises(ScenarioError, match="--wind: nan"):
        s.with_overrides(wind_mps=math.nan)


def test_crosswind_sim_exits_2_on_a_bad_file(tmp_path: pathlib.Path) -> None:
    p = _write(tmp_path, GOOD.replace("seed: 3", "seed: x"))
    r = subprocess.run([sys.executable, "-m", "crosswind.service.cli", "sim", str(p)],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    assert f"{p}: seed: 'x': must be an integer >= 0" in r.stderr


def test_crosswind_sim_exits_0_with_a_json_report_and_plots(tmp_path: pathlib.Path) -> None:
    p = _write(tmp_path, GOOD + "duration_s: 5.0\n")
    r = subprocess.run([sys.executable, "-m", "crosswind.service.cli", "sim", str(p), "--json",
                        "--plot", str(tmp_path / "plots"), "--mode", "helix"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["case"] == 1 and doc["end_reason"] == "time limit"
    assert doc["duration_s"] == pytest.approx(5.0)
    assert sorted(x.name for x in (tmp_path / "plots").iterdir()) == [
        "lateral.png", "profile.png", "track.png"]


@pytest.mark.parametrize(("params", "field", "why"), [
    ("{KP: 1}", "parameters.KP", "not a crosswind parameter"),
    ("{CW_PAT_MODE: 1}", "parameters.CW_PAT_MODE", "set mode: instead"),
    ("{CW_VF_KLINE: fast}", "parameters.CW_VF_KLINE", "must be a finite number"),
    ("[1, 2]", "parameters", "must be a mapping"),
])
def test_bad_parameters_are_named(tmp_path: pathlib.Path, params: str, field: str,
                                  why: str) -> None:
    p = _write(tmp_path, GOOD + f"parameters: {params}\n")
    with pytest.raises(ScenarioError) as err:
        load_scenario(p)
    assert str(err.value).startswith(f"{p}: {field}: ") and why in str(err.value)


def test_plant_overrides_of_a_scenario_reach_the_plant(tmp_path: pathlib.Path) -> None:
    from crosswind.sim.runner import make_simulator, prepare_landing

    s = load_scenario(_write(tmp_path, GOOD + "plant_overrides:\n"
                             "  autopilot: {params: {DIFF_THR_MAX: 0.3}}\n"
                             "  wind: {turbulence_scale: {p: 0.5}}\n"))
    sim = make_simulator(s, prepare_landing(s))
    assert sim.autopilot.params["DIFF_THR_MAX"] == 0.3
    assert sim.config.wind.turbulence_scale.p == 0.5
    assert sim.config.wind.speed_mps == 3.0  # the scenario's wind is untouched


@pytest.mark.parametrize(("overrides", "message"), [
    ("plant_overrides: 3\n", r"plant_overrides: 3: must be a mapping"),
    ("plant_overrides: {wind: {direction_from_deg: 90}}\n",
     r"plant_overrides: wind\.direction_from_deg: set by the scenario"),
    ("plant_overrides: {aircraft: {runway: {length_m: 900}}}\n",
     r"plant_overrides: aircraft\.runway: set by the scenario \(the landing file's runway\)"),
])
def test_bad_plant_overrides_name_file_and_key(tmp_path: pathlib.Path, overrides: str,
                                               message: str) -> None:
    with pytest.raises(ScenarioError, match=r"s\.yaml: " + message):
        load_scenario(_write(tmp_path, GOOD + overrides))


@pytest.mark.parametrize(("overrides", "message"), [
    ("{wind: {turbulence_scale: {roll: 0}}}", r"plant: wind\.yaml: turbulence_scale: unknown"),
    ("{wind: 3}", r"plant: overrides: wind: is a mapping, got 3"),
    ("{autopilot: {params: {GUIDED_X: 1}}}", r"plant: .*unknown autopilot parameter 'GUIDED_X'"),
])
def test_a_plant_override_unknown_to_the_plant_is_named_when_the_plant_is_built(
        tmp_path: pathlib.Path, overrides: str, message: str) -> None:
    from crosswind.sim.runner import make_simulator, prepare_landing

    s = load_scenario(_write(tmp_path, GOOD + f"plant_overrides: {overrides}\n"))
    with pytest.raises(ScenarioError, match=message):
        make_simulator(s, prepare_landing(s))
