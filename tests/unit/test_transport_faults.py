"""Real link failures on real sockets and pseudo-terminals: a busy or missing port at start-up,
a USB-serial adapter unplugged and plugged back, a serial or TCP peer that stops reading, a
TCP peer that goes away, an unreachable udpout peer. Each test is bounded (about a second)."""

from __future__ import annotations

import asyncio
import logging
import os
import socket
import threading
import tty
from collections.abc import Awaitable, Callable
from pathlib import Path

import pytest

from crosswind.mavlink.transport import (
    LinkOpenError,
    SerialTransport,
    TcpClientTransport,
    open_transport,
    parse_connection,
)

LOGGER = "crosswind.mavlink.transport"


def run(scenario: Callable[[], Awaitable[None]]) -> None:
    asyncio.run(scenario())  # type: ignore[arg-type]


async def until(predicate: Callable[[], bool], timeout: float = 2.0) -> None:
    async with asyncio.timeout(timeout):
        while not predicate():
            await asyncio.sleep(0.005)


def warnings_of(caplog: pytest.LogCaptureFixture) -> list[str]:
    return [r.getMessage() for r in caplog.records
            if r.name == LOGGER and r.levelno >= logging.WARNING]


def free_port(kind: int = socket.SOCK_DGRAM) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Pty:
    """A pseudo-terminal whose slave is reached through a stable symlink, as a udev
    /dev/serial/by-id name is: unplug() closes the master (the device vanishes), plug() makes
    a new pair behind the same name."""

    def __init__(self, link: Path) -> None:
        self.link = link
        self.master = -1
        self._slave = -1
        self.plug()

    def plug(self) -> None:
        self.master, self._slave = os.openpty()
        tty.setraw(self.master)
        tty.setraw(self._slave)
        self.link.unlink(missing_ok=True)
        self.link.symlink_to(os.ttyname(self._slave))

    def unplug(self) -> None:
        os.close(self.master)
        os.close(self._slave)
        self.master = self._slave = -1
        self.link.unlink()

    def close(self) -> None:
        if self.master >= 0:
            self.unplug()


# -- start-up: the link cannot be opened -------------------------------------------------------


def test_a_udpin_port_in_use_is_an_open_error_naming_the_connection() -> None:
    async def scenario() -> None:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as busy:
            busy.bind(("127.0.0.1", 0))
            text = f"udpin:127.0.0.1:{busy.getsockname()[1]}"
            with pytest.raises(LinkOpenError) as info:
                await open_transport(text)
        assert str(info.value).startswith(f"cannot open {text}: ")
        assert "in use" in str(info.value)

    run(scenario)


def test_a_missing_serial_device_is_an_open_error_naming_the_connection(tmp_path: Path) -> None:
    async def scenario() -> None:
        text = f"serial:{tmp_path / 'ttyUSB0'}:57600"
        with pytest.raises(LinkOpenError) as info:
            await open_transport(text)
        assert str(info.value).startswith(f"cannot open {text}: ")
        assert "No such file or directory" in str(info.value)

    run(scenario)


