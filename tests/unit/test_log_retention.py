"""Log retention (service/log_retention.py): the oldest crosswind logs go first, nothing else
ever, until logging.min_free_mb is free; and the daemon does it before opening its new logs."""

from __future__ import annotations

import asyncio
import logging
import shutil
from collections import namedtuple
from pathlib import Path

import pytest
from mavlink import FakeTransport
from test_daemon_fakes import daemon_config

from crosswind.service import log_retention
from crosswind.service.daemon_link import open_link
from crosswind.service.log_retention import MB, make_room

OLD = ["crosswind-20261201-080000.tlog", "decisions-20261201-080000.jsonl",
       "crosswind-20261202-090000.tlog", "decisions-20261202-090000.jsonl",
       "crosswind-20261203-100000.tlog"]


def _logs(tmp_path: Path, size: int = 3 * MB) -> Path:
    logs = tmp_path / "logs"
    logs.mkdir()
    for name in OLD:
        (logs / name).write_bytes(b"\0" * size)
    (logs / "notes.txt").write_bytes(b"\0" * size)  # the operator's: never ours to delete
    (logs / "crosswind-manual-copy").mkdir()
    (tmp_path / "params.json").write_text("{}")
    return logs


class Disk:
    """Free space that grows by what make_room deletes (a file system of ``free_mb`` free)."""

    def __init__(self, logs: Path, free_mb: float) -> None:
        self.logs, self.base = logs, free_mb * MB
        self.start = self._used()

    def _used(self) -> int:
        return sum(p.stat().st_size for p in self.logs.iterdir() if p.is_file())

    def __call__(self, _path: Path) -> int:
        return int(self.base + self.start - self._used())


def test_the_oldest_logs_go_first_until_enough_is_free(tmp_path: Path) -> None:
    logs = _logs(tmp_path)
    deleted = make_room(logs, 500.0, Disk(logs, 494.0))  # 6 MB short: two 3 MB files
    assert [p.name for p in deleted] == OLD[:2]
    assert sorted(p.name for p in logs.iterdir()) == sorted(
        [*OLD[2:], "notes.txt", "crosswind-manual-copy"])
    assert (tmp_path / "params.json").exists()


def test_only_crosswind_logs_are_deleted_and_a_shortfall_is_warned(
        tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    logs = _logs(tmp_path)
    with caplog.at_level(logging.INFO, logger="crosswind.logs"):
        deleted = make_room(logs, 500.0, Disk(logs, 10.0))
    assert [p.name for p in deleted] == OLD
    assert sorted(p.name for p in logs.iterdir()) == ["crosswind-manual-copy", "notes.txt"]
    text = caplog.text
    assert "deleted crosswind-20261201-080000.tlog (3.0 MB)" in text
    assert "after deleting 5 old logs, less than logging.min_free_mb = 500 MB" in text


def test_zero_keeps_everything_and_a_missing_directory_is_nothing_to_do(tmp_path: Path) -> None:
    logs = _logs(tmp_path)
    assert make_room(logs, 0.0, Disk(logs, 0.0)) == []
    assert len(list(logs.iterdir())) == len(OLD) + 2
    assert make_room(tmp_path / "nowhere", 500.0, Disk(logs, 0.0)) == []


def test_a_file_that_cannot_be_deleted_is_skipped(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        caplog: pytest.LogCaptureFixture) -> None:
    logs = _logs(tmp_path)
    real_unlink = Path.unlink

    def unlink(self: Path, missing_ok: bool = False) -> None:
        if self.name == OLD[0]:
            raise PermissionError(13, "Permission denied", str(self))
        real_unlink(self, missing_ok)

    monkeypatch.setattr(Path, "unlink", unlink)
    deleted = make_room(logs, 500.0, Disk(logs, 497.0))  # 3 MB short
    assert [p.name for p in deleted] == [OLD[1]]
    assert "cannot delete" in caplog.text and OLD[0] in caplog.text


def test_the_daemon_makes_room_before_it_opens_its_new_logs(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    logs = _logs(tmp_path)
    usage = namedtuple("usage", "total used free")
    monkeypatch.setattr(log_retention.shutil, "disk_usage",
                        lambda p: usage(0, 0, Disk(logs, 0.0)(p)))
    assert log_retention.shutil is shutil
    cfg = daemon_config(tmp_path)

    async def scenario() -> None:
        link = await open_link(cfg, FakeTransport(), lambda: 0.0)
        try:
            names = sorted(p.name for p in logs.iterdir())
            # every old log is gone (0 MB free is always short), the new two are open
            assert [n for n in names if n in OLD] == []
            assert link.tlog is not None and link.tlog.path.name in names
            assert link.decisions is not None and link.decisions.path.name in names
            assert "notes.txt" in names
        finally:
            await link.session.close()
            for log in (link.decisions, link.tlog):
                if log is not None:
                    log.close()

    asyncio.run(scenario())
