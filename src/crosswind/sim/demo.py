"""The loopback demo: ``crosswind-sitl`` and ``crosswind run`` as separate processes over UDP.

Layout (all on 127.0.0.1, free ports picked at start):

    crosswind run  (udpin:P1)  <--  crosswind-sitl --endpoint udpout:P1 --endpoint udpin:P2
                                                                          ^-- this process: GCS

The daemon is started first and listens, so the plant's first heartbeat reaches it (the
daemon engages within about a simulated second instead of after its own 1 s wall-clock
heartbeat). Its configuration is generated from the scenario into a temporary directory:
landing file (moved to the scenario's site), plant configuration directory, daemon YAML with
``policies.engage: request_guided``, and CW_PAT_MODE stored in its parameter file. This process
listens to the plant as a ground station (the plant routes like ArduPilot): SIMSTATE (truth
position and attitude), ATTITUDE, GLOBAL_POSITION_INT, SERVO_OUTPUT_RAW (motors),
EXTENDED_SYS_STATE, HEARTBEAT (mode, crash) and STATUSTEXT; the daemon's decision log gives the
guidance side. Both processes are always terminated (SIGTERM, then SIGKILL), also on Ctrl-C.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import pathlib
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, TextIO

import yaml
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from crosswind.guidance.landing.pattern import LandingPattern
from crosswind.guidance.landing.spec import LandingSpec
from crosswind.mavlink.params import ParamStore
from crosswind.service.decision_log import GLOB as DECISION_LOGS
from crosswind.service.geodesy import LocalFrame
from crosswind.service.landing_source import LoadedLanding
from crosswind.sim.demo_flight import DemoStreams, flight_from_logs
from crosswind.sim.runner import (
    Flight,
    make_controller,
    parameter_values,
    plant_documents,
    prepare_landing,
    run_scenario,
)
from crosswind.sim.scenario import Scenario
from crosswind_sitl.simulator import SimConfig

GCS_SYSTEM, GCS_COMPONENT = 255, 190
PLANT_READY = "crosswind-sitl ready"
TERMINAL = ("stopped", "hand_back")


class DemoError(RuntimeError):
    """The demo could not run (a process failed to start or died); the message says which."""


def free_udp_port() -> int:
    """A UDP port free on 127.0.0.1 right now (the OS picks it)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def landing_mapping(spec: LandingSpec, frame: LocalFrame) -> dict[str, Any]:
    """A LandingSpec as a local-frame landing file (config/landing/*.yaml structure)."""
    rw, alt = spec.runway, spec.runway_alt_amsl_m
    return {
        "name": spec.name, "frame": "local",
        "origin": {"lat_deg": frame.lat_deg, "lon_deg": frame.lon_deg, "alt_amsl_m": alt},
        "runway": {"threshold_north_m": rw.threshold_ne[0], "threshold_east_m": rw.threshold_ne[1],
                   "heading_deg": math.degrees(rw.heading_rad), "length_m": rw.length_m,
                   "width_m": rw.width_m, "alt_amsl_m": alt},
        "waypoints": {w.name: {"north_m": w.position_ned[0], "east_m": w.position_ned[1],
                               "alt_amsl_m": alt - w.position_ned[2],
                               "airspeed_mps": w.airspeed_mps} for w in spec.waypoints},
        "window": {"lateral_m": spec.window.lateral_m, "height_m": spec.window.height_m,
                   "airspeed_mps": spec.window.airspeed_mps},
        "flare": {"gain": spec.flare.gain,
                  "touchdown_airspeed_mps": spec.flare.touchdown_airspeed_mps},
        "max_attempts": spec.max_attempts,
    }


def write_plant_dir(doc: dict[str, Any], directory: pathlib.Path) -> None:
    """The merged plant configuration split back into crosswind_sitl's five files."""
    directory.mkdir(parents=True, exist_ok=True)
    split = {"aircraft.yaml": doc["aircraft"], "wind.yaml": doc["wind"],
             "autopilot.yaml": doc["autopilot"],
             "sensors.yaml": {k: doc[k] for k in ("sensors", "estimator") if k in doc}}
    taken = {"aircraft", "wind", "autopilot", "sensors", "estimator"}
    split["sim.yaml"] = {k: v for k, v in doc.items() if k not in taken}
    for name, data in split.items():
        (directory / name).write_text(yaml.safe_dump(data, sort_keys=False))


@dataclass
class DemoSetup:
    """Everything generated for one demo run (paths in a temporary directory)."""

    root: pathlib.Path
    plant_dir: pathlib.Path
    daemon_config: pathlib.Path
    state_dir: pathlib.Path
    daemon_port: int
    gcs_port: int
    landing: LoadedLanding
    pattern: LandingPattern
    diff_thr_max: float


