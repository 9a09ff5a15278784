"""Process fixtures for loopback integration tests: the SITL plant, ``crosswind run``, a GCS.

- ``Rig.plant()`` starts ``crosswind-sitl`` on ``udpin:127.0.0.1:0`` (the daemon's link) and
  ``tcp:127.0.0.1:0`` (a ground station's): the OS picks free ports, read back from the ready
  line, so parallel runs never collide.
- ``Rig.daemon()`` writes a daemon YAML (udpout to the plant, the shipped pattern and
  aircraft, a state directory under the test's tmp_path) and starts ``crosswind run``.
- ``Rig.gcs()`` connects a pymavlink ground station (system 255) to the plant's TCP port; a
  reader thread records every message it sees (SIMSTATE truth, heartbeats, STATUSTEXT routed
  from component 191).
The plant flies from its ready line on, so the daemon engages wherever its wall-clock start-up
(times SPEEDUP) has left the aircraft: measured 5-21 s simulated, 89 m before A to 100 m past
it, under the suite's CPU load; the daemon's entry path covers every such start.
Every process is stopped at teardown (SIGTERM, then SIGKILL after 5 s), and when a test
fails its process logs are attached to the report. The waits are guards against a hang,
never measurements.
"""

from __future__ import annotations

import json
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
import yaml
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from crosswind.service.geodesy import LocalFrame

REPO = Path(__file__).resolve().parents[2]
HOME = "40.0,100.0,550"  # the landing file's origin: runway datum 550 m AMSL
AIRBORNE = "-150,0,30,0,13"  # 150 m south of A, 30 m up, flying north at 13 m/s
SPEEDUP = 8.0
LOGS = pytest.StashKey[list[tuple[str, Path]]]()
GUIDED, LOITER, AUTO, RTL = 15, 12, 10, 11
#: The landing file the daemon flies (Rig.daemon); the plant's runway is the same rectangle
#: (config/sitl/aircraft.yaml): threshold 150 m north of A, 300 m long along +X, 50 m wide.
LANDING = yaml.safe_load((REPO / "config" / "landing" / "paper_table6.yaml").read_text())
ORIGIN = LocalFrame(LANDING["origin"]["lat_deg"], LANDING["origin"]["lon_deg"],
                    LANDING["origin"]["alt_amsl_m"])
_RW = LANDING["runway"]
RUNWAY_N = (_RW["threshold_north_m"], _RW["threshold_north_m"] + _RW["length_m"])
RUNWAY_E, RUNWAY_HALF_WIDTH = _RW["threshold_east_m"], _RW["width_m"] / 2.0


def tail(path: Path, lines: int = 150) -> str:
    try:
        return "\n".join(path.read_text(errors="replace").splitlines()[-lines:])
    except OSError as exc:
        return f"(no log: {exc})"


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo[None]) -> Iterator[None]:
    """Attach the logs of this test's processes to a failed (or xfailed) report."""
    outcome = yield
    report = outcome.get_result()  # type: ignore[attr-defined]
    if report.when == "call" and (report.failed or hasattr(report, "wasxfail")):
        for name, path in item.stash.get(LOGS, []):
            report.sections.append((f"{name}: {path.name} (last lines)", tail(path)))


def wait_until(condition: Callable[[], bool], what: str, guard_s: float = 60.0) -> None:
    deadline = time.monotonic() + guard_s
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"gave up after {guard_s:.0f} s waiting for: {what}")
        time.sleep(0.05)


@dataclass
class Proc:
    name: str
    popen: subprocess.Popen[bytes]
    log: Path

    def alive(self) -> bool:
        return self.popen.poll() is None

    def stop(self, sig: int = signal.SIGTERM, wait_s: float = 5.0) -> int:
        if self.alive():
            self.popen.send_signal(sig)
            try:
                self.popen.wait(wait_s)
            except subprocess.TimeoutExpired:
                self.popen.kill()
                self.popen.wait()
        return int(self.popen.returncode)

    def kill(self) -> None:
        """SIGKILL: no hand-back, no cleanup, as a crash or power loss."""
        self.popen.kill()
        self.popen.wait()


@dataclass
class Plant(Proc):
    udp_port: int = 0
    tcp_port: int = 0


