"""A key given twice in an operator's YAML file is an error with its line, in every loader
(daemon config, landing and aircraft files, scenarios), not a silent last-one-wins."""

from __future__ import annotations

import pathlib

import pytest
import yaml

from crosswind.service.config import ConfigError, load_config
from crosswind.service.landing_config import LandingConfigError, load_landing_spec
from crosswind.sim.scenario import ScenarioError, load_scenario
from crosswind.yamlfile import safe_load_strict

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_a_duplicate_key_names_both_lines() -> None:
    with pytest.raises(yaml.YAMLError) as info:
        safe_load_strict("window:\n  lateral_m: 6\n  height_m: 4\n  lateral_m: 9\n")
    text = str(info.value)
    assert "found the key 'lateral_m' a second time (first on line 2)" in text
    assert "line 4" in text


def test_what_safe_load_reads_reads_the_same() -> None:
    text = "a: 1\nb: [1, 2]\nbase: &x {p: 1, r: 3}\nd:\n  <<: *x\n  p: 2\nlist: [{k: 1}, {k: 2}]\n"
    assert safe_load_strict(text) == yaml.safe_load(text)
    assert safe_load_strict("") is None
    with pytest.raises(yaml.constructor.ConstructorError):  # python objects stay refused
        safe_load_strict("!!python/object:os.system {}\n")


def test_every_loader_refuses_a_key_given_twice(tmp_path: pathlib.Path) -> None:
    landing = tmp_path / "landing.yaml"
    landing.write_text((ROOT / "config" / "landing" / "paper_table6.yaml").read_text()
                       + "\nmax_attempts: 5\nmax_attempts: 3\n")
    with pytest.raises(LandingConfigError, match=rf"(?s){landing}: .*'max_attempts' a second time"):
        load_landing_spec(landing)
    daemon = tmp_path / "crosswind.yaml"
    daemon.write_text("state_dir: a\nstate_dir: b\n")
    with pytest.raises(ConfigError, match=r"(?s)line 2, column 1: .*'state_dir' a second time"):
        load_config(daemon)
    scenario = tmp_path / "s.yaml"
    scenario.write_text("mode: helix\nmode: ll\n")
    with pytest.raises(ScenarioError, match=rf"(?s){scenario}: .*'mode' a second time"):
        load_scenario(scenario)
