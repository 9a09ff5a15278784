"""Autopilot telemetry -> AircraftState in the pattern's local frame, with plausibility gates.

The MAVLink layer knows messages and the guidance core knows none, so this is the one place
that reads message fields. A state is produced on each GLOBAL_POSITION_INT (the event that
drives the guidance loop); ATTITUDE, VFR_HUD, EXTENDED_SYS_STATE and a downward DISTANCE_SENSOR
update the latest values.
Implausible telemetry (non-finite fields, a jump no aircraft can make, a speed beyond the
airframe) is rejected and counted, never steered on.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from crosswind.guidance.state import AircraftState, height_from_range
from crosswind.service.geodesy import GeodesyError, LocalFrame

MAV_LANDED_STATE_ON_GROUND = 1
MAV_SENSOR_ROTATION_PITCH_270 = 25  # facing down
RANGE_MAX_AGE_S = 0.5
"""A rangefinder return further than this from the position's time (autopilot time) is not
used: the aircraft sinks ~0.5 m in that time on the glide."""


def message_rates(telemetry_hz: float) -> dict[str, float]:
    """The streams the daemon asks the autopilot for (Hz): the guidance loop's at
    ``telemetry_hz``, the slow context at a few Hz."""
    return {"GLOBAL_POSITION_INT": telemetry_hz, "ATTITUDE": telemetry_hz,
            "VFR_HUD": telemetry_hz, "DISTANCE_SENSOR": telemetry_hz,
            "EXTENDED_SYS_STATE": 2.0, "WIND": 2.0, "HOME_POSITION": 0.5,
            # time_boot_ms going back reveals a reboot shorter than the heartbeat timeout
            # (the session watches SYSTEM_TIME)
            "SYSTEM_TIME": 1.0}


@dataclass(frozen=True, slots=True)
class PlausibilityLimits:
    max_speed_mps: float = 45.0  # ground speed no flying wing of this class reaches
    max_jump_m: float = 25.0  # position step beyond the distance flown since the last fix
    max_gap_s: float = 2.0  # older than this, the next fix starts a new track (no jump test)


class TelemetryAssembler:
    def __init__(self, frame: LocalFrame, limits: PlausibilityLimits | None = None) -> None:
        self.frame = frame
        self.limits = limits or PlausibilityLimits()
        self.rejected: Counter[str] = Counter()
        #: accepted messages per input (position, attitude, airspeed): the daemon hands back
        #: when one stops moving while it commands (service/freshness.py)
        self.accepted: Counter[str] = Counter()
        self.airspeed_mps: float | None = None
        self.roll_rad = 0.0
        self.pitch_rad = 0.0
        self.heading_rad = 0.0
        self.on_ground = False
        self.wind_ned: tuple[float, float, float] | None = None
        self.range_m: float | None = None  # the last downward slant range, m (None: no return)
        self.range_time_s = -math.inf
        self.last: AircraftState | None = None
        #: times time_boot_ms went back beyond any reordering (a reboot or its wrap): new track
        self.time_restarts = 0
        #: told of such a restart (subscribe_telemetry: the session, which treats it as a reboot)
        self.on_time_restart: Callable[[str], None] | None = None

    def _reject(self, why: str) -> None:
        self.rejected[why] += 1

    def on_attitude(self, msg: Any) -> None:
        vals = (msg.roll, msg.pitch, msg.yaw)
        if not all(math.isfinite(v) for v in vals):
            self._reject("attitude non-finite")
            return
        self.roll_rad, self.pitch_rad, self.heading_rad = (float(v) for v in vals)
        self.accepted["attitude"] += 1

    def on_vfr_hud(self, msg: Any) -> None:
        a = float(msg.airspeed)
        if not math.isfinite(a) or not 0.0 <= a < 80.0:
            self._reject("airspeed implausible")
            return
        self.airspeed_mps = a
        self.accepted["airspeed"] += 1

    def on_extended_sys_state(self, msg: Any) -> None:
        self.on_ground = int(msg.landed_state) == MAV_LANDED_STATE_ON_GROUND

    def on_wind(self, msg: Any) -> None:
        """ArduPilot WIND: direction the wind comes FROM (deg), speed m/s, speed_z."""
        d, s, z = float(msg.direction), float(msg.speed), float(msg.speed_z)
        if not (math.isfinite(d) and math.isfinite(s) and math.isfinite(z)
                and 0.0 <= s < 60.0 and abs(z) < 60.0):
            self._reject("wind implausible")
            return
        to = math.radians(d) + math.pi
        self.wind_ned = (s * math.cos(to), s * math.sin(to), -z)

    def on_distance_sensor(self, msg: Any) -> None:
        """DISTANCE_SENSOR (cm): only a downward sensor; a reading outside its own
        [min, max] or flagged invalid (signal_quality 1) is no return."""
        if int(msg.orientation) != MAV_SENSOR_ROTATION_PITCH_270:
            return
        d, lo, hi = int(msg.current_distance), int(msg.min_distance), int(msg.max_distance)
        quality = int(getattr(msg, "signal_quality", 0))
        self.range_m = d / 100.0 if lo <= d <= hi and quality != 1 else None
        self.range_time_s = msg.time_boot_ms / 1000.0

    def _range_height(self, t: float) -> float | None:
        # Either order: the autopilot stamps a position with its estimate's time and a
        # DISTANCE_SENSOR when sent, so the return may be a few milliseconds the newer.
        if self.range_m is None or abs(t - self.range_time_s) > RANGE_MAX_AGE_S:
            return None
        return height_from_range(self.range_m, self.roll_rad, self.pitch_rad)

    def on_global_position_int(self, msg: Any) -> AircraftState | None:
        """A new state, or None when the fix is rejected (the reason is counted)."""
        lat, lon, alt = msg.lat / 1e7, msg.lon / 1e7, msg.alt / 1000.0
        vel = (msg.vx / 100.0, msg.vy / 100.0, msg.vz / 100.0)
        if (lat, lon) == (0.0, 0.0):
            self._reject("no position fix")
            return None
        if self.airspeed_mps is None:
            self._reject("no airspeed yet")
            return None
        try:
            north, east, _ = self.frame.to_ned(lat, lon, alt)
            # Down is the AMSL difference, not the tangent plane's: the autopilot flies AMSL,
            # the runway is level at its AMSL altitude and the pattern's heights (and the
            # setpoints' z) are AMSL minus the runway's; the plane falls away by d^2 / 2R
            # (31 cm at 2 km from the origin), which read the aircraft that much low.
            ned = (north, east, self.frame.alt_m - alt)
        except GeodesyError:
            self._reject("position out of range")
            return None
        t = msg.time_boot_ms / 1000.0
        speed = math.hypot(vel[0], vel[1])
        if speed > self.limits.max_speed_mps or abs(vel[2]) > self.limits.max_speed_mps:
            self._reject("velocity implausible")
            return None
        last = self.last
        if last is not None and t <= last.time_s:
            if last.time_s - t <= self.limits.max_gap_s:
                # The same fix over two routes, or one overtaken on the way: steered on, it
                # would move the guidance back in time (the wind filter restarts on a clock
                # that does not advance) or onto an old position.
                self._reject("position not newer")
                return None
            # Further back than any reordering: time_boot_ms restarted (a reboot, the 49.7-day
            # wrap), so this fix starts a new track on the new time base.
            self.time_restarts += 1
            if self.on_time_restart is not None:
                self.on_time_restart(f"position time_boot_ms went back from "
                                     f"{last.time_s * 1000:.0f} to {t * 1000:.0f}")
            last = None
        if last is not None and t - last.time_s <= self.limits.max_gap_s:
            step = math.dist(ned, last.position_ned)
            flown = max(speed, last.ground_speed_mps) * (t - last.time_s)
            if step > flown + self.limits.max_jump_m:
                self._reject("position jump")
                return None
        state = AircraftState(
            time_s=t,
            position_ned=ned,
            velocity_ned=vel,
            airspeed_mps=self.airspeed_mps,
            heading_rad=self.heading_rad,
            roll_rad=self.roll_rad,
            pitch_rad=self.pitch_rad,
            on_ground=self.on_ground,
            range_height_m=self._range_height(t),
        )
        self.last = state
        self.accepted["position"] += 1
        return state

    def reset(self) -> None:
        """Forget the track (autopilot reboot: time and position may restart)."""
        self.last = None
        self.range_m, self.range_time_s = None, -math.inf


def subscribe_telemetry(session: Any, assembler: TelemetryAssembler,
                        on_position: Callable[[Any], None],
                        on_home: Callable[[Any], None]) -> None:
    """Feed ``assembler`` (and the two handlers) from the discovered autopilot only: another
    vehicle or a tracker on the same radio link must never be steered on."""

    def from_autopilot(handler: Callable[[Any], Any]) -> Callable[[Any], None]:
        def filtered(msg: Any) -> None:
            if session.target == (msg.get_srcSystem(), msg.get_srcComponent()):
                handler(msg)
            else:
                assembler.rejected["not from the autopilot"] += 1

        return filtered

    # Positions come at 20 Hz, SYSTEM_TIME at 1 Hz (and a rebooted autopilot has forgotten
    # that rate): the positions' clock going back is the first sign of a quick reboot.
    assembler.on_time_restart = session.clock_restarted

    for kind, handler in (
        ("GLOBAL_POSITION_INT", on_position),
        ("ATTITUDE", assembler.on_attitude),
        ("VFR_HUD", assembler.on_vfr_hud),
        ("EXTENDED_SYS_STATE", assembler.on_extended_sys_state),
        ("WIND", assembler.on_wind),
        ("DISTANCE_SENSOR", assembler.on_distance_sensor),
        ("HOME_POSITION", on_home),
    ):
        session.subscribe(kind, from_autopilot(handler))