class Gcs:
    """A pymavlink ground station on the plant's TCP port, recording what it receives."""

    def __init__(self, port: int) -> None:
        self.sock = socket.create_connection(("127.0.0.1", port), timeout=5.0)
        self.sock.settimeout(0.2)
        self.mav = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
        self.messages: list[tuple[float, Any]] = []  # (wall time, message)
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._read, name="gcs reader", daemon=True)
        self._thread.start()

    def _read(self) -> None:
        while not self._stop.is_set():
            try:
                data = self.sock.recv(65536)
            except TimeoutError:
                continue
            except OSError:
                return
            if not data:
                return
            msgs = self.mav.parse_buffer(data) or []
            now = time.time()
            with self._lock:
                self.messages.extend((now, m) for m in msgs)

    def of_type(self, kind: str, component: int | None = None) -> list[Any]:
        with self._lock:
            return [m for _, m in self.messages if m.get_type() == kind
                    and (component is None or m.get_srcComponent() == component)]

    def plant_mode(self) -> int | None:
        beats = self.of_type("HEARTBEAT", component=1)
        return int(beats[-1].custom_mode) if beats else None

    def statustexts(self) -> list[str]:
        """crosswind's STATUSTEXT, chunks joined (a chunk under 50 bytes ends a text)."""
        out: list[str] = []
        parts: dict[int, list[str]] = {}
        for m in self.of_type("STATUSTEXT", component=191):
            if m.id == 0:
                out.append(m.text)
                continue
            parts.setdefault(m.id, []).append(m.text)
            if len(m.text.encode()) < 50:
                out.append("".join(parts.pop(m.id)))
        return out

    def has_text(self, fragment: str) -> bool:
        return any(fragment in t for t in self.statustexts())

    def send(self, msg: Any) -> None:
        self.sock.sendall(msg.pack(self.mav))
        self.mav.seq = (self.mav.seq + 1) % 256

    def set_mode(self, custom_mode: int) -> None:
        """SET_MODE as Mission Planner sends it (custom mode enabled)."""
        self.send(mavlink2.MAVLink_set_mode_message(
            1, mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, custom_mode))

    def close(self) -> None:
        self._stop.set()
        self.sock.close()
        self._thread.join(2.0)


@dataclass
class DaemonProc(Proc):
    state_dir: Path = field(default_factory=Path)
    started_at: float = 0.0

    def logs(self, pattern: str) -> list[Path]:
        return sorted((self.state_dir / "logs").glob(pattern))

    def decisions(self, path: Path | None = None) -> list[dict[str, Any]]:
        """The complete records of a decisions file the daemon may still be writing: a last
        line without its newline is a record being written, not a broken one."""
        path = path or self.logs("decisions-*.jsonl")[-1]
        text = path.read_text()
        if not text.endswith("\n"):
            text = text[:text.rfind("\n") + 1]
        return [json.loads(line) for line in text.splitlines() if line.strip()]


class Rig:
    """Starts and always stops this test's processes; registers their logs for the report."""

    def __init__(self, tmp: Path, item: pytest.Item) -> None:
        self.tmp = tmp
        self._item = item
        self._procs: list[Proc] = []
        self._gcs: list[Gcs] = []
        item.stash[LOGS] = []

    def _spawn(self, name: str, argv: list[str]) -> tuple[subprocess.Popen[bytes], Path]:
        log = self.tmp / f"{name}-{len(self._procs)}.log"
        out = log.open("wb")
        popen = subprocess.Popen(argv, cwd=REPO, stdout=out, stderr=subprocess.STDOUT,
                                 env={**os.environ, "PYTHONUNBUFFERED": "1"})
        out.close()
        self._item.stash[LOGS].append((name, log))
        return popen, log

    def plant(self, wind: str = "3,270", speedup: float = SPEEDUP) -> Plant:
        argv = [sys.executable, "-m", "crosswind_sitl.cli", "--config-dir",
                str(REPO / "config" / "sitl"), "--home", HOME, "--wind", wind, "--speedup",
                str(speedup), "--seed", "1", "--endpoint", "udpin:127.0.0.1:0",
                "--endpoint", "tcp:127.0.0.1:0", f"--airborne={AIRBORNE}"]
        popen, log = self._spawn("plant", argv)
        plant = Plant("plant", popen, log)
        self._procs.append(plant)
        ready = re.compile(r"crosswind-sitl ready: udpin:127\.0\.0\.1:(\d+) tcp:127\.0\.0\.1:(\d+)")
        found: list[re.Match[str]] = []

        def is_ready() -> bool:
            if not plant.alive():
                raise AssertionError(f"crosswind-sitl exited:\n{tail(log)}")
            m = ready.search(log.read_text(errors="replace"))
            if m:
                found.append(m)
            return bool(m)

        wait_until(is_ready, "the crosswind-sitl ready line", 30.0)
        plant.udp_port, plant.tcp_port = int(found[0].group(1)), int(found[0].group(2))
        return plant

    def daemon(self, plant: Plant, state_dir: Path | None = None, **policies: Any) -> DaemonProc:
        state_dir = state_dir or self.tmp / "state"
        config = {
            "mavlink": {"connection": f"udpout:127.0.0.1:{plant.udp_port}"},
            "landing": {"pattern": str(REPO / "config" / "landing" / "paper_table6.yaml"),
                        "aircraft": str(REPO / "config" / "aircraft.yaml")},
            "policies": {"engage": "on_guided", **policies},
            "state_dir": str(state_dir),
            "logging": {"level": "info"},
        }
        path = self.tmp / f"crosswind-{len(self._procs)}.yaml"
        path.write_text(yaml.safe_dump(config))
        popen, log = self._spawn("daemon", [sys.executable, "-m", "crosswind.service.cli",
                                            "run", "--config", str(path)])
        proc = DaemonProc("daemon", popen, log, state_dir, time.time())
        self._procs.append(proc)
        return proc

    def gcs(self, plant: Plant) -> Gcs:
        gcs = Gcs(plant.tcp_port)
        self._gcs.append(gcs)
        return gcs

    def close(self) -> None:
        for gcs in self._gcs:
            gcs.close()
        for proc in reversed(self._procs):  # the daemon first: it hands back to a live plant
            proc.stop()


