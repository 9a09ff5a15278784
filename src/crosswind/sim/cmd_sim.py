"""``crosswind sim SCENARIO.yaml``: one closed-loop flight in process, then the landing report.

Exit status 0 when the flight ran (a go-around or a crash is a result, not an error), 2 when
the scenario file or an option is unusable (the message names the file or option, the field,
the value and why; a --plot directory that cannot be written is found before flying), 1 when
writing a plot failed.
"""

from __future__ import annotations

import argparse
import pathlib
import sys

from crosswind.sim.scenario import MODES, ScenarioError, load_scenario


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", help="scenario YAML (config/scenarios/*.yaml)")
    parser.add_argument("--json", action="store_true", help="print the report as JSON")
    parser.add_argument("--plot", metavar="DIR", help="write track/profile/lateral PNGs here")
    parser.add_argument("--mode", choices=MODES, help="override the scenario's pattern mode")
    parser.add_argument("--seed", type=int, help="override the scenario's seed")


def run(args: argparse.Namespace) -> int:
    from crosswind.sim.report import build_report, format_text, to_json
    from crosswind.sim.runner import run_scenario

    if args.plot:
        from crosswind.atomicfile import output_dir_problem

        problem = output_dir_problem(pathlib.Path(args.plot))  # before flying, not after
        if problem is not None:
            print(f"crosswind sim: --plot: {args.plot!r}: {problem}", file=sys.stderr)
            return 2
    try:
        scenario = load_scenario(args.scenario).with_overrides(mode=args.mode, seed=args.seed)
        flight = run_scenario(scenario)
    except ScenarioError as exc:
        print(f"crosswind sim: {exc}", file=sys.stderr)
        return 2
    report = build_report(flight)
    print(to_json(report) if args.json else format_text(report))
    if args.plot:
        from crosswind.sim.plots import write_plots

        try:
            paths = write_plots(flight, args.plot)
        except OSError as exc:
            print(f"crosswind sim: cannot write {exc.filename}: {exc.strerror or exc}",
                  file=sys.stderr)
            return 1
        print("plots: " + " ".join(str(p) for p in paths), file=sys.stderr if args.json
              else sys.stdout)
    return 0
