"""Issue #7 over MAVLink: the demo scenario with the tuned beyond-the-paper set
(config/scenarios/demo_ll_3ms_features.yaml: line gain 0.5, altitude lead, bearing
feasibility, balked landing, unstable approach, the glide and crab limits that do not act at
3 m/s, the rangefinder height) flown by the daemon against the plant processes meets the window
at G closer to the centre line than the paper's guidance does on the same scenario, and the
plant's lidar reaches the daemon."""

from __future__ import annotations

import json
import pathlib

import pytest

from crosswind.sim.demo import DemoResult, run_demo
from crosswind.sim.report import LandingReport, build_report
from crosswind.sim.runner import run_scenario
from crosswind.sim.scenario import load_scenario

pytestmark = pytest.mark.integration

SCENARIOS = pathlib.Path(__file__).resolve().parents[2] / "config" / "scenarios"
# On this seed the paper's guidance meets G at -4.4 m (estimate) / -7.3 m (truth) and the tuned
# set at +0.6 / -2.3 m in process, +0.4 / -2.5 m over MAVLink (test_demo.py: the two transports
# agree within 2 m).
IMPROVEMENT_M = 3.0


@pytest.fixture(scope="module")
def out_dir(tmp_path_factory: pytest.TempPathFactory) -> pathlib.Path:
    return tmp_path_factory.mktemp("f")


@pytest.fixture(scope="module")
def flown(out_dir: pathlib.Path) -> tuple[LandingReport, LandingReport]:
    features = load_scenario(SCENARIOS / "demo_ll_3ms_features.yaml")
    demo: DemoResult = run_demo(features, speedup=10.0, out_dir=out_dir)
    assert len(demo.flight) > 0, "the daemon never engaged"
    paper = run_scenario(load_scenario(SCENARIOS / "demo_ll_3ms.yaml"),
                         guided_at_s=demo.guided_at_s or 0.0,
                         engage_at_s=demo.flight.engaged_at_s)
    return build_report(demo.flight), build_report(paper)


def test_features_over_mavlink_meet_g_nearer_the_centre_line(
        flown: tuple[LandingReport, LandingReport]) -> None:
    features, paper = flown
    assert features.windows and paper.windows
    f, p = features.windows[0], paper.windows[0]
    assert f.passed and p.passed
    assert abs(f.estimate.lateral_m) <= abs(p.estimate.lateral_m) - IMPROVEMENT_M
    assert abs(f.truth.lateral_m) <= abs(p.truth.lateral_m) - IMPROVEMENT_M


def test_features_over_mavlink_end_in_a_defined_safe_state(
        flown: tuple[LandingReport, LandingReport]) -> None:
    features, _ = flown
    assert features.crash_reason is None
    # Landed and stopped on the runway, or balked (CW_BALK_ROLL) and climbing away.
    stopped = features.stop is not None and features.stop.on_runway
    assert stopped or features.balked == 1, features.final_phase


def test_the_plants_rangefinder_reaches_the_daemon_over_mavlink(
        flown: tuple[LandingReport, LandingReport], out_dir: pathlib.Path) -> None:
    # CW_RNG_LAND: the daemon's state carries the lidar height (DISTANCE_SENSOR through the
    # endpoint and the assembler) on the short approach and in the flare, within the sensor's
    # 20 m, and it agrees with the estimated height to the estimate's own error.
    records = [json.loads(line) for line in (out_dir / "decisions.jsonl").read_text().splitlines()]
    low = [r for r in records if r["phase"] in ("short_approach", "flaring") and r["h"] > 1.0]
    assert low
    seen = [r for r in low if r["h_range"] is not None]
    assert len(seen) > 0.9 * len(low)
    assert all(abs(r["h"] - r["h_range"]) < 4.0 for r in seen)
    high = [r for r in records if r["phase"] == "pattern" and r["h"] > 25.0]
    assert high and all(r["h_range"] is None for r in high)  # beyond its range: no return
