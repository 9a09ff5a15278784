"""``crosswind plan``: print, export or plot a landing pattern (CASE 0/1/2, section 4.2).

Exit status: 0 on success, 2 for a bad option, a bad configuration or an infeasible pattern
(the message names the option or file, the field, the value and the rule, or the radius
constraint that failed; options, --plot's format and directory included, are checked before
anything is printed), 1 when the plot could not be written (an existing file is kept).
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import sys
from typing import Any

from crosswind.atomicfile import atomic_savefig, figure_target_problem
from crosswind.guidance.geometry import GuidanceError
from crosswind.guidance.landing.pattern import (
    DEFAULT_ACCEPTANCE_M,
    Bound,
    LandingPattern,
    PatternMode,
    build_pattern,
)
from crosswind.guidance.landing.sample import sample_pattern
from crosswind.guidance.landing.spec import AircraftLimits
from crosswind.service.cli import write_plot
from crosswind.service.landing_config import (
    LandingConfigError,
    load_aircraft_limits,
    load_landing_spec,
)

EXIT_BAD_CONFIG = 2


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", required=True, type=pathlib.Path,
                        help="landing pattern YAML (e.g. config/landing/paper_table6.yaml)")
    parser.add_argument("--aircraft", type=pathlib.Path, default=None,
                        help="aircraft limits YAML (default: built-in limits, the values of "
                             "config/aircraft.yaml)")
    parser.add_argument("--mode", choices=[m.value for m in PatternMode], default="auto",
                        help="straight (CASE 0), helix (CASE 1), ll (CASE 2) or auto")
    parser.add_argument("--radius", type=float, default=None, metavar="R",
                        help="turn radius in metres (default: the smallest feasible)")
    parser.add_argument("--acceptance", type=float, default=DEFAULT_ACCEPTANCE_M, metavar="B",
                        help="CASE 0/1 waypoint acceptance distance in metres")
    parser.add_argument("--json", action="store_true", help="print a machine-readable form")
    parser.add_argument("--plot", type=pathlib.Path, default=None, metavar="OUT.png",
                        help="draw the 2D track and the altitude profile (the format is the "
                             "suffix's: .png, .svg, .pdf, ...; .png is added without one)")


def _finite(x: float) -> float | None:
    return x if math.isfinite(x) else None


def _bound(b: Bound) -> dict[str, Any]:
    return {"value_m": _finite(b.value_m), "label": b.label, "strict": b.strict}


def pattern_as_dict(p: LandingPattern) -> dict[str, Any]:
    """The JSON form of a pattern (angles in degrees, lengths in metres, NED about the origin)."""
    s = p.spec
    return {
        "name": s.name,
        "case": int(p.case),
        "case_name": p.case.name.lower(),
        "radius_m": p.radius_m,
        "r_min": {"radius_m": p.min_radius.radius_m, "eq12_m": p.min_radius.eq12_m,
                  "ground_speed_mps": p.min_radius.ground_speed_mps,
                  "bank_deg": math.degrees(p.min_radius.bank_rad),
                  "floor_m": p.min_radius.floor_m},
        "ranges": [{"case": int(r.case), "low": _bound(r.low), "high": _bound(r.high),
                    "feasible": r.feasible,
                    "reason": None if r.feasible else r.why_infeasible(),
                    "lower": [_bound(b) for b in r.lower],
                    "upper": [_bound(b) for b in r.upper]} for r in p.ranges],
        "glide_deg": {"approach": math.degrees(s.gamma_app_rad),
                      "short_approach": math.degrees(s.gamma_sapp_rad),
                      "flare_eq22": math.degrees(p.flare.gamma_rad),
                      "flare_reference_eta": math.degrees(p.flare.eta_rad)},
        "touchdown_ned": list(p.flare.touchdown_ned),
        "gate_leg": p.legs[p.gate_index].name,
        "length_m": p.length_m,
        "legs": [{"name": g.name, "kind": g.kind, "start_ned": list(g.start),
                  "end_ned": list(g.end), "length_m": g.length_m, "radius_m": g.radius_m,
                  "airspeed_mps": g.airspeed_mps,
                  "course_start_deg": math.degrees(g.course_start) % 360.0,
                  "course_end_deg": math.degrees(g.course_end) % 360.0}
                 for g in p.segments],
    }


def plot_pattern(p: LandingPattern, out: pathlib.Path) -> pathlib.Path:
    """2D track (east right, north up) and altitude profile along the path, to a PNG (or the
    format of ``out``'s suffix); the path written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pts = sample_pattern(p, 2.0)
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 5))
    ax1.plot([q.east for q in pts], [q.north for q in pts], "b-", lw=1.2, label="path")
    rw = p.spec.runway
    c, s = math.cos(rw.heading_rad), math.sin(rw.heading_rad)
    hw = 0.5 * rw.width_m
    corners = [(0.0, -hw), (rw.length_m, -hw), (rw.length_m, hw), (0.0, hw), (0.0, -hw)]
    ax1.plot([rw.threshold_ne[1] + a * s + r * c for a, r in corners],
             [rw.threshold_ne[0] + a * c - r * s for a, r in corners], "k-", lw=0.8,
             label="runway")
    for w in p.spec.waypoints:
        ax1.plot(w.position_ned[1], w.position_ned[0], "ro", ms=3)
        ax1.annotate(w.name, (w.position_ned[1], w.position_ned[0]), textcoords="offset points",
                     xytext=(4, 4))
    ax1.set_xlabel("east (m)")
    ax1.set_ylabel("north (m)")
    ax1.set_aspect("equal")
    ax1.set_title(f"{p.spec.name}: CASE {int(p.case)}"
                  + ("" if p.radius_m is None else f", R = {p.radius_m:.1f} m"))
    ax1.legend(loc="best")
    ax2.plot([q.distance_m for q in pts], [q.altitude_m for q in pts], "b-")
    ax2.set_xlabel("distance flown from A (m)")
    ax2.set_ylabel("height above the runway (m)")
    ax2.grid(True)
    fig.tight_layout()
    try:
        return atomic_savefig(fig, out, dpi=100)  # a failed write keeps the old file
    finally:
        plt.close(fig)


