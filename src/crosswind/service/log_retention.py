"""Log retention: delete the oldest crosswind logs until the file system has room.

A companion board logs to an SD card; the tlog alone grows ~10 MB an hour of telemetry and
nothing else ever deletes it. A full card then fails the parameter store's saves too, not just
the logs. So at each start, before the new logs are opened, the oldest of this daemon's own
log files (``crosswind-*.tlog``, ``decisions-*.jsonl`` in state_dir/logs, nothing else) are
deleted until ``min_free_mb`` is free, as ArduPilot's LOG_FILE_MB_FREE does for its dataflash
logs. 0 keeps everything. Oldest by the time stamp in the name, which is the start time.
"""

from __future__ import annotations

import logging
import shutil
from collections.abc import Callable
from pathlib import Path

from crosswind.service.decision_log import GLOB as DECISION_GLOB
from crosswind.service.tlog import GLOB as TLOG_GLOB

log = logging.getLogger("crosswind.logs")

MB = 1_000_000


def _stamp(path: Path) -> str:
    """The YYYYMMDD-HHMMSS part of a log's name (the names differ only in their prefix)."""
    return path.stem.split("-", 1)[-1]


def make_room(logs_dir: Path, min_free_mb: float,
              free_bytes: Callable[[Path], int] | None = None) -> list[Path]:
    """Delete the oldest logs in ``logs_dir`` until ``min_free_mb`` MB are free; returns the
    deleted paths, oldest first. Best effort: a file that cannot be deleted is logged and
    skipped; a directory that does not exist yet has nothing to delete."""
    try:
        return _make_room(logs_dir, min_free_mb, free_bytes)
    except OSError as exc:  # an unreadable directory: the logs still open, or fail, as before
        log.error("log retention in %s: %s", logs_dir, exc)
        return []


def _make_room(logs_dir: Path, min_free_mb: float,
               free_bytes: Callable[[Path], int] | None) -> list[Path]:
    if min_free_mb <= 0 or not logs_dir.is_dir():
        return []
    free = free_bytes or (lambda p: shutil.disk_usage(p).free)
    need = min_free_mb * MB
    logs = sorted((p for g in (TLOG_GLOB, DECISION_GLOB) for p in logs_dir.glob(g)
                   if p.is_file()), key=lambda p: (_stamp(p), p.name))
    deleted: list[Path] = []
    for path in logs:
        if free(logs_dir) >= need:
            break
        try:
            size = path.stat().st_size
            path.unlink()
        except OSError as exc:
            log.error("log retention: cannot delete %s: %s", path, exc)
            continue
        deleted.append(path)
        log.info("log retention: deleted %s (%.1f MB): less than logging.min_free_mb = %g MB "
                 "free", path.name, size / MB, min_free_mb)
    if logs and free(logs_dir) < need:
        log.warning("log retention: %.0f MB free in %s after deleting %d old logs, less than "
                    "logging.min_free_mb = %g MB", free(logs_dir) / MB, logs_dir, len(deleted),
                    min_free_mb)
    return deleted


__all__ = ["make_room"]
