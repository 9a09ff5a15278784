"""Median landing-pattern generation time (target: under 5 ms per pattern).

Usage: .venv/bin/python bench/bench_pattern.py [repeats]
Prints the median and the 90th percentile of build_pattern for each mode on Table 6, and of
one LandingController.update on the LL pattern: with the paper's guidance, and with the tuned
beyond-the-paper set of config/scenarios/demo_ll_3ms_features.yaml and a valid 3 m/s crosswind
estimate (what an operator flying that set runs per telemetry update).
"""

from __future__ import annotations

import functools
import math
import pathlib
import statistics
import sys
import time
from collections.abc import Callable

import yaml

from crosswind.guidance.controller import LandingController, make_config
from crosswind.guidance.landing.pattern import PatternMode, build_pattern
from crosswind.guidance.landing.spec import AircraftLimits
from crosswind.guidance.landing.spec_mapping import spec_from_mapping
from crosswind.guidance.state import AircraftState
from crosswind.guidance.wind import WindEstimate, WindSource
from crosswind.service.param_schema import wind_features

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _time(fn: Callable[[], object], repeats: int) -> list[float]:
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def main() -> None:
    repeats = int(sys.argv[1]) if len(sys.argv) > 1 else 500
    spec = spec_from_mapping(yaml.safe_load(
        (ROOT / "config" / "landing" / "paper_table6.yaml").read_text()))
    limits = AircraftLimits()
    print(f"build_pattern on Table 6, {repeats} repeats")
    for mode in (PatternMode.STRAIGHT, PatternMode.HELIX, PatternMode.LL, PatternMode.AUTO):
        ts = _time(functools.partial(build_pattern, spec, limits, mode), repeats)
        q = statistics.quantiles(ts, n=10)
        print(f"  {mode.value:<8} median {statistics.median(ts) * 1e3:7.3f} ms   "
              f"p90 {q[-1] * 1e3:7.3f} ms")
    tuned = yaml.safe_load((ROOT / "config" / "scenarios" / "demo_ll_3ms_features.yaml")
                           .read_text())["parameters"]
    wind = WindEstimate(0.0, 3.0, True, WindSource.AUTOPILOT)  # from 270 deg: across the runway
    for name, ctrl, w in (
        ("paper", LandingController(make_config(spec, limits, PatternMode.LL)), None),
        ("tuned set", LandingController(make_config(spec, limits, PatternMode.LL,
                                                    features=wind_features(tuned), wind=wind)),
         wind),
    ):
        ctrl.update(AircraftState(0.0, (0.0, 0.0, -30.0), (13.0, 0.0, 0.0), 13.0), w)
        ts = _time(_updates(ctrl, w), repeats)
        print(f"  LandingController.update ({name}) median {statistics.median(ts) * 1e6:7.1f} us")


def _updates(ctrl: LandingController, wind: WindEstimate | None) -> Callable[[], object]:
    """One update per call along A-B, weaving 0.5 m about the line."""
    k = [0]

    def one() -> object:
        k[0] += 1
        n = 0.01 * k[0]
        return ctrl.update(AircraftState(n, (n, 0.5 * math.sin(n), -30.0), (13.0, 0.0, 0.0),
                                         13.0), wind)

    return one


if __name__ == "__main__":
    main()
