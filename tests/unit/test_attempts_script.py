"""scripts/attempts.py: the after-the-first-go-around table from campaign records."""

from __future__ import annotations

import importlib.util
import pathlib
from typing import Any

ROOT = pathlib.Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("attempts", ROOT / "scripts" / "attempts.py")
assert _spec is not None and _spec.loader is not None
attempts = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(attempts)


def _record(index: int, times: list[float], passed: list[bool], **kw: Any) -> dict[str, Any]:
    return {"field": False, "crosswind_mps": 7.0, "mode": "straight", "index": index,
            "window_times_s": times, "window_passed": passed,
            "decision": "land" if passed and passed[0] else "go_around",
            "crashed": kw.get("crashed", False), "final_phase": kw.get("final", "go_around")}


def test_rows_count_second_attempts_their_gap_and_their_windows() -> None:
    records = [_record(0, [240.0, 580.0], [True, False]),
               _record(1, [250.0, 600.0, 690.0], [False, True, True]),
               _record(2, [245.0], [True], final="stopped"),
               _record(3, [], [], crashed=True)]
    (row,) = attempts.rows("ground", records)
    # 4 runs, 2 first windows passed, 2 second attempts 340 and 350 s after the first,
    # 1 of them passed; 1 crash, 1 landed.
    assert row == "| ground | 7 | straight | 4 | 2 | 2 | 345 | 1 of 2 | 1 | 1 |"


def test_records_without_the_attempt_fields_are_refused(tmp_path: pathlib.Path) -> None:
    (tmp_path / "results.jsonl").write_text('{"key": "x7/straight/0", "index": 0}\n')
    assert attempts.main([str(tmp_path)]) == 2
