"""Flight modes, arming, MAVLink command handling and the per-step dispatch of the autopilot.

Mode numbers are ArduPlane's custom_mode values. With no RC link in the plant, MANUAL means
throttle off and neutral elevator, and FBWA means wings level, zero pitch demand and
TRIM_THROTTLE (sticks centred). There is no takeoff mode: flights start airborne.
"""

from __future__ import annotations

import math
from enum import IntEnum
from typing import NamedTuple

from crosswind_sitl.autopilot import guided as g
from crosswind_sitl.autopilot.auto import L1Controller, MissionRunner, NavDemand
from crosswind_sitl.autopilot.lateral import (
    HeadingToBank,
    RollController,
    bank_for_lateral_accel,
    mix_differential,
    taxi_differential,
    wrap_pi,
)
from crosswind_sitl.autopilot.mission import MissionStore
from crosswind_sitl.autopilot.params import AutopilotParams
from crosswind_sitl.autopilot.tecs import PitchController, Tecs
from crosswind_sitl.types import ActuatorCommand, EstimatedState

MAV_CMD_NAV_LOITER_UNLIM = 17
MAV_CMD_NAV_RETURN_TO_LAUNCH = 20
MAV_CMD_DO_SET_MODE = 176
MAV_CMD_DO_CHANGE_SPEED = 178
MAV_CMD_DO_LAND_START = 189
MAV_CMD_MISSION_START = 300
MAV_CMD_COMPONENT_ARM_DISARM = 400
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
FORCE_ARM_DISARM_MAGIC = 21196.0

SEVERITY_WARNING = 4
SEVERITY_NOTICE = 5
SEVERITY_INFO = 6


class Mode(IntEnum):
    """ArduPlane custom_mode numbers (HEARTBEAT.custom_mode)."""

    MANUAL = 0
    FBWA = 5
    AUTO = 10
    RTL = 11
    LOITER = 12
    GUIDED = 15


class NavOutput(NamedTuple):
    """NAV_CONTROLLER_OUTPUT's content in SI units (radians, m, m/s); the endpoint converts."""

    nav_roll: float
    nav_pitch: float
    nav_bearing: float
    target_bearing: float
    wp_dist: float
    alt_error: float
    aspd_error: float
    xtrack_error: float


_IDLE = ActuatorCommand(0.0, 0.0, 0.0)
# A GUIDED altitude target this close above home counts as the runway itself (m): ArduPlane
# refuses exactly 0, so a companion asks for touchdown with e.g. +0.01 m or a negative height.
RUNWAY_TARGET_M = 0.05


