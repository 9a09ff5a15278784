"""Byte transports for MAVLink: connection strings, UDP in/out, TCP client, serial.

A transport moves opaque bytes; it knows nothing of MAVLink framing (that is codec.py).
Every transport has the same small surface (`Transport`): `set_receiver(callback)`,
`async send(data)` and an idempotent `async close()`, so the session and the tests can
swap a real link for a FakeTransport.
"""

from __future__ import annotations

import asyncio
import contextlib
import functools
import logging
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal, Protocol, cast

from crosswind.aiotasks import cancel_and_wait

__all__ = [
    "ConnectionSpec",
    "ConnectionStringError",
    "LinkOpenError",
    "MavlinkError",
    "SerialTransport",
    "TcpClientTransport",
    "Transport",
    "UdpTransport",
    "open_transport",
    "parse_connection",
]

_log = logging.getLogger(__name__)

Receiver = Callable[[bytes], None]
Kind = Literal["udpin", "udpout", "tcp", "serial"]

EXPECTED_FORMS = (
    "udpin:HOST:PORT (listen, reply to the last peer), udpout:HOST:PORT, "
    "tcp:HOST:PORT (client), serial:DEVICE:BAUD"
)


class MavlinkError(Exception):
    """Base of every error raised by crosswind.mavlink."""


class FileLineError(MavlinkError, ValueError):
    """A line of a ground-station file that cannot be read: names the line, field and value
    (the parameter files and QGC WPL missions share this shape)."""

    def __init__(self, source: str, line: int, field: str, value: str, rule: str) -> None:
        super().__init__(f"{source}:{line}: {field} {value!r}: {rule}")
        self.line = line
        self.field = field
        self.value = value


class ConnectionStringError(MavlinkError, ValueError):
    """A connection string that does not match one of the expected forms."""


class LinkOpenError(MavlinkError):
    """The link cannot be opened (serial device missing, udpin port in use, host unknown);
    the message names the connection string and the OS error."""


class Transport(Protocol):
    """What the session needs from a link: push received bytes, send bytes, close once."""

    def set_receiver(self, receiver: Receiver) -> None:
        """Install the callback that gets every chunk of received bytes."""

    async def send(self, data: bytes) -> None:
        """Send bytes; drops them (and counts the drop) while the link is down."""

    async def close(self) -> None:
        """Release the link; safe to call more than once."""


@dataclass(frozen=True)
class ConnectionSpec:
    """A parsed connection string; `host`/`port` for the network kinds, `device`/`baudrate`
    for serial."""

    kind: Kind
    host: str = ""
    port: int = 0
    device: str = ""
    baudrate: int = 0

    def __str__(self) -> str:
        if self.kind == "serial":
            return f"serial:{self.device}:{self.baudrate}"
        return f"{self.kind}:{self.host}:{self.port}"


def _bad(text: str, why: str) -> ConnectionStringError:
    return ConnectionStringError(
        f"connection string {text!r}: {why}; expected one of {EXPECTED_FORMS}"
    )


def _int_field(text: str, field: str, value: str, lo: int, hi: int) -> int:
    try:
        number = int(value)
    except ValueError:
        raise _bad(text, f"{field} {value!r} is not an integer") from None
    if not lo <= number <= hi:
        raise _bad(text, f"{field} {number} is outside [{lo}, {hi}]")
    return number


def parse_connection(text: str) -> ConnectionSpec:
    """Parse `udpin:0.0.0.0:14550`, `udpout:host:port`, `tcp:host:port`, `serial:dev:baud`.

    Raises ConnectionStringError (a ValueError) naming the string and the expected forms.
    Port 0 is accepted for udpin only (an ephemeral port, useful for tests).
    """
    kind, sep, rest = text.strip().partition(":")
    if not sep:
        raise _bad(text, "missing ':' after the link kind")
    # rpartition so that a serial device path may itself contain ':' (rare, but legal).
    first, sep, last = rest.rpartition(":")
    if not sep or not first or not last:
        raise _bad(text, f"kind {kind!r} needs two fields after it")
    if kind == "serial":
        baud = _int_field(text, "baud rate", last, 1, 20_000_000)
        return ConnectionSpec("serial", device=first, baudrate=baud)
    if kind in ("udpin", "udpout", "tcp"):
        port = _int_field(text, "port", last, 0 if kind == "udpin" else 1, 65535)
        return ConnectionSpec(cast(Kind, kind), host=first, port=port)
    raise _bad(text, f"unknown link kind {kind!r}")


