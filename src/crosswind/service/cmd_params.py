"""``crosswind params``: export, import and document crosswind's MAVLink parameters (CW_*).

- ``export``: the values the daemon would start with (defaults from the configuration files,
  overlaid with the persisted store ``state_dir/params.json``) as a Mission Planner ``.param``
  or a QGroundControl ``.params`` file.
- ``import``: read either format (detected from the content), check EVERY row against the
  schema (unknown id, out of range, not a number, malformed row, duplicate), then try a landing
  plan with the resulting values. Any problem: one message per problem (file, line, parameter,
  value, rule), exit status 2 and nothing written. Otherwise the store is written atomically.
- ``doc``: the generated parameter / configuration reference (service/docgen.py).

A running daemon reads the store only when it starts and rewrites it on every PARAM_SET, so an
import while it runs is lost at the next ground-station change. The rule: stop the daemon,
import, start it; or upload over MAVLink while it runs. The daemon holds no lock on the store,
so this command cannot detect a running daemon and does not try.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import pathlib
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from crosswind.guidance.geometry import GuidanceError
from crosswind.mavlink.param_files import (
    format_mp_param,
    format_qgc_params,
    parse_mp_param,
    parse_qgc_params,
)
from crosswind.mavlink.params import (
    ParamSpec,
    ParamStore,
    ParamStoreCorrupt,
    ParamStoreError,
    accept_stored,
    float32,
)
from crosswind.service import param_schema as ps
from crosswind.service.config import ConfigError, DaemonConfig, load_config
from crosswind.service.landing_mission import landing_for
from crosswind.service.landing_source import LandingFileError, LoadedLanding

EXIT_OK = 0
EXIT_REJECTED = 2
STORE_NAME = "params.json"  # the daemon's ParamStore file inside state_dir
_QGC_FIELDS = 5


class ParamsCommandError(Exception):
    """Configuration or file problems that stop the command; one line per problem."""

    def __init__(self, problems: Sequence[str]) -> None:
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


# -- loading the daemon's view -----------------------------------------------------------------


@dataclass(frozen=True)
class ParamContext:
    """What the daemon would serve: its schema, the store and the values it would start with."""

    config: DaemonConfig
    landing: LoadedLanding
    specs: list[ParamSpec]
    store: ParamStore
    stored: dict[str, float]  # the store's valid entries
    values: dict[str, float]  # defaults overlaid with `stored`, as float32 like the server
    warnings: list[str]  # store entries the daemon would ignore, and why


def load_context(config_path: str | pathlib.Path,
                 state_dir: str | pathlib.Path | None = None) -> ParamContext:
    """Read the daemon configuration and its store; raises ParamsCommandError."""
    try:
        cfg = load_config(config_path)
        if state_dir is not None:
            cfg = dataclasses.replace(cfg, state_dir=pathlib.Path(state_dir))
        landing = landing_for(cfg)[0]  # the YAML, WPL or (checked at engagement) mission source
    except ConfigError as exc:
        raise ParamsCommandError(exc.problems) from None
    except LandingFileError as exc:
        raise ParamsCommandError([str(exc)]) from None
    specs = ps.build_specs(landing.spec, landing.limits, cfg.policies)
    store = ParamStore(cfg.state_dir / STORE_NAME)
    raw = _read_store(store)
    stored, warnings = accept_stored({s.name: s for s in specs}, raw, store.path)
    values = {s.name: float32(s.default) for s in specs}
    values.update(stored)
    return ParamContext(cfg, landing, specs, store, stored, values, warnings)


def _read_store(store: ParamStore) -> dict[str, float]:
    """The store's content without side effects (moving a corrupt file aside is the
    daemon's job); here a corrupt or unreadable store is an error."""
    try:
        return store.read()
    except ParamStoreError as exc:  # e.g. state_dir is 0750 and we are not in its group
        raise ParamsCommandError([f"{exc}; run as the daemon's user (sudo -u crosswind ...)"]
                                 ) from None
    except ParamStoreCorrupt as exc:
        raise ParamsCommandError([f"{store.path}: unreadable ({exc}); fix or remove it (the "
                                  "daemon would move it aside and start with the defaults)"]
                                 ) from None


# -- reading a parameter file with every problem reported --------------------------------------


@dataclass(frozen=True)
class Row:
    line: int
    name: str
    value_text: str


def detect_format(text: str) -> str:
    """'qgc' if the first data row has five tab-separated fields, else 'mp'."""
    for raw in text.splitlines():
        stripped = raw.strip()
        if not stripped or stripped.startswith("#"):
            continue
        return "qgc" if len(stripped.split("\t")) == _QGC_FIELDS else "mp"
    return "mp"


