"""Configuration files with every kind of error (issue 6), through the real command line.

``crosswind check-config`` and ``crosswind run`` run as processes on a file with one fault
each; they must print one line per problem naming the file, the field, the value and the rule,
exit non-zero, and send no MAVLink: the connection is udpout to a UDP socket the test binds, and
that socket must have received nothing. A valid file run the same way does reach the socket
(the check is not vacuous).
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

REPO = Path(__file__).resolve().parents[2]
PATTERN = REPO / "config" / "landing" / "paper_table6.yaml"
AIRCRAFT = REPO / "config" / "aircraft.yaml"
KEY = bytes(range(1, 33))


@pytest.fixture
def udp() -> Iterator[socket.socket]:
    """Where the daemon would send its first heartbeat (udpout)."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    yield sock
    sock.close()


def received(sock: socket.socket) -> bytes:
    """Whatever arrived so far (b"" if nothing)."""
    sock.setblocking(False)
    try:
        return sock.recv(4096)
    except BlockingIOError:
        return b""


def config_text(port: int, mavlink: str = "", rest: str = "", state_dir: str = "state") -> str:
    lines = ["mavlink:", f"  connection: udpout:127.0.0.1:{port}"]
    lines += [f"  {line}" for line in mavlink.splitlines()]
    lines += ["landing:", f"  pattern: {PATTERN}", f"  aircraft: {AIRCRAFT}",
              f"state_dir: {state_dir}", "logging: {tlog: false, decisions: false}"]
    return "\n".join(lines) + "\n" + rest


@dataclass
class Result:
    code: int
    out: str

    def problems(self, config: Path) -> list[str]:
        return [line for line in self.out.splitlines() if f"{config}: " in line]


#: As root, run without the capabilities that bypass file modes, so a mode-0000 file is as
#: unreadable as it is for the unprivileged crosswind user under systemd.
NO_DAC_OVERRIDE = ["setpriv", "--inh-caps=-all",
                   "--bounding-set=-dac_override,-dac_read_search", "--"]


def crosswind(command: str, config: Path, *, unprivileged: bool = False) -> Result:
    prefix = NO_DAC_OVERRIDE if unprivileged and os.geteuid() == 0 else []
    proc = subprocess.run(
        [*prefix, sys.executable, "-m", "crosswind.service.cli", command, "--config",
         str(config)], capture_output=True, text=True, timeout=60, cwd=config.parent)
    return Result(proc.returncode, proc.stdout + proc.stderr)


def key_file(directory: Path, data: bytes = KEY, mode: int = 0o600) -> Path:
    path = directory / "signing.key"
    path.write_bytes(data)
    path.chmod(mode)
    return path


# Each case: (id, mavlink lines, other top-level lines, fragments the one problem line holds).
CONFIG_CASES: list[tuple[str, str, str, list[str]]] = [
    ("yaml syntax", "component_id: [191\n", "", ["line 4", "not valid YAML"]),
    ("unknown field", "colour: red", "", ["mavlink.colour: 'red': unknown field (known: "]),
    ("unknown top-level field", "", "autopilot: arduplane\n",
     ["autopilot: 'arduplane': unknown field"]),
    ("wrong type", "component_id: abc", "", ["mavlink.component_id: 'abc': must be an integer"]),
    ("wrong type bool", "require_signed: 'yes'", "",
     ["mavlink.require_signed: 'yes': must be true or false"]),
    ("out of range", "telemetry_rate_hz: 500", "",
     ["mavlink.telemetry_rate_hz: 500: must be within [1.0, 100.0]"]),
    ("not finite", "heartbeat_timeout_s: .nan", "",
     ["mavlink.heartbeat_timeout_s: nan: must be a finite number"]),
    ("bad choice", "", "policies: {hand_back: land}\n",
     ["policies.hand_back: 'land': must be one of: leave, loiter, rtl"]),
    ("bad connection string", "", "",
     ["mavlink.connection: 'carrier-pigeon': missing ':' after the link kind; expected one of "
      "udpin:HOST:PORT"]),
    ("missing key file", "signing_key_file: nowhere.key", "",
     ["mavlink.signing_key_file: 'nowhere.key': file not found"]),
    ("require_signed without a key", "require_signed: true", "",
     ["mavlink.require_signed: True: needs signing_key_file or signing_passphrase"]),
]


@pytest.mark.parametrize("command", ["check-config", "run"])
@pytest.mark.parametrize(("kind", "mavlink", "rest", "fragments"), CONFIG_CASES,
                         ids=[c[0] for c in CONFIG_CASES])
