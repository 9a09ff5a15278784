"""Bad plant configuration: every error names the file it came from, the key path and the value.

The plant's five files (config/sitl/*.yaml) are read by ``load_documents`` / ``SimConfig.load``;
an empty or non-mapping file, an unknown key, a wrong type or a non-integer for an integer field
is refused with ``<file path>: <key path>: ...``. Values merged over the files (the overrides of
SimConfig.load, a scenario's plant_overrides) are blamed on the overrides, not on a file.
"""

from __future__ import annotations

import dataclasses
import pathlib
import shutil
from typing import Any

import pytest
import yaml

from crosswind.sim.runner import make_simulator, plant_documents, prepare_landing
from crosswind.sim.scenario import ScenarioError, load_scenario
from crosswind_sitl.cli import main as sitl_main
from crosswind_sitl.params import SitlConfigError
from crosswind_sitl.simulator import SimConfig, Simulator, load_documents

REPO = pathlib.Path(__file__).resolve().parents[2]
CONFIG = REPO / "config" / "sitl"
SCENARIOS = REPO / "config" / "scenarios"
FILES = ("sim.yaml", "aircraft.yaml", "wind.yaml", "sensors.yaml", "autopilot.yaml")


@pytest.fixture
def plant(tmp_path: pathlib.Path) -> pathlib.Path:
    """A copy of the shipped plant directory to break."""
    out = tmp_path / "plant"
    shutil.copytree(CONFIG, out)
    return out


def edit(directory: pathlib.Path, name: str, path: str, value: Any) -> pathlib.Path:
    """Set the dotted ``path`` of ``directory/name`` to ``value`` (mappings created as needed)."""
    file = directory / name
    doc = yaml.safe_load(file.read_text())
    *parents, last = path.split(".")
    node = doc
    for key in parents:
        node = node.setdefault(key, {})
    node[last] = value
    file.write_text(yaml.safe_dump(doc, sort_keys=False))
    return file


def refused(directory: pathlib.Path) -> str:
    with pytest.raises(SitlConfigError) as info:
        SimConfig.load(directory)
    return str(info.value)


# ------------------------------------------------------------- 1. empty or non-mapping files


@pytest.mark.parametrize("name", FILES)
@pytest.mark.parametrize("text", ["", "# all commented out\n", "[1, 2]\n", "3\n"])
def test_an_empty_or_non_mapping_file_is_an_error_naming_it(plant: pathlib.Path, name: str,
                                                           text: str) -> None:
    (plant / name).write_text(text)
    message = refused(plant)
    assert message.startswith(f"{plant / name}: ")
    assert ("is empty" in message) if text.strip() in ("", "# all commented out") else \
        ("must hold a mapping" in message)


# ------------------------------------------------------------- 2. unknown keys, wrong types


def test_a_typo_in_home_is_refused_with_the_known_keys(plant: pathlib.Path) -> None:
    sim = edit(plant, "sim.yaml", "home.altt", 3)
    assert refused(plant) == (f"{sim}: home: unknown key(s) altt; "
                              "known: lat_deg, lon_deg, alt_amsl_m")


@pytest.mark.parametrize(("key", "value", "rule"), [
    ("lat_deg", "north", "must be a number, got 'north'"),
    ("lon_deg", True, "must be a number, got True"),
    ("alt_amsl_m", float("nan"), "must be finite, got nan"),
    ("lat_deg", 90.0, r"must be within (-90, 90), got 90.0"),
    ("lon_deg", -181, "must be within [-180, 180], got -181"),
])
def test_a_bad_home_value_names_its_field_and_value(plant: pathlib.Path, key: str, value: Any,
                                                   rule: str) -> None:
    sim = edit(plant, "sim.yaml", f"home.{key}", value)
    assert refused(plant) == f"{sim}: home.{key}: {rule}"


def test_a_missing_or_non_mapping_home_is_refused(plant: pathlib.Path) -> None:
    doc = yaml.safe_load((plant / "sim.yaml").read_text())
    del doc["home"]["lon_deg"]
    (plant / "sim.yaml").write_text(yaml.safe_dump(doc))
    assert refused(plant) == f"{plant / 'sim.yaml'}: home.lon_deg: missing"
    edit(plant, "sim.yaml", "home", [1, 2, 3])
    assert refused(plant) == f"{plant / 'sim.yaml'}: home: must be a mapping, got list"


@pytest.mark.parametrize(("name", "key", "known"), [
    ("sim.yaml", "physic_dt_s", "home, physics_dt_s, initial"),
    ("sensors.yaml", "sensor", "sensors, estimator"),
    ("autopilot.yaml", "THR_MIN", "params"),
])
def test_an_unknown_top_level_key_names_the_file_and_the_known_keys(
        plant: pathlib.Path, name: str, key: str, known: str) -> None:
    file = edit(plant, name, key, 1.0)
    assert refused(plant) == f"{file}: unknown key(s) {key}; known: {known}"


