"""Daemon configuration: the shipped file loads; every kind of error is named precisely."""

from __future__ import annotations

import pathlib
import shutil

import pytest

from crosswind.service.config import (
    ConfigError,
    EngagePolicy,
    FinalPhasePolicy,
    HandBack,
    load_config,
)

CONFIG_DIR = pathlib.Path(__file__).resolve().parents[2] / "config"


@pytest.fixture()
def cfgdir(tmp_path: pathlib.Path) -> pathlib.Path:
    shutil.copytree(CONFIG_DIR / "landing", tmp_path / "landing")
    shutil.copy(CONFIG_DIR / "aircraft.yaml", tmp_path / "aircraft.yaml")
    return tmp_path


def _write(d: pathlib.Path, text: str) -> pathlib.Path:
    p = d / "crosswind.yaml"
    p.write_text(text)
    return p


BASE = "landing: {pattern: landing/paper_table6.yaml, aircraft: aircraft.yaml}\n"


def test_shipped_config_loads_with_relative_paths_resolved() -> None:
    cfg = load_config(CONFIG_DIR / "crosswind.yaml")
    assert cfg.landing_file == CONFIG_DIR / "landing" / "paper_table6.yaml"
    assert cfg.mavlink.component_id == 191
    assert cfg.policies.engage is EngagePolicy.ON_GUIDED
    assert cfg.policies.final_phase is FinalPhasePolicy.COMPANION
    assert cfg.policies.hand_back is HandBack.LOITER


def test_every_error_is_reported_at_once_with_file_field_value_and_rule(cfgdir) -> None:
    p = _write(
        cfgdir,
        BASE
        + "mavlink: {component_id: 300, heartbeat_timeout_s: .nan, colour: red}\n"
        + "policies: {hand_back: land_anywhere}\n"
        + "altitude_frame: agl\n",
    )
    with pytest.raises(ConfigError) as err:
        load_config(p)
    problems = err.value.problems
    assert len(problems) == 5, problems
    text = "\n".join(problems)
    assert f"{p}: mavlink.component_id: 300: must be within [1, 255]" in text
    assert "mavlink.heartbeat_timeout_s: nan: must be a finite number" in text
    assert "mavlink.colour: 'red': unknown field" in text
    assert "policies.hand_back: 'land_anywhere': must be one of: leave, loiter, rtl" in text
    assert "altitude_frame: 'agl': must be relative or amsl" in text


def test_missing_pattern_file_names_where_it_looked(cfgdir) -> None:
    p = _write(cfgdir, "landing: {pattern: nowhere.yaml, aircraft: aircraft.yaml}\n")
    with pytest.raises(ConfigError, match=r"landing.pattern: 'nowhere.yaml': file not found"):
        load_config(p)


def test_required_sections_are_required(cfgdir) -> None:
    with pytest.raises(ConfigError, match=r"landing\.pattern: None: is required"):
        load_config(_write(cfgdir, "mavlink: {}\n"))


def test_yaml_syntax_error_gives_the_line(cfgdir) -> None:
    with pytest.raises(ConfigError, match="line 2"):
        load_config(_write(cfgdir, BASE + "mavlink: [unclosed\n"))


def test_unreadable_file_is_a_config_error(tmp_path) -> None:
    with pytest.raises(ConfigError, match="cannot read"):
        load_config(tmp_path / "absent.yaml")


def test_require_signed_without_a_key_is_refused(cfgdir) -> None:
    with pytest.raises(ConfigError, match="needs signing_key_file or signing_passphrase"):
        load_config(_write(cfgdir, BASE + "mavlink: {require_signed: true}\n"))


def test_booleans_are_not_numbers(cfgdir) -> None:
    with pytest.raises(ConfigError, match="system_id: True: must be an integer"):
        load_config(_write(cfgdir, BASE + "mavlink: {system_id: true}\n"))


@pytest.mark.parametrize(("logging", "problem"), [
    ('{tlog: "false"}', "logging.tlog: 'false': must be true or false"),
    ("{decisions: 0}", "logging.decisions: 0: must be true or false"),
])
def test_bad_logging_switches_are_refused_not_dropped(cfgdir, logging: str, problem: str) -> None:
    # Read after the problems check, they were reported too late and the logs stayed on.
    p = _write(cfgdir, BASE + f"logging: {logging}\n")
    with pytest.raises(ConfigError) as err:
        load_config(p)
    assert err.value.problems == [f"{p}: {problem}"]


def test_logging_switches_are_read() -> None:
    cfg = load_config(CONFIG_DIR / "crosswind.yaml")
    assert (cfg.tlog, cfg.decision_log) == (True, True)


@pytest.mark.parametrize(("landing", "problem"), [
    ("{pattern: ~, aircraft: aircraft.yaml}",
     "landing.pattern: None: is required (a landing pattern YAML file)"),
    ("{pattern: landing/paper_table6.yaml, aircraft: ~}",
     "landing.aircraft: None: is required (an aircraft limits YAML file)"),
    ("{pattern: landing/paper_table6.yaml, aircraft: aircraft.yaml, source: wpl, waypoints: ~}",
     "landing.waypoints: None: needed with source wpl"),
])
def test_an_empty_required_file_is_reported_as_missing(cfgdir, landing: str,
                                                       problem: str) -> None:
    p = _write(cfgdir, f"landing: {landing}\n")
    with pytest.raises(ConfigError) as err:
        load_config(p)
    assert err.value.problems == [f"{p}: {problem}"]


def test_a_bad_required_file_is_reported_once(cfgdir) -> None:
    p = _write(cfgdir, "landing: {pattern: 5, aircraft: aircraft.yaml}\n")
    with pytest.raises(ConfigError) as err:
        load_config(p)
    assert err.value.problems == [f"{p}: landing.pattern: 5: must be a file path"]


def test_final_phase_autopilot_is_refused_with_the_mission_source(cfgdir) -> None:
    # ArduPlane's DO_LAND_START jumps to the nearest DO_LAND_START: with the pattern taken
    # from the mission that is the pattern's own, before A (the whole pattern flown again)
    p = _write(cfgdir, "landing: {pattern: landing/paper_table6.yaml, aircraft: aircraft.yaml,"
                       " source: mission}\npolicies: {final_phase: autopilot}\n")
    with pytest.raises(ConfigError) as err:
        load_config(p)
    assert err.value.problems == [
        f"{p}: policies.final_phase: 'autopilot': cannot go with landing.source mission: "
        "ArduPlane's DO_LAND_START would jump to the pattern's own DO_LAND_START, before A, "
        "and fly the whole pattern again in AUTO; use final_phase companion, or a file source "
        "with a separate DO_LAND_START + NAV_LAND mission"]