def test_config_error_is_one_clear_line_and_nothing_is_sent(
        tmp_path: Path, udp: socket.socket, command: str, kind: str, mavlink: str, rest: str,
        fragments: list[str], reliability: Any) -> None:
    port = udp.getsockname()[1]
    text = config_text(port, mavlink, rest)
    if kind == "bad connection string":
        text = text.replace(f"udpout:127.0.0.1:{port}", "carrier-pigeon")
    config = tmp_path / "crosswind.yaml"
    config.write_text(text)
    result = crosswind(command, config)
    assert result.code == 2, result.out
    (problem,) = result.problems(config)
    assert problem.startswith(f"crosswind: {config}: ")
    for fragment in fragments:
        assert fragment in problem
    assert "Traceback" not in result.out
    assert received(udp) == b""
    reliability.record("config", f"{kind} ({command})", "refused")


@pytest.mark.parametrize("command", ["check-config", "run"])
def test_several_errors_are_all_reported_at_once(tmp_path: Path, udp: socket.socket,
                                                 command: str) -> None:
    config = tmp_path / "crosswind.yaml"
    config.write_text(config_text(udp.getsockname()[1], "component_id: 0\nsystem_id: -1",
                                  "altitude_frame: agl\n"))
    result = crosswind(command, config)
    assert result.code == 2
    assert result.problems(config) == [
        f"crosswind: {config}: mavlink.system_id: -1: must be within [0, 255]",
        f"crosswind: {config}: mavlink.component_id: 0: must be within [1, 255]",
        f"crosswind: {config}: altitude_frame: 'agl': must be relative or amsl",
    ]
    assert received(udp) == b""


@pytest.mark.parametrize("command", ["check-config", "run"])
def test_missing_config_file_is_named(tmp_path: Path, command: str) -> None:
    config = tmp_path / "absent.yaml"
    result = crosswind(command, config)
    assert result.code == 2
    assert result.problems(config) == [
        f"crosswind: {config}: cannot read: No such file or directory"]


# -- signing keys: checked when the daemon opens its link, before any traffic ----------------


KEY_CASES: list[tuple[str, bytes, int, str]] = [
    ("key of the wrong length", KEY[:31], 0o600,
     "holds 31 bytes; the rule is exactly 32 raw bytes (head -c32 /dev/urandom) or 64 "
     "hexadecimal characters"),
    ("key file readable by others", KEY, 0o644,
     "has mode 0644, accessible by group or others; the rule is 0600 or 0400"),
    ("all-zero key", bytes(32), 0o600, "is all zero bytes"),
]


def check_key_refusal(result: Result, config: Path, key: Path, why: str,
                      udp: socket.socket) -> None:
    assert result.code == 2, result.out
    (problem,) = result.problems(config)
    assert f"{config}: mavlink.signing_key_file: '{key}': {why}" in problem
    assert "Traceback" not in result.out
    assert received(udp) == b""


@pytest.mark.parametrize(("kind", "data", "mode", "why"), KEY_CASES, ids=[c[0] for c in KEY_CASES])
def test_bad_key_stops_run_before_any_traffic(tmp_path: Path, udp: socket.socket, kind: str,
                                              data: bytes, mode: int, why: str,
                                              reliability: Any) -> None:
    key = key_file(tmp_path, data, mode)
    config = tmp_path / "crosswind.yaml"
    config.write_text(config_text(udp.getsockname()[1], f"signing_key_file: {key}"))
    check_key_refusal(crosswind("run", config), config, key, why, udp)
    assert not (tmp_path / "state").exists()  # stopped before it touched the state directory
    reliability.record("config", f"{kind} (run)", "refused")


@pytest.mark.parametrize(("kind", "data", "mode", "why"), KEY_CASES, ids=[c[0] for c in KEY_CASES])
def test_bad_key_is_reported_by_check_config(tmp_path: Path, udp: socket.socket, kind: str,
                                             data: bytes, mode: int, why: str) -> None:
    key = key_file(tmp_path, data, mode)
    config = tmp_path / "crosswind.yaml"
    config.write_text(config_text(udp.getsockname()[1], f"signing_key_file: {key}"))
    check_key_refusal(crosswind("check-config", config), config, key, why, udp)


@pytest.mark.skipif(os.geteuid() == 0 and shutil.which("setpriv") is None,
                    reason="root without setpriv: every file is readable")
def test_unreadable_key_file_stops_run_before_any_traffic(tmp_path: Path, udp: socket.socket,
                                                          reliability: Any) -> None:
    # Mode 0000 passes the privacy rule (nobody else may read it) but the daemon cannot read it
    # either: the mistake of a key installed for the wrong user.
    key = key_file(tmp_path, KEY, 0o000)
    config = tmp_path / "crosswind.yaml"
    config.write_text(config_text(udp.getsockname()[1], f"signing_key_file: {key}"))
    result = crosswind("run", config, unprivileged=True)
    check_key_refusal(result, config, key, "cannot read: Permission denied", udp)
    reliability.record("config", "unreadable key file (run)", "refused")


