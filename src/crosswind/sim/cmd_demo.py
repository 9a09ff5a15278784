"""``crosswind demo``: the SITL plant and the daemon as processes on loopback; land, report, plot.

Flies config/scenarios/demo_ll_3ms.yaml (the paper's Table 6 L-L landing in a 3 m/s crosswind)
unless --scenario says otherwise. Exit 0 when the flight ran, 2 on a bad scenario or option (an
--out that cannot be a directory included), 1 when the demo itself failed (a process did not
start or died; see the logs in --out) or its report or plots could not be written.
"""

from __future__ import annotations

import argparse
import pathlib
import sys

from crosswind.sim.scenario import MODES, ScenarioError, load_scenario

DEFAULT_SCENARIO = "config/scenarios/demo_ll_3ms.yaml"
REPO = pathlib.Path(__file__).resolve().parents[3]
DEFAULT_SPEEDUP = 10.0  # 165 s of flight in about 17 s of wall time


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", default=DEFAULT_SCENARIO,
                        help=f"scenario YAML (default {DEFAULT_SCENARIO})")
    parser.add_argument("--mode", choices=MODES, help="pattern mode (CW_PAT_MODE)")
    parser.add_argument("--wind", type=float, metavar="SPD", help="crosswind speed m/s")
    parser.add_argument("--seed", type=int, help="seed of the plant's wind and sensor noise")
    parser.add_argument("--speedup", type=float, default=DEFAULT_SPEEDUP,
                        help=f"simulated seconds per wall second (default {DEFAULT_SPEEDUP:g})")
    parser.add_argument("--out", default="out/demo", help="report, plots and logs (out/demo)")
    parser.add_argument("--json", action="store_true", help="print the report as JSON")


def run(args: argparse.Namespace) -> int:
    from crosswind.atomicfile import atomic_write_text, output_dir_problem
    from crosswind.sim.demo import DemoError, run_demo
    from crosswind.sim.plots import write_plots
    from crosswind.sim.report import build_report, format_text, to_json

    if not args.speedup > 0:
        print(f"crosswind demo: --speedup {args.speedup}: must be > 0", file=sys.stderr)
        return 2
    path = pathlib.Path(args.scenario)
    if args.scenario == DEFAULT_SCENARIO and not path.exists():
        path = REPO / DEFAULT_SCENARIO  # run from elsewhere than the repository root
    try:
        scenario = load_scenario(path).with_overrides(
            mode=args.mode, seed=args.seed, wind_mps=args.wind)
    except ScenarioError as exc:
        print(f"crosswind demo: {exc}", file=sys.stderr)
        return 2
    out = pathlib.Path(args.out)
    problem = output_dir_problem(out)  # before two processes and a flight, not after
    if problem is not None:
        print(f"crosswind demo: --out: {args.out!r}: {problem}", file=sys.stderr)
        return 2
    info = sys.stderr if args.json else sys.stdout
    print(f"crosswind demo: {scenario.name}, mode {scenario.mode.value}, wind "
          f"{scenario.wind.speed_mps:g} m/s from {scenario.wind.direction_from_deg:g} deg, "
          f"speed-up {args.speedup:g}", file=info, flush=True)
    try:
        result = run_demo(scenario, speedup=args.speedup, out_dir=out,
                          progress=lambda line: print(line, file=info, flush=True))
    except ScenarioError as exc:
        print(f"crosswind demo: {exc}", file=sys.stderr)
        return 2
    except DemoError as exc:
        print(f"crosswind demo: {exc} (logs in {out})", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("crosswind demo: interrupted; both processes stopped", file=sys.stderr)
        return 130
    if not len(result.flight):
        print(f"crosswind demo: the daemon never engaged (logs in {out})", file=sys.stderr)
        return 1
    report = build_report(result.flight)
    text = format_text(report)
    print(to_json(report) if args.json else text)
    try:  # each replaced atomically: a failed write keeps the file it would have replaced
        atomic_write_text(out / "report.txt", text + "\n", new_mode=None)
        atomic_write_text(out / "report.json", to_json(report) + "\n", new_mode=None)
        paths = write_plots(result.flight, out)
    except OSError as exc:
        print(f"crosswind demo: cannot write {exc.filename}: {exc.strerror or exc}",
              file=sys.stderr)
        return 1
    print(f"demo took {result.wall_s:.1f} s; plots: " + " ".join(str(p) for p in paths),
          file=info)
    return 0
