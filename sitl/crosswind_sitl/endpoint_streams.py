"""Telemetry streams of the SITL endpoint: per-link schedules and the message builders.

Rates are in SIMULATED time, as in ArduPilot SITL: at ``--speedup 10`` a 4 Hz stream arrives
40 times per wall-clock second. Telemetry reports the ESTIMATE (what ArduPilot's EKF would
report); only SIMSTATE carries the truth. Legacy REQUEST_DATA_STREAM groups follow ArduPlane's
stream tables (libraries/GCS_MAVLink/GCS_Common.cpp, ArduPlane/GCS_Mavlink.cpp).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from crosswind_sitl.geodesy import Home

if TYPE_CHECKING:
    from crosswind_sitl.endpoint_sim import PlantView

M = mavlink2

# Default stream rates in Hz of simulated time (ArduPilot SITL's SRn_* defaults are in the
# same few-Hz range; MAVSDK and the companion raise what they need with SET_MESSAGE_INTERVAL).
DEFAULT_RATES_HZ: dict[int, float] = {
    M.MAVLINK_MSG_ID_HEARTBEAT: 1.0,
    M.MAVLINK_MSG_ID_SYS_STATUS: 1.0,
    M.MAVLINK_MSG_ID_SYSTEM_TIME: 1.0,
    M.MAVLINK_MSG_ID_GPS_RAW_INT: 2.0,
    M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 4.0,
    M.MAVLINK_MSG_ID_ATTITUDE: 10.0,
    M.MAVLINK_MSG_ID_VFR_HUD: 4.0,
    M.MAVLINK_MSG_ID_WIND: 2.0,
    M.MAVLINK_MSG_ID_DISTANCE_SENSOR: 2.0,
    M.MAVLINK_MSG_ID_NAV_CONTROLLER_OUTPUT: 2.0,
    M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: 2.0,
    M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 1.0,
    M.MAVLINK_MSG_ID_HOME_POSITION: 0.5,
    M.MAVLINK_MSG_ID_SIMSTATE: 4.0,
    M.MAVLINK_MSG_ID_MISSION_CURRENT: 1.0,
}

# MAV_DATA_STREAM id -> the messages ArduPlane puts in that stream (only those we produce).
LEGACY_STREAMS: dict[int, tuple[int, ...]] = {
    M.MAV_DATA_STREAM_EXTENDED_STATUS: (
        M.MAVLINK_MSG_ID_SYS_STATUS,
        M.MAVLINK_MSG_ID_MISSION_CURRENT,
        M.MAVLINK_MSG_ID_GPS_RAW_INT,
        M.MAVLINK_MSG_ID_NAV_CONTROLLER_OUTPUT,
        M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE,
    ),
    M.MAV_DATA_STREAM_POSITION: (M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,),
    M.MAV_DATA_STREAM_RC_CHANNELS: (M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW,),
    M.MAV_DATA_STREAM_EXTRA1: (M.MAVLINK_MSG_ID_ATTITUDE, M.MAVLINK_MSG_ID_SIMSTATE),
    M.MAV_DATA_STREAM_EXTRA2: (M.MAVLINK_MSG_ID_VFR_HUD,),
    M.MAV_DATA_STREAM_EXTRA3: (M.MAVLINK_MSG_ID_WIND, M.MAVLINK_MSG_ID_SYSTEM_TIME,
                               M.MAVLINK_MSG_ID_DISTANCE_SENSOR),
}

# The heartbeat is never switched off by stream requests: ArduPilot sends it regardless.
_ALWAYS_ON = frozenset({M.MAVLINK_MSG_ID_HEARTBEAT})


class StreamSchedule:
    """When each streamed message is next due on one link, in simulated seconds."""

    def __init__(self, now_s: float) -> None:
        self._interval_s: dict[int, float] = {k: 1.0 / v for k, v in DEFAULT_RATES_HZ.items()}
        self._next_s: dict[int, float] = dict.fromkeys(self._interval_s, now_s)
        self.next_due_s = now_s  # earliest of _next_s: lets the endpoint skip idle steps

    def interval_s(self, msg_id: int) -> float | None:
        """The current interval, or None when the message is not streamed."""
        return self._interval_s.get(msg_id)

    def set_interval(self, msg_id: int, interval_s: float | None, now_s: float) -> None:
        """Stream ``msg_id`` every ``interval_s`` seconds; None stops it (except HEARTBEAT)."""
        if interval_s is None:
            if msg_id not in _ALWAYS_ON:
                self._interval_s.pop(msg_id, None)
                self._next_s.pop(msg_id, None)
                self.next_due_s = min(self._next_s.values(), default=float("inf"))
            return
        if not interval_s > 0.0:
            raise ValueError(f"stream interval_s={interval_s} for msg {msg_id}: must be > 0")
        self._interval_s[msg_id] = interval_s
        self._next_s[msg_id] = now_s
        self.next_due_s = now_s

    def set_legacy_rate(self, stream_id: int, rate_hz: float, now_s: float) -> None:
        """REQUEST_DATA_STREAM: one rate for every message of a stream group (0 stops it)."""
        groups = LEGACY_STREAMS.values() if stream_id == M.MAV_DATA_STREAM_ALL else (
            [LEGACY_STREAMS[stream_id]] if stream_id in LEGACY_STREAMS else [])
        for group in groups:
            for msg_id in group:
                self.set_interval(msg_id, 1.0 / rate_hz if rate_hz > 0 else None, now_s)

    def due(self, now_s: float) -> list[int]:
        """Messages due at ``now_s``; each is rescheduled one interval on (no burst catch-up)."""
        out: list[int] = []
        for msg_id, t_next in self._next_s.items():
            if t_next <= now_s + 1e-9:
                out.append(msg_id)
                t = t_next + self._interval_s[msg_id]
                # Fell more than one interval behind (rate raised, or a long step): restart
                # from now instead of sending a burst of stale copies.
                self._next_s[msg_id] = t if t > now_s else now_s + self._interval_s[msg_id]
        self.next_due_s = min(self._next_s.values(), default=float("inf"))
        return out


def _e7(deg: float) -> int:
    return round(deg * 1e7)


def _clamp(v: float, lo: int, hi: int) -> int:
    return max(lo, min(hi, round(v)))


def _cdeg360(rad: float) -> int:
    """Angle in radians -> centidegrees in [0, 36000) (MAVLink headings)."""
    return round(math.degrees(rad) % 360.0 * 100.0) % 36000


class TelemetryBuilder:
    """Builds each streamed message from the plant, at most once per simulated instant."""

    def __init__(self, plant: PlantView, home: Home, unix_epoch_s: float) -> None:
        self._plant = plant
        self._home = home
        self._unix_epoch_s = unix_epoch_s  # wall-clock UTC at simulated time 0 (SYSTEM_TIME)
        self._cache: dict[int, mavlink2.MAVLink_message | None] = {}
        self._cache_time = -1.0
        self._builders: dict[int, Callable[[], mavlink2.MAVLink_message | None]] = {
            M.MAVLINK_MSG_ID_HEARTBEAT: self.heartbeat,
            M.MAVLINK_MSG_ID_SYS_STATUS: self.sys_status,
            M.MAVLINK_MSG_ID_SYSTEM_TIME: self.system_time,
            M.MAVLINK_MSG_ID_GPS_RAW_INT: self.gps_raw_int,
            M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: self.global_position_int,
            M.MAVLINK_MSG_ID_ATTITUDE: self.attitude,
            M.MAVLINK_MSG_ID_VFR_HUD: self.vfr_hud,
            M.MAVLINK_MSG_ID_WIND: self.wind,
            M.MAVLINK_MSG_ID_DISTANCE_SENSOR: self.distance_sensor,
            M.MAVLINK_MSG_ID_NAV_CONTROLLER_OUTPUT: self.nav_controller_output,
            M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: self.servo_output_raw,
            M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: self.extended_sys_state,
            M.MAVLINK_MSG_ID_HOME_POSITION: self.home_position,
            M.MAVLINK_MSG_ID_SIMSTATE: self.simstate,
            M.MAVLINK_MSG_ID_MISSION_CURRENT: self.mission_current,
            M.MAVLINK_MSG_ID_AUTOPILOT_VERSION: self.autopilot_version,
        }

    def can_build(self, msg_id: int) -> bool:
        return msg_id in self._builders

    def build(self, msg_id: int) -> mavlink2.MAVLink_message | None:
        """The message for the current simulated instant, shared by every link."""
        now = self._plant.time_s
        if now != self._cache_time:
            self._cache.clear()
            self._cache_time = now
        if msg_id not in self._cache:
            builder = self._builders.get(msg_id)
            self._cache[msg_id] = builder() if builder is not None else None
        return self._cache[msg_id]

    # --- helpers -------------------------------------------------------------------------
    def _boot_ms(self) -> int:
        return int(self._plant.time_s * 1000.0) & 0xFFFFFFFF

    def _usec(self) -> int:
        return int(self._plant.time_s * 1e6)

    # --- messages ------------------------------------------------------------------------
    def heartbeat(self) -> mavlink2.MAVLink_message:
        """ArduPlane's HEARTBEAT: custom_mode is the mode number, base_mode a rough hint."""
        mode = self._plant.mode
        if mode == 0:  # MANUAL
            base = M.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
        elif mode == 5:  # FBWA
            base = M.MAV_MODE_FLAG_STABILIZE_ENABLED
        else:  # AUTO, RTL, LOITER, GUIDED
            base = M.MAV_MODE_FLAG_GUIDED_ENABLED | M.MAV_MODE_FLAG_STABILIZE_ENABLED
        base |= M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if self._plant.armed:
            base |= M.MAV_MODE_FLAG_SAFETY_ARMED
        truth = self._plant.truth
        if truth.crashed:
            status = M.MAV_STATE_EMERGENCY
        elif self._plant.armed and not self._plant.estimate.on_ground:
            status = M.MAV_STATE_ACTIVE
        else:
            status = M.MAV_STATE_STANDBY
        return M.MAVLink_heartbeat_message(
            M.MAV_TYPE_FIXED_WING, M.MAV_AUTOPILOT_ARDUPILOTMEGA, base, int(mode), status, 3)

    def sys_status(self) -> mavlink2.MAVLink_message:
        sensors = (M.MAV_SYS_STATUS_SENSOR_3D_GYRO | M.MAV_SYS_STATUS_SENSOR_3D_ACCEL
                   | M.MAV_SYS_STATUS_SENSOR_3D_MAG | M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
                   | M.MAV_SYS_STATUS_SENSOR_DIFFERENTIAL_PRESSURE | M.MAV_SYS_STATUS_SENSOR_GPS
                   | M.MAV_SYS_STATUS_AHRS)
        healthy = sensors if self._plant.estimate.gps_ok else sensors & ~M.MAV_SYS_STATUS_SENSOR_GPS
        # The plant has no battery model: report a constant healthy pack, remaining unknown (-1).
        return M.MAVLink_sys_status_message(
            sensors, sensors, healthy, 100, 25200, -1, -1, 0, 0, 0, 0, 0, 0)

    def system_time(self) -> mavlink2.MAVLink_message:
        unix_us = int((self._unix_epoch_s + self._plant.time_s) * 1e6)
        return M.MAVLink_system_time_message(unix_us, self._boot_ms())

    def _geodetic(self) -> tuple[float, float, float]:
        n, e, d = self._plant.estimate.position_ned
        return self._home.to_geodetic(n, e, d)

    def gps_raw_int(self) -> mavlink2.MAVLink_message:
        est = self._plant.estimate
        lat, lon, alt = self._geodetic()
        vn, ve, _ = est.velocity_ned
        fix = M.GPS_FIX_TYPE_3D_FIX if est.gps_ok else M.GPS_FIX_TYPE_NO_FIX
        return M.MAVLink_gps_raw_int_message(
            self._usec(), fix, _e7(lat), _e7(lon), round(alt * 1000.0), 121, 160,
            _clamp(math.hypot(vn, ve) * 100.0, 0, 65534), _cdeg360(math.atan2(ve, vn)),
            12 if est.gps_ok else 0)

    def global_position_int(self) -> mavlink2.MAVLink_message:
        est = self._plant.estimate
        lat, lon, alt = self._geodetic()
        vn, ve, vd = est.velocity_ned
        return M.MAVLink_global_position_int_message(
            self._boot_ms(), _e7(lat), _e7(lon), round(alt * 1000.0),
            round(-est.position_ned[2] * 1000.0), _clamp(vn * 100, -32767, 32767),
            _clamp(ve * 100, -32767, 32767), _clamp(vd * 100, -32767, 32767),
            _cdeg360(est.euler_rad[2]))

    def attitude(self) -> mavlink2.MAVLink_message:
        est = self._plant.estimate
        r, p, y = est.euler_rad
        wx, wy, wz = est.omega_body
        yaw = math.atan2(math.sin(y), math.cos(y))
        return M.MAVLink_attitude_message(self._boot_ms(), r, p, yaw, wx, wy, wz)

    def vfr_hud(self) -> mavlink2.MAVLink_message:
        est = self._plant.estimate
        vn, ve, vd = est.velocity_ned
        alt = self._geodetic()[2]
        thr_l, thr_r = self._plant.truth.throttle
        throttle_pct = _clamp(50.0 * (thr_l + thr_r), 0, 100)  # mean of the two motors
        heading = round(math.degrees(est.euler_rad[2])) % 360
        return M.MAVLink_vfr_hud_message(
            est.airspeed_mps, math.hypot(vn, ve), heading, throttle_pct, alt, -vd)

    def wind(self) -> mavlink2.MAVLink_message:
        """ArduPilot's WIND: direction the wind comes FROM, degrees; estimate, not truth."""
        wn, we, wd = self._plant.estimate.wind_ned
        direction_from = math.degrees(math.atan2(-we, -wn)) % 360.0
        return M.MAVLink_wind_message(direction_from, math.hypot(wn, we), -wd)

    def distance_sensor(self) -> mavlink2.MAVLink_message | None:
        """DISTANCE_SENSOR of the downward lidar (orientation PITCH_270), centimetres, the raw
        slant range as ArduPilot forwards it; no return is sent as max + 1 cm with signal
        quality 1 (invalid). None (not sent) when the plant has no rangefinder."""
        r = self._plant.rangefinder
        if r is None:
            return None
        d_m, lo_m, hi_m = r
        lo, hi = round(lo_m * 100.0), round(hi_m * 100.0)
        valid = math.isfinite(d_m)
        d = _clamp(d_m * 100.0, lo, hi) if valid else hi + 1
        return M.MAVLink_distance_sensor_message(
            self._boot_ms(), lo, hi, d, M.MAV_DISTANCE_SENSOR_LASER, 0,
            M.MAV_SENSOR_ROTATION_PITCH_270, 255, signal_quality=0 if valid else 1)

    def nav_controller_output(self) -> mavlink2.MAVLink_message | None:
        nav = self._plant.nav_output
        if nav is None:
            return None
        return M.MAVLink_nav_controller_output_message(
            nav.nav_roll_deg, nav.nav_pitch_deg, _clamp(nav.nav_bearing_deg, -32768, 32767),
            _clamp(nav.target_bearing_deg, -32768, 32767), _clamp(nav.wp_dist_m, 0, 65535),
            nav.alt_error_m, nav.aspd_error_mps, nav.xtrack_error_m)

    def servo_output_raw(self) -> mavlink2.MAVLink_message:
        """Servo 1 left motor, 2 right motor (throttle 0..1 -> 1000..2000), 3 elevator."""
        thr_l, thr_r = self._plant.truth.throttle
        elev = self._plant.elevator_fraction  # -1..1 of full deflection, + trailing edge down
        pwm = [_clamp(1000 + 1000 * thr_l, 1000, 2000), _clamp(1000 + 1000 * thr_r, 1000, 2000),
               _clamp(1500 + 500 * elev, 1000, 2000)]
        return M.MAVLink_servo_output_raw_message(
            self._usec() & 0xFFFFFFFF, 0, *pwm, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0)

    def extended_sys_state(self) -> mavlink2.MAVLink_message:
        landed = (M.MAV_LANDED_STATE_ON_GROUND if self._plant.estimate.on_ground
                  else M.MAV_LANDED_STATE_IN_AIR)
        return M.MAVLink_extended_sys_state_message(M.MAV_VTOL_STATE_UNDEFINED, landed)

    def home_position(self) -> mavlink2.MAVLink_message:
        h = self._home
        return M.MAVLink_home_position_message(
            _e7(h.lat_deg), _e7(h.lon_deg), round(h.alt_amsl_m * 1000.0), 0.0, 0.0, 0.0,
            [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, self._usec())

    def simstate(self) -> mavlink2.MAVLink_message:
        """The TRUTH (ArduPilot SITL's SIMSTATE), for comparing against the estimate."""
        t = self._plant.truth
        lat, lon, _ = self._home.to_geodetic(*t.position_ned)
        r, p, y = t.euler_rad
        ax, ay, az = t.accel_body
        wx, wy, wz = t.omega_body
        return M.MAVLink_simstate_message(r, p, math.atan2(math.sin(y), math.cos(y)),
                                          ax, ay, az, wx, wy, wz, _e7(lat), _e7(lon))

    def mission_current(self) -> mavlink2.MAVLink_message:
        """ArduPilot's MISSION_CURRENT: ``total`` excludes home (item 0), as the spec asks."""
        total = max(self._plant.mission_count - 1, 0)
        if total == 0:
            state = M.MISSION_STATE_NO_MISSION
        elif self._plant.mode == 10:  # AUTO
            state = M.MISSION_STATE_ACTIVE
        elif self._plant.mission_current_seq > 1:
            state = M.MISSION_STATE_PAUSED
        else:
            state = M.MISSION_STATE_NOT_STARTED
        return M.MAVLink_mission_current_message(
            self._plant.mission_current_seq, total, state, int(self._plant.mode == 10))

    def autopilot_version(self) -> mavlink2.MAVLink_message:
        """Capabilities ArduPilot advertises that this endpoint also implements."""
        caps = (M.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT | M.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
                | M.MAV_PROTOCOL_CAPABILITY_MISSION_INT | M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                | M.MAV_PROTOCOL_CAPABILITY_MAVLINK2)
        version = (4 << 24) | (5 << 16) | (0 << 8) | 255  # "4.5.0 official", the emulated API
        return M.MAVLink_autopilot_version_message(
            caps, version, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, 0x43575344)