def prepare(scenario: Scenario, root: pathlib.Path) -> DemoSetup:
    landing = prepare_landing(scenario)
    doc = plant_documents(scenario, landing)
    plant_dir = root / "plant"
    write_plant_dir(doc, plant_dir)
    landing_file = root / "landing.yaml"
    landing_file.write_text(yaml.safe_dump(landing_mapping(landing.spec, landing.frame),
                                           sort_keys=False))
    state_dir = root / "state"
    values = parameter_values(scenario, landing)
    # CW_PAT_MODE and the scenario's parameters are parameters, not config fields: store them
    # as a ground station's PARAM_SETs would have been.
    ParamStore(state_dir / "params.json").save(
        {**scenario.parameters, "CW_PAT_MODE": values["CW_PAT_MODE"]})
    daemon_port, gcs_port = free_udp_port(), free_udp_port()
    config = {
        "mavlink": {"connection": f"udpin:127.0.0.1:{daemon_port}",
                    "telemetry_rate_hz": scenario.telemetry_rate_hz},
        "landing": {"pattern": str(landing_file), "aircraft": str(scenario.aircraft_file)},
        "policies": {"engage": "request_guided", "final_phase": "companion",
                     "hand_back": "loiter"},
        "altitude_frame": "relative",
        "state_dir": str(state_dir),
        "logging": {"level": "info", "tlog": False, "decisions": True},
    }
    daemon_config = root / "crosswind.yaml"
    daemon_config.write_text(yaml.safe_dump(config, sort_keys=False))
    diff_max = float(SimConfig.from_mapping(doc).autopilot["DIFF_THR_MAX"])
    pattern = make_controller(values, landing).pattern
    return DemoSetup(root, plant_dir, daemon_config, state_dir, daemon_port, gcs_port, landing,
                     pattern, diff_max)


# --- processes -----------------------------------------------------------------------------------


class Processes:
    """Child processes, each in its own session so that a terminal Ctrl-C reaches only us and we
    stop them in order (daemon first: it hands back on SIGTERM, then the plant)."""

    def __init__(self) -> None:
        self.procs: list[tuple[str, subprocess.Popen[bytes]]] = []
        self.logs: list[TextIO] = []

    def start(self, name: str, argv: list[str], log_path: pathlib.Path,
              stdout: bool = False) -> subprocess.Popen[bytes]:
        log = log_path.open("w")
        self.logs.append(log)
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        proc = subprocess.Popen(argv, stdout=subprocess.PIPE if stdout else log,
                                stderr=log, stdin=subprocess.DEVNULL, start_new_session=True,
                                env=env, preexec_fn=_die_with_parent)
        self.procs.append((name, proc))
        return proc

    def check(self) -> None:
        for name, proc in self.procs:
            if proc.poll() is not None:
                raise DemoError(f"{name} exited early with status {proc.returncode} "
                                f"(see its log)")

    def stop_all(self, grace_s: float = 5.0) -> None:
        for _, proc in self.procs:  # start order: the daemon first
            if proc.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    proc.send_signal(signal.SIGTERM)
            deadline = time.monotonic() + grace_s
            while proc.poll() is None and time.monotonic() < deadline:
                time.sleep(0.05)
            if proc.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    proc.kill()
                proc.wait(timeout=5.0)
        for log in self.logs:
            log.close()


def _die_with_parent() -> None:
    """In the child before exec (Linux): SIGTERM when the demo dies, even by SIGKILL, so a
    killed demo leaves no orphans; elsewhere a no-op (stop_all still covers normal exits)."""
    with contextlib.suppress(Exception):
        import ctypes

        PR_SET_PDEATHSIG = 1
        ctypes.CDLL("libc.so.6").prctl(PR_SET_PDEATHSIG, signal.SIGTERM)


def _udp_bound(port: int) -> bool:
    """Is anything bound to 127.0.0.1:port (Linux /proc/net/udp)?"""
    try:
        lines = pathlib.Path("/proc/net/udp").read_text().splitlines()[1:]
    except OSError:
        return False
    want = f":{port:04X}"
    return any(line.split()[1].endswith(want) for line in lines if len(line.split()) > 1)


