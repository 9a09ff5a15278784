"""scripts/mavlink_seeds.py: the per-transport table row and the seed range."""

from __future__ import annotations

import argparse
import importlib.util
import math
import pathlib
from types import SimpleNamespace as NS

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("mavlink_seeds",
                                               ROOT / "scripts" / "mavlink_seeds.py")
assert _spec is not None and _spec.loader is not None
seeds = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(seeds)


def _report(lateral: float | None, truth: float, passed: bool, **kw: object) -> NS:
    windows = () if lateral is None else (
        NS(passed=passed, estimate=NS(lateral_m=lateral), truth=NS(lateral_m=truth)),)
    return NS(windows=windows, crash_reason=kw.get("crash"), balked=kw.get("balked", 0),
              end_reason=kw.get("end", "time limit"), stop=kw.get("stop"))


def test_row_counts_windows_crashes_balks_and_landings() -> None:
    reports = [
        _report(-2.0, -3.0, True, end="stopped", stop=NS(on_runway=True)),
        _report(4.0, math.nan, True, balked=1),      # truth unknown: left out of its median
        _report(9.0, 8.0, False, crash="wing-tip strike"),
        _report(None, 0.0, False),                   # never reached G
    ]
    row = seeds.row("demo", "MAVLink", reports)
    assert row == "| demo | MAVLink | 4 | 2 | 4.0 / 5.5 | 1 | 1 | 1 |"


def test_seed_ranges_and_their_errors() -> None:
    assert seeds._seeds("3") == [3]
    assert seeds._seeds("1:4") == [1, 2, 3, 4]
    with pytest.raises(argparse.ArgumentTypeError, match="LAST is below FIRST"):
        seeds._seeds("5:2")
    with pytest.raises(argparse.ArgumentTypeError, match="expected N or FIRST:LAST"):
        seeds._seeds("a:b")
