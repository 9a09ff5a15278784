"""Before/after table of two sets of campaign results on the same draws (issue #7), as
markdown. Usage: python scripts/compare_campaigns.py --before DIR [DIR...] --after DIR [DIR...]
[--runs N]

Cells are matched by (field, crosswind, mode); only cells present on both sides are shown.
Each rate is "before -> after" in percent of the cell's runs. ``--runs N`` keeps only each
cell's first N draws (index < N) on both sides, so a short screening compares with a full
campaign on the same draws.
"""

from __future__ import annotations

import argparse
import pathlib
import sys

from crosswind.sim.campaign import read_results
from crosswind.sim.campaign_summary import RATES, Cell, summarise


def _cells(dirs: list[str], runs: int | None = None) -> dict[tuple[bool, float, str], Cell]:
    records = [r for d in dirs for r in read_results(pathlib.Path(d) / "results.jsonl")
               if runs is None or r["index"] < runs]
    return {(c.field, c.crosswind_mps, c.mode): c for c in summarise(records)}


def table(before: dict[tuple[bool, float, str], Cell],
          after: dict[tuple[bool, float, str], Cell]) -> str:
    cols = ("crosswind m/s", "mode", "runs", "window pass", "go-around",
            "early go-around (forecast)", "balked after G", "crash", "landed and stopped")
    rows = ["| " + " | ".join(cols) + " |", "|" + "|".join("---" for _ in cols) + "|"]
    for key in sorted(set(before) & set(after)):
        b, a = before[key], after[key]
        wind = f"{key[1]:g} (field)" if key[0] else f"{key[1]:g}"
        rates = [f"{100 * getattr(b, k).value:.1f} -> {100 * getattr(a, k).value:.1f}"
                 for k in RATES]
        rows.append("| " + " | ".join((wind, key[2], f"{b.runs} / {a.runs}", *rates)) + " |")
    return "\n".join(rows) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", nargs="+", required=True, metavar="DIR")
    parser.add_argument("--after", nargs="+", required=True, metavar="DIR")
    parser.add_argument("--runs", type=int, metavar="N",
                        help="only each cell's first N draws on both sides")
    args = parser.parse_args(argv)
    if args.runs is not None and args.runs < 1:
        parser.error(f"--runs: must be >= 1, got {args.runs}")
    print(table(_cells(args.before, args.runs), _cells(args.after, args.runs)), end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