def _wait_for(what: str, ready: Callable[[], bool], procs: Processes, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while not ready():
        procs.check()
        if time.monotonic() > deadline:
            raise DemoError(f"timed out after {timeout_s:.0f} s waiting for {what}")
        time.sleep(0.05)


# --- the run -------------------------------------------------------------------------------------


@dataclass
class DemoResult:
    flight: Flight
    wall_s: float
    logs: dict[str, pathlib.Path] = field(default_factory=dict)
    pids: list[int] = field(default_factory=list)  # the children (all stopped on return)
    guided_at_s: float | None = None  # simulated time the autopilot was first seen in GUIDED


def in_process_twin(scenario: Scenario, demo: DemoResult) -> Flight:
    """``scenario`` flown in process with the demo's GUIDED and engagement times: the run the
    MAVLink flight is compared with (the same plant seed, the same moments of hand-over)."""
    return run_scenario(scenario, guided_at_s=demo.guided_at_s or 0.0,
                        engage_at_s=demo.flight.engaged_at_s)


def run_demo(scenario: Scenario, *, speedup: float = 10.0, out_dir: pathlib.Path | None = None,
             progress: Callable[[str], None] | None = None,
             progress_every_s: float = 10.0) -> DemoResult:
    """Fly ``scenario`` with the daemon and the plant over loopback MAVLink (module docstring).

    Stops at STOPPED / hand-back / the daemon leaving GUIDED / ``duration_s`` of simulated time
    after engagement; a wall-clock guard of twice the expected time ends a stuck run.
    """
    wall0 = time.monotonic()
    say = progress or (lambda _line: None)
    # SIGTERM to the demo must stop the children as Ctrl-C does (they run in their own
    # sessions, so nothing else would): turn it into KeyboardInterrupt while we run.
    main = threading.current_thread() is threading.main_thread()
    old_term = signal.signal(signal.SIGTERM, _interrupt) if main else None
    try:
        return _run(scenario, speedup, out_dir, say, progress_every_s, wall0)
    finally:
        if main:
            signal.signal(signal.SIGTERM, old_term)


def _interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt(f"signal {signum}")


def _run(scenario: Scenario, speedup: float, out_dir: pathlib.Path | None,
         say: Callable[[str], None], progress_every_s: float, wall0: float) -> DemoResult:
    from pymavlink import mavutil

    out = pathlib.Path(out_dir) if out_dir is not None else None
    with tempfile.TemporaryDirectory(prefix="crosswind-demo-") as tmp:
        setup = prepare(scenario, pathlib.Path(tmp))
        logs_dir = out if out is not None else setup.root
        try:
            logs_dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise DemoError(f"cannot create {logs_dir} for the logs: "
                            f"{exc.strerror or exc}") from None
        logs = {"daemon": logs_dir / "daemon.log", "sitl": logs_dir / "sitl.log"}
        procs = Processes()
        streams = DemoStreams()
        conn: Any = None
        try:
            procs.start("crosswind run", [sys.executable, "-m", "crosswind.service.cli", "run",
                                          "--config", str(setup.daemon_config)], logs["daemon"])
            _wait_for("the daemon's UDP port", lambda: _udp_bound(setup.daemon_port), procs, 30.0)
            say(f"started crosswind run (pid {procs.procs[0][1].pid}), daemon on udpin:"
                f"127.0.0.1:{setup.daemon_port}")
            plant = procs.start("crosswind-sitl", [
                sys.executable, "-m", "crosswind_sitl.cli", "--config-dir", str(setup.plant_dir),
                "--speedup", f"{speedup:g}", "--seed", str(scenario.seed),
                "--endpoint", f"udpout:127.0.0.1:{setup.daemon_port}",
                "--endpoint", f"udpin:127.0.0.1:{setup.gcs_port}"], logs["sitl"], stdout=True)
            ready = _watch_ready(plant, procs.logs[-1])
            _wait_for("'crosswind-sitl ready'", ready.is_set, procs, 30.0)
            say(f"started crosswind-sitl (pid {plant.pid}), ground station on udpin:"
                f"127.0.0.1:{setup.gcs_port}")
            conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{setup.gcs_port}",
                                              source_system=GCS_SYSTEM,
                                              source_component=GCS_COMPONENT,
                                              dialect="ardupilotmega")
            _fly(conn, scenario, setup, streams, procs, speedup, say, progress_every_s)
        finally:
            procs.stop_all()
            if conn is not None:
                with contextlib.suppress(Exception):
                    conn.close()
        decisions = sorted((setup.state_dir / "logs").glob(DECISION_LOGS))
        records = [json.loads(line) for p in decisions for line in p.read_text().splitlines()
                   if line.strip()]
        if out is not None and decisions:
            (out / "decisions.jsonl").write_text("".join(p.read_text() for p in decisions))
    flight = flight_from_logs(scenario.name, setup.landing, setup.pattern, records, streams,
                              setup.diff_thr_max)
    return DemoResult(flight, time.monotonic() - wall0, logs,
                      [proc.pid for _, proc in procs.procs], streams.guided_at_s)


