"""The shipped systemd unit is valid and keeps its safety properties."""

from __future__ import annotations

import configparser
import pathlib
import shutil
import subprocess
import sys

import pytest

UNIT = pathlib.Path(__file__).resolve().parents[2] / "config" / "systemd" / "crosswind.service"
needs_systemd = pytest.mark.skipif(
    shutil.which("systemd-analyze") is None, reason="systemd-analyze is not installed here"
)


def _verify(text: str, tmp_path: pathlib.Path) -> subprocess.CompletedProcess[str]:
    # systemd-analyze checks that ExecStart exists: point it at this venv's entry point.
    exe = pathlib.Path(sys.executable).with_name("crosswind")
    unit = tmp_path / "crosswind.service"
    unit.write_text(text.replace("/opt/crosswind/venv/bin/crosswind", str(exe)))
    return subprocess.run(
        ["systemd-analyze", "verify", str(unit)], capture_output=True, text=True, timeout=60
    )


@needs_systemd
def test_unit_passes_systemd_analyze_verify(tmp_path: pathlib.Path) -> None:
    result = _verify(UNIT.read_text(), tmp_path)
    assert result.returncode == 0, result.stderr
    assert "crosswind.service" not in result.stderr, result.stderr


@needs_systemd
def test_verify_catches_a_broken_unit(tmp_path: pathlib.Path) -> None:
    broken = UNIT.read_text().replace("Type=notify", "Type=notfy")
    result = _verify(broken, tmp_path)
    assert result.returncode != 0 or "Failed to parse service type" in result.stderr


def test_unit_keeps_watchdog_sandbox_and_unprivileged_user() -> None:
    cp = configparser.ConfigParser(strict=False, interpolation=None)
    cp.optionxform = str  # type: ignore[assignment, method-assign]
    cp.read_string(UNIT.read_text())
    svc = cp["Service"]
    assert svc["Type"] == "notify"
    assert float(svc["WatchdogSec"]) > 0
    assert svc["Restart"] == "on-failure"
    assert svc["User"] not in ("", "root")
    assert svc["ProtectSystem"] == "strict"
    assert svc["StateDirectory"] == "crosswind"
    assert svc["NoNewPrivileges"] == "true"


def test_unit_never_stops_restarting_and_reaches_the_usual_companion_uarts() -> None:
    """A port that appears late fails each start (exit 1): the default start limit would
    leave the board without guidance after five of them. configparser keeps only the last
    DeviceAllow, so those are read line by line."""
    text = UNIT.read_text()
    cp = configparser.ConfigParser(strict=False, interpolation=None)
    cp.optionxform = str  # type: ignore[assignment, method-assign]
    cp.read_string(text)
    assert cp["Unit"]["StartLimitIntervalSec"] == "0"
    allowed = {line.split("=", 1)[1].split()[0] for line in text.splitlines()
               if line.startswith("DeviceAllow=")}
    assert {"char-ttyAMA", "char-ttyS", "char-ttyTHS", "char-ttyUSB",
            "char-ttyACM"} <= allowed
