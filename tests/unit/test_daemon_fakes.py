"""A scripted ArduPlane for the daemon's protocol tests, and the tests that keep it honest.

``FakeArduPlane`` extends tests/unit/mavlink's FakeAutopilot (real framing both ways) with what
the daemon needs from an ArduPlane: a custom_mode that SET_MODE / DO_SET_MODE change, COMMAND_ACK
for every COMMAND_LONG / COMMAND_INT with ArduPlane's rules for the GUIDED_CHANGE_* commands
(FAILED outside GUIDED; DENIED for a course outside [0, 360), an altitude z of 0 or -1, a frame
other than GLOBAL / GLOBAL_RELATIVE_ALT, an airspeed outside AIRSPEED_MIN..MAX; see
sitl/crosswind_sitl/autopilot/guided.py), and a point-mass aircraft that flies those targets
(course loop tau 1 s limited to the turn rate a / V_g of the CHANGE_HEADING accel limit a,
altitude loop tau 3 s limited to 3 m/s, airspeed loop tau 2 s; a steady wind drifts it). On
the ground (height <= 0.2 m) it rolls out at 2 m/s^2 on idle throttle. Telemetry goes out on
each ``step``: ATTITUDE, VFR_HUD, EXTENDED_SYS_STATE, GLOBAL_POSITION_INT, a HEARTBEAT every
second and HOME_POSITION every two. The clock is the FakeClock the daemon reads, moved by
``step``; nothing here waits on wall time.
"""

from __future__ import annotations

import asyncio
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mavlink import FakeAutopilot, FakeClock, FakeTransport

from crosswind.mavlink.codec import MavCodec, dialect
from crosswind.service.config import DaemonConfig, PolicyConfig
from crosswind.service.daemon import Daemon
from crosswind.service.geodesy import LocalFrame
from crosswind.service.landing_config import load_aircraft_limits
from crosswind.service.sdnotify import SdNotifier

REPO = Path(__file__).resolve().parents[2]
LANDING_FILE = REPO / "config" / "landing" / "paper_table6.yaml"
AIRCRAFT_FILE = REPO / "config" / "aircraft.yaml"
RUNWAY_AMSL_M = 550.0  # datum of the landing file's local frame
ORIGIN = LocalFrame(40.0, 100.0, RUNWAY_AMSL_M)
HOME_AMSL_M = 552.0  # 2 m above the runway datum, so a relative z is the height minus 2 m
G = 9.80665
FBWA, AUTO, RTL, LOITER, GUIDED = 5, 10, 11, 12, 15
# The autopilot's AIRSPEED_MIN / MAX match the aircraft file the daemon plans with.
_LIMITS = load_aircraft_limits(AIRCRAFT_FILE)
AIRSPEED_MIN, AIRSPEED_MAX = _LIMITS.airspeed_min_mps, _LIMITS.airspeed_max_mps
BANK_MAX_RAD, WIND_MAX_MPS = _LIMITS.max_bank_rad, _LIMITS.max_wind_mps


def pattern_radius_m(wind_max_mps: float = WIND_MAX_MPS, airspeed_mps: float = 13.0) -> float:
    """Eq. (12) as the planner sizes the L-L arcs: R = V_g^2 / (g tan(phi_max)), with the
    ground speed V_g = airspeed + the wind allowance (CW_WIND_MAX)."""
    return (airspeed_mps + wind_max_mps) ** 2 / (G * math.tan(BANK_MAX_RAD))


ACCEPTED: int = dialect.MAV_RESULT_ACCEPTED
DENIED: int = dialect.MAV_RESULT_DENIED
FAILED: int = dialect.MAV_RESULT_FAILED
UNSUPPORTED: int = dialect.MAV_RESULT_UNSUPPORTED
CHANGE_SPEED, CHANGE_ALTITUDE, CHANGE_HEADING = 43000, 43001, 43002
GUIDED_CHANGES = (CHANGE_SPEED, CHANGE_ALTITUDE, CHANGE_HEADING)


