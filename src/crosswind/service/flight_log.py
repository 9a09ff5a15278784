"""Reading the daemon's decision logs back: one summary per engagement (``crosswind log``).

After a flight the engineer's question is what each approach did and why it ended. The
decision log (decision_log.py) has one record per guidance update while the daemon commands;
this module splits the records into engagements and summarises each: how it ended, the
landing attempts, every window check at G, the balks and go-arounds with their reasons, the
touchdown and stop points, and the extremes that matter (cross-track on the final, roll below
the flare height). No I/O here beyond reading the files; the CLI prints and plots.

An engagement starts at the first record, after a landing's terminal record (stopped, hand
back), when the autopilot's time goes back or pauses for more than ``GAP_S`` (no update is
logged between engagements; a reboot restarts time_boot_ms), or when a record's phase can only
begin one (entry; pattern other than after entry or a go-around).
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

GAP_S = 5.0
"""A pause in the records longer than this starts a new engagement: while commanding, the
daemon logs every position (20 Hz) and hands back after CW_TLM_TIMEOUT without one."""

TERMINAL = frozenset({"stopped", "hand_back"})
_PATTERN_AFTER = frozenset({"entry", "go_around", "pattern"})
REQUIRED = ("t", "phase", "n", "e", "h", "airspeed", "xtrack", "sent", "events")
#: phases from the window at G to the touchdown, where the roll matters (the balk's phases)
LOW_PHASES = frozenset({"land_no_return", "short_approach", "flaring"})


class FlightLogError(ValueError):
    """A decision log that cannot be read: names the file, the line and what is wrong."""


@dataclass(frozen=True)
class Window:
    """A window check at G: time s, passed, biases (lateral m right of the final, height m
    above G, airspeed m/s over G's)."""

    t: float
    passed: bool
    lateral_m: float
    height_m: float
    airspeed_mps: float


@dataclass(frozen=True)
class Engagement:
    """One engagement's records and what they say."""

    source: str  # file:first line
    records: Sequence[dict[str, Any]] = field(repr=False)

    @property
    def start_s(self) -> float:
        return float(self.records[0]["t"])

    @property
    def end_s(self) -> float:
        return float(self.records[-1]["t"])

    @property
    def outcome(self) -> str:
        last = self.records[-1]["phase"]
        if last == "stopped":
            return "landed and stopped"
        if last == "hand_back":
            return "handed back by the landing (attempts used up)"
        return (f"stopped commanding in phase {last} (a mode change, link or telemetry loss, "
                "a refusal or a shutdown: the journal says which)")

    @property
    def events(self) -> list[tuple[float, str]]:
        return [(float(r["t"]), e) for r in self.records for e in r["events"]]

    @property
    def attempts(self) -> int:
        return 1 + sum(1 for a, b in itertools.pairwise(self.records)
                       if b["phase"] == "go_around" and a["phase"] != "go_around")

    @property
    def windows(self) -> list[Window]:
        return [Window(float(r["t"]), bool(w["passed"]), float(w["lateral_m"]),
                       float(w["height_m"]), float(w["airspeed_mps"]))
                for r in self.records if (w := r.get("window")) is not None]

    @property
    def balks(self) -> list[tuple[float, str]]:
        return [(t, e) for t, e in self.events if e.startswith("balked landing")]

    def _first(self, phase: str) -> dict[str, Any] | None:
        return next((r for r in self.records if r["phase"] == phase), None)

    @property
    def touchdown(self) -> dict[str, Any] | None:
        """The first record on the ground (phase taxi)."""
        return self._first("taxi")

    @property
    def stop(self) -> dict[str, Any] | None:
        return self._first("stopped")

    @property
    def commands_sent(self) -> int:
        return sum(int(r["sent"]) for r in self.records)

    def phase_times(self) -> dict[str, float]:
        """Seconds in each phase, in the order first entered."""
        out: dict[str, float] = {}
        for a, b in itertools.pairwise(self.records):
            out[a["phase"]] = out.get(a["phase"], 0.0) + float(b["t"]) - float(a["t"])
        out.setdefault(self.records[-1]["phase"], 0.0)
        return out

    def max_abs(self, key: str, phases: Iterable[str]) -> float | None:
        """The largest |key| over the records in ``phases`` (None: none there, or no key)."""
        wanted = set(phases)
        values = [abs(float(r[key])) for r in self.records
                  if r["phase"] in wanted and r.get(key) is not None]
        return max(values) if values else None


def _starts_engagement(prev: dict[str, Any] | None, rec: dict[str, Any]) -> bool:
    if prev is None or prev["phase"] in TERMINAL:
        return True
    dt = float(rec["t"]) - float(prev["t"])
    if not 0.0 <= dt <= GAP_S:
        return True
    if rec["phase"] == "entry" and prev["phase"] != "entry":
        return True
    return rec["phase"] == "pattern" and prev["phase"] not in _PATTERN_AFTER


def _check(rec: Any, where: str) -> dict[str, Any]:
    if not isinstance(rec, dict):
        raise FlightLogError(f"{where}: not a decision record (a JSON object), got "
                             f"{type(rec).__name__}")
    missing = [k for k in REQUIRED if k not in rec]
    if missing:
        raise FlightLogError(f"{where}: not a decision record: no {', '.join(missing)}")
    for key in ("t", "n", "e", "h", "airspeed"):
        v = rec[key]
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise FlightLogError(f"{where}: {key}: {v!r}: must be a finite number")
    if not isinstance(rec["phase"], str) or not isinstance(rec["events"], list):
        raise FlightLogError(f"{where}: phase must be a string and events a list")
    return rec


def read_records(path: Path, warnings: list[str]) -> list[tuple[str, dict[str, Any]]]:
    """(file:line, record) of one log. An incomplete LAST line is the one being written when
    the daemon stopped: skipped with a warning; any other bad line is a FlightLogError."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise FlightLogError(f"{path}: cannot read: {exc}") from None
    lines = text.split("\n")
    out: list[tuple[str, dict[str, Any]]] = []
    for number, line in enumerate(lines, 1):
        if not line.strip():
            continue
        where = f"{path}:{number}"
        try:
            rec = json.loads(line)
        except json.JSONDecodeError as exc:
            if number == len(lines) and not text.endswith("\n"):
                warnings.append(f"{where}: incomplete last record skipped (the daemon stopped "
                                "while writing it)")
                continue
            raise FlightLogError(f"{where}: not JSON: {exc.msg}") from None
        out.append((where, _check(rec, where)))
    return out


def engagements(paths: Sequence[Path], warnings: list[str]) -> list[Engagement]:
    """The engagements of the logs, in the order given (each file its own daemon run)."""
    found: list[Engagement] = []
    for path in paths:
        current: list[dict[str, Any]] = []
        source = ""
        for where, rec in read_records(path, warnings):
            if _starts_engagement(current[-1] if current else None, rec):
                if current:
                    found.append(Engagement(source, current))
                current, source = [], where
            current.append(rec)
        if current:
            found.append(Engagement(source, current))
    return found


def summary(e: Engagement) -> dict[str, Any]:
    """The machine-readable summary of one engagement (``crosswind log --json``)."""
    def point(r: dict[str, Any] | None) -> dict[str, float] | None:
        if r is None:
            return None
        return {"t": float(r["t"]), "north_m": float(r["n"]), "east_m": float(r["e"]),
                "airspeed_mps": float(r["airspeed"])}

    roll = e.max_abs("roll", LOW_PHASES)
    return {
        "source": e.source, "start_s": e.start_s, "end_s": e.end_s,
        "duration_s": e.end_s - e.start_s, "outcome": e.outcome, "attempts": e.attempts,
        "windows": [vars(w) for w in e.windows],
        "balks": [{"t": t, "reason": r} for t, r in e.balks],
        "touchdown": point(e.touchdown), "stop": point(e.stop),
        "commands_sent": e.commands_sent, "phase_s": e.phase_times(),
        "max_abs_xtrack_final_m": e.max_abs("xtrack", ("approach",)),
        "max_abs_roll_after_g_deg": None if roll is None else math.degrees(roll),
        "events": [{"t": t, "text": x} for t, x in e.events],
    }


def format_summary(n: int, e: Engagement) -> str:
    """The text block of engagement ``n`` (1-based)."""
    s = summary(e)
    lines = [f"engagement {n} ({e.source}): t {e.start_s:.1f}-{e.end_s:.1f} s "
             f"({s['duration_s']:.1f} s), {e.outcome}",
             f"  attempts {e.attempts}, commands sent {e.commands_sent}"]
    for w in e.windows:
        lines.append(f"  window at G, t {w.t:.1f} s: {'met' if w.passed else 'MISSED'} "
                     f"(lateral {w.lateral_m:+.1f} m, height {w.height_m:+.1f} m, airspeed "
                     f"{w.airspeed_mps:+.1f} m/s)")
    for key, label in (("touchdown", "touchdown"), ("stop", "stopped")):
        p = s[key]
        if p is not None:
            lines.append(f"  {label} at t {p['t']:.1f} s: north {p['north_m']:.1f} m, east "
                         f"{p['east_m']:.1f} m, airspeed {p['airspeed_mps']:.1f} m/s")
    if s["max_abs_xtrack_final_m"] is not None:
        lines.append(f"  largest |cross-track| on the final (approach): "
                     f"{s['max_abs_xtrack_final_m']:.1f} m")
    if s["max_abs_roll_after_g_deg"] is not None:
        lines.append(f"  largest |roll| from G to touchdown: "
                     f"{s['max_abs_roll_after_g_deg']:.1f} deg")
    lines.append("  phases: " + ", ".join(f"{k} {v:.1f} s" for k, v in s["phase_s"].items()))
    lines.append("  events:")
    lines += [f"    t {t:7.1f} s  {x}" for t, x in e.events] or ["    (none)"]
    return "\n".join(lines)


__all__ = ["Engagement", "FlightLogError", "Window", "engagements", "format_summary",
           "read_records", "summary"]
