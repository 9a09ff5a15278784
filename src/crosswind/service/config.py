"""Daemon configuration: one YAML file, validated in full before any MAVLink traffic.

Every problem is reported at once as ``file: field: value: why`` so an integrator fixes a bad
file in one pass; ``ConfigError.problems`` holds them. Paths inside the file are relative to it.
"""

from __future__ import annotations

import enum
import math
import pathlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import yaml

from crosswind.mavlink.transport import ConnectionStringError, parse_connection
from crosswind.yamlfile import safe_load_strict


class ConfigError(ValueError):
    """A configuration file that cannot be used; ``problems`` lists every error found."""

    def __init__(self, problems: list[str]) -> None:
        self.problems = problems
        super().__init__("\n".join(problems))


class EngagePolicy(enum.Enum):
    ON_GUIDED = "on_guided"  # start the landing when the pilot selects GUIDED
    REQUEST_GUIDED = "request_guided"  # crosswind requests GUIDED itself (demo, bench tests)


class FinalPhasePolicy(enum.Enum):
    COMPANION = "companion"  # flare and taxi by setpoints (the bundled SITL supports it)
    AUTOPILOT = "autopilot"  # after LAND_NO_RETURN: MAV_CMD_DO_LAND_START, the autopilot flares


class HandBack(enum.Enum):
    LEAVE = "leave"  # stop commanding, leave the mode as it is
    LOITER = "loiter"
    RTL = "rtl"


class LandingSource(enum.Enum):
    FILE = "file"  # the waypoints of the landing.pattern YAML file
    WPL = "wpl"  # a QGC WPL 110 file (landing.waypoints); runway, window, flare from the YAML
    MISSION = "mission"  # the autopilot's mission after DO_LAND_START, fetched per engagement


#: why final_phase autopilot cannot go with landing.source mission (ArduPlane's
#: jump_to_landing_sequence goes to the nearest DO_LAND_START: the pattern's own, before A)
MISSION_AND_LAND_START = (
    "cannot go with landing.source mission: ArduPlane's DO_LAND_START would jump to the "
    "pattern's own DO_LAND_START, before A, and fly the whole pattern again in AUTO; use "
    "final_phase companion, or a file source with a separate DO_LAND_START + NAV_LAND mission")


class StartupPolicy(enum.Enum):
    REPLAN = "replan"  # aircraft already in GUIDED at start: plan a fresh entry from its state
    HAND_BACK = "hand_back"  # ... or apply the hand-back and wait for the pilot


@dataclass(frozen=True)
class MavlinkConfig:
    connection: str = "udpin:127.0.0.1:14551"
    system_id: int = 0  # 0: adopt the autopilot's system id
    autopilot_system_id: int = 0  # 0: the first autopilot heard; else only this system id
    component_id: int = 191
    heartbeat_timeout_s: float = 3.0
    telemetry_rate_hz: float = 20.0
    signing_key_file: pathlib.Path | None = None
    signing_passphrase: str | None = field(default=None, repr=False)  # a secret: never shown
    require_signed: bool = False


@dataclass(frozen=True)
class PolicyConfig:
    engage: EngagePolicy = EngagePolicy.ON_GUIDED
    final_phase: FinalPhasePolicy = FinalPhasePolicy.COMPANION
    hand_back: HandBack = HandBack.LOITER
    on_startup_in_guided: StartupPolicy = StartupPolicy.HAND_BACK
    telemetry_timeout_s: float = 2.0
    max_refusals: int = 5


@dataclass(frozen=True)
class DaemonConfig:
    source: pathlib.Path
    landing_file: pathlib.Path
    aircraft_file: pathlib.Path
    state_dir: pathlib.Path
    landing_source: LandingSource = LandingSource.FILE
    waypoints_file: pathlib.Path | None = None  # with LandingSource.WPL
    mavlink: MavlinkConfig = field(default_factory=MavlinkConfig)
    policies: PolicyConfig = field(default_factory=PolicyConfig)
    altitude_frame: str = "relative"
    log_level: str = "info"
    tlog: bool = True
    decision_log: bool = True
    #: at start, delete the oldest logs until this much is free (0: keep all); LOG_FILE_MB_FREE
    min_free_mb: float = 500.0