def test_a_key_of_another_file_is_not_silently_taken_over(plant: pathlib.Path) -> None:
    # sim.yaml holding an aircraft: section would have been replaced by aircraft.yaml's.
    file = edit(plant, "sim.yaml", "aircraft.mass_kg", 12.0)
    assert refused(plant).startswith(f"{file}: unknown key(s) aircraft; known: ")


@pytest.mark.parametrize(("name", "path", "value", "expected"), [
    ("aircraft.yaml", "mass_kg", -3, "mass_kg: must be > 0, got -3"),
    ("aircraft.yaml", "aero.CL_max", 0.1, r"aero.CL_max: must be > aero.CL0 (0.35), got 0.1"),
    ("aircraft.yaml", "aero", None, "aero: must be a mapping, got null"),
    ("wind.yaml", "turbulance", True, "unknown key(s) turbulance; known: speed_mps, "),
    ("sensors.yaml", "sensors.gps.rate_hz", -5.0, "sensors.gps.rate_hz: must be in (0, 50]"),
    ("sensors.yaml", "sensors.baro.sigma_m", "low", "sensors.baro.sigma_m: must be a number"),
    ("sensors.yaml", "sensors.gps", None, "sensors.gps: must be a mapping, got null"),
    ("sensors.yaml", "estimator.wind_tau_s", 0.0, "estimator.wind_tau_s: must be > 0, got 0.0"),
    ("sim.yaml", "physics_dt_s", 0.5, "physics_dt_s: must be a number in [0.001, 0.05], got 0.5"),
    ("sim.yaml", "initial.course_deg", True, "initial.course_deg: must be a finite number"),
    ("sim.yaml", "initial.modes", "FBWA", "initial.modes: unknown key"),
    ("autopilot.yaml", "params.THR_MIN", float("nan"),
     "params.THR_MIN: THR_MIN must be finite, got nan"),
    ("autopilot.yaml", "params.THR_MINN", 10.0,
     "params.THR_MINN: unknown autopilot parameter 'THR_MINN'"),
    ("autopilot.yaml", "params.THR_MIN", "10", "params.THR_MIN: must be a number, got '10'"),
    ("autopilot.yaml", "params.AIRSPEED_CRUISE", 30.0, "params: AIRSPEED_CRUISE must be within"),
])
def test_every_plant_file_error_starts_with_its_path(plant: pathlib.Path, name: str, path: str,
                                                    value: Any, expected: str) -> None:
    file = edit(plant, name, path, value)
    message = refused(plant)
    assert message.startswith(f"{file}: {expected}"), message


def test_load_documents_refuses_a_bad_file_before_anything_is_merged(plant: pathlib.Path) -> None:
    file = edit(plant, "aircraft.yaml", "mass_kg", -3)
    with pytest.raises(SitlConfigError, match=rf"^{file}: mass_kg: must be > 0, got -3$"):
        load_documents(plant)


# ------------------------------------------------------------- 3. integer fields


@pytest.mark.parametrize(("value", "rule"), [
    (14.5, "must be a whole number, got 14.5"),
    (True, "must be a whole number, got True"),
    ("14", "must be a whole number, got '14'"),
    (-1, "must be in [0, 255], got -1"),
    (300, "must be in [0, 255], got 300"),
])
def test_num_sats_is_an_integer_field(plant: pathlib.Path, value: Any, rule: str) -> None:
    file = edit(plant, "sensors.yaml", "sensors.gps.num_sats", value)
    assert refused(plant) == f"{file}: sensors.gps.num_sats: {rule}"


def test_a_whole_num_sats_loads_as_an_int(plant: pathlib.Path) -> None:
    assert SimConfig.load(CONFIG).sensors.gps.num_sats == 14
    edit(plant, "sensors.yaml", "sensors.gps.num_sats", 9.0)
    sats = SimConfig.load(plant).sensors.gps.num_sats
    assert sats == 9 and isinstance(sats, int)


# ------------------------------------------------------------- 4. where the value came from


def test_an_override_error_is_blamed_on_the_overrides_not_a_file() -> None:
    # The key path inside the overrides, named after the file the section belongs in.
    with pytest.raises(SitlConfigError, match=r"^overrides: aircraft\.yaml: mass_kg: must be > 0"):
        SimConfig.load(CONFIG, {"aircraft": {"mass_kg": -3}})
    with pytest.raises(SitlConfigError, match=r"^--home: home\.lat_deg: must be within"):
        SimConfig.load(CONFIG, {"home": {"lat_deg": 95.0}}, overrides_source="--home")


def test_an_in_memory_document_names_the_section_and_key_path() -> None:
    doc = load_documents(CONFIG)
    doc["aircraft"]["inertia"]["Ixx"] = 0.0
    with pytest.raises(SitlConfigError,
                       match=r"^aircraft\.yaml: inertia\.Ixx: must be > 0, got 0\.0$"):
        SimConfig.from_mapping(doc)
    doc = load_documents(CONFIG)
    doc["sensors"]["gps"]["num_sats"] = 14.5
    with pytest.raises(SitlConfigError, match=r"^sensors\.gps\.num_sats: must be a whole number"):
        SimConfig.from_mapping(doc)