def _option_problem(args: argparse.Namespace) -> str | None:
    """A bad --radius, --acceptance or --plot, found before anything is planned or printed."""
    for option, value in (("--radius", args.radius), ("--acceptance", args.acceptance)):
        if value is not None and not (math.isfinite(value) and value > 0):
            return f"{option}: {value!r}: must be a finite number > 0 (metres)"
    if args.plot is not None:
        problem = figure_target_problem(args.plot)
        if problem is not None:
            return f"--plot: {problem}"
    return None


def run(args: argparse.Namespace) -> int:
    problem = _option_problem(args)
    if problem is not None:
        print(f"crosswind plan: {problem}", file=sys.stderr)
        return EXIT_BAD_CONFIG
    try:
        spec = load_landing_spec(args.config)
        limits = (load_aircraft_limits(args.aircraft) if args.aircraft is not None
                  else AircraftLimits())
    except LandingConfigError as exc:
        print(f"crosswind plan: {exc}", file=sys.stderr)
        return EXIT_BAD_CONFIG
    try:
        pattern = build_pattern(spec, limits, PatternMode(args.mode), args.radius,
                                acceptance_radius_m=args.acceptance)
    except GuidanceError as exc:
        print(f"crosswind plan: {args.config}: {exc}", file=sys.stderr)
        return EXIT_BAD_CONFIG
    if args.json:
        print(json.dumps(pattern_as_dict(pattern), indent=2))
    else:
        print(pattern.summary())
    if args.plot is not None:
        return write_plot("crosswind plan", lambda: plot_pattern(pattern, args.plot), args.plot,
                          not args.json)
    return 0