class _Reader:
    """Collects problems while reading typed fields out of nested mappings."""

    def __init__(self, path: pathlib.Path) -> None:
        self.path = path
        self.problems: list[str] = []

    def fail(self, where: str, value: object, why: str) -> None:
        self.problems.append(f"{self.path}: {where}: {value!r}: {why}")

    def section(self, data: Mapping[str, Any], key: str, allowed: set[str]) -> Mapping[str, Any]:
        raw = data.get(key, {})
        if raw is None:
            return {}
        if not isinstance(raw, Mapping):
            self.fail(key, raw, "must be a mapping")
            return {}
        for k in raw:
            if k not in allowed:
                known = ", ".join(sorted(allowed))
                self.fail(f"{key}.{k}", raw[k], f"unknown field (known: {known})")
        return raw

    def number(
        self, data: Mapping[str, Any], where: str, key: str, default: float, lo: float, hi: float
    ) -> float:
        v = data.get(key, default)
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            self.fail(f"{where}{key}", v, "must be a finite number")
            return default
        if not lo <= v <= hi:
            self.fail(f"{where}{key}", v, f"must be within [{lo}, {hi}]")
            return default
        return float(v)

    def integer(
        self, data: Mapping[str, Any], where: str, key: str, default: int, lo: int, hi: int
    ) -> int:
        v = data.get(key, default)
        if isinstance(v, bool) or not isinstance(v, int):
            self.fail(f"{where}{key}", v, "must be an integer")
            return default
        if not lo <= v <= hi:
            self.fail(f"{where}{key}", v, f"must be within [{lo}, {hi}]")
            return default
        return v

    def enum(self, data: Mapping[str, Any], where: str, key: str, default: enum.Enum) -> Any:
        v = data.get(key, default.value)
        kind = type(default)
        try:
            return kind(v)
        except ValueError:
            choices = ", ".join(str(m.value) for m in kind)
            self.fail(f"{where}{key}", v, f"must be one of: {choices}")
            return default

    def boolean(self, data: Mapping[str, Any], where: str, key: str, default: bool) -> bool:
        v = data.get(key, default)
        if not isinstance(v, bool):
            self.fail(f"{where}{key}", v, "must be true or false")
            return default
        return v

    def file(self, data: Mapping[str, Any], where: str, key: str, default: str | None) -> Any:
        v = data.get(key, default)
        if v is None:
            return None
        if not isinstance(v, str) or not v:
            self.fail(f"{where}{key}", v, "must be a file path")
            return None
        p = pathlib.Path(v)
        p = p if p.is_absolute() else self.path.parent / p
        if not p.is_file():
            self.fail(f"{where}{key}", v, f"file not found (looked at {p})")
        return p


TOP_KEYS = {"mavlink", "landing", "policies", "state_dir", "logging", "altitude_frame"}