def _watch_ready(plant: subprocess.Popen[bytes], log: TextIO) -> threading.Event:
    """Copy the plant's stdout into its log (so the pipe never fills) and flag its ready line."""
    ready = threading.Event()
    out = plant.stdout
    assert out is not None

    def pump() -> None:
        for raw in out:
            line = raw.decode(errors="replace")
            with contextlib.suppress(ValueError):  # the log is closed after the plant exits
                log.write(line)
                log.flush()
            if PLANT_READY in line:
                ready.set()

    threading.Thread(target=pump, name="sitl stdout", daemon=True).start()
    return ready


def _request_streams(conn: Any, rate_hz: float) -> None:
    """SET_MESSAGE_INTERVAL on our link for what the recording needs (simulated-time Hz)."""
    m = conn.mav
    for msg_id in (mavlink2.MAVLINK_MSG_ID_SIMSTATE, mavlink2.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
                   mavlink2.MAVLINK_MSG_ID_ATTITUDE, mavlink2.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW,
                   mavlink2.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, mavlink2.MAVLINK_MSG_ID_VFR_HUD):
        m.command_long_send(1, 1, mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, 0, float(msg_id),
                            1e6 / rate_hz, 0, 0, 0, 0, 0)


class _DecisionTail:
    """The daemon's decision log, read as it grows (it is line-buffered)."""

    def __init__(self, logs_dir: pathlib.Path) -> None:
        self.dir = logs_dir
        self.file: TextIO | None = None
        self.partial = ""
        self.last: dict[str, Any] | None = None
        self.first_t: float | None = None

    def poll(self) -> None:
        if self.file is None:
            found = sorted(self.dir.glob(DECISION_LOGS))
            if not found:
                return
            self.file = found[0].open()
        chunk = self.file.read()
        if not chunk:
            return
        text = self.partial + chunk
        lines = text.split("\n")
        self.partial = lines.pop()
        for line in lines:
            if line.strip():
                self.last = json.loads(line)
                if self.first_t is None:
                    self.first_t = float(self.last["t"])

    def close(self) -> None:
        if self.file is not None:
            self.file.close()


def _fly(conn: Any, scenario: Scenario, setup: DemoSetup, streams: DemoStreams,
         procs: Processes, speedup: float, say: Callable[[str], None],
         progress_every_s: float) -> None:
    tail = _DecisionTail(setup.state_dir / "logs")
    g = setup.landing.spec.wp("G")
    wall_limit = time.monotonic() + 2.0 * (scenario.duration_s + 30.0) / speedup + 30.0
    next_hb = 0.0
    next_progress = 0.0
    requested = False
    shown = 0  # companion STATUSTEXT lines printed
    try:
        while True:
            now = time.monotonic()
            if now >= next_hb:
                conn.mav.heartbeat_send(mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID,
                                        0, 0, 0)
                next_hb = now + 1.0
            while (msg := conn.recv_match(blocking=False)) is not None:
                streams.on_message(msg)
            if not requested and streams.heard:
                _request_streams(conn, scenario.telemetry_rate_hz)
                requested = True
            for t_text, text in streams.companion_text[shown:]:
                say(f"t {t_text:6.1f} s  {text}")
            shown = len(streams.companion_text)
            tail.poll()
            rec = tail.last
            if rec is not None and streams.t >= next_progress:
                next_progress = streams.t + progress_every_s
                dist = math.hypot(rec["n"] - g.position_ned[0], rec["e"] - g.position_ned[1])
                say(f"t {rec['t']:6.1f} s  {rec['phase']:<14} leg {rec['leg']:<18} "
                    f"to G {dist:6.0f} m  height {rec['h']:5.1f} m  airspeed "
                    f"{rec['airspeed']:4.1f} m/s")
            if rec is not None and rec["phase"] in TERMINAL:
                say(f"t {rec['t']:6.1f} s  {rec['phase']}: done")
                return
            if tail.first_t is not None and streams.mode_left_guided:
                say(f"t {streams.t:6.1f} s  the daemon handed back (mode {streams.mode})")
                return
            if tail.first_t is not None and streams.t >= tail.first_t + scenario.duration_s:
                say(f"t {streams.t:6.1f} s  time limit")
                return
            if streams.crashed:
                say(f"t {streams.t:6.1f} s  crash (MAV_STATE_EMERGENCY)")
                return
            procs.check()
            if now > wall_limit:
                raise DemoError(f"wall-clock guard: no end after {now - wall_limit:.0f} s over "
                                f"the expected time")
            time.sleep(0.002)
    finally:
        tail.poll()
        tail.close()


__all__ = ["DemoError", "DemoResult", "DemoSetup", "free_udp_port", "in_process_twin",
           "landing_mapping", "prepare", "run_demo", "write_plant_dir"]