def test_the_daemon_exits_1_with_one_line_when_its_port_is_in_use(
        tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    import dataclasses

    from test_daemon_fakes import daemon_config

    from crosswind.service.daemon import Daemon
    from crosswind.service.sdnotify import SdNotifier

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as busy:
        busy.bind(("127.0.0.1", 0))
        text = f"udpin:127.0.0.1:{busy.getsockname()[1]}"
        cfg = daemon_config(tmp_path)
        cfg = dataclasses.replace(cfg, mavlink=dataclasses.replace(cfg.mavlink, connection=text))
        caplog.set_level(logging.INFO)
        code = asyncio.run(Daemon(cfg, notifier=SdNotifier(address="")).run())
    assert code == 1  # not 2 (a bad file): systemd's Restart=on-failure tries again
    errors = [r for r in caplog.records if r.levelno >= logging.ERROR]
    assert len(errors) == 1, [r.getMessage() for r in errors]
    assert f"cannot open {text}: " in errors[0].getMessage()
    assert errors[0].exc_info is None  # one line, not a traceback


# -- serial ------------------------------------------------------------------------------------


def test_a_write_to_a_full_serial_port_does_not_stall_the_event_loop(tmp_path: Path) -> None:
    async def scenario() -> None:
        pty = Pty(tmp_path / "ttyACM0")
        port = SerialTransport(parse_connection(f"serial:{pty.link}:57600"))
        await port.open()
        assert port._transport is not None
        fd = port._transport.serial.fd  # type: ignore[attr-defined]
        with pytest.raises(BlockingIOError):  # fill the kernel's buffer to the brim
            while True:
                os.write(fd, b"\0" * 512)
        # the autopilot side reads again after 0.8 s; a send must not wait for that
        drained = threading.Event()

        def drain() -> None:
            drained.set()  # before the read: a write that waited for it sees the flag set
            os.read(pty.master, 1 << 16)

        unblock = threading.Timer(0.8, drain)
        unblock.start()
        try:
            await port.send(b"x" * 64)
            # An order, not a duration (a loaded machine must not fail it): the send is back
            # before the line drains; pyserial spun on EAGAIN inside write() until it did.
            returned_first = not drained.is_set()
        finally:
            unblock.join()
        assert returned_first
        got = bytearray()
        loop = asyncio.get_running_loop()
        loop.add_reader(pty.master, lambda: got.extend(os.read(pty.master, 1 << 16)))
        try:
            await until(lambda: got.endswith(b"x" * 64))  # queued, then written in order
        finally:
            loop.remove_reader(pty.master)
            await port.close()
            pty.close()

    run(scenario)


def test_a_serial_port_nobody_drains_queues_at_most_about_a_second_of_line_time(
        tmp_path: Path) -> None:
    async def scenario() -> None:
        pty = Pty(tmp_path / "ttyUSB0")
        port = SerialTransport(parse_connection(f"serial:{pty.link}:57600"))
        await port.open()
        try:
            for _ in range(200):  # 100 kB, ~17 s at 57600 baud
                await port.send(b"s" * 500)
            assert port._transport is not None
            queued = port._transport.get_write_buffer_size()
            assert queued <= 57600 // 10 + 500  # stale setpoints are worse than none
            assert port.tx_dropped > 0
            # what is queued is dropped, not waited for (it waited its 2 s timeout before)
            await asyncio.wait_for(port.close(), 1.5)
        finally:
            await port.close()
            pty.close()

    run(scenario)


def test_an_unplugged_serial_adapter_is_reopened_when_it_comes_back(
        tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    caplog.set_level(logging.DEBUG, logger=LOGGER)

    async def scenario() -> None:
        pty = Pty(tmp_path / "ttyUSB0")
        port = SerialTransport(parse_connection(f"serial:{pty.link}:57600"),
                               backoff_initial=0.01, backoff_max=0.04)
        got = bytearray()
        port.set_receiver(got.extend)
        await port.open()
        try:
            os.write(pty.master, b"before")
            await until(lambda: got == b"before")
            pty.unplug()
            await until(lambda: port._transport is None)
            await asyncio.sleep(0.3)  # several reopen attempts on a missing device
            await port.send(b"lost")
            assert port.tx_dropped == 1
            pty.plug()
            await until(lambda: port._transport is not None)
            os.write(pty.master, b"after")
            await until(lambda: got == b"beforeafter")
            await port.send(b"back")
            await until(lambda: os.read(pty.master, 64) == b"back")
        finally:
            await port.close()
            pty.close()

    run(scenario)
    warned = warnings_of(caplog)
    assert len(warned) == 1, warned  # once per outage, not once per attempt
    assert f"serial:{tmp_path / 'ttyUSB0'}:57600" in warned[0]
    assert any("reopened" in r.getMessage() for r in caplog.records if r.levelno == logging.INFO)


def test_a_session_on_an_unplugged_adapter_goes_lost_and_comes_back(tmp_path: Path) -> None:
    """The daemon's LINK_LOST path (its hand-back, owed until the link returns) hangs on the
    session's heartbeat timeout; the reopened port must bring the heartbeats back."""
    from crosswind.mavlink.codec import MavCodec, dialect
    from crosswind.mavlink.session import LinkState, MavlinkSession, SessionConfig

    async def scenario() -> None:
        pty = Pty(tmp_path / "ttyUSB0")
        port = SerialTransport(parse_connection(f"serial:{pty.link}:57600"),
                               backoff_initial=0.01, backoff_max=0.04)
        await port.open()
        session = MavlinkSession(port, SessionConfig(
            heartbeat_interval=0.05, heartbeat_timeout=0.2, tick_interval=0.01))
        states: list[LinkState] = []
        session.on_link_state(lambda _old, new: states.append(new))
        autopilot = MavCodec(1, 1)
        beat = autopilot.encode(dialect.MAVLink_heartbeat_message(1, 3, 0, 0, 4, 3))
        await session.start()
        try:
            os.write(pty.master, beat)
            await until(lambda: states == [LinkState.CONNECTED])
            pty.unplug()
            await until(lambda: states[-1] is LinkState.LOST)
            pty.plug()
            await until(lambda: port._transport is not None)
            from_us = MavCodec(1, 1)
            heard: list[object] = []
            loop = asyncio.get_running_loop()
            loop.add_reader(pty.master,
                            lambda: heard.extend(from_us.feed(os.read(pty.master, 4096))))
            try:
                await until(lambda: len(heard) > 0)  # our heartbeats reach the new port
                os.write(pty.master, beat)
                await until(lambda: states[-1] is LinkState.CONNECTED)
            finally:
                loop.remove_reader(pty.master)
        finally:
            await session.close()
            pty.close()

    run(scenario)


# -- TCP ---------------------------------------------------------------------------------------


def test_a_tcp_peer_that_stops_reading_never_blocks_a_send() -> None:
    async def scenario() -> None:
        with socket.socket() as server:
            server.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
            server.bind(("127.0.0.1", 0))
            server.listen(1)
            client = TcpClientTransport(parse_connection(
                f"tcp:127.0.0.1:{server.getsockname()[1]}"))
            await client.open()
            await asyncio.wait_for(client.connected.wait(), 2.0)
            peer, _ = server.accept()  # accepted, never read: SITL stopped in a debugger
            assert client._writer is not None
            client._writer.transport.get_extra_info("socket").setsockopt(
                socket.SOL_SOCKET, socket.SO_SNDBUF, 4096)
            try:
                for _ in range(50):  # 500 kB
                    await asyncio.wait_for(client.send(b"t" * 10_000), 0.5)
                assert client.tx_dropped > 0
                await asyncio.wait_for(client.close(), 1.0)  # nor the close, on its buffer
            finally:
                await client.close()
                peer.close()

    run(scenario)


def test_a_tcp_outage_is_logged_once_not_once_per_retry(caplog: pytest.LogCaptureFixture) -> None:
    caplog.set_level(logging.DEBUG, logger=LOGGER)

    async def scenario() -> None:
        writers: list[asyncio.StreamWriter] = []

        async def handle(_r: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
            writers.append(writer)
            writer.write(b"\xfd")  # the autopilot's first bytes

        server = await asyncio.start_server(handle, "127.0.0.1", 0)
        port = server.sockets[0].getsockname()[1]
        client = TcpClientTransport(parse_connection(f"tcp:127.0.0.1:{port}"),
                                    backoff_initial=0.01, backoff_max=0.04)
        await client.open()
        await until(lambda: len(writers) == 1)
        server.close()
        await server.wait_closed()
        writers[0].close()  # the peer (mavlink-router, SITL) goes away: a clean close
        await until(lambda: not client.connected.is_set())
        await asyncio.sleep(0.3)  # several refused reconnects
        server = await asyncio.start_server(handle, "127.0.0.1", port)
        await until(lambda: client.connect_count == 2)
        await client.close()
        server.close()
        await server.wait_closed()

    run(scenario)
    warned = warnings_of(caplog)
    assert len(warned) == 1, warned
    assert "closed by the peer" in warned[0]
    assert any("connected after" in r.getMessage() for r in caplog.records)


def test_a_tcp_peer_that_accepts_and_hangs_up_is_one_outage(
        caplog: pytest.LogCaptureFixture) -> None:
    """A port forwarder (docker-proxy, ssh -L) accepts while SITL behind it is down, then
    closes at once: that is no link, so no log line per connection and a growing backoff."""
    caplog.set_level(logging.DEBUG, logger=LOGGER)

    async def scenario() -> None:
        async def handle(_r: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
            writer.close()

        server = await asyncio.start_server(handle, "127.0.0.1", 0)
        client = TcpClientTransport(
            parse_connection(f"tcp:127.0.0.1:{server.sockets[0].getsockname()[1]}"),
            backoff_initial=0.01, backoff_max=0.08)
        await client.open()
        await asyncio.sleep(0.4)
        await client.close()
        server.close()
        await server.wait_closed()
        assert client.connect_count <= 10  # 0.01, 0.02, 0.04, 0.08, 0.08 ... s apart

    run(scenario)
    warned = warnings_of(caplog)
    assert len(warned) == 1, warned


# -- UDP ---------------------------------------------------------------------------------------


def test_an_unreachable_udpout_peer_is_warned_once_per_outage(
        caplog: pytest.LogCaptureFixture) -> None:
    caplog.set_level(logging.DEBUG, logger=LOGGER)

    async def scenario() -> None:
        port = free_port()
        client = await open_transport(f"udpout:127.0.0.1:{port}")
        for _ in range(5):  # ICMP port unreachable: ECONNREFUSED on the connected socket
            await client.send(b"hb")
            await asyncio.sleep(0.02)
        assert len(warnings_of(caplog)) == 1
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as peer:
            peer.bind(("127.0.0.1", port))
            await client.send(b"hb")
            _, addr = peer.recvfrom(16)
            peer.sendto(b"ap", addr)
            await until(lambda: client.rx_bytes == 2)
        for _ in range(3):  # a second outage is a second warning
            await client.send(b"hb")
            await asyncio.sleep(0.02)
        await client.close()

    run(scenario)
    warned = warnings_of(caplog)
    assert len(warned) == 2, warned
    assert all("udpout:127.0.0.1:" in w and "refused" in w for w in warned)


# -- the tlog on a link that is down -----------------------------------------------------------


def test_the_tlog_does_not_record_as_sent_what_a_down_link_dropped(tmp_path: Path) -> None:
    from crosswind.service.tlog import TlogTransport, TlogWriter

    async def scenario() -> None:
        inner = await open_transport("udpin:127.0.0.1:0")  # no peer yet: sends are dropped
        writer = TlogWriter(tmp_path / "x.tlog")
        link = TlogTransport(inner, writer)
        await link.send(b"\xfd hand-back")  # e.g. DO_SET_MODE while the link is dark
        writer.flush()
        assert (tmp_path / "x.tlog").stat().st_size == 0
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as peer:
            peer.sendto(b"hi", inner.local_address)
            await until(lambda: inner.rx_bytes == 2)
            await link.send(b"\xfd heartbeat")
        writer.flush()
        assert (tmp_path / "x.tlog").read_bytes()[8:] == b"\xfd heartbeat"
        await link.close()
        writer.close()

    run(scenario)