def test_a_start_the_plant_cannot_fly_names_the_file_it_came_from(plant: pathlib.Path) -> None:
    file = edit(plant, "sim.yaml", "initial.airspeed_mps", 6.0)
    with pytest.raises(SitlConfigError, match=rf"^{file}: initial\.airspeed_mps: no level trim"):
        Simulator(SimConfig.load(plant))
    with pytest.raises(SitlConfigError, match=r"^overrides: initial\.airspeed_mps: no level trim"):
        Simulator(SimConfig.load(CONFIG, {"initial": {"airspeed_mps": 6.0}}))


def _scenario_file(tmp_path: pathlib.Path, **changes: str) -> pathlib.Path:
    doc = yaml.safe_load((SCENARIOS / "straight_3ms.yaml").read_text())
    doc.update(landing=str(REPO / "config/landing/paper_table6.yaml"),
               aircraft=str(REPO / "config/aircraft.yaml"), plant=str(CONFIG), duration_s=1.0)
    doc.update(changes)
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def test_a_bad_aircraft_limits_file_in_a_scenario_is_labelled_aircraft(
        tmp_path: pathlib.Path) -> None:
    limits = tmp_path / "limits.yaml"
    text = (REPO / "config" / "aircraft.yaml").read_text()
    limits.write_text(text.replace("max_bank_deg: 20.0", "max_bank_deg: -5"))
    s = load_scenario(_scenario_file(tmp_path, aircraft=str(limits)))
    with pytest.raises(ScenarioError, match=rf"^{s.source}: aircraft: {limits}: max_bank"):
        prepare_landing(s)


def test_a_scenarios_plant_file_and_override_errors_name_where_they_came_from(
        tmp_path: pathlib.Path, plant: pathlib.Path) -> None:
    s = load_scenario(_scenario_file(tmp_path, plant=str(plant)))
    landing = prepare_landing(s)
    bad = dataclasses.replace(s, plant_overrides={"aircraft": {"mass_kg": -3}})
    with pytest.raises(ScenarioError,
                       match=rf"^{s.source}: plant_overrides: refused by the plant: "
                             r"aircraft\.yaml: mass_kg: must be > 0"):
        make_simulator(bad, landing)
    file = edit(plant, "aircraft.yaml", "mass_kg", -3)
    with pytest.raises(ScenarioError, match=rf"^{s.source}: plant: {file}: mass_kg: must be > 0"):
        make_simulator(s, landing)


# ------------------------------------------------------------- what ships still loads


def test_the_shipped_plant_files_load_as_they_are() -> None:
    doc = load_documents(CONFIG)
    assert set(doc) == {"home", "physics_dt_s", "initial", "aircraft", "wind", "sensors",
                        "estimator", "autopilot"}
    Simulator(SimConfig.load(CONFIG))


@pytest.mark.parametrize("name", sorted(p.name for p in SCENARIOS.glob("*.yaml")))
def test_every_shipped_scenarios_plant_loads(name: str) -> None:
    s = load_scenario(SCENARIOS / name)
    SimConfig.from_mapping(plant_documents(s, prepare_landing(s)))


# ------------------------------------------------------------- 5. the command line


@pytest.mark.parametrize(("argv", "expected"), [
    (["--seed", "-1"], "--seed -1: must be an integer >= 0\n"),
    (["--speedup", "inf"], "--speedup inf: must be a finite number > 0\n"),
    (["--airborne", "0,0,30,0,6"], "--airborne: initial.airspeed_mps: no level trim at 6 m/s"),
    (["--home", "95,0,0"], "--home: home.lat_deg: must be within (-90, 90), got 95.0\n"),
])
def test_the_cli_names_the_option_and_exits_2(argv: list[str], expected: str,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    assert sitl_main(["--config-dir", str(CONFIG), "--endpoint", "tcp:127.0.0.1:0", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"crosswind-sitl: {expected}"), err


def test_the_cli_names_a_bad_plant_file_and_exits_2(plant: pathlib.Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    file = edit(plant, "aircraft.yaml", "mass_kg", -3)
    assert sitl_main(["--config-dir", str(plant), "--endpoint", "tcp:127.0.0.1:0"]) == 2
    assert capsys.readouterr().err == f"crosswind-sitl: {file}: mass_kg: must be > 0, got -3\n"


def test_a_plant_file_with_a_key_given_twice_is_refused_with_its_line(
        tmp_path: pathlib.Path) -> None:
    shutil.copytree(CONFIG, tmp_path / "sitl")
    wind = tmp_path / "sitl" / "wind.yaml"
    wind.write_text(wind.read_text() + "speed_mps: 9.0\n")
    with pytest.raises(SitlConfigError, match=r"(?s)wind\.yaml.*'speed_mps' a second time"):
        load_documents(tmp_path / "sitl")