def _rows(text: str, source: str, fmt: str, component_id: int,
          problems: list[tuple[int, str]]) -> list[Row]:
    """Split the file into (line, name, value) rows; malformed lines go to `problems`.
    The line syntax is the one parse_mp_param / parse_qgc_params accept."""
    rows: list[Row] = []
    for number, raw in enumerate(text.splitlines(), start=1):
        if fmt == "mp":
            line = raw.split("#", 1)[0].strip()
            if not line:
                continue
            parts = [p.strip() for p in (line.split(",") if "," in line else line.split())]
            if len(parts) != 2:
                problems.append((number, f"{source}:{number}: line {raw.strip()!r}: "
                                 "expected NAME,VALUE"))
                continue
            rows.append(Row(number, parts[0], parts[1]))
            continue
        if not raw.strip() or raw.lstrip().startswith("#"):
            continue
        parts = [p.strip() for p in raw.strip().split("\t")]
        if len(parts) != _QGC_FIELDS:
            problems.append((number, f"{source}:{number}: line {raw.strip()!r}: expected 5 "
                             f"tab-separated fields (sysid compid name value type), got "
                             f"{len(parts)}"))
            continue
        # the same integer columns parse_qgc_params reads, each reported by name
        bad = [(what, text) for what, text in (("vehicle id", parts[0]),
                                              ("component id", parts[1]), ("type", parts[4]))
               if not _is_int(text)]
        if bad:
            problems += [(number, f"{source}:{number}: {parts[2]}: {what} {text!r} is not an "
                          "integer") for what, text in bad]
            continue
        compid = parts[1]
        if int(compid) != component_id:
            continue  # another component's row (a whole-vehicle QGC file): not ours
        rows.append(Row(number, parts[2], parts[3]))
    return rows


def _is_int(text: str) -> bool:
    try:
        int(text)
    except ValueError:
        return False
    return True


def check_file(text: str, source: str, specs: Sequence[ParamSpec],
               component_id: int) -> tuple[dict[str, float], list[str]]:
    """The file's values and every problem found (empty when the file may be imported)."""
    fmt = detect_format(text)
    problems: list[tuple[int, str]] = []
    rows = _rows(text, source, fmt, component_id, problems)
    by_name = {s.name: s for s in specs}
    seen: dict[str, int] = {}
    values: dict[str, float] = {}
    for row in rows:
        where = f"{source}:{row.line}: {row.name}={row.value_text}"
        spec = by_name.get(row.name)
        if spec is None:
            hint = ("crosswind's names start with CW_" if not row.name.startswith("CW_")
                    else "'crosswind params doc' lists them")
            problems.append((row.line, f"{where}: unknown parameter ({hint})"))
            continue
        if row.name in seen:
            problems.append((row.line, f"{where}: already set on line {seen[row.name]}; "
                             "a parameter may appear once"))
            continue
        seen[row.name] = row.line
        try:
            value = float(row.value_text)
        except ValueError:
            problems.append((row.line, f"{where}: the value is not a number"))
            continue
        if not math.isfinite(value):
            problems.append((row.line, f"{where}: not a finite number (NaN and infinity are "
                             "refused)"))
            continue
        if spec.check(value) is not None:  # as a double: float32 of 1e39 would raise
            unit = f" {spec.unit}" if spec.unit else ""
            rule = "must be a whole number in" if spec.integer else "outside the allowed range"
            problems.append((row.line, f"{where}: {rule} [{spec.min:g}, {spec.max:g}]{unit}"))
            continue
        values[row.name] = float32(value)
    if not rows and not problems:
        what = f"no rows for component {component_id}" if fmt == "qgc" else "no parameters"
        problems.append((0, f"{source}: {what}; nothing to import"))
    if not problems:
        # Belt and braces: what we accept must be what the shared file readers read.
        parsed = (parse_qgc_params(text, source, component_id) if fmt == "qgc"
                  else parse_mp_param(text, source))
        assert {k: float32(v) for k, v in parsed.items()} == values, (parsed, values)
    return values, [msg for _, msg in sorted(problems, key=lambda p: p[0])]


def check_plan(ctx: ParamContext, values: Mapping[str, float]) -> list[str]:
    """A trial landing plan with `values` (what the daemon does on engaging); [] if it plans."""
    s = ps.landing_settings(values, ctx.landing.spec, ctx.landing.limits)
    try:
        ps.make_landing_controller(s)
    except (GuidanceError, ValueError) as exc:
        return [f"with these values the landing pattern cannot be planned: {exc}"]
    return []


# -- subcommands ---------------------------------------------------------------------------------


def export_text(ctx: ParamContext, fmt: str, system_id: int | None = None) -> str:
    """The current values as a .param (mp) or .params (qgc) file."""
    if fmt == "qgc":
        sysid = system_id or ctx.config.mavlink.system_id or 1
        return format_qgc_params(ctx.values, sysid, ctx.config.mavlink.component_id)
    return format_mp_param(ctx.values)


