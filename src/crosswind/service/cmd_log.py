"""``crosswind log``: what each engagement of a flight did, from the daemon's decision logs.

Give it decision logs (state_dir/logs/decisions-*.jsonl) or the logs directory itself: one
summary per engagement (flight_log.py), as text or ``--json``, and ``--plot`` draws the track,
cross-track, height and airspeed against what was commanded.

Exit status: 0 on success (a log with no engagement too: the daemon may never have been
engaged); 2 for a bad option, a missing file or a line that is not a decision record (the
message names the file, the line and the field); 1 when the plot could not be written (an
existing file is kept).
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys

from crosswind.atomicfile import atomic_savefig, figure_target_problem
from crosswind.service.cli import write_plot
from crosswind.service.decision_log import GLOB
from crosswind.service.flight_log import (
    Engagement,
    FlightLogError,
    engagements,
    format_summary,
    summary,
)

EXIT_BAD_INPUT = 2


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("logs", nargs="+", type=pathlib.Path, metavar="LOG",
                        help="decision log(s) decisions-*.jsonl, or a directory holding them "
                             "(state_dir/logs: every one, oldest first)")
    parser.add_argument("--json", action="store_true",
                        help="print the summaries as one JSON list")
    parser.add_argument("--plot", type=pathlib.Path, default=None, metavar="OUT.png",
                        help="draw track, cross-track, height and airspeed (the format is the "
                             "suffix's; .png is added without one)")
    parser.add_argument("--engagement", type=int, default=None, metavar="N",
                        help="only engagement N (1-based, as numbered in the summary)")


def _files(paths: list[pathlib.Path]) -> list[pathlib.Path]:
    out: list[pathlib.Path] = []
    for p in paths:
        if p.is_dir():
            found = sorted(p.glob(GLOB))
            if not found:
                raise FlightLogError(f"{p}: no decision log ({GLOB}) in this directory")
            out += found
        elif p.is_file():
            out.append(p)
        else:
            raise FlightLogError(f"{p}: no such file or directory")
    return out


def plot_engagements(chosen: list[tuple[int, Engagement]], out: pathlib.Path) -> pathlib.Path:
    """Track (east right, north up), cross-track, height and airspeed against time from each
    engagement's start, commanded values dashed, window checks marked; the path written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(13, 8))
    track, xtrack, height, speed = axes.flat
    for n, e in chosen:
        r, t0 = e.records, e.start_s
        t = [float(x["t"]) - t0 for x in r]
        line = track.plot([x["e"] for x in r], [x["n"] for x in r], lw=1.0,
                          label=f"engagement {n}")[0]
        colour = line.get_color()
        for point, marker in ((e.touchdown, "v"), (e.stop, "s")):
            if point is not None:
                track.plot(point["e"], point["n"], marker, color=colour)
        xtrack.plot(t, [x["xtrack"] for x in r], color=colour, lw=1.0)
        height.plot(t, [x["h"] for x in r], color=colour, lw=1.0)
        height.plot(t, [x.get("cmd_alt") for x in r], "--", color=colour, lw=0.8)
        speed.plot(t, [x["airspeed"] for x in r], color=colour, lw=1.0)
        speed.plot(t, [x.get("cmd_airspeed") for x in r], "--", color=colour, lw=0.8)
        for w in e.windows:
            xtrack.plot(w.t - t0, w.lateral_m, "o" if w.passed else "x", color=colour)
    track.set(xlabel="east (m)", ylabel="north (m)", title="track (v touchdown, s stop)")
    track.set_aspect("equal", adjustable="datalim")
    track.legend(loc="best")
    xtrack.set(xlabel="time from engagement (s)", ylabel="cross-track (m)",
               title="cross-track (o window met, x missed)")
    height.set(xlabel="time from engagement (s)", ylabel="height above runway (m)",
               title="height (dashed: commanded)")
    speed.set(xlabel="time from engagement (s)", ylabel="airspeed (m/s)",
              title="airspeed (dashed: commanded)")
    for ax in (xtrack, height, speed):
        ax.grid(True)
    fig.tight_layout()
    try:
        return atomic_savefig(fig, out, dpi=100)
    finally:
        plt.close(fig)


def run(args: argparse.Namespace) -> int:
    def fail(problem: str) -> int:
        print(f"crosswind log: {problem}", file=sys.stderr)
        return EXIT_BAD_INPUT

    if args.plot is not None and (problem := figure_target_problem(args.plot)) is not None:
        return fail(f"--plot: {problem}")
    if args.engagement is not None and args.engagement < 1:
        return fail(f"--engagement: {args.engagement}: must be >= 1")
    warnings: list[str] = []
    try:
        found = engagements(_files(args.logs), warnings)
    except FlightLogError as exc:
        return fail(str(exc))
    for w in warnings:
        print(f"crosswind log: warning: {w}", file=sys.stderr)
    chosen = list(enumerate(found, 1))
    if args.engagement is not None:
        if args.engagement > len(found):
            return fail(f"--engagement: {args.engagement}: the logs hold {len(found)} "
                        "engagement(s)")
        chosen = [chosen[args.engagement - 1]]
    if args.json:
        print(json.dumps([{"engagement": n, **summary(e)} for n, e in chosen], indent=2))
    elif not chosen:
        print("no engagement in these logs (the daemon never commanded)")
    else:
        print("\n\n".join(format_summary(n, e) for n, e in chosen))
    if args.plot is not None and chosen:
        return write_plot("crosswind log", lambda: plot_engagements(chosen, args.plot),
                          args.plot, not args.json)
    return 0
