"""The daemon's decision log: one JSON line per guidance update while it commands.

A flight-test engineer's record of what the guidance saw and asked for (docs/operations.md
section 8): the state it was given, the setpoints, the errors, how many commands went out and
the events. The update that ends a landing (stopped, or its own hand-back) is the last line:
stopped sends nothing, a hand-back its climb-out first; an engagement ended from outside (a
mode change, telemetry loss, shutdown) has no closing record. Line-buffered, so a reader (the
demo, ``jq``, ``tail -f``) sees whole records as they are written and a crash loses at most
the line being written. Best effort: an OSError (a full disk) disables the log with one error
and never reaches the guidance update that wrote.
"""

from __future__ import annotations

import contextlib
import json
import logging
from pathlib import Path
from typing import Any, TextIO

from crosswind.guidance.controller import ControllerOutput

log = logging.getLogger("crosswind.decision_log")

GLOB = "decisions-*.jsonl"
"""The log files of a state directory's logs/ (one per daemon start, named by its time)."""


def log_path(logs_dir: Path, stamp: str) -> Path:
    return logs_dir / f"decisions-{stamp}.jsonl"


def decision_record(state: Any, out: ControllerOutput, sent: int) -> dict[str, Any]:
    """One update: the AircraftState given to the controller, its output, commands sent;
    ``window``: the window check at G when this update made one (biases as in WindowResult)."""
    sp = out.setpoints
    return {
        "t": state.time_s, "phase": sp.phase.value, "leg": sp.leg,
        "n": state.position_ned[0], "e": state.position_ned[1], "h": state.altitude_m,
        "h_range": state.range_height_m,
        "airspeed": state.airspeed_mps, "course": state.course_rad,
        "cmd_course": sp.course_rad, "cmd_alt": sp.altitude_m, "cmd_airspeed": sp.airspeed_mps,
        "xtrack": sp.crosstrack_m, "alt_err": sp.altitude_error_m,
        "aspd_err": sp.airspeed_error_mps, "sent": sent,
        "roll": state.roll_rad,
        "events": [e.reason for e in out.events],
        "window": next(({"lateral_m": w.lateral_m, "height_m": w.height_m,
                         "airspeed_mps": w.airspeed_mps, "passed": w.passed}
                        for e in out.events if (w := e.window) is not None), None),
    }


class DecisionLog:
    """Appends decision records to one file (its directory is created)."""

    def __init__(self, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self._file: TextIO | None = path.open("a", buffering=1)

    def write(self, state: Any, out: ControllerOutput, sent: int) -> None:
        if self._file is None:
            return
        try:
            self._file.write(json.dumps(decision_record(state, out, sent)) + "\n")
        except OSError as exc:
            log.error("decision log %s stopped: %s (guidance carries on without it)",
                      self.path, exc)
            file, self._file = self._file, None
            with contextlib.suppress(OSError):
                file.close()

    def close(self) -> None:
        """Idempotent: the daemon's one cleanup may run after an earlier close."""
        file, self._file = self._file, None
        if file is not None:
            try:
                file.close()
            except OSError as exc:
                log.error("decision log %s: closing it failed: %s", self.path, exc)


__all__ = ["GLOB", "DecisionLog", "decision_record", "log_path"]