def true_position(gcs: Gcs) -> tuple[float, float]:
    """(north, east) of A of the aircraft's last SIMSTATE: the plant's truth, not the
    autopilot's estimate."""
    states = gcs.of_type("SIMSTATE")
    assert states, "no SIMSTATE (the plant's truth) reached the GCS"
    north, east, _ = ORIGIN.to_ned(states[-1].lat / 1e7, states[-1].lng / 1e7,
                                   LANDING["origin"]["alt_amsl_m"])
    return north, east


def assert_not_crashed(gcs: Gcs, beats: int = 2, guard_s: float = 30.0) -> None:
    """No heartbeat of the autopilot (component 1) said MAV_STATE_EMERGENCY: the plant's one
    report of a crash (hard landing, wing-tip or tail strike, ground contact off the runway;
    crosswind_sitl.endpoint_streams.heartbeat). The daemon cannot tell: it decides "landed
    and stopped" on the autopilot's estimate, and a wreck on the runway is at rest too. A
    crash is latched, so ``beats`` more heartbeats are awaited first: one sent after anything
    that happened before this call."""
    seen = len(gcs.of_type("HEARTBEAT", component=1))
    wait_until(lambda: len(gcs.of_type("HEARTBEAT", component=1)) >= seen + beats,
               f"{beats} more plant heartbeats", guard_s)
    heartbeats = gcs.of_type("HEARTBEAT", component=1)
    crashed = [m for m in heartbeats if m.system_status == mavlink2.MAV_STATE_EMERGENCY]
    if crashed:
        north, east = true_position(gcs)
        raise AssertionError(
            f"the plant reported a crash: {len(crashed)} of {len(heartbeats)} heartbeats with "
            f"system_status MAV_STATE_EMERGENCY; the wreck is at N {north:.1f} m, "
            f"E {east:+.1f} m of A")


def assert_stopped_on_runway(gcs: Gcs, guard_s: float = 10.0) -> None:
    """The aircraft at rest (VFR_HUD ground speed < 0.5 m/s) within the runway rectangle by
    the plant's truth (SIMSTATE)."""
    assert _RW["heading_deg"] == 0.0, "the stop check assumes a runway along +X (north)"

    def at_rest() -> bool:
        huds = gcs.of_type("VFR_HUD", component=1)
        return bool(huds) and huds[-1].groundspeed < 0.5

    wait_until(at_rest, "the aircraft at rest (VFR_HUD ground speed < 0.5 m/s)", guard_s)
    north, east = true_position(gcs)
    lo, hi = RUNWAY_N
    assert lo <= north <= hi, f"stopped {north:.1f} m north of A (runway {lo:.0f}-{hi:.0f} m)"
    assert abs(east - RUNWAY_E) <= RUNWAY_HALF_WIDTH, (
        f"stopped {east:+.1f} m east of A (runway {2 * RUNWAY_HALF_WIDTH:.0f} m wide)")


def tlog_messages(path: Path) -> list[Any]:
    """Every message of a .tlog, in file order, read back by pymavlink (``_timestamp``: s)."""
    from pymavlink import mavutil

    log = mavutil.mavlink_connection(str(path))
    out = []
    while (msg := log.recv_match()) is not None:
        if msg.get_type() != "BAD_DATA":
            out.append(msg)
    return out


@pytest.fixture
def sitl_rig(tmp_path: Path, request: pytest.FixtureRequest) -> Iterator[Rig]:
    r = Rig(tmp_path, request.node)
    try:
        yield r
    finally:
        r.close()