@pytest.mark.parametrize("command", ["check-config", "run"])
def test_connection_string_with_a_bad_port_is_a_config_error(tmp_path: Path,
                                                             command: str) -> None:
    config = tmp_path / "crosswind.yaml"
    config.write_text(config_text(0).replace("udpout:127.0.0.1:0", "udpin:127.0.0.1:99999"))
    result = crosswind(command, config)
    assert result.code == 2
    (problem,) = result.problems(config)
    assert "mavlink.connection: 'udpin:127.0.0.1:99999': port 99999 is outside" in problem
    assert "Traceback" not in result.out


def test_a_valid_config_does_reach_the_socket(tmp_path: Path, udp: socket.socket) -> None:
    """The control: the same harness sees the daemon's first heartbeat with a good file."""
    config = tmp_path / "crosswind.yaml"
    config.write_text(config_text(udp.getsockname()[1], f"signing_key_file: {key_file(tmp_path)}"))
    proc = subprocess.Popen([sys.executable, "-m", "crosswind.service.cli", "run", "--config",
                             str(config)], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            cwd=tmp_path)
    try:
        udp.settimeout(30.0)  # a hang guard, not a measurement
        data = udp.recv(4096)
    finally:
        proc.send_signal(signal.SIGTERM)
        out, _ = proc.communicate(timeout=30)
    assert data[0] == 0xFD and data[2] & 0x01  # MAVLink 2, signed
    assert proc.returncode == 0, out


# -- values that were read too late or not at all (audit h3) ----------------------------------


LATE_CASES: list[tuple[str, str, str, list[str]]] = [
    ("logging switches not booleans", "logging: {tlog: false, decisions: false}",
     'logging: {tlog: "false", decisions: 0}',
     ["logging.tlog: 'false': must be true or false",
      "logging.decisions: 0: must be true or false"]),
    ("empty landing.pattern", f"  pattern: {PATTERN}", "  pattern:",
     ["landing.pattern: None: is required (a landing pattern YAML file)"]),
    ("null landing.aircraft", f"  aircraft: {AIRCRAFT}", "  aircraft: ~",
     ["landing.aircraft: None: is required (an aircraft limits YAML file)"]),
    ("empty landing.waypoints with source wpl", f"  aircraft: {AIRCRAFT}",
     f"  aircraft: {AIRCRAFT}\n  source: wpl\n  waypoints:",
     ["landing.waypoints: None: needed with source wpl"]),
]


@pytest.mark.parametrize("command", ["check-config", "run", "params export"])
@pytest.mark.parametrize(("kind", "old", "new", "expected"), LATE_CASES,
                         ids=[c[0] for c in LATE_CASES])
def test_empty_or_mistyped_values_are_config_errors(
        tmp_path: Path, udp: socket.socket, command: str, kind: str, old: str, new: str,
        expected: list[str]) -> None:
    config = tmp_path / "crosswind.yaml"
    text = config_text(udp.getsockname()[1])
    assert old in text
    config.write_text(text.replace(old, new))
    words = command.split()
    proc = subprocess.run([sys.executable, "-m", "crosswind.service.cli", *words, "--config",
                           str(config)], capture_output=True, text=True, timeout=60,
                          cwd=tmp_path)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 2, out
    assert "Traceback" not in out
    prefix = "crosswind params export: " if words[0] == "params" else "crosswind: "
    assert Result(proc.returncode, out).problems(config) == [
        f"{prefix}{config}: {e}" for e in expected]
    assert received(udp) == b""
    assert not (tmp_path / "state").exists()  # no logs opened, nothing written


@pytest.mark.parametrize("command", ["check-config", "run"])
def test_typos_in_the_landing_and_aircraft_files_stop_the_daemon(
        tmp_path: Path, udp: socket.socket, command: str) -> None:
    # Accepted silently, they left the defaults in force (flare gain 0.5, bank 20 deg).
    landing, aircraft = tmp_path / "landing.yaml", tmp_path / "aircraft.yaml"
    landing.write_text(PATTERN.read_text().replace("  gain: 0.5", "  gian: 0.9"))
    aircraft.write_text(AIRCRAFT.read_text().replace("max_bank_deg: 20.0", "max_bank_dg: 45.0"))
    config = tmp_path / "crosswind.yaml"
    config.write_text(config_text(udp.getsockname()[1]).replace(str(PATTERN), str(landing)))
    result = crosswind(command, config)
    assert result.code == 2, result.out
    assert result.problems(landing) == [
        f"crosswind: {landing}: flare.gian: unknown field, got 0.9 "
        "(known: gain, touchdown_airspeed_mps)"]
    config.write_text(config_text(udp.getsockname()[1]).replace(str(AIRCRAFT), str(aircraft)))
    result = crosswind(command, config)
    assert result.code == 2, result.out
    (problem,) = result.problems(aircraft)
    assert problem.startswith(f"crosswind: {aircraft}: max_bank_dg: unknown field, got 45.0 "
                              "(known: airspeed_max_mps, ")
    assert "Traceback" not in result.out
    assert received(udp) == b""
    assert not (tmp_path / "state").exists()
