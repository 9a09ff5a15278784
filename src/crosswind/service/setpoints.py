"""Setpoints -> ArduPlane GUIDED_CHANGE_* commands: unit conversion, guards, dead-band, keep-alive.

This is the MAVLink edge of the guidance output, so degrees appear here and nowhere upstream.
ArduPlane (GCS_Mavlink.cpp, handle_command_int_guided_slew_commands) accepts:
- CHANGE_HEADING 43002: param1 0 = course over ground, param2 degrees in [0, 360), param3 the
  maximum centripetal acceleration (m/s^2; the bank is limited to atan(param3 / g)).
- CHANGE_ALTITUDE 43001: altitude in z with frame GLOBAL_RELATIVE_ALT (3) or GLOBAL (0); it
  DENIES z == 0 and z == -1 exactly. param3 is the vertical rate: a non-zero value makes the
  target move about 30x slower than asked on ArduPlane 4.7-dev SITL, so we send 0 (no limit) and
  shape the descent by updating the target continuously.
- CHANGE_SPEED 43000: param1 0 = airspeed, param2 m/s within AIRSPEED_MIN..MAX, param3 accel.
The targets never time out on the autopilot, hence the keep-alive only refreshes them; the
dead-band keeps the link quiet while the setpoint is steady.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field, replace

MAV_CMD_GUIDED_CHANGE_SPEED = 43000
MAV_CMD_GUIDED_CHANGE_ALTITUDE = 43001
MAV_CMD_GUIDED_CHANGE_HEADING = 43002
MAV_FRAME_GLOBAL = 0
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
HEADING_TYPE_COURSE_OVER_GROUND = 0
SPEED_TYPE_AIRSPEED = 0
GRAVITY_MPS2 = 9.80665


class AltitudeFrame(enum.Enum):
    """How the altitude target is expressed on the wire."""

    RELATIVE = "relative"  # MAV_FRAME_GLOBAL_RELATIVE_ALT: above the autopilot's home
    AMSL = "amsl"  # MAV_FRAME_GLOBAL: above mean sea level


@dataclass(frozen=True, slots=True)
class CommandRequest:
    """One COMMAND_INT to send: ``command`` with params 1-4, ``frame`` and z (x, y unused = 0)."""

    command: int
    param1: float
    param2: float
    param3: float
    param4: float = 0.0
    frame: int = MAV_FRAME_GLOBAL
    z: float = 0.0


@dataclass(frozen=True, slots=True)
class EncoderConfig:
    """Dead-bands and keep-alive of the setpoint stream (see the module docstring)."""

    course_deadband_deg: float = 0.5
    altitude_deadband_m: float = 0.2
    airspeed_deadband_mps: float = 0.1
    keepalive_s: float = 1.0
    altitude_frame: AltitudeFrame = AltitudeFrame.RELATIVE
    airspeed_min_mps: float = 7.0
    airspeed_max_mps: float = 18.0


def course_to_wire_deg(course_rad: float) -> float:
    """Course in radians (any range) -> degrees in [0, 360) that survive float32 on the wire.

    359.99999 would round to 360.0f, which ArduPlane denies, so values that close wrap to 0.
    """
    if not math.isfinite(course_rad):
        raise ValueError(f"course_rad must be finite, got {course_rad!r}")
    deg = math.degrees(course_rad) % 360.0
    return 0.0 if deg >= 359.995 else deg


def altitude_to_wire(altitude_m: float) -> float:
    """Nudge exact 0 and -1 (refused by ArduPlane as 'dangerous' and 'default') by 1 cm."""
    if not math.isfinite(altitude_m):
        raise ValueError(f"altitude_m must be finite, got {altitude_m!r}")
    for forbidden in (0.0, -1.0):
        if abs(altitude_m - forbidden) < 0.005:
            return forbidden + 0.01
    return altitude_m


def accel_limit_for_bank(max_bank_rad: float) -> float:
    """param3 of CHANGE_HEADING for a bank limit: a = g tan(phi); never 0 (see module doc)."""
    if not (math.isfinite(max_bank_rad) and 0.0 < max_bank_rad < math.radians(80)):
        raise ValueError(f"max_bank_rad must be within (0, 80 deg), got {max_bank_rad!r}")
    return GRAVITY_MPS2 * math.tan(max_bank_rad)


@dataclass
class SetpointEncoder:
    """Turns each new setpoint into the commands that need sending now.

    ``datum_amsl_m`` is the AMSL height of the guidance datum (the runway); ``home_amsl_m`` the
    autopilot's home (for the relative frame). Call ``reset()`` on (re-)engagement so the first
    update sends all three targets.
    """

    config: EncoderConfig
    datum_amsl_m: float
    home_amsl_m: float
    _last: dict[int, tuple[float, float]] = field(default_factory=dict)  # cmd -> (value, time)

    def reset(self) -> None:
        self._last.clear()

    def _due(self, command: int, value: float, band: float, now_s: float, angle: bool) -> bool:
        last = self._last.get(command)
        # A clock that went back (an autopilot reboot restarts time_boot_ms) re-sends too.
        if last is None or not 0.0 <= now_s - last[1] < self.config.keepalive_s:
            return True
        diff = value - last[0]
        if angle:
            diff = (diff + 180.0) % 360.0 - 180.0
        return abs(diff) > band

    def encode(
        self,
        now_s: float,
        course_rad: float,
        altitude_m: float,
        airspeed_mps: float,
        max_bank_rad: float,
    ) -> list[CommandRequest]:
        """The commands due at ``now_s`` for this setpoint.

        ``now_s`` is the clock the guidance runs on (the autopilot's time_boot_ms in the daemon,
        the simulated time in process), so the keep-alive is in flight time: a SITL run faster
        than real time refreshes its targets as often per flown second as the aircraft does.
        """
        cfg = self.config
        out: list[CommandRequest] = []
        course = course_to_wire_deg(course_rad)
        if self._due(MAV_CMD_GUIDED_CHANGE_HEADING, course, cfg.course_deadband_deg, now_s, True):
            out.append(
                CommandRequest(
                    MAV_CMD_GUIDED_CHANGE_HEADING,
                    HEADING_TYPE_COURSE_OVER_GROUND,
                    course,
                    accel_limit_for_bank(max_bank_rad),
                )
            )
            self._last[MAV_CMD_GUIDED_CHANGE_HEADING] = (course, now_s)
        if cfg.altitude_frame is AltitudeFrame.RELATIVE:
            frame = MAV_FRAME_GLOBAL_RELATIVE_ALT
            z = altitude_m + self.datum_amsl_m - self.home_amsl_m
        else:
            frame, z = MAV_FRAME_GLOBAL, altitude_m + self.datum_amsl_m
        z = altitude_to_wire(z)
        if self._due(MAV_CMD_GUIDED_CHANGE_ALTITUDE, z, cfg.altitude_deadband_m, now_s, False):
            out.append(
                CommandRequest(MAV_CMD_GUIDED_CHANGE_ALTITUDE, 0.0, 0.0, 0.0, frame=frame, z=z)
            )
            self._last[MAV_CMD_GUIDED_CHANGE_ALTITUDE] = (z, now_s)
        if not math.isfinite(airspeed_mps):
            raise ValueError(f"airspeed_mps must be finite, got {airspeed_mps!r}")
        speed = min(max(airspeed_mps, cfg.airspeed_min_mps), cfg.airspeed_max_mps)
        if self._due(MAV_CMD_GUIDED_CHANGE_SPEED, speed, cfg.airspeed_deadband_mps, now_s, False):
            out.append(CommandRequest(MAV_CMD_GUIDED_CHANGE_SPEED, SPEED_TYPE_AIRSPEED, speed, 0.0))
            self._last[MAV_CMD_GUIDED_CHANGE_SPEED] = (speed, now_s)
        return out


def within_autopilot_airspeeds(config: EncoderConfig, lo_mps: float, hi_mps: float
                               ) -> EncoderConfig:
    """The airspeed clamp narrowed to the autopilot's AIRSPEED_MIN..MAX: ArduPlane DENIES a
    CHANGE_SPEED outside them (and keeps its old target), so none is sent there."""
    return replace(config, airspeed_min_mps=max(config.airspeed_min_mps, lo_mps),
                   airspeed_max_mps=min(config.airspeed_max_mps, hi_mps))


def airspeed_mismatch(file_lo_mps: float, file_hi_mps: float, lo_mps: float, hi_mps: float
                      ) -> str | None:
    """What to tell the operator when the aircraft file's airspeed range is not inside the
    autopilot's (None when it is)."""
    if lo_mps <= file_lo_mps and file_hi_mps <= hi_mps:
        return None
    return (f"crosswind: aircraft file airspeeds {file_lo_mps:g}-{file_hi_mps:g} m/s outside "
            f"the autopilot's AIRSPEED_MIN..MAX {lo_mps:g}-{hi_mps:g}: kept within them")

