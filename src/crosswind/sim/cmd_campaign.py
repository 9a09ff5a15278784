"""``crosswind campaign``: a Monte Carlo landing campaign in process (campaign.py), then its
table (markdown and CSV) and plot (campaign_summary.py) in --out.

Exit 0 when the campaign ran (go-arounds and crashes are results), 2 on a bad option or an
--out that does not fit (the message says which and why), 130 when interrupted (the finished
runs are kept: continue with --resume).
"""

from __future__ import annotations

import argparse
import pathlib
import sys
from typing import TYPE_CHECKING, Any

from crosswind.sim.scenario import MODES

if TYPE_CHECKING:
    from crosswind.sim.campaign import CampaignSpec


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--runs", type=int, default=20, help="runs per mode and crosswind (20)")
    parser.add_argument("--modes", default="straight,helix,ll",
                        help=f"comma list of {', '.join(MODES)} (straight,helix,ll)")
    parser.add_argument("--crosswind", default=None, metavar="SPEC",
                        help="m/s: start:stop:step (stop included), a speed or a comma list "
                             "(0:6:1; 5.5 with --field)")
    parser.add_argument("--workers", type=int, default=1, help="worker processes (1)")
    parser.add_argument("--out", default="out/campaign", help="results directory "
                        "(out/campaign)")
    parser.add_argument("--resume", action="store_true",
                        help="continue the campaign in --out, skipping the runs it holds")
    parser.add_argument("--field", action="store_true",
                        help="the Gansu field condition: 3,840 m site, 15 m/s command airspeed "
                             "(config/scenarios/field_5p5ms.yaml)")
    parser.add_argument("--seed", type=int, default=0, help="master seed (0)")
    parser.add_argument("--duration", type=float, default=None, metavar="S",
                        help="simulated seconds per run (210; the field scenario's 400 with "
                             "--field)")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="a CW_* parameter for every run, e.g. --set CW_BALK_ROLL=4 "
                             "(repeatable; recorded in the campaign's settings)")
    parser.add_argument("--plant", action="append", default=[], metavar="KEY=VALUE",
                        help="a plant configuration value for every run, a dotted key into "
                             "config/sitl, e.g. --plant wind.turbulence_scale.p=0 or --plant "
                             "autopilot.params.DIFF_THR_MAX=0.4 (repeatable; recorded; a "
                             "sensitivity study, not the aircraft)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--doc", metavar="MD", default=None,
                        help="also (re)write this campaign's section of a markdown file "
                             "(docs/campaigns.md), its plot beside it under figures/")


def run(args: argparse.Namespace) -> int:
    from crosswind.sim.campaign import (
        FIELD_CROSSWIND_MPS,
        CampaignError,
        CampaignSpec,
        run_campaign,
    )
    from crosswind.sim.campaign_options import parse_crosswinds, parse_parameters, parse_plant
    from crosswind.sim.campaign_summary import markdown_table, summarise, write_summary
    from crosswind.sim.scenario import ScenarioError

    try:
        if args.doc:
            _check_doc(pathlib.Path(args.doc))  # before the campaign, not after hours of it
        if args.crosswind is None:
            winds = (FIELD_CROSSWIND_MPS,) if args.field else parse_crosswinds("0:6:1")
        else:
            winds = parse_crosswinds(args.crosswind)
        spec = CampaignSpec(
            modes=tuple(m.strip() for m in args.modes.split(",") if m.strip()),
            crosswinds_mps=winds, runs=args.runs, seed=args.seed, field=args.field,
            duration_s=args.duration, parameters=parse_parameters(args.set),
            plant=parse_plant(args.plant))
        records = run_campaign(spec, args.out, workers=args.workers, resume=args.resume,
                               quiet=args.quiet)
    except (CampaignError, ScenarioError) as exc:
        print(f"crosswind campaign: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"\ncrosswind campaign: interrupted; finished runs are in {args.out}: "
              "continue with --resume", file=sys.stderr)
        return 130
    print(markdown_table(summarise(records)), end="")
    try:
        paths = write_summary(records, args.out)
        if args.doc:
            paths.append(_document(args, spec, records, paths[-1]))
    except OSError as exc:
        # Each output is replaced atomically: the one that failed is as it was before.
        print(f"crosswind campaign: cannot write {exc.filename}: {exc.strerror or exc}; the "
              f"runs are kept in {args.out}: run again with --resume to write the summary",
              file=sys.stderr)
        return 1
    print("wrote " + " ".join(str(p) for p in paths), file=sys.stderr)
    return 0


def _command(args: argparse.Namespace, spec: CampaignSpec) -> str:
    """The command line that regenerates this campaign (worker count included: it changes
    the wall time, not the records)."""
    winds = args.crosswind if args.crosswind is not None else (
        None if spec.field else "0:6:1")
    parts = ["crosswind campaign", f"--runs {spec.runs}", f"--modes {','.join(spec.modes)}"]
    parts += [f"--crosswind {winds}"] if winds else []
    parts += ["--field"] if spec.field else []
    parts += [f"--duration {spec.duration_s:g}"] if spec.duration_s is not None else []
    parts += [f"--set {k}={v:g}" for k, v in spec.parameters]
    parts += [f"--plant {k}={str(v).lower() if isinstance(v, bool) else format(v, 'g')}"
              for k, v in spec.plant]
    parts += [f"--seed {spec.seed}", f"--workers {args.workers}", f"--out {args.out}",
              f"--doc {args.doc}"]
    return " ".join(parts)


def _check_doc(doc: pathlib.Path) -> None:
    """--doc must be a readable text file (or not exist yet) in a directory that can hold it
    and figures/."""
    from crosswind.atomicfile import output_dir_problem
    from crosswind.sim.campaign import CampaignError

    if doc.is_dir():
        raise CampaignError(f"--doc: {str(doc)!r}: is a directory, not a markdown file")
    if doc.exists():
        try:
            doc.read_text()
        except (OSError, UnicodeDecodeError) as exc:
            why = exc.strerror if isinstance(exc, OSError) else f"not UTF-8 text ({exc.reason})"
            raise CampaignError(f"--doc: {str(doc)!r}: cannot read: {why}") from None
    for d in (doc.parent, doc.parent / "figures"):
        problem = output_dir_problem(d)
        if problem is not None:
            raise CampaignError(f"--doc: {str(doc)!r}: {d}: {problem}")


def _document(args: argparse.Namespace, spec: CampaignSpec, records: list[dict[str, Any]],
              plot: pathlib.Path) -> pathlib.Path:
    from crosswind.atomicfile import atomic_write_bytes
    from crosswind.sim.campaign_summary import doc_section, summarise, update_doc

    doc = pathlib.Path(args.doc)
    name = pathlib.Path(args.out).name
    figure = doc.parent / "figures" / f"{name}.png"
    atomic_write_bytes(figure, plot.read_bytes(), new_mode=None)
    section = doc_section(name, _command(args, spec), summarise(records),
                          str(figure.relative_to(doc.parent)))
    update_doc(doc, name, section)
    return doc