class _BaseTransport:
    """Receiver plumbing and counters shared by the concrete transports."""

    def __init__(self) -> None:
        self._receiver: Receiver | None = None
        self._closed = False
        self.tx_bytes = 0
        self.rx_bytes = 0
        self.tx_dropped = 0

    def set_receiver(self, receiver: Receiver) -> None:
        self._receiver = receiver

    def _deliver(self, data: bytes) -> None:
        self.rx_bytes += len(data)
        if self._receiver is not None:
            try:
                self._receiver(data)
            except Exception:
                # A bug upstream must not kill the socket's protocol callbacks.
                _log.exception("receiver raised on %d bytes", len(data))


class _Datagram(asyncio.DatagramProtocol):
    def __init__(self, owner: UdpTransport) -> None:
        self._owner = owner

    def datagram_received(self, data: bytes, addr: tuple[str | int, ...]) -> None:
        self._owner._on_datagram(data, (str(addr[0]), int(addr[1])))

    def error_received(self, exc: Exception) -> None:
        # ICMP port unreachable while the peer is not up yet: expected, not fatal.
        self._owner._on_error(exc)


class UdpTransport(_BaseTransport):
    """udpin (bind, reply to the last peer) or udpout (fixed remote)."""

    def __init__(self, spec: ConnectionSpec) -> None:
        super().__init__()
        if spec.kind not in ("udpin", "udpout"):
            raise ValueError(f"UdpTransport: kind {spec.kind!r} is not udpin/udpout")
        self.spec = spec
        self._transport: asyncio.DatagramTransport | None = None
        self.peer: tuple[str, int] | None = None
        self._error_logged = False  # an outage already warned about, until a datagram arrives

    async def open(self) -> None:
        loop = asyncio.get_running_loop()
        if self.spec.kind == "udpin":
            transport, _ = await loop.create_datagram_endpoint(
                lambda: _Datagram(self), local_addr=(self.spec.host, self.spec.port)
            )
        else:
            transport, _ = await loop.create_datagram_endpoint(
                lambda: _Datagram(self), remote_addr=(self.spec.host, self.spec.port)
            )
            self.peer = (self.spec.host, self.spec.port)
        self._transport = transport

    @property
    def local_address(self) -> tuple[str, int]:
        if self._transport is None:
            raise MavlinkError(f"{self.spec}: not open")
        host, port = self._transport.get_extra_info("sockname")[:2]
        return str(host), int(port)

    def _on_error(self, exc: Exception) -> None:
        # Was debug only: a udpout peer that is not listening (ECONNREFUSED on every heartbeat)
        # left the journal silent. One warning per outage, the repeats at debug.
        if self._error_logged:
            _log.debug("%s: %s", self.spec, exc)
            return
        self._error_logged = True
        _log.warning("%s: %s (is the peer up, at this address?); sending on", self.spec, exc)

    def _on_datagram(self, data: bytes, addr: tuple[str, int]) -> None:
        if self._error_logged:
            self._error_logged = False
            _log.info("%s: the peer answers again", self.spec)
        if self.spec.kind == "udpin":
            self.peer = addr
        self._deliver(data)

    async def send(self, data: bytes) -> None:
        if self._transport is None or self._closed or self.peer is None:
            self.tx_dropped += 1  # udpin before any peer has spoken: nowhere to send
            return
        if self.spec.kind == "udpin":
            self._transport.sendto(data, self.peer)
        else:
            self._transport.sendto(data)
        self.tx_bytes += len(data)

    async def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        if self._transport is not None:
            self._transport.close()


#: The most a TCP link queues in user space beyond the kernel's socket buffer; past it,
#: sends are dropped (tx_dropped) rather than waited for.
TCP_BACKLOG_BYTES = 16 * 1024