def wrap_pi(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@dataclass
class Airframe:
    """The point mass: height above the runway datum, heading of the air velocity."""

    north: float = 0.0
    east: float = 0.0
    height: float = 30.0
    heading: float = 0.0
    airspeed: float = 13.0
    climb: float = 0.0
    turn_rate: float = 0.0
    on_ground: bool = False


@dataclass
class FakeArduPlane(FakeAutopilot):
    clock: FakeClock = field(default_factory=FakeClock)
    mode: int = FBWA
    home_amsl_m: float = HOME_AMSL_M
    wind_ned: tuple[float, float] = (0.0, 0.0)
    air: Airframe = field(default_factory=Airframe)
    #: ACK result forced on every GUIDED_CHANGE_* in GUIDED (None: ArduPlane's own rules).
    setpoint_result: int | None = None
    mode_result: int = ACCEPTED
    #: DO_LAND_START: ACCEPTED switches to AUTO (its landing sequence), as ArduPlane does.
    land_start_result: int = ACCEPTED
    #: True: telemetry repeats the same state (a setpoint that never changes).
    frozen: bool = False
    telemetry_on: bool = True
    heartbeat_on: bool = True
    send_home: bool = True
    #: A downward rangefinder (DISTANCE_SENSOR, 0.1-20 m) reading the true height.
    rangefinder: bool = False
    intervals_us: dict[int, float] = field(default_factory=dict)
    interval_requests: int = 0
    mode_requests: list[int] = field(default_factory=list)
    #: (command, result) of every GUIDED_CHANGE_* answered.
    setpoint_acks: list[tuple[int, int]] = field(default_factory=list)
    #: transport.close_calls at each mode request (0: the link was still open).
    closes_at_mode_request: list[int] = field(default_factory=list)
    #: how many GUIDED_CHANGE_* had been answered at each mode request.
    acks_at_mode_request: list[int] = field(default_factory=list)
    position_reports: int = 0
    #: (north, east, ground speed) at the first contact with the ground.
    touchdown: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        self.boot_s = 0.0
        self.target_course: float | None = None
        self.target_accel = G * math.tan(math.radians(45.0))
        self.target_height: float | None = None
        self.target_airspeed: float | None = None
        self._next_heartbeat = 0.0
        self._next_home = 0.0

    # -- what the daemon sent ---------------------------------------------------------------

    def setpoints(self) -> list[Any]:
        """Every GUIDED_CHANGE_* COMMAND_INT received, oldest first."""
        return [m for m in self.of_type("COMMAND_INT") if m.command in GUIDED_CHANGES]

    def statustexts(self) -> list[str]:
        """STATUSTEXT as a ground station shows them: chunks of one id joined, in order; a
        chunk shorter than 50 bytes (a NUL on the wire) ends its text (MAVLink rule)."""
        out: list[str] = []
        open_texts: dict[int, list[str]] = {}
        for m in self.of_type("STATUSTEXT"):
            if m.id == 0:
                out.append(m.text)
                continue
            parts = open_texts.setdefault(m.id, [])
            parts.append(m.text)
            if len(m.text.encode()) < 50:
                out.append("".join(open_texts.pop(m.id)))
        return out

    # -- the autopilot's answers ------------------------------------------------------------

    def _answer(self, msg: Any) -> Any:
        kind = msg.get_type()
        if kind == "SET_MODE":
            self._request_mode(int(msg.custom_mode))
            return None
        if kind not in ("COMMAND_LONG", "COMMAND_INT") or self.command_results.get(msg.command):
            return super()._answer(msg)  # scripted answers first
        result = self._execute(msg, kind == "COMMAND_INT")
        return dialect.MAVLink_command_ack_message(
            msg.command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent())

    def _request_mode(self, mode: int) -> int:
        self.mode_requests.append(mode)
        self.closes_at_mode_request.append(self.transport.close_calls)
        self.acks_at_mode_request.append(len(self.setpoint_acks))
        if self.mode_result == ACCEPTED:
            self.set_mode(mode)
        return self.mode_result

    def set_mode(self, mode: int, heartbeat_in_s: float = 0.0) -> None:
        """A mode change on the autopilot (by anyone), reported by a heartbeat after
        ``heartbeat_in_s`` (0: at the next step; ArduPilot's 1 Hz heartbeat can lag up to 1 s)."""
        if mode == GUIDED and self.mode != GUIDED:
            # ArduPlane: entering GUIDED clears the targets and holds the current state.
            self.target_course = self.target_height = self.target_airspeed = None
        self.mode = mode
        self._next_heartbeat = self.boot_s + heartbeat_in_s

    def _execute(self, msg: Any, is_int: bool) -> int:
        c = msg.command
        if c == dialect.MAV_CMD_SET_MESSAGE_INTERVAL:
            self.intervals_us[int(msg.param1)] = float(msg.param2)
            self.interval_requests += 1
            return ACCEPTED
        if c == dialect.MAV_CMD_DO_SET_MODE:
            if not int(msg.param1) & dialect.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
                return UNSUPPORTED
            return self._request_mode(int(msg.param2))
        if c == dialect.MAV_CMD_DO_LAND_START:
            if self.land_start_result == ACCEPTED:
                self.set_mode(AUTO)
            return self.land_start_result
        if c not in GUIDED_CHANGES:
            return ACCEPTED
        result = self._guided_change(msg, is_int) if self.mode == GUIDED else FAILED
        if result == ACCEPTED and self.setpoint_result is not None:
            result = self.setpoint_result
        self.setpoint_acks.append((c, result))
        return result

    def _guided_change(self, msg: Any, is_int: bool) -> int:
        c = msg.command
        if c == CHANGE_HEADING:
            if not 0.0 <= msg.param2 < 360.0 or int(msg.param1) not in (0, 1):
                return DENIED
            self.target_course = math.radians(msg.param2)
            self.target_accel = max(float(msg.param3), 0.05)
        elif c == CHANGE_ALTITUDE:
            z = float(msg.z) if is_int else float(msg.param7)
            frame = int(msg.frame) if is_int else 3
            if z in (0.0, -1.0) or frame not in (0, 3):
                return DENIED
            amsl = z if frame == 0 else z + self.home_amsl_m
            self.target_height = amsl - RUNWAY_AMSL_M
        else:
            lo = self.params.get("AIRSPEED_MIN", AIRSPEED_MIN)
            hi = self.params.get("AIRSPEED_MAX", AIRSPEED_MAX)
            if int(msg.param1) != 0 or not lo <= msg.param2 <= hi:
                return DENIED
            self.target_airspeed = float(msg.param2)
        return ACCEPTED

    # -- flying and telemetry ----------------------------------------------------------------

    def ground_velocity(self) -> tuple[float, float]:
        a = self.air
        vn, ve = a.airspeed * math.cos(a.heading), a.airspeed * math.sin(a.heading)
        if a.on_ground:
            return vn, ve
        return vn + self.wind_ned[0], ve + self.wind_ned[1]

    def _fly(self, dt: float) -> None:
        a = self.air
        if a.on_ground:
            a.airspeed = max(0.0, a.airspeed - 2.0 * dt)
            a.turn_rate = a.climb = 0.0
            a.north += a.airspeed * math.cos(a.heading) * dt
            a.east += a.airspeed * math.sin(a.heading) * dt
            return
        guided = self.mode == GUIDED
        vn, ve = self.ground_velocity()
        a.turn_rate = a.climb = 0.0
        if guided and self.target_course is not None:
            err = wrap_pi(self.target_course - math.atan2(ve, vn))
            limit = self.target_accel / max(math.hypot(vn, ve), 1.0)
            a.turn_rate = max(-limit, min(limit, err / 1.0))
        if guided and self.target_height is not None:
            a.climb = max(-3.0, min(3.0, (self.target_height - a.height) / 3.0))
        if guided and self.target_airspeed is not None:
            a.airspeed += (self.target_airspeed - a.airspeed) * dt / 2.0
        a.heading = wrap_pi(a.heading + a.turn_rate * dt)
        a.height += a.climb * dt
        a.north += vn * dt
        a.east += ve * dt
        if a.height <= 0.2:
            a.height, a.climb, a.on_ground = 0.0, 0.0, True
            self.touchdown = (a.north, a.east, math.hypot(*self.ground_velocity()))

    def step(self, dt: float) -> None:
        """Advance the clock and the aircraft by dt, then send the telemetry of the new state."""
        self.clock.advance(dt)
        self.boot_s += dt
        if not self.frozen:
            self._fly(dt)
        if self.heartbeat_on and self.boot_s >= self._next_heartbeat:
            self.heartbeat(self.mode, armed=True)
            self._next_heartbeat = self.boot_s + 1.0
        if self.telemetry_on:
            self.telemetry()

    def telemetry(self) -> None:
        a = self.air
        ms = int(self.boot_s * 1000)
        vn, ve = self.ground_velocity()
        roll = math.atan(a.turn_rate * math.hypot(vn, ve) / G)
        self.say(dialect.MAVLink_attitude_message(ms, roll, 0.0, a.heading, 0.0, 0.0, 0.0))
        self.say(dialect.MAVLink_vfr_hud_message(
            a.airspeed, math.hypot(vn, ve), round(math.degrees(a.heading)) % 360, 40,
            RUNWAY_AMSL_M + a.height, a.climb))
        landed = dialect.MAV_LANDED_STATE_ON_GROUND if a.on_ground else 2
        self.say(dialect.MAVLink_extended_sys_state_message(0, landed))
        if self.rangefinder:
            cm = round(a.height * 100 / math.cos(roll))
            self.say(dialect.MAVLink_distance_sensor_message(
                ms, 10, 2000, cm if 10 <= cm <= 2000 else 2001, 0, 0, 25, 255,
                signal_quality=0 if 10 <= cm <= 2000 else 1))
        lat, lon, alt = ORIGIN.to_geodetic(a.north, a.east, -a.height)
        self.position_reports += 1
        self.say(dialect.MAVLink_global_position_int_message(
            ms, round(lat * 1e7), round(lon * 1e7), round(alt * 1000),
            round((alt - self.home_amsl_m) * 1000), round(vn * 100), round(ve * 100),
            round(-a.climb * 100), round(math.degrees(a.heading) * 100) % 36000))
        if self.send_home and self.boot_s >= self._next_home:
            self.home()
            self._next_home = self.boot_s + 2.0

    def home(self) -> None:
        lat, lon, _ = ORIGIN.to_geodetic(0.0, 0.0, 0.0)
        self.say(dialect.MAVLink_home_position_message(
            round(lat * 1e7), round(lon * 1e7), round(self.home_amsl_m * 1000), 0.0, 0.0,
            -(self.home_amsl_m - RUNWAY_AMSL_M), [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0))


async def settle(rounds: int = 4) -> None:
    """Let spawned sends run and the fake's call_soon replies arrive (no wall-clock wait)."""
    for _ in range(rounds):
        await asyncio.sleep(0)


# -- the daemon under test, wired to the fake ---------------------------------------------


def daemon_config(state_dir: Path, altitude_frame: str = "relative",
                  **policies: Any) -> DaemonConfig:
    """The shipped landing pattern and aircraft limits, state in ``state_dir``."""
    return DaemonConfig(source=state_dir / "crosswind.yaml", landing_file=LANDING_FILE,
                        aircraft_file=AIRCRAFT_FILE, state_dir=state_dir,
                        policies=PolicyConfig(**policies), altitude_frame=altitude_frame)


class Flight:
    """A Daemon on a FakeTransport with a FakeArduPlane at the other end, one shared FakeClock.

    ``start()`` runs the daemon as a task; ``fly(seconds)`` steps the plane at ``dt`` and lets
    the event loop deliver the daemon's commands and the fake's ACKs after every step.
    """

    def __init__(self, state_dir: Path, *, mode: int = FBWA, air: Airframe | None = None,
                 wind_ned: tuple[float, float] = (0.0, 0.0), altitude_frame: str = "relative",
                 autopilot_system: int = 1, **policies: Any) -> None:
        self.clock = FakeClock()
        self.transport = FakeTransport()
        self.plane = FakeArduPlane(self.transport, autopilot_system, clock=self.clock,
                                   mode=mode, air=air or Airframe(), wind_ned=wind_ned)
        config = daemon_config(state_dir, altitude_frame, **policies)
        self.daemon = Daemon(config, transport=self.transport, notifier=SdNotifier(""),
                             now=self.clock)
        self.task: asyncio.Task[int] | None = None
        self.gcs = MavCodec(255, 190)

    async def start(self) -> None:
        self.task = asyncio.create_task(self.daemon.run())
        await settle()

    async def fly(self, seconds: float, dt: float = 0.125,
                  until: Callable[[], bool] | None = None) -> bool:
        """Step for ``seconds`` of fake time; True as soon as ``until()`` holds."""
        for _ in range(round(seconds / dt)):
            self.plane.step(dt)
            await settle()
            if until is not None and until():
                return True
        return until is None

    async def wait_for(self, condition: Callable[[], bool], what: str) -> None:
        """Let the daemon's own loops (supervisor, session tick: 0.1 s of loop time) run until
        ``condition`` holds; the 5 s guard only catches a hang, it measures nothing."""
        for _ in range(500):
            if condition():
                return
            await asyncio.sleep(0.01)
        raise AssertionError(f"never happened: {what}")

    def gcs_says(self, msg: Any) -> None:
        """A ground station (system 255) on the same link, e.g. a PARAM_SET to component 191."""
        self.transport.inject(self.gcs.encode(msg))

    def param_set(self, name: str, value: float) -> None:
        self.gcs_says(dialect.MAVLink_param_set_message(
            self.plane.system_id, 191, name.encode("ascii"), value, dialect.MAV_PARAM_TYPE_REAL32))

    def param_values(self, name: str) -> list[float]:
        return [m.param_value for m in self.plane.of_type("PARAM_VALUE") if m.param_id == name]

    async def stop(self) -> int:
        assert self.task is not None
        self.daemon.stop()
        return await asyncio.wait_for(self.task, 10.0)


# -- the fake's own tests ------------------------------------------------------------------


def _plane() -> FakeArduPlane:
    transport = FakeTransport()
    transport.set_receiver(lambda _data: None)  # nobody listens: only the fake's state matters
    return FakeArduPlane(transport)


def test_fake_turns_to_a_guided_course_at_the_rate_of_its_accel_limit() -> None:
    # 90 deg course error, V = 13 m/s, a = 1.3 m/s^2 -> 0.1 rad/s: after 1 s the heading is 0.1.
    plane = _plane()
    plane.mode, plane.target_course, plane.target_accel = GUIDED, math.pi / 2, 1.3
    plane.telemetry_on = False
    plane.step(1.0)
    assert math.isclose(plane.air.heading, 0.1, rel_tol=1e-9)


def test_fake_flies_a_relative_altitude_target_above_its_home_not_above_the_runway() -> None:
    # z = 30 m relative to a home 2 m above the runway -> 32 m above the runway datum.
    plane = _plane()
    plane.mode = GUIDED
    msg = dialect.MAVLink_command_int_message(1, 1, 3, CHANGE_ALTITUDE, 0, 0, 0, 0, 0, 0, 0, 0,
                                              30.0)
    assert plane._execute(msg, True) == ACCEPTED
    assert plane.target_height == 32.0


def test_fake_refuses_setpoints_like_arduplane() -> None:
    plane = _plane()

    def cmd(command: int, p1: float, p2: float, frame: int = 3, z: float = 10.0) -> int:
        m = dialect.MAVLink_command_int_message(1, 1, frame, command, 0, 0, p1, p2, 0, 0, 0, 0, z)
        return plane._execute(m, True)

    assert cmd(CHANGE_HEADING, 0, 10.0) == FAILED  # not in GUIDED
    plane.mode = GUIDED
    assert cmd(CHANGE_HEADING, 0, 360.0) == DENIED
    assert cmd(CHANGE_ALTITUDE, 0, 0, z=0.0) == DENIED
    assert cmd(CHANGE_ALTITUDE, 0, 0, frame=10) == DENIED
    assert cmd(CHANGE_SPEED, 0, AIRSPEED_MIN - 0.5) == DENIED
    assert cmd(CHANGE_SPEED, 0, 13.0) == ACCEPTED


def test_fake_rolls_out_and_stops_after_touchdown() -> None:
    # 8 m/s at touchdown, 2 m/s^2 of braking: stopped after 4 s, 16 m further on.
    plane = _plane()
    plane.telemetry_on = False
    plane.air = Airframe(height=0.0, airspeed=8.0, on_ground=True)
    for _ in range(50):
        plane.step(0.1)
    assert plane.air.airspeed == 0.0
    assert math.isclose(plane.air.north, 16.0, abs_tol=0.5)
