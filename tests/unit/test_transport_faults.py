"""Real link failures on real sockets and pseudo-terminals: a busy or missing port at start-up,
a USB-serial adapter unplugged and plugged back, a serial or TCP peer that stops reading, a
TCP peer that goes away, an unreachable udpout peer. Each test is bounded (about a second)."""

from __future__ import annotations

import asyncio
import logging
import os
import socket
import tty
from collections.abc import Awaitable, Callable
from pathlib import Path

import pytest

from crosswind.mavlink.transport import (
    LinkOpenError,
    open_transport,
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