class TcpClientTransport(_BaseTransport):
    """TCP client that reconnects with exponential backoff (initial .. maximum seconds)."""

    def __init__(
        self,
        spec: ConnectionSpec,
        *,
        backoff_initial: float = 0.5,
        backoff_max: float = 8.0,
        connect_timeout: float = 5.0,
    ) -> None:
        super().__init__()
        if spec.kind != "tcp":
            raise ValueError(f"TcpClientTransport: kind {spec.kind!r} is not tcp")
        self.spec = spec
        self._backoff_initial = backoff_initial
        self._backoff_max = backoff_max
        self._connect_timeout = connect_timeout
        self._writer: asyncio.StreamWriter | None = None
        self._task: asyncio.Task[None] | None = None
        self.connected = asyncio.Event()
        self.connect_count = 0

    async def open(self) -> None:
        self._task = asyncio.create_task(self._run(), name=f"mavlink {self.spec}")

    async def _run(self) -> None:
        delay = self._backoff_initial
        down_since: float | None = None  # set once an outage has been logged
        while not self._closed:
            try:
                # A SYN into a black hole would otherwise wait for the OS timeout (minutes).
                reader, writer = await asyncio.wait_for(
                    asyncio.open_connection(self.spec.host, self.spec.port), self._connect_timeout
                )
            except OSError as exc:  # TimeoutError is an OSError
                # One warning per outage, not one per retry (every 8 s for as long as it lasts).
                if down_since is None:
                    down_since = time.monotonic()
                    _log.warning("%s: connect failed (%s); retrying every %g s at most",
                                 self.spec, exc, self._backoff_max)
                else:
                    _log.debug("%s: connect failed (%s), retry in %.1f s", self.spec, exc, delay)
                await asyncio.sleep(delay)
                delay = min(delay * 2.0, self._backoff_max)
                continue
            self._writer = writer
            self.connect_count += 1
            self.connected.set()
            rx_before = self.rx_bytes
            try:
                while chunk := await reader.read(4096):
                    if down_since is not None:  # the outage ends with the peer's first bytes
                        _log.info("%s: connected after %.1f s", self.spec,
                                  time.monotonic() - down_since)
                        down_since = None
                    self._deliver(chunk)
                why = "closed by the peer"  # SITL or mavlink-router stopped: EOF, was silent
            except OSError as exc:
                why = f"connection lost ({exc})"
            finally:
                self.connected.clear()
                self._writer = None
                # abort, not close: close() waits to flush what a peer that stopped reading
                # never takes, and the task (and the daemon's shutdown) hung on wait_closed().
                writer.transport.abort()
                with contextlib.suppress(OSError):
                    await writer.wait_closed()
            if self._closed:
                break
            if self.rx_bytes > rx_before:  # a real link ended: a new outage, backoff anew
                delay = self._backoff_initial
            # A forwarder (docker-proxy, ssh -L) accepts and hangs up while SITL behind it is
            # down: that connection carried nothing, so it is a retry of the same outage.
            if down_since is None:
                down_since = time.monotonic()
                _log.warning("%s: %s; reconnecting", self.spec, why)
            else:
                _log.debug("%s: %s, retry in %.1f s", self.spec, why, delay)
            await asyncio.sleep(delay)
            delay = min(delay * 2.0, self._backoff_max)

    async def send(self, data: bytes) -> None:
        writer = self._writer
        if writer is None or self._closed or writer.transport.is_closing():
            self.tx_dropped += 1
            return
        if writer.transport.get_write_buffer_size() > TCP_BACKLOG_BYTES:
            # A peer that stopped reading (paused SITL, stuck router) used to block drain() for
            # good: the session's tick, its heartbeat timeout and every sender with it.
            # Drop instead, as while the link is down; the data would be stale anyway.
            self.tx_dropped += 1
            return
        writer.write(data)
        self.tx_bytes += len(data)

    async def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        await cancel_and_wait([self._task])


class _SerialProtocol(asyncio.Protocol):
    def __init__(self, owner: SerialTransport) -> None:
        self._owner = owner

    def data_received(self, data: bytes) -> None:
        self._owner._deliver(data)

    def connection_lost(self, exc: Exception | None) -> None:
        self._owner._on_lost(exc)


#: The most a serial port queues in user space, in seconds of line time (8N1: 10 bits a
#: byte). More is a line slower than our traffic or a stalled adapter: a setpoint that old is
#: worse than none, so it is dropped (counted in tx_dropped) instead of sent late.
SERIAL_BACKLOG_S = 1.0


def _write_once(port: Any, data: bytes) -> int:
    """One non-blocking write(2), in place of pyserial's Serial.write for the asyncio transport.

    With write_timeout 0, pyserial's write() retries EAGAIN at once, in a loop
    (serialposix.Serial.write): a full kernel buffer (57600 baud, a stalled adapter) spun the
    event loop at 100 % CPU until the line drained, or until the watchdog killed us.
    BlockingIOError makes pyserial-asyncio-fast queue the bytes and wait for the fd instead.
    """
    try:
        return os.write(port.fd, data)
    except BlockingIOError:
        raise
    except OSError as exc:
        import serial  # comes with serial_asyncio_fast

        raise serial.SerialException(f"write failed: {exc}") from exc


