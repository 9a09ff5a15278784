"""After the first go-around: how soon the aircraft is back at G and how the later attempts
fare, per campaign cell, as markdown (issue #7, the trochoidal go-around). Usage:
python scripts/attempts.py DIR [DIR...]

Reads each campaign's records (window_times_s, window_passed: every attempt's check at G) and
prints one row per directory and cell. Runs must be long enough for a second attempt
(`crosswind campaign --duration 700` at 7 m/s); the first window is the campaign table's.
"""

from __future__ import annotations

import argparse
import pathlib
import statistics
import sys
from collections import defaultdict
from typing import Any

from crosswind.sim.campaign import read_results

COLUMNS = ("campaign", "crosswind m/s", "mode", "runs", "first window passed",
           "second attempt reached", "first to second G, median s", "second window passed",
           "crash", "landed and stopped")


def rows(name: str, records: list[dict[str, Any]]) -> list[str]:
    cells: dict[tuple[bool, float, str], list[dict[str, Any]]] = defaultdict(list)
    for r in records:
        cells[(r["field"], r["crosswind_mps"], r["mode"])].append(r)
    out = []
    for (field, wind, mode), rs in sorted(cells.items()):
        second = [r for r in rs if len(r["window_times_s"]) >= 2]
        gaps = [r["window_times_s"][1] - r["window_times_s"][0] for r in second]
        passed = sum(r["window_passed"][1] for r in second)
        out.append("| " + " | ".join((
            name, f"{wind:g} (field)" if field else f"{wind:g}", mode, str(len(rs)),
            str(sum(r["decision"] == "land" for r in rs)), str(len(second)),
            f"{statistics.median(gaps):.0f}" if gaps else "-",
            f"{passed} of {len(second)}" if second else "-",
            str(sum(bool(r["crashed"]) for r in rs)),
            str(sum(r["final_phase"] == "stopped" for r in rs)))) + " |")
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dirs", nargs="+", help="campaign result directories")
    args = ap.parse_args(argv)
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "|".join("---" for _ in COLUMNS) + "|"]
    for d in args.dirs:
        path = pathlib.Path(d) / "results.jsonl"
        records = read_results(path)
        if any("window_times_s" not in r for r in records):
            print(f"{path}: records without window_times_s (flown before the field existed)",
                  file=sys.stderr)
            return 2
        lines += rows(pathlib.Path(d).name, records)
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
