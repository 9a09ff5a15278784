"""Monte Carlo landing campaigns: many randomised in-process landings, resumable, parallel.

A campaign flies ``runs`` landings for every pattern mode and crosswind step. Run ``i`` of a
crosswind condition takes its seed from (master seed, condition, i) by hashing (``run_seed``),
so a record does not depend on the worker count or on the order runs finish in. The condition
is the environment (crosswind speed, field site), not the mode: the modes fly the same draws
(turbulence, sensor noise, start, wind direction), a paired comparison whose rate differences
are not blurred by different luck.

Randomised per run (``draw``): wind direction 270 +- 20 deg (a crosswind on the +X runway),
Dryden turbulence with W20 equal to the crosswind speed, the plant's noise / turbulence seed,
the start at A +- 20 m north and east, course +- 15 deg.

Every finished run is appended to DIR/results.jsonl as one JSON line and flushed, so an
interrupted campaign loses at most the runs in flight; ``resume`` skips the keys already there.
DIR/campaign.json pins what must not change between resumed parts (seed, field, duration,
--set parameters, --plant overrides).

``--plant`` changes the plant, not crosswind: an airframe variant or a sensitivity study (which
gust axis, how much differential thrust), never a result to compare with the targets as if
it were the aircraft.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
import math
import multiprocessing
import pathlib
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from typing import Any

import numpy as np

from crosswind.atomicfile import atomic_write_text, output_dir_problem
from crosswind.sim.campaign_progress import ProgressBar
from crosswind.sim.scenario import (
    MODES,
    Scenario,
    ScenarioError,
    load_scenario,
)

REPO = pathlib.Path(__file__).resolve().parents[3]
LANDING_SCENARIO = REPO / "config" / "scenarios" / "demo_ll_3ms.yaml"
FIELD_SCENARIO = REPO / "config" / "scenarios" / "field_5p5ms.yaml"
FIELD_CROSSWIND_MPS = 5.5
DEFAULT_DURATION_S = 210.0
"""Long enough to touch down and stop after a first window met at G (about 150 s in), not for a
second attempt: the campaign measures the first approach."""

WIND_DIRECTION_SPREAD_DEG = 20.0
START_POSITION_SPREAD_M = 20.0
START_COURSE_SPREAD_DEG = 15.0

PlantValue = float | bool
"""A --plant value: a number or a switch (the plant's configuration holds nothing else)."""

RESULTS = "results.jsonl"
MANIFEST = "campaign.json"


class CampaignError(ValueError):
    """A campaign that cannot start: the message names the option, the value and the rule."""


@dataclass(frozen=True)
class CampaignSpec:
    """What to fly. ``duration_s`` None: DEFAULT_DURATION_S (the scenario file's for --field,
    long enough for a go-around and a second attempt)."""

    modes: tuple[str, ...]
    crosswinds_mps: tuple[float, ...]
    runs: int
    seed: int = 0
    field: bool = False
    duration_s: float | None = None
    parameters: tuple[tuple[str, float], ...] = ()  # CW_* over the scenario's (--set)
    plant: tuple[tuple[str, PlantValue], ...] = ()  # dotted keys over the plant's (--plant)

    def __post_init__(self) -> None:
        if not self.modes:
            raise CampaignError("--modes: empty: give at least one mode")
        for m in self.modes:
            if m not in MODES:
                raise CampaignError(f"--modes: {m!r}: must be one of {', '.join(MODES)}")
        if len(set(self.modes)) != len(self.modes):
            raise CampaignError(f"--modes: {','.join(self.modes)}: a mode is listed twice")
        if not self.crosswinds_mps:
            raise CampaignError("--crosswind: empty: give at least one speed")
        for w in self.crosswinds_mps:
            if not (math.isfinite(w) and 0.0 <= w <= 15.0):
                raise CampaignError(f"--crosswind: {w!r}: must be within [0, 15] m/s")
        if self.runs < 1:
            raise CampaignError(f"--runs: {self.runs}: must be >= 1")
        if self.seed < 0:
            raise CampaignError(f"--seed: {self.seed}: must be >= 0")
        if self.duration_s is not None and not (math.isfinite(self.duration_s)
                                                and 10.0 <= self.duration_s <= 3600.0):
            raise CampaignError(f"--duration: {self.duration_s!r}: must be within [10, 3600] s")

    @property
    def scenario_path(self) -> pathlib.Path:
        return FIELD_SCENARIO if self.field else LANDING_SCENARIO

    def manifest(self) -> dict[str, Any]:
        """The settings every part of a resumed campaign must share."""
        m: dict[str, Any] = {"seed": self.seed, "field": self.field,
                             "duration_s": self.duration_s, "scenario": self.scenario_path.name}
        if self.parameters:  # absent when none: manifests written before --set still resume
            m["parameters"] = dict(self.parameters)
        if self.plant:
            m["plant"] = dict(self.plant)
        return m

    def tasks(self) -> list[RunTask]:
        """Every run, in a fixed order (crosswind, run, mode)."""
        out = []
        for w in self.crosswinds_mps:
            cond = condition_name(w, self.field)
            for i in range(self.runs):
                s = run_seed(self.seed, cond, i)
                out += [RunTask(str(self.scenario_path), m, w, i, s, self.field,
                                self.duration_s, self.parameters, self.plant)
                        for m in self.modes]
        return out


def condition_name(crosswind_mps: float, field: bool) -> str:
    """The environment condition a run's seed derives from, e.g. 'x3' or 'field-x5.5'."""
    return f"{'field-' if field else ''}x{crosswind_mps:g}"


def run_seed(master: int, condition: str, index: int) -> int:
    """Seed of run ``index`` of ``condition``: SHA-256 of the three, the first 31 bits (a hash,
    not master + index, so neighbouring campaigns and conditions share no streams)."""
    digest = hashlib.sha256(f"{master}/{condition}/{index}".encode()).digest()
    return int.from_bytes(digest[:4], "big") & 0x7FFFFFFF


@dataclass(frozen=True)
class RunTask:
    """One run, picklable for the worker processes."""

    scenario: str
    mode: str
    crosswind_mps: float
    index: int
    seed: int
    field: bool
    duration_s: float | None
    parameters: tuple[tuple[str, float], ...] = ()
    plant: tuple[tuple[str, PlantValue], ...] = ()

    @property
    def key(self) -> str:
        return run_key(self.field, self.mode, self.crosswind_mps, self.index)


def run_key(field: bool, mode: str, crosswind_mps: float, index: int) -> str:
    return f"{condition_name(crosswind_mps, field)}/{mode}/{index}"


@dataclass(frozen=True)
class Draws:
    """The randomised inputs of one run (recorded with it)."""

    wind_from_deg: float
    turbulence_w20_mps: float | None
    north_m: float
    east_m: float
    course_deg: float


def draw(task: RunTask, base: Scenario) -> Draws:
    """The run's random inputs from its seed (a stream separate from the plant's seed*2+1 and
    seed*2+2 streams: spawn key 1)."""
    rng = np.random.default_rng(np.random.SeedSequence(task.seed, spawn_key=(1,)))
    u = rng.uniform(-1.0, 1.0, size=4)
    return Draws(
        wind_from_deg=base.wind.direction_from_deg + WIND_DIRECTION_SPREAD_DEG * float(u[0]),
        # W20 = the crosswind (light turbulence grows with the wind); none in calm air.
        turbulence_w20_mps=task.crosswind_mps if task.crosswind_mps > 0.0 else None,
        north_m=base.initial.north_m + START_POSITION_SPREAD_M * float(u[1]),
        east_m=base.initial.east_m + START_POSITION_SPREAD_M * float(u[2]),
        course_deg=base.initial.course_deg + START_COURSE_SPREAD_DEG * float(u[3]),
    )


def build_scenario(task: RunTask) -> tuple[Scenario, Draws]:
    """The base scenario file with the task's mode, seed, crosswind and draws applied."""
    base = load_scenario(task.scenario)
    d = draw(task, base)
    s = base.with_overrides(mode=task.mode, seed=task.seed, wind_mps=task.crosswind_mps)
    duration = task.duration_s
    if duration is None:
        duration = base.duration_s if task.field else DEFAULT_DURATION_S
    s = dataclasses.replace(
        s,
        name=f"{base.name}:{task.key}",
        wind=dataclasses.replace(s.wind, direction_from_deg=d.wind_from_deg,
                                 turbulence_w20_mps=d.turbulence_w20_mps),
        initial=dataclasses.replace(s.initial, north_m=d.north_m, east_m=d.east_m,
                                    course_deg=d.course_deg),
        duration_s=duration,
        parameters={**s.parameters, **dict(task.parameters)},
        plant_overrides=nest_plant(task.plant, s.plant_overrides),
    )
    return s, d


def nest_plant(dotted: Sequence[tuple[str, PlantValue]],
               base: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """``("autopilot.params.DIFF_THR_MAX", 0.4)`` pairs as nested mappings over ``base`` (the
    scenario's plant_overrides: a --plant key replaces what it holds at that key)."""
    out: dict[str, Any] = copy.deepcopy(dict(base or {}))
    for key, value in dotted:
        *parents, leaf = key.split(".")
        node = out
        for name in parents:
            if not isinstance(node.get(name), dict):
                node[name] = {}
            node = node[name]
        node[leaf] = value
    return out


def run_one(task: RunTask) -> dict[str, Any]:
    """Fly one run and return its record (the worker: top level, so spawn can import it)."""
    from crosswind.sim.report import build_report, to_json
    from crosswind.sim.runner import run_scenario

    wall0 = time.perf_counter()
    scenario, d = build_scenario(task)
    flight = run_scenario(scenario, record=True)  # the report's truth window needs the series
    rep = json.loads(to_json(build_report(flight)))  # to_json maps NaN (not measured) to null
    first = rep["windows"][0] if rep["windows"] else None
    decision = "not_reached" if first is None else ("land" if first["passed"] else "go_around")
    return {
        "key": task.key, "mode": task.mode, "crosswind_mps": task.crosswind_mps,
        "field": task.field, "index": task.index, "seed": task.seed,
        "draws": json.loads(json.dumps(dataclasses.asdict(d))),
        "decision": decision, "window": first, "windows": len(rep["windows"]),
        # every attempt's check at G, when and whether it passed (a faster way back to A after
        # a go-around shows as more attempts and earlier ones)
        "window_times_s": [round(w["time_s"], 1) for w in rep["windows"]],
        "window_passed": [bool(w["passed"]) for w in rep["windows"]],
        "go_arounds": rep["go_arounds"], "early": rep["early"], "balked": rep["balked"],
        "crashed": rep["crash_reason"] is not None,
        "crash_reason": rep["crash_reason"], "touchdown": rep["touchdown"], "stop": rep["stop"],
        "saturated_s": rep["saturated_s"], "airborne_s": rep["airborne_s"],
        "max_bank_deg": rep["max_bank_deg"], "end_reason": rep["end_reason"],
        "final_phase": rep["final_phase"], "duration_s": scenario.duration_s,
        "wall_s": round(time.perf_counter() - wall0, 3),
    }


def check_plannable(spec: CampaignSpec) -> None:
    """Every mode must have a feasible pattern at every condition, before anything is flown:
    a pattern depends on the site and the mode, not on a run's draws (the L-L case, for one,
    has no radius at the field site's ground speed)."""
    from crosswind.sim.runner import make_controller, parameter_values, prepare_landing
    from crosswind.sim.scenario import ScenarioError

    seen = set()
    for t in spec.tasks():
        if (t.mode, t.crosswind_mps) in seen:
            continue
        seen.add((t.mode, t.crosswind_mps))
        scenario, _ = build_scenario(t)
        try:
            landing = prepare_landing(scenario)
        except (ValueError, ScenarioError) as exc:
            raise CampaignError(f"--modes: {t.mode!r}: cannot load the landing for "
                                f"{condition_name(t.crosswind_mps, t.field)}: {exc}") from None
        try:
            values = parameter_values(scenario, landing)
        except ScenarioError as exc:
            raise CampaignError(f"--set: {exc}") from None
        try:
            make_controller(values, landing)
        except (ValueError, ScenarioError) as exc:
            raise CampaignError(f"--modes: {t.mode!r}: cannot plan at "
                                f"{condition_name(t.crosswind_mps, t.field)}: {exc}; leave the "
                                "mode out (auto picks a feasible case)") from None
        if spec.plant and len(seen) == 1:
            _check_plant(scenario, landing)


def _check_plant(scenario: Scenario, landing: Any) -> None:
    """--plant keys and values against the plant's own loader, before anything is flown."""
    from crosswind.sim.runner import plant_documents
    from crosswind_sitl.params import SitlConfigError
    from crosswind_sitl.simulator import SimConfig

    try:
        SimConfig.from_mapping(plant_documents(scenario, landing))
    except (SitlConfigError, ScenarioError) as exc:
        raise CampaignError(f"--plant: {exc}") from None


# --- the results file ---------------------------------------------------------------------------


def read_results(path: pathlib.Path) -> list[dict[str, Any]]:
    """The records in a results.jsonl; a torn last line (an interrupted write) is dropped."""
    if not path.exists():
        return []
    out = []
    try:
        lines = path.read_text().splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        why = exc.strerror if isinstance(exc, OSError) else "not UTF-8 text"
        raise CampaignError(f"{path}: cannot read: {why}: fix or remove it") from None
    for n, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            if n == len(lines):
                break  # the write that was interrupted
            raise CampaignError(f"{path}: line {n}: not JSON (only the last line may be "
                                "torn): fix or remove the file") from None
        if not isinstance(rec, dict) or "key" not in rec:
            raise CampaignError(f"{path}: line {n}: not a run record (no 'key')")
        out.append(rec)
    return out


def read_manifest(path: pathlib.Path) -> dict[str, Any]:
    """A campaign.json's settings; CampaignError naming the file when it cannot be used."""
    fix = "fix it, or remove it to resume with the settings given now"
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError) as exc:
        why = exc.strerror if isinstance(exc, OSError) else "not UTF-8 text"
        raise CampaignError(f"--resume: {path}: cannot read: {why}") from None
    except json.JSONDecodeError as exc:
        raise CampaignError(f"--resume: {path}: not valid JSON (line {exc.lineno}, column "
                            f"{exc.colno}: {exc.msg}): {fix}") from None
    if not isinstance(data, dict):
        raise CampaignError(f"--resume: {path}: must hold a JSON object of the campaign's "
                            f"settings, not {type(data).__name__}: {fix}")
    return data


def _prepare(out_dir: pathlib.Path, spec: CampaignSpec, resume: bool) -> list[dict[str, Any]]:
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CampaignError(f"--out: {str(out_dir)!r}: cannot create it: "
                            f"{exc.strerror or exc}") from None
    results, manifest = out_dir / RESULTS, out_dir / MANIFEST
    done = read_results(results)
    if done and not resume:
        raise CampaignError(f"--out: {out_dir}: holds {len(done)} runs already: pass --resume "
                            "to continue it, or choose another directory")
    if resume and manifest.exists():
        old = read_manifest(manifest)
        new = spec.manifest()
        # --set and --plant are left out of a manifest without them, so a campaign that had
        # them must not be resumed without them either.
        for k in ("parameters", "plant"):
            if k in old and k not in new:
                new[k] = {}
        for k, v in new.items():
            if old.get(k) != v:
                raise CampaignError(f"--resume: {k} {v!r} differs from the campaign in "
                                    f"{out_dir} ({k} {old.get(k)!r}): use the same value or "
                                    "another --out")
    try:
        atomic_write_text(manifest, json.dumps(spec.manifest(), indent=1) + "\n", new_mode=None)
        # Rewrite without a torn last line, so that appends start on a line of their own (an
        # atomic replace: a failed rewrite keeps every run).
        atomic_write_text(results, "".join(json.dumps(r) + "\n" for r in done), new_mode=None)
    except OSError as exc:
        raise CampaignError(f"--out: cannot write {exc.filename}: {exc.strerror or exc}"
                            ) from None
    return done


def run_campaign(spec: CampaignSpec, out_dir: str | pathlib.Path, *, workers: int = 1,
                 resume: bool = False, progress: ProgressBar | None = None,
                 quiet: bool = False) -> list[dict[str, Any]]:
    """Fly every run of ``spec`` not yet in ``out_dir``/results.jsonl and return all records
    (sorted by key). ``workers`` > 1: that many spawned processes."""
    if workers < 1:
        raise CampaignError(f"--workers: {workers}: must be >= 1")
    out = pathlib.Path(out_dir)
    problem = output_dir_problem(out)  # before planning and flying, not at the first write
    if problem is not None:
        raise CampaignError(f"--out: {str(out)!r}: {problem}")
    check_plannable(spec)
    done = _prepare(out, spec, resume)
    have = {r["key"] for r in done}
    tasks = spec.tasks()
    todo = [t for t in tasks if t.key not in have]
    total = len(have | {t.key for t in tasks})
    bar = progress if progress is not None else (
        None if quiet else ProgressBar(total, len(have)))
    records = list(done)
    with (out / RESULTS).open("a") as sink:
        def keep(rec: dict[str, Any]) -> None:
            sink.write(json.dumps(rec) + "\n")
            sink.flush()  # one line per run: an interrupt loses only the runs in flight
            records.append(rec)
            if bar is not None:
                bar.update(len(records))

        if bar is not None and todo:
            bar.update(len(records))
        if workers == 1:
            for t in todo:
                keep(run_one(t))
        else:
            _run_parallel(todo, workers, keep)
    return sorted(records, key=sort_key)


def _run_parallel(todo: Sequence[RunTask], workers: int,
                  keep: Callable[[dict[str, Any]], None]) -> None:
    # spawn: no forked copies of the parent's state (locks, open files); the worker is
    # importable by name. At most 2 tasks per worker in flight keeps an interrupt cheap.
    ctx = multiprocessing.get_context("spawn")
    pending: set[Future[dict[str, Any]]] = set()
    it = iter(todo)
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        try:
            for t in _take(it, 2 * workers):
                pending.add(pool.submit(run_one, t))
            while pending:
                finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                for f in finished:
                    keep(f.result())
                    for t in _take(it, 1):
                        pending.add(pool.submit(run_one, t))
        except BaseException:
            for f in pending:
                f.cancel()
            raise


def _take(it: Iterable[RunTask], n: int) -> list[RunTask]:
    out = []
    for t in it:
        out.append(t)
        if len(out) == n:
            break
    return out


def sort_key(rec: dict[str, Any]) -> tuple[bool, float, str, int]:
    return (bool(rec["field"]), float(rec["crosswind_mps"]), str(rec["mode"]), int(rec["index"]))


__all__ = ["DEFAULT_DURATION_S", "CampaignError", "CampaignSpec", "Draws", "PlantValue",
           "ProgressBar", "RunTask", "build_scenario", "check_plannable", "condition_name",
           "draw", "nest_plant", "read_results", "run_campaign", "run_key", "run_one",
           "run_seed", "sort_key"]
