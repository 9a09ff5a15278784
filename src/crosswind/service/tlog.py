"""MAVLink telemetry log (.tlog) readable by pymavlink's tools (mavlogdump.py, MAVExplorer).

Each record is an 8-byte big-endian timestamp in microseconds since the epoch followed by one
whole MAVLink packet. Received packets come from the session's dispatch (one message each, so
records stay aligned even on a byte-stream transport); sent packets from the transport wrapper,
after they went out. The log is best effort: an OSError (a full disk) disables it with one error
and never reaches the uplink or the guidance that called (a log must not silence the vehicle).
"""

from __future__ import annotations

import contextlib
import logging
import os
import struct
import time
from pathlib import Path
from typing import Any, BinaryIO

from crosswind.mavlink.transport import Receiver, Transport

log = logging.getLogger("crosswind.tlog")

GLOB = "crosswind-*.tlog"
"""The tlogs of a state directory's logs/ (one per daemon start, named by its time)."""


def tlog_path(logs_dir: Path, stamp: str) -> Path:
    return logs_dir / f"crosswind-{stamp}.tlog"


class TlogWriter:
    def __init__(self, path: Path, wall_clock: Any = time.time) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        # 0600: the log holds every parameter and signed frame of the flight
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o600)
        self._file: BinaryIO | None = os.fdopen(fd, "ab")
        self._clock = wall_clock

    def write(self, packet: bytes) -> None:
        if self._file is None or not packet:
            return
        try:
            self._file.write(struct.pack(">Q", int(self._clock() * 1e6)) + packet)
        except OSError as exc:
            self._stop(exc)

    def _stop(self, exc: OSError) -> None:
        """Disable the log after a write failed: one error, the file dropped."""
        log.error("tlog %s stopped: %s (the link carries on without it)", self.path, exc)
        file, self._file = self._file, None
        if file is not None:
            with contextlib.suppress(OSError):
                file.close()

    def on_message(self, msg: Any) -> None:
        """Session subscriber ("*"): log a received message's original bytes."""
        if msg.get_type() == "SETUP_SIGNING":
            return  # it carries a secret key in clear (MAVLink signing spec, "Logging")
        buf = msg.get_msgbuf()
        if buf:
            self.write(bytes(buf))

    def flush(self) -> None:
        if self._file is not None:
            try:
                self._file.flush()
            except OSError as exc:
                self._stop(exc)

    def close(self) -> None:
        file, self._file = self._file, None
        if file is not None:
            try:
                file.close()
            except OSError as exc:
                log.error("tlog %s: closing it failed: %s", self.path, exc)


class TlogTransport:
    """Wraps a transport so every packet we send is also written to the tlog, once sent."""

    def __init__(self, inner: Transport, writer: TlogWriter) -> None:
        self._inner = inner
        self._writer = writer

    def set_receiver(self, receiver: Receiver) -> None:
        self._inner.set_receiver(receiver)

    async def send(self, data: bytes) -> None:
        dropped = getattr(self._inner, "tx_dropped", 0)
        await self._inner.send(data)
        # A packet the transport dropped (serial unplugged, TCP reconnecting, udpin before any
        # peer, a line that does not drain) never went out: recorded as sent, the tlog showed
        # e.g. a hand-back the autopilot never got.
        if getattr(self._inner, "tx_dropped", 0) == dropped:
            self._writer.write(data)

    async def close(self) -> None:
        await self._inner.close()