def load_config(path: str | pathlib.Path) -> DaemonConfig:
    """Read and validate the daemon configuration; raise ConfigError listing every problem."""
    path = pathlib.Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError([f"{path}: cannot read: {exc.strerror}"]) from exc
    try:
        data = safe_load_strict(text) or {}
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "?"
        raise ConfigError([f"{path}: {where}: not valid YAML: {exc}"]) from exc
    if not isinstance(data, Mapping):
        raise ConfigError([f"{path}: top level must be a mapping, got {type(data).__name__}"])
    r = _Reader(path)
    for k in data:
        if k not in TOP_KEYS:
            r.fail(str(k), data[k], f"unknown field (known: {', '.join(sorted(TOP_KEYS))})")

    m = r.section(data, "mavlink", {f for f in MavlinkConfig.__dataclass_fields__})
    conn = m.get("connection", MavlinkConfig.connection)
    if not isinstance(conn, str):
        r.fail("mavlink.connection", conn, "must be like udpin:0.0.0.0:14550, udpout:host:port, "
               "tcp:host:port or serial:/dev/ttyAMA0:921600")
    else:
        try:
            parse_connection(conn)
        except ConnectionStringError as exc:
            why = str(exc).removeprefix(f"connection string {conn!r}: ")
            r.fail("mavlink.connection", conn, why)
    passphrase = m.get("signing_passphrase")
    if passphrase is not None and (not isinstance(passphrase, str) or not passphrase):
        r.fail("mavlink.signing_passphrase", "***", "must be a non-empty string")
        passphrase = None
    mav = MavlinkConfig(
        connection=str(conn),
        system_id=r.integer(m, "mavlink.", "system_id", 0, 0, 255),
        autopilot_system_id=r.integer(m, "mavlink.", "autopilot_system_id", 0, 0, 255),
        component_id=r.integer(m, "mavlink.", "component_id", 191, 1, 255),
        heartbeat_timeout_s=r.number(m, "mavlink.", "heartbeat_timeout_s", 3.0, 0.5, 60.0),
        telemetry_rate_hz=r.number(m, "mavlink.", "telemetry_rate_hz", 20.0, 1.0, 100.0),
        signing_key_file=r.file(m, "mavlink.", "signing_key_file", None),
        signing_passphrase=passphrase,
        require_signed=r.boolean(m, "mavlink.", "require_signed", False),
    )
    if mav.require_signed and mav.signing_key_file is None and mav.signing_passphrase is None:
        r.fail("mavlink.require_signed", True, "needs signing_key_file or signing_passphrase")

    p = r.section(data, "policies", {f for f in PolicyConfig.__dataclass_fields__})
    pol = PolicyConfig(
        engage=r.enum(p, "policies.", "engage", PolicyConfig.engage),
        final_phase=r.enum(p, "policies.", "final_phase", PolicyConfig.final_phase),
        hand_back=r.enum(p, "policies.", "hand_back", PolicyConfig.hand_back),
        on_startup_in_guided=r.enum(
            p, "policies.", "on_startup_in_guided", PolicyConfig.on_startup_in_guided
        ),
        telemetry_timeout_s=r.number(p, "policies.", "telemetry_timeout_s", 2.0, 0.2, 30.0),
        max_refusals=r.integer(p, "policies.", "max_refusals", 5, 1, 1000),
    )

    ld = r.section(data, "landing", {"pattern", "aircraft", "source", "waypoints"})
    # An empty value (`pattern:`) is as missing as an absent key: r.file returns None for both.
    landing_file = r.file(ld, "landing.", "pattern", None)
    if ld.get("pattern") is None:
        r.fail("landing.pattern", None, "is required (a landing pattern YAML file)")
    aircraft_file = r.file(ld, "landing.", "aircraft", None)
    if ld.get("aircraft") is None:
        r.fail("landing.aircraft", None, "is required (an aircraft limits YAML file)")
    landing_source = r.enum(ld, "landing.", "source", LandingSource.FILE)
    waypoints_file = r.file(ld, "landing.", "waypoints", None)
    if landing_source is LandingSource.WPL and ld.get("waypoints") is None:
        r.fail("landing.waypoints", None, "needed with source wpl")
    if landing_source is not LandingSource.WPL and "waypoints" in ld:
        r.fail("landing.waypoints", ld["waypoints"], "used only with source wpl")
    if (landing_source is LandingSource.MISSION
            and pol.final_phase is FinalPhasePolicy.AUTOPILOT):
        r.fail("policies.final_phase", "autopilot", MISSION_AND_LAND_START)

    lg = r.section(data, "logging", {"level", "tlog", "decisions", "min_free_mb"})
    level = lg.get("level", "info")
    if level not in ("debug", "info", "warning", "error"):
        r.fail("logging.level", level, "must be one of: debug, info, warning, error")
        level = "info"
    # Read before the problems check below, or a bad value is never reported (and the log stays on).
    tlog = r.boolean(lg, "logging.", "tlog", True)
    decision_log = r.boolean(lg, "logging.", "decisions", True)
    min_free_mb = r.number(lg, "logging.", "min_free_mb", 500.0, 0.0, 1e6)
    alt_frame = data.get("altitude_frame", "relative")
    if alt_frame not in ("relative", "amsl"):
        r.fail("altitude_frame", alt_frame, "must be relative or amsl")
    state_dir = data.get("state_dir", "/var/lib/crosswind")
    if not isinstance(state_dir, str) or not state_dir:
        r.fail("state_dir", state_dir, "must be a directory path")
        state_dir = "/var/lib/crosswind"
    sd = pathlib.Path(state_dir)
    sd = sd if sd.is_absolute() else path.parent / sd

    if r.problems:
        raise ConfigError(r.problems)
    return DaemonConfig(
        source=path,
        landing_file=landing_file,
        aircraft_file=aircraft_file,
        state_dir=sd,
        landing_source=landing_source,
        waypoints_file=waypoints_file,
        mavlink=mav,
        policies=pol,
        altitude_frame=str(alt_frame),
        log_level=str(level),
        tlog=tlog,
        min_free_mb=min_free_mb,
        decision_log=decision_log,
    )
