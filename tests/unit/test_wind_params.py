"""The wind-feature switches as CW_* parameters: names, defaults off, mapping to WindFeatures."""

from __future__ import annotations

import math
import pathlib

import pytest
import yaml

from crosswind.guidance.controller import WindFeatures
from crosswind.guidance.landing.spec import AircraftLimits
from crosswind.guidance.landing.spec_mapping import spec_from_mapping
from crosswind.service import param_schema as ps
from crosswind.service.config import PolicyConfig

ROOT = pathlib.Path(__file__).resolve().parents[2]
SPEC = spec_from_mapping(yaml.safe_load(
    (ROOT / "config" / "landing" / "paper_table6.yaml").read_text()))
LIMITS = AircraftLimits()
SWITCHES = ("CW_WIND_RMIN", "CW_FF_ENABLE", "CW_FEAS_ENABLE", "CW_WIND_PLACE", "CW_WIN_PREDICT",
            "CW_TROCHOID")


def test_every_switch_is_documented_short_enough_and_off_by_default() -> None:
    specs = {s.name: s for s in ps.build_specs(SPEC, LIMITS, PolicyConfig())}
    for name in (*SWITCHES, "CW_WIND_SRC", "CW_GLIDE_MAX", "CW_GLIDE_XW", "CW_CRAB_MAX",
                 "CW_BALK_SLOPE", "CW_BALK_SLP_XW", "CW_RNG_LAND"):
        assert len(name) <= 16
        assert specs[name].default == 0.0
        assert specs[name].description
    s = ps.landing_settings(ps.defaults(list(specs.values())), SPEC, LIMITS)
    assert s.features == WindFeatures()
    assert s.wind_source == "none"


def test_switches_and_tunables_reach_the_features() -> None:
    values = ps.defaults(ps.build_specs(SPEC, LIMITS, PolicyConfig()))
    values.update({n: 1.0 for n in SWITCHES})
    values.update({"CW_WIND_SRC": 2.0, "CW_FF_TAU": 1.7, "CW_FEAS_BUF": 2.5,
                   "CW_PRED_HOR": 4.0, "CW_PRED_PERS": 0.5, "CW_PRED_MARG": 0.1,
                   "CW_GLIDE_MAX": 4.0, "CW_GLIDE_XW": 4.5, "CW_CRAB_MAX": 40.0,
                   "CW_BALK_SLOPE": 2.0, "CW_BALK_SLP_XW": 1.5, "CW_RNG_LAND": 1.0})
    s = ps.landing_settings(values, SPEC, LIMITS)
    assert s.features == WindFeatures(wind_radius=True, feedforward=True, course_tau_s=1.7,
                                      feasibility=True, feasibility_buffer_mps=2.5,
                                      place_for_wind=True, predict_window=True,
                                      predict_horizon_s=4.0, predict_persist_s=0.5,
                                      predict_margin=0.1,
                                      max_final_glide_rad=math.radians(4.0),
                                      glide_min_crosswind_mps=4.5,
                                      balk_roll_per_m=math.radians(2.0),
                                      balk_slope_max_crosswind_mps=1.5, range_landing=True,
                                      max_crab_rad=math.radians(40.0), trochoidal=True)
    assert s.wind_source == "estimator"


def test_a_switch_outside_0_1_is_refused_with_its_name() -> None:
    values = ps.defaults(ps.build_specs(SPEC, LIMITS, PolicyConfig()))
    values["CW_FF_ENABLE"] = 2.0
    with pytest.raises(ValueError, match=r"CW_FF_ENABLE: 2.0 is not one of 0..1"):
        ps.landing_settings(values, SPEC, LIMITS)


def test_switches_modes_and_counts_are_whole_numbers_and_nothing_else_is() -> None:
    specs = {s.name: s for s in ps.build_specs(SPEC, LIMITS, PolicyConfig())}
    whole = {n for n, s in specs.items() if s.integer}
    # every 0/1 switch and every enumeration (max <= 3, no unit) plus the two counts
    assert whole == {n for n, s in specs.items()
                     if s.unit == "" and s.max <= 3 and s.min == 0 and n != "CW_FLARE_GAIN"
                     and n != "CW_PRED_MARG"} | {"CW_MAX_ATTEMPT", "CW_MAX_REFUSE"}
    assert specs["CW_PAT_MODE"].check(2.5) == "CW_PAT_MODE: 2.5 is not a whole number"
    assert specs["CW_ENABLE"].check(0.5) is not None
    assert specs["CW_FLARE_GAIN"].check(0.55) is None