class Autopilot:
    """The ArduPlane-like autopilot: ``update(est, dt) -> ActuatorCommand`` every physics step.

    ``home_alt_amsl_m`` converts MAV_FRAME_GLOBAL altitudes; local altitudes are above home.
    """

    def __init__(
        self,
        params: AutopilotParams,
        mission: MissionStore | None = None,
        home_alt_amsl_m: float = 0.0,
        mode: Mode = Mode.MANUAL,
        armed: bool = False,
    ) -> None:
        self.params = params
        self.mission = mission if mission is not None else MissionStore()
        self.mode = Mode(mode)
        self.armed = armed
        self.statustext: list[tuple[int, str]] = []
        self.reached: list[int] = []
        self.nav_output = NavOutput(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        self.l1 = L1Controller(params)
        self.runner = MissionRunner(params, self.mission, self.l1)
        self.guided = g.Guided(home_alt_amsl_m)
        self.tecs = Tecs(params)
        self.pitch_ctl = PitchController(params)
        self.roll_ctl = RollController(params)
        self.heading_ctl = HeadingToBank(params)
        self.speed_cmd: float | None = None  # DO_CHANGE_SPEED; None: AIRSPEED_CRUISE
        self._est: EstimatedState | None = None
        self._loiter_center = (0.0, 0.0)
        self._loiter_alt = 0.0
        self._taxiing = False
        self._landed_time: float | None = None
        self._entry_pending = False

    # -- state --------------------------------------------------------------------------------

    @property
    def home_alt_amsl_m(self) -> float:
        return self.guided.home_alt_amsl_m

    @home_alt_amsl_m.setter
    def home_alt_amsl_m(self, value: float) -> None:
        self.guided.home_alt_amsl_m = float(value)

    @property
    def current_seq(self) -> int:
        """The mission item being flown (MISSION_CURRENT.seq)."""
        return self.runner.current_seq

    def _where(self) -> tuple[tuple[float, float], float]:
        est = self._est
        if est is None:
            return (0.0, 0.0), 0.0
        return (est.position_ned[0], est.position_ned[1]), -est.position_ned[2]

    def _say(self, severity: int, text: str) -> None:
        self.statustext.append((severity, text))

    def _cruise_dem(self) -> float:
        return self.params["AIRSPEED_CRUISE"] if self.speed_cmd is None else self.speed_cmd

    # -- modes and arming -----------------------------------------------------------------------

    def set_mode(self, custom_mode: int, land_start: bool = False) -> bool:
        """Switch to ArduPlane mode ``custom_mode``; False when it is not one of ours."""
        try:
            mode = Mode(int(custom_mode))
        except ValueError:
            return False
        self._enter(mode, land_start)
        self._say(SEVERITY_INFO, f"Mode {mode.name}")
        return True

    def _enter(self, mode: Mode, land_start: bool = False) -> None:
        """Mode entry: set up the mode's targets from the latest estimate."""
        pos, alt = self._where()
        # Before the first estimate there is no "here": enter again on the first update.
        self._entry_pending = self._est is None
        self.mode = mode
        self._taxiing = False
        self._landed_time = None
        self.heading_ctl.reset()
        if mode is Mode.GUIDED:
            airspeed = self._est.airspeed_mps if self._est is not None else self._cruise_dem()
            self.guided.enter(pos[0], pos[1], alt, max(airspeed, self.params["AIRSPEED_MIN"]))
        elif mode is Mode.LOITER:
            self._loiter_center, self._loiter_alt = pos, alt
        elif mode is Mode.RTL:
            rtl = self.params["RTL_ALTITUDE"]
            self._loiter_center, self._loiter_alt = (0.0, 0.0), (alt if rtl < 0 else rtl)
        elif mode is Mode.AUTO:
            if land_start:
                seq = self.mission.land_start_index() or 1
            else:
                seq = self.runner.current_seq if self.runner.current_seq >= 1 else 1
            self.runner.start(seq, pos, alt)

    def set_current(self, seq: int) -> bool:
        """MISSION_SET_CURRENT: fly item ``seq`` next (in AUTO at once)."""
        if not 1 <= seq < len(self.mission):
            return False
        pos, alt = self._where()
        if self.mode is Mode.AUTO:
            self.runner.start(seq, pos, alt)
        else:
            self.runner.current_seq = seq
        return True

    def arm(self) -> bool:
        if not self.armed:
            self.armed = True
            self._say(SEVERITY_INFO, "Throttle armed")
        return True

    def disarm(self, force: bool = False) -> bool:
        """Refused in flight unless forced (AP_Arming_Plane: no MAVLink disarm while flying)."""
        if not self.armed:
            return True
        flying = self._est is not None and not self._est.on_ground
        if flying and not force:
            return False
        self.armed = False
        self._say(SEVERITY_INFO, "Throttle disarmed")
        return True

    # -- commands -------------------------------------------------------------------------------

    def handle_command(
        self,
        command: int,
        params: tuple[float, ...],
        frame: int | None = None,
        x: float | None = None,
        y: float | None = None,
        z: float | None = None,
        is_int: bool = False,
    ) -> int:
        """One COMMAND_LONG / COMMAND_INT -> MAV_RESULT (ArduPlane semantics, see guided.py).

        ``params`` are param1..param7 of COMMAND_LONG (for COMMAND_INT only param1..4 are
        read and x, y, z, frame carry the rest). COMMAND_LONG's altitude is param7 in the
        above-home frame.
        """
        p = tuple(float(v) for v in params) + (0.0,) * max(0, 7 - len(params))
        if command in (g.MAV_CMD_GUIDED_CHANGE_SPEED, g.MAV_CMD_GUIDED_CHANGE_ALTITUDE,
                       g.MAV_CMD_GUIDED_CHANGE_HEADING):
            if self.mode is not Mode.GUIDED:
                return g.MAV_RESULT_FAILED
            if command == g.MAV_CMD_GUIDED_CHANGE_SPEED:
                return self.guided.change_speed(
                    p, self.params["AIRSPEED_MIN"], self.params["AIRSPEED_MAX"]
                )
            if command == g.MAV_CMD_GUIDED_CHANGE_HEADING:
                result = self.guided.change_heading(p)
                if result == g.MAV_RESULT_ACCEPTED:
                    self.heading_ctl.reset()
                return result
            if is_int:
                alt = float(z) if z is not None else math.nan
                alt_frame = -1 if frame is None else int(frame)
            else:
                alt, alt_frame = p[6], g.MAV_FRAME_GLOBAL_RELATIVE_ALT
            return self.guided.change_altitude(alt, alt_frame, p[2])
        if command == MAV_CMD_COMPONENT_ARM_DISARM:
            if p[0] == 1.0:
                return g.MAV_RESULT_ACCEPTED if self.arm() else g.MAV_RESULT_FAILED
            if p[0] == 0.0:
                ok = self.disarm(force=p[1] == FORCE_ARM_DISARM_MAGIC)
                return g.MAV_RESULT_ACCEPTED if ok else g.MAV_RESULT_FAILED
            return g.MAV_RESULT_UNSUPPORTED
        if command == MAV_CMD_DO_SET_MODE:
            if not g.as_int(p[0]) & MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
                return g.MAV_RESULT_UNSUPPORTED
            return g.MAV_RESULT_ACCEPTED if self.set_mode(g.as_int(p[1])) else g.MAV_RESULT_FAILED
        if command == MAV_CMD_DO_CHANGE_SPEED:
            return self._do_change_speed(p)
        if command == MAV_CMD_DO_LAND_START:
            if self.mission.land_start_index() is None:
                return g.MAV_RESULT_FAILED
            self.set_mode(Mode.AUTO, land_start=True)
            return g.MAV_RESULT_ACCEPTED
        if command == MAV_CMD_MISSION_START:
            if p[0] != 0.0 or p[1] != 0.0:
                return g.MAV_RESULT_DENIED  # ArduPlane: first/last item not supported
            self.set_mode(Mode.AUTO)
            return g.MAV_RESULT_ACCEPTED
        if command == MAV_CMD_NAV_RETURN_TO_LAUNCH:
            self.set_mode(Mode.RTL)
            return g.MAV_RESULT_ACCEPTED
        if command == MAV_CMD_NAV_LOITER_UNLIM:
            self.set_mode(Mode.LOITER)
            return g.MAV_RESULT_ACCEPTED
        return g.MAV_RESULT_UNSUPPORTED

    def _do_change_speed(self, p: tuple[float, ...]) -> int:
        """DO_CHANGE_SPEED (Plane::do_change_speed): only in GUIDED or AUTO; an airspeed
        outside AIRSPEED_MIN..AIRSPEED_MAX is refused; -2 returns to AIRSPEED_CRUISE."""
        if self.mode not in (Mode.GUIDED, Mode.AUTO):
            return g.MAV_RESULT_FAILED
        if g.as_int(p[0]) != 0:
            return g.MAV_RESULT_FAILED  # ground-speed and throttle types are not modelled
        if p[1] == -2.0:
            self.speed_cmd = None
            return g.MAV_RESULT_ACCEPTED
        if not self.params["AIRSPEED_MIN"] <= p[1] <= self.params["AIRSPEED_MAX"]:
            return g.MAV_RESULT_FAILED
        self.speed_cmd = p[1]
        self._say(SEVERITY_INFO, f"Set airspeed {self.speed_cmd:.1f} m/s")
        return g.MAV_RESULT_ACCEPTED

    # -- the step -------------------------------------------------------------------------------

    def update(self, est: EstimatedState, dt: float) -> ActuatorCommand:
        self._est = est
        if self._entry_pending:
            # The deferred entry only places the mode at the first estimate: commands accepted
            # since the mode change (e.g. a GUIDED course sent with it) stay.
            kept = self.guided.targets
            self._enter(self.mode)
            if self.mode is Mode.GUIDED:
                self.guided.targets = kept
        if not self.armed:
            self.roll_ctl.reset()
            self.pitch_ctl.reset()
            self.tecs.reset()
            return _IDLE
        mode = self.mode
        if mode is Mode.MANUAL:
            return _IDLE
        n, e, d = est.position_ned
        pos, vel = (n, e), (est.velocity_ned[0], est.velocity_ned[1])
        alt, climb = -d, -est.velocity_ned[2]
        roll, pitch, yaw = est.euler_rad
        ground = None  # heading to steer on the ground, when rolling out / taxiing
        flare = landing = idle = False
        alt_dem, spd_dem = alt, self._cruise_dem()
        target_bearing, nav_bearing, wp_dist, xtrack = 0.0, yaw, 0.0, 0.0
        limit = math.radians(self.params["ROLL_LIMIT_DEG"])
        if mode is Mode.FBWA:
            roll_dem = 0.0
        elif mode is Mode.GUIDED:
            roll_dem, alt_dem, spd_dem, ground = self._guided(est, pos, vel, alt, yaw, dt)
            landing, idle, flare = self._guided_landing(alt)
            heading = self.guided.targets.heading_rad
            if heading is None:  # loitering about the guided point
                nav_bearing, target_bearing = self.l1.nav_bearing, self.l1.target_bearing
                xtrack = self.l1.crosstrack_error
            else:
                nav_bearing = target_bearing = heading
            wp_dist = math.hypot(self.guided.guided_point[0] - n, self.guided.guided_point[1] - e)
        else:
            nav = self._navigate(mode, est, pos, vel, alt, climb, yaw, dt)
            if self.mode is not mode:  # the mission ended and switched to RTL
                return self.update(est, dt)
            if self.runner.speed_dem is not None:  # a mission DO_CHANGE_SPEED
                speed = self.runner.speed_dem
                if self.params["AIRSPEED_MIN"] <= speed <= self.params["AIRSPEED_MAX"]:
                    self.speed_cmd = speed
                self.runner.speed_dem = None
            roll_dem = bank_for_lateral_accel(nav.lat_acc, pitch, limit)
            alt_dem, spd_dem = nav.alt_dem_m, self._cruise_dem()
            flare, landing = nav.flare, nav.landing
            ground = nav.on_ground_heading
            if nav.stopped:
                self._after_stop(est)
            target_bearing, nav_bearing = self.l1.target_bearing, self.l1.nav_bearing
            wp_dist = self.runner.wp_dist if mode is Mode.AUTO else math.hypot(
                self._loiter_center[0] - n, self._loiter_center[1] - e)
            xtrack = self.l1.crosstrack_error
        if ground is not None:
            return self._ground(est, ground, yaw, dt)
        if mode is Mode.FBWA:
            pitch_dem, base = 0.0, self.params["TRIM_THROTTLE"] / 100.0
        else:
            out = self.tecs.update(alt_dem, alt, climb, spd_dem, est.airspeed_mps, roll, pitch,
                                   dt, flare, landing, idle)
            pitch_dem, base = out.pitch_dem_rad, out.throttle
        p_rate, q_rate, r_rate = est.omega_body
        elevator = self.pitch_ctl.update(pitch_dem, pitch, q_rate, est.airspeed_mps, dt)
        diff = self.roll_ctl.update(roll_dem, roll, p_rate, r_rate, est.airspeed_mps, dt)
        left, right = mix_differential(base, diff)
        self.nav_output = NavOutput(roll_dem, pitch_dem, nav_bearing, target_bearing, wp_dist,
                                    alt_dem - alt, spd_dem - est.airspeed_mps, xtrack)
        return ActuatorCommand(left, right, elevator)

    def _navigate(
        self, mode: Mode, est: EstimatedState, pos: tuple[float, float],
        vel: tuple[float, float], alt: float, climb: float, yaw: float, dt: float,
    ) -> NavDemand:
        if mode is Mode.AUTO:
            runner = self.runner
            nav = NavDemand(0.0, alt)
            if not runner.complete:
                nav = runner.update(pos, vel, alt, climb, yaw, est.on_ground, est.time_s, dt)
            self.reached.extend(runner.reached)
            runner.reached.clear()
            for msg in runner.messages:
                self._say(SEVERITY_INFO, msg[1])
            runner.messages.clear()
            if runner.complete:
                self._say(SEVERITY_INFO, "Mission complete, changing mode to RTL")
                self.set_mode(Mode.RTL)
            return nav
        radius = self.params["WP_LOITER_RAD"]
        direction = -1 if radius < 0 else 1
        lat = self.l1.update_loiter(self._loiter_center, abs(radius), direction, pos, vel, yaw)
        return NavDemand(lat, self._loiter_alt)

    def _guided(
        self, est: EstimatedState, pos: tuple[float, float], vel: tuple[float, float],
        alt: float, yaw: float, dt: float,
    ) -> tuple[float, float, float, float | None]:
        """(bank demand, height demand, airspeed demand, ground heading or None)."""
        gd, t = self.guided, self.guided.targets
        if est.on_ground or self._taxiing:
            # Companion-flown landing: on the ground, taxi on the commanded heading/course.
            if not self._taxiing:
                self._taxiing = True
                self._say(SEVERITY_INFO, "GUIDED: on ground, taxiing")
            if t.heading_rad is None:  # no heading commanded: keep the one at touchdown
                t.heading_rad, t.heading_is_course = yaw, False
            return 0.0, alt, 0.0, t.heading_rad
        alt_dem = gd.altitude_demand(alt, dt)
        spd_dem = gd.airspeed_demand(self._cruise_dem(), dt)
        if t.heading_rad is None:
            radius = self.params["WP_LOITER_RAD"]
            lat = self.l1.update_loiter(gd.guided_point, abs(radius), -1 if radius < 0 else 1,
                                        pos, vel, yaw)
            bank = bank_for_lateral_accel(lat, est.euler_rad[1],
                                          math.radians(self.params["ROLL_LIMIT_DEG"]))
            return bank, alt_dem, spd_dem, None
        # ArduPlane's course: atan2(-vy, -vx) + pi of the ground velocity.
        actual = math.atan2(-vel[1], -vel[0]) + math.pi if t.heading_is_course else yaw
        error = wrap_pi(t.heading_rad - actual)
        bank = self.heading_ctl.update(error, t.heading_accel_limit, dt)
        return bank, alt_dem, spd_dem, None

    def _guided_landing(self, alt: float) -> tuple[bool, bool, bool]:
        """(landing, idle, flare) of a companion-flown landing in GUIDED.

        A target below LAND_FLARE_ALT above the runway (home) asks for nothing but a
        touchdown: the final descent. TECS then drops the THR_MIN floor (idle, as ArduPlane's
        final approach and flare suppress throttle), weights pitch by TECS_LAND_SPDWGT and has
        no underspeed. Once the target is at the runway (RUNWAY_TARGET_M: the companion nudges
        ArduPlane's refused 0 by 1 cm) and the aircraft is within LAND_FLARE_ALT, pitch holds
        the TECS_LAND_SINK sink rate instead of diving at the runway (the AUTO flare's law).
        """
        target = self.guided.targets.alt_m
        p = self.params
        landing = target is not None and target < p["LAND_FLARE_ALT"]
        flare = landing and target is not None and target <= RUNWAY_TARGET_M and (
            alt <= p["LAND_FLARE_ALT"])
        return landing, landing, flare

    def _ground(self, est: EstimatedState, heading: float, yaw: float,
                dt: float) -> ActuatorCommand:
        """On the runway: idle base throttle, differential steering, and the elevator holding
        LAND_PITCH_DEG until stopped.

        The pitch hold is ArduPlane's: its landing stays in the flare through touchdown, TECS
        keeping the pitch demand at or above LAND_PITCH_CD until disarm, so the elevator keeps
        flying the still-lifting wing. At 8-10 m/s that wing holds its pitch only with the
        trailing edge well up (about -7 deg in the flare); a neutral elevator there pitched it
        onto the nose wheel, below the -5 deg crash limit (docs/campaigns.md, seventh round).
        """
        self.tecs.reset()
        self.roll_ctl.reset()
        vn, ve = est.velocity_ned[0], est.velocity_ned[1]
        if math.hypot(vn, ve) < self.params["LAND_STOP_SPD"]:
            self.pitch_ctl.reset()
            return _IDLE
        t = self.guided.targets
        actual = yaw
        if self.mode is Mode.GUIDED and t.heading_is_course and math.hypot(vn, ve) > 1.0:
            actual = math.atan2(ve, vn)
        diff = taxi_differential(wrap_pi(heading - actual), est.omega_body[2], self.params)
        left, right = mix_differential(0.0, diff)
        pitch_dem = math.radians(self.params["LAND_PITCH_DEG"])
        elevator = self.pitch_ctl.update(pitch_dem, est.euler_rad[1], est.omega_body[1],
                                         est.airspeed_mps, dt)
        self.nav_output = NavOutput(0.0, pitch_dem, heading, heading, 0.0, 0.0, 0.0, 0.0)
        return ActuatorCommand(left, right, elevator)

    def _after_stop(self, est: EstimatedState) -> None:
        if self._landed_time is None:
            self._landed_time = est.time_s
            self._say(SEVERITY_INFO, "Landed")
        delay = self.params["LAND_DISARMDELAY"]
        if delay > 0.0 and est.time_s - self._landed_time >= delay:
            self.disarm(force=True)