class SerialTransport(_BaseTransport):
    """A serial port through pyserial-asyncio-fast (8N1, no flow control).

    The first open's error is the caller's (the daemon exits and systemd restarts it); a port
    lost later (a USB adapter unplugged: EIO, ENODEV or EOF) is reopened under the same name
    with exponential backoff (initial .. maximum seconds), sends dropped meanwhile."""

    def __init__(
        self, spec: ConnectionSpec, *, backoff_initial: float = 0.5, backoff_max: float = 8.0
    ) -> None:
        super().__init__()
        if spec.kind != "serial":
            raise ValueError(f"SerialTransport: kind {spec.kind!r} is not serial")
        self.spec = spec
        self._backoff_initial = backoff_initial
        self._backoff_max = backoff_max
        self._backlog_limit = max(1024, int(spec.baudrate * SERIAL_BACKLOG_S / 10))
        self._congested = False
        self._transport: asyncio.Transport | None = None
        self._lost: asyncio.Future[None] | None = None
        self._reopen_task: asyncio.Task[None] | None = None
        self.open_count = 0

    async def open(self) -> None:
        import serial_asyncio_fast  # local import: only serial users pay for it

        loop = asyncio.get_running_loop()
        self._lost = loop.create_future()
        transport, _ = await serial_asyncio_fast.create_serial_connection(
            loop, lambda: _SerialProtocol(self), self.spec.device, baudrate=self.spec.baudrate
        )
        port: Any = transport.get_extra_info("serial")
        if getattr(port, "fd", None) is not None:  # a POSIX device, not a socket:// URL
            port.write = functools.partial(_write_once, port)
        self._transport = transport
        self.open_count += 1

    def _on_lost(self, exc: Exception | None) -> None:
        self._transport = None
        if self._lost is not None and not self._lost.done():
            self._lost.set_result(None)
        if self._closed:
            return
        # Without this the port stayed dead for good after an unplug, every send dropped and
        # the replugged adapter never read: one warning, then silence for the rest of the run.
        _log.warning("%s: port lost (%s); reopening it (every %g s at most)",
                     self.spec, exc or "closed", self._backoff_max)
        self._reopen_task = asyncio.get_running_loop().create_task(
            self._reopen(time.monotonic()), name=f"reopen {self.spec}")

    async def _reopen(self, lost_at: float) -> None:
        delay = self._backoff_initial
        while True:
            await asyncio.sleep(delay)
            try:
                await self.open()
            except OSError as exc:  # still unplugged; logged once above, not per attempt
                _log.debug("%s: reopen failed (%s), retry in %.1f s", self.spec, exc, delay)
                delay = min(delay * 2.0, self._backoff_max)
                continue
            _log.info("%s: port reopened after %.1f s", self.spec, time.monotonic() - lost_at)
            return

    async def send(self, data: bytes) -> None:
        transport = self._transport
        if transport is None or self._closed:
            self.tx_dropped += 1
            return
        queued = transport.get_write_buffer_size()
        if queued > self._backlog_limit:
            self.tx_dropped += 1
            if not self._congested:
                self._congested = True
                _log.warning("%s: over %d bytes waiting for the line (%g s at this baud "
                             "rate): dropping what we send until it drains",
                             self.spec, self._backlog_limit, SERIAL_BACKLOG_S)
            return
        if queued == 0:
            self._congested = False
        transport.write(data)
        self.tx_bytes += len(data)

    async def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        await cancel_and_wait([self._reopen_task])
        transport = self._transport
        if transport is not None:
            if transport.get_write_buffer_size() > 0:
                # A line that does not drain would never finish a graceful close (nor its
                # tcdrain in the executor): discard what is queued, it is stale anyway.
                with contextlib.suppress(Exception):
                    transport.get_extra_info("serial").reset_output_buffer()
                transport.abort()
            else:
                transport.close()
            if self._lost is not None:
                # The serial transport closes from an executor; do not hang on a dead port.
                with contextlib.suppress(TimeoutError):
                    await asyncio.wait_for(asyncio.shield(self._lost), 2.0)


AnyTransport = UdpTransport | TcpClientTransport | SerialTransport


async def open_transport(spec: ConnectionSpec | str) -> AnyTransport:
    """Open the transport a spec (or connection string) names. TCP connects in the background."""
    if isinstance(spec, str):
        spec = parse_connection(spec)
    transport: AnyTransport
    if spec.kind in ("udpin", "udpout"):
        transport = UdpTransport(spec)
    elif spec.kind == "tcp":
        transport = TcpClientTransport(spec)
    else:
        transport = SerialTransport(spec)
    try:
        await transport.open()
    except OSError as exc:  # SerialException and socket.gaierror are OSErrors too
        # At start-up this must reach the journal as one line naming the link (the daemon
        # exits 1 and systemd restarts it, e.g. until udev has created the device), not as a
        # traceback naming only a bare errno.
        raise LinkOpenError(f"cannot open {spec}: {exc}") from exc
    return transport
