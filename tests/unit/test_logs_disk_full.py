"""A full disk (OSError ENOSPC) stops a log, never the uplink or the guidance path.

The tlog wraps the transport and taps every received message, and the decision log is written
on every guidance update: an OSError from either must not propagate. The log is disabled and
one error says it stopped and why.
"""

from __future__ import annotations

import asyncio
import errno
import logging
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest
from mavlink import FakeTransport

from crosswind.guidance.controller import ControllerOutput, Setpoints
from crosswind.guidance.landing.machine import LandingPhase
from crosswind.service.decision_log import DecisionLog
from crosswind.service.tlog import TlogTransport, TlogWriter


class FullFile:
    """A file on a full disk: every write (and the flush of close) raises ENOSPC."""

    def __init__(self) -> None:
        self.writes = 0
        self.closed = False

    def _full(self) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    def write(self, data: Any) -> int:
        self.writes += 1
        self._full()
        return 0

    def flush(self) -> None:
        self._full()

    def close(self) -> None:
        self.closed = True
        self._full()


def errors(caplog: pytest.LogCaptureFixture) -> list[str]:
    return [r.getMessage() for r in caplog.records if r.levelno >= logging.ERROR]


def full_tlog(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> tuple[TlogWriter, FullFile]:
    writer = TlogWriter(tmp_path / "logs" / "x.tlog")
    full = FullFile()
    monkeypatch.setattr(writer, "_file", full)
    return writer, full


def test_sent_packet_goes_out_when_the_tlog_cannot_be_written(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    writer, full = full_tlog(tmp_path, monkeypatch)
    inner = FakeTransport()
    link = TlogTransport(inner, writer)

    async def scenario() -> None:
        await link.send(b"\xfd heartbeat")
        await link.send(b"\xfd setpoint")

    asyncio.run(scenario())
    assert inner.sent == [b"\xfd heartbeat", b"\xfd setpoint"]
    assert full.writes == 1  # disabled after the first failure
    (error,) = errors(caplog)
    assert "tlog" in error and "stopped" in error and "No space left on device" in error
    writer.flush()
    writer.close()  # the daemon's cleanup: nothing raises
    assert errors(caplog) == [error]


def test_received_message_with_a_full_tlog_raises_nothing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    writer, full = full_tlog(tmp_path, monkeypatch)
    msg = SimpleNamespace(get_msgbuf=lambda: bytearray(b"\xfd attitude"),
                          get_type=lambda: "ATTITUDE")
    writer.on_message(msg)
    writer.on_message(msg)
    assert full.writes == 1
    assert len(errors(caplog)) == 1


class Recorder:
    def __init__(self, order: list[str]) -> None:
        self.order = order

    def write(self, data: bytes) -> int:
        self.order.append(f"logged {data[8:]!r}")
        return len(data)


def test_tlog_records_the_packet_after_sending_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    writer = TlogWriter(tmp_path / "x.tlog", wall_clock=lambda: 1.0)
    order: list[str] = []
    monkeypatch.setattr(writer, "_file", Recorder(order))
    inner = FakeTransport()
    inner.on_send = lambda data: order.append(f"sent {data!r}")
    asyncio.run(TlogTransport(inner, writer).send(b"abc"))
    assert order == ["sent b'abc'", "logged b'abc'"]


def _update() -> tuple[Any, ControllerOutput]:
    state = SimpleNamespace(time_s=1.0, position_ned=(0.0, 0.0, -50.0), altitude_m=50.0,
                            range_height_m=None, airspeed_mps=20.0, course_rad=0.0, roll_rad=0.0)
    sp = Setpoints(0.0, 50.0, 20.0, LandingPhase.PATTERN, False, 0.5, 0.0, 0.0, 0.0, "A")
    return state, ControllerOutput(sp, ())


def test_decision_log_on_a_full_disk_stops_with_one_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    log = DecisionLog(tmp_path / "logs" / "decisions-x.jsonl")
    full = FullFile()
    monkeypatch.setattr(log, "_file", full)
    state, out = _update()
    log.write(state, out, 1)
    log.write(state, out, 1)
    log.close()
    assert full.writes == 1
    (error,) = errors(caplog)
    assert "decision log" in error and "stopped" in error and "No space left on device" in error


def test_the_tlog_is_private_and_never_holds_a_signing_key(tmp_path: Path) -> None:
    from crosswind.mavlink.codec import MavCodec, dialect

    writer = TlogWriter(tmp_path / "flight.tlog")
    gcs = MavCodec(255, 190)
    secret = bytes(range(32))
    for msg in (dialect.MAVLink_setup_signing_message(1, 191, secret, 123),
                dialect.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3)):
        (decoded,) = MavCodec(1, 191).feed(gcs.encode(msg))
        writer.on_message(decoded)
    writer.close()
    data = (tmp_path / "flight.tlog").read_bytes()
    assert secret not in data and len(data) > 0  # the heartbeat is there, the key is not
    assert (tmp_path / "flight.tlog").stat().st_mode & 0o777 == 0o600