def import_file(ctx: ParamContext, path: pathlib.Path) -> tuple[dict[str, float], int]:
    """Validate `path` and write the store; returns (imported values, changed count).
    Raises ParamsCommandError (nothing written) on any problem."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ParamsCommandError([f"{path}: cannot read: {exc}"]) from None
    values, problems = check_file(text, str(path), ctx.specs, ctx.config.mavlink.component_id)
    if problems:
        raise ParamsCommandError(problems)
    merged = {**ctx.values, **values}
    plan = check_plan(ctx, merged)
    if plan:
        raise ParamsCommandError([f"{path}: {p}" for p in plan])
    changed = sum(1 for k, v in values.items() if ctx.values[k] != v)
    # Only the stored entries plus the imported ones: parameters not in the store keep
    # following the configuration files. (The daemon itself writes every value on each
    # PARAM_SET, ParamServer._persist, which pins them all from then on.)
    try:
        ctx.store.save({**ctx.stored, **values})
    except OSError as exc:
        raise ParamsCommandError([f"{ctx.store.path}: cannot write: {exc}"]) from None
    return values, changed


def _run_export(args: argparse.Namespace) -> int:
    ctx = load_context(args.config, args.state_dir)
    for warning in ctx.warnings:
        print(f"crosswind params: warning: {warning}", file=sys.stderr)
    text = export_text(ctx, args.format, args.sysid)
    if args.output is None:
        sys.stdout.write(text)
        return EXIT_OK
    try:
        pathlib.Path(args.output).write_text(text, encoding="utf-8")
    except OSError as exc:
        raise ParamsCommandError([f"{args.output}: cannot write: {exc}"]) from None
    print(f"{len(ctx.values)} parameters written to {args.output}", file=sys.stderr)
    return EXIT_OK


def _run_import(args: argparse.Namespace) -> int:
    ctx = load_context(args.config, args.state_dir)
    values, changed = import_file(ctx, pathlib.Path(args.file))
    print(f"{len(values)} parameters checked, {changed} changed, written to {ctx.store.path}")
    print("the daemon reads them when it starts: restart it (systemctl restart crosswind); "
          "while it runs, upload over MAVLink instead")
    return EXIT_OK


def _run_doc(args: argparse.Namespace) -> int:
    from crosswind.service import docgen

    try:
        if args.configuration and args.write is None:
            text = docgen.configuration_markdown()  # needs no configuration file
        else:
            config = args.config or docgen.default_config()
            if args.write is not None:
                for path in docgen.write_docs(pathlib.Path(args.write), config):
                    print(f"written {path}")
                return EXIT_OK
            text = docgen.parameters_markdown(config)
    except docgen.DocgenError as exc:
        raise ParamsCommandError([str(exc)]) from None
    except OSError as exc:
        raise ParamsCommandError([f"{args.write}: cannot write: {exc}"]) from None
    sys.stdout.write(text)
    return EXIT_OK


def _vehicle_id(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if not 1 <= value <= 255:
        raise argparse.ArgumentTypeError(f"{text!r}: a MAVLink system id is 1..255")
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="action", required=True, metavar="ACTION")
    exp = sub.add_parser("export", help="print or write the current values")
    imp = sub.add_parser("import", help="check a .param / .params file and write the store")
    for p in (exp, imp):
        p.add_argument("--config", required=True, help="daemon YAML (config/crosswind.yaml)")
        p.add_argument("--state-dir", help="override state_dir (where params.json lives)")
    exp.add_argument("--format", choices=("mp", "qgc"), default="mp",
                     help="mp: Mission Planner .param (default); qgc: QGroundControl .params")
    exp.add_argument("--sysid", type=_vehicle_id, default=None,
                     help="system id written in a qgc file (default: mavlink.system_id or 1)")
    exp.add_argument("-o", "--output", help="file to write (default: stdout)")
    imp.add_argument("file", help="a Mission Planner .param or QGroundControl .params file")
    doc = sub.add_parser("doc", help="print the generated reference (markdown)")
    doc.add_argument("--config", help="daemon YAML whose files give the defaults (default: the "
                                      "repository's config/crosswind.yaml)")
    doc.add_argument("--configuration", action="store_true",
                     help="the daemon YAML reference instead of the parameter reference")
    doc.add_argument("--write", metavar="DIR",
                     help="write parameters.md and configuration.md into DIR")


def run(args: argparse.Namespace) -> int:
    actions = {"export": _run_export, "import": _run_import, "doc": _run_doc}
    try:
        return actions[args.action](args)
    except ParamsCommandError as exc:
        for problem in exc.problems:
            print(f"crosswind params {args.action}: {problem}", file=sys.stderr)
        return EXIT_REJECTED
