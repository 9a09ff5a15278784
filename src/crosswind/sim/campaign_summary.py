"""Campaign tables and plots: per mode and crosswind, the rates with Wilson 95 % intervals.

Rates per cell (mode x crosswind condition), each over the runs of that cell:

- window pass: the FIRST check at G was met (paper section 2 window, on the estimate, as the
  controller decides); a run that never reaches G counts as not passed;
- go-around: the run went around at least once;
- crash: the plant reported a crash.

Wilson score interval (Wilson 1927), z = 1.96: centre (p + z^2 / 2n) / (1 + z^2 / n),
half-width z / (1 + z^2 / n) sqrt(p (1 - p) / n + z^2 / 4n^2). Unlike p +- z sqrt(p(1-p)/n) it
stays inside [0, 1] and is not zero-width at 0 or n successes, which matters for 20-run cells.
"""

from __future__ import annotations

import csv
import io
import math
import pathlib
import statistics
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from crosswind.atomicfile import atomic_savefig, atomic_write_text

Z95 = 1.959963984540054


def wilson(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval (low, high) of a binomial proportion successes / n."""
    if n <= 0:
        raise ValueError(f"n: {n}: must be >= 1")
    if not 0 <= successes <= n:
        raise ValueError(f"successes: {successes}: must be within [0, n = {n}]")
    p = successes / n
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2.0 * n)) / denom
    half = z / denom * math.sqrt(p * (1.0 - p) / n + z2 / (4.0 * n * n))
    # The bounds contain p exactly; rounding must not put 1 (or 0) outside its own interval.
    return min(p, max(0.0, centre - half)), max(p, min(1.0, centre + half))


@dataclass(frozen=True)
class Rate:
    count: int
    n: int

    @property
    def value(self) -> float:
        return self.count / self.n

    @property
    def interval(self) -> tuple[float, float]:
        return wilson(self.count, self.n)

    def text(self) -> str:
        lo, hi = self.interval
        return f"{100 * self.value:.0f} % [{100 * lo:.0f}, {100 * hi:.0f}]"


@dataclass(frozen=True)
class Cell:
    """One mode at one crosswind condition."""

    mode: str
    crosswind_mps: float
    field: bool
    runs: int
    passed: Rate
    go_around: Rate
    early: Rate  # went around (or handed back) before G on the window forecast: CW_WIN_PREDICT
    balked: Rate  # went around (or handed back) between G and touchdown: CW_BALK_ROLL
    crash: Rate
    landed: Rate  # stopped on the runway, no crash
    median_abs_lateral_m: float  # truth at the first window, runs that reached G
    median_abs_height_m: float
    median_abs_airspeed_mps: float
    mean_saturated_share: float  # saturated / airborne time
    median_wall_s: float


def _median_abs(values: Sequence[float | None]) -> float:
    xs = [abs(v) for v in values if v is not None]
    return statistics.median(xs) if xs else math.nan


def summarise(records: Sequence[dict[str, Any]]) -> list[Cell]:
    """One Cell per (field, crosswind, mode), ordered field last, then by crosswind, mode."""
    groups: dict[tuple[bool, float, str], list[dict[str, Any]]] = {}
    for r in records:
        groups.setdefault((bool(r["field"]), float(r["crosswind_mps"]), str(r["mode"])),
                          []).append(r)
    cells = []
    for (field, wind, mode), rs in sorted(groups.items()):
        n = len(rs)
        truth = [r["window"]["truth"] for r in rs if r["window"] is not None]
        shares = [r["saturated_s"] / r["airborne_s"] for r in rs if r["airborne_s"]]
        cells.append(Cell(
            mode=mode, crosswind_mps=wind, field=field, runs=n,
            passed=Rate(sum(r["decision"] == "land" for r in rs), n),
            go_around=Rate(sum(r["go_arounds"] > 0 for r in rs), n),
            # Records from before the forecast was counted have no "early": it was off in all.
            early=Rate(sum(r.get("early", 0) > 0 for r in rs), n),
            # Records from before the balk existed have no "balked": none balked then.
            balked=Rate(sum(r.get("balked", 0) > 0 for r in rs), n),
            crash=Rate(sum(bool(r["crashed"]) for r in rs), n),
            landed=Rate(sum(_landed(r) for r in rs), n),
            median_abs_lateral_m=_median_abs([t["lateral_m"] for t in truth]),
            median_abs_height_m=_median_abs([t["height_m"] for t in truth]),
            median_abs_airspeed_mps=_median_abs([t["airspeed_mps"] for t in truth]),
            mean_saturated_share=statistics.fmean(shares) if shares else math.nan,
            median_wall_s=statistics.median(float(r["wall_s"]) for r in rs),
        ))
    return cells


def _landed(r: dict[str, Any]) -> bool:
    stop = r.get("stop")
    return not r["crashed"] and isinstance(stop, dict) and bool(stop.get("on_runway"))


def _condition(c: Cell) -> str:
    return f"{c.crosswind_mps:g} (field)" if c.field else f"{c.crosswind_mps:g}"


def _num(v: float, fmt: str) -> str:
    return "-" if not math.isfinite(v) else format(v, fmt)


RATES = ("passed", "go_around", "early", "balked", "crash", "landed")
"""The Cell's rates in table order (markdown, CSV and scripts/compare_campaigns.py)."""

COLUMNS = ("crosswind m/s", "mode", "runs", "window pass", "go-around",
           "early go-around (forecast)", "balked after G",
           "crash", "landed and stopped",
           "median abs lateral at G m", "median abs height at G m",
           "median abs airspeed at G m/s", "diff. throttle saturated")


def markdown_table(cells: Sequence[Cell]) -> str:
    """The table of docs/campaigns.md: rates with their 95 % intervals in brackets."""
    rows = ["| " + " | ".join(COLUMNS) + " |", "|" + "|".join("---" for _ in COLUMNS) + "|"]
    for c in cells:
        rows.append("| " + " | ".join((
            _condition(c), c.mode, str(c.runs), *(getattr(c, k).text() for k in RATES),
            _num(c.median_abs_lateral_m, ".1f"),
            _num(c.median_abs_height_m, ".1f"), _num(c.median_abs_airspeed_mps, ".1f"),
            _num(100 * c.mean_saturated_share, ".0f") + " %",
        )) + " |")
    return "\n".join(rows) + "\n"


def csv_table(cells: Sequence[Cell]) -> str:
    """The same cells as CSV, rates and interval bounds as fractions."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["crosswind_mps", "field", "mode", "runs",
                *(f"{'pass' if k == 'passed' else k}{s}" for k in RATES
                  for s in ("", "_lo", "_hi")),
                "median_abs_lateral_m", "median_abs_height_m", "median_abs_airspeed_mps",
                "mean_saturated_share", "median_wall_s"])
    for c in cells:
        rates = []
        for r in (getattr(c, k) for k in RATES):
            lo, hi = r.interval
            rates += [f"{r.value:.4f}", f"{lo:.4f}", f"{hi:.4f}"]
        w.writerow([f"{c.crosswind_mps:g}", int(c.field), c.mode, c.runs, *rates,
                    *(f"{v:.3f}" if math.isfinite(v) else "" for v in (
                        c.median_abs_lateral_m, c.median_abs_height_m,
                        c.median_abs_airspeed_mps, c.mean_saturated_share, c.median_wall_s))])
    return buf.getvalue()


def plot_rates(cells: Sequence[Cell], path: pathlib.Path) -> pathlib.Path:
    """Pass, go-around, crash and landed rate against crosswind, one line per mode, Wilson bars."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 4, figsize=(14, 3.6), sharey=True)
    modes = sorted({c.mode for c in cells})
    for ax, (title, attr) in zip(axes, (("window met at G", "passed"),
                                        ("go-around", "go_around"), ("crash", "crash"),
                                        ("landed and stopped", "landed")),
                                 strict=True):
        for k, mode in enumerate(modes):
            cs = [c for c in cells if c.mode == mode]
            # A small horizontal offset per mode keeps overlapping error bars readable.
            x = [c.crosswind_mps + 0.06 * (k - (len(modes) - 1) / 2) for c in cs]
            rates = [getattr(c, attr) for c in cs]
            y = [r.value for r in rates]
            lo = [max(0.0, r.value - r.interval[0]) for r in rates]
            hi = [max(0.0, r.interval[1] - r.value) for r in rates]
            ax.errorbar(x, y, yerr=[lo, hi], marker="o", ms=4, capsize=3, lw=1.0, label=mode)
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("crosswind (m/s)")
        ax.set_ylim(-0.05, 1.05)
        ax.grid(True, lw=0.3)
    axes[0].set_ylabel("rate (Wilson 95 % interval)")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    try:
        return atomic_savefig(fig, path, dpi=80)  # a failed write keeps the old plot
    finally:
        plt.close(fig)


def write_summary(records: Sequence[dict[str, Any]],
                  out_dir: str | pathlib.Path) -> list[pathlib.Path]:
    """summary.md, summary.csv and rates.png into ``out_dir``; their paths. Each is replaced
    atomically: a failed write (OSError) leaves the file it would have replaced."""
    d = pathlib.Path(out_dir)
    cells = summarise(records)
    atomic_write_text(d / "summary.md", markdown_table(cells), new_mode=None)
    atomic_write_text(d / "summary.csv", csv_table(cells), new_mode=None)
    return [d / "summary.md", d / "summary.csv", plot_rates(cells, d / "rates.png")]


# --- docs/campaigns.md ---------------------------------------------------------------------------


def doc_section(name: str, command: str, cells: Sequence[Cell], plot: str) -> str:
    """One campaign's measured section of docs/campaigns.md (between its markers)."""
    runs = sum(c.runs for c in cells)
    per_cell = sorted({c.runs for c in cells})
    wall = statistics.median(c.median_wall_s for c in cells) if cells else math.nan
    return "\n".join([
        f"<!-- BEGIN campaign {name} (generated by crosswind campaign --doc) -->",
        f"### {name}", "",
        f"`{command}`", "",
        f"{runs} runs, {'/'.join(map(str, per_cell))} per mode and crosswind; median wall time "
        f"{_num(wall, '.2f')} s per run (one process). Rates with Wilson 95 % intervals in "
        "brackets.", "",
        markdown_table(cells).rstrip(), "",
        f"![{name}]({plot})",
        f"<!-- END campaign {name} -->",
    ])


def update_doc(doc: pathlib.Path, name: str, section: str) -> None:
    """Replace campaign ``name``'s section of ``doc`` (or append it); the rest is kept, and
    all of it if the write fails (the file is replaced atomically)."""
    text = doc.read_text() if doc.exists() else "# Landing campaigns\n"
    begin, end = f"<!-- BEGIN campaign {name} ", f"<!-- END campaign {name} -->"
    if begin in text and end in text:
        a = text.index(begin)
        b = text.index(end) + len(end)
        text = text[:a] + section + text[b:]
    else:
        text = text.rstrip() + "\n\n" + section + "\n"
    atomic_write_text(doc, text, new_mode=None)


__all__ = ["Cell", "Rate", "csv_table", "doc_section", "markdown_table", "plot_rates",
           "summarise", "update_doc", "wilson", "write_summary"]
