"""AUTO: ArduPlane's L1 controller, mission sequencing and the NAV_LAND flare and roll-out.

L1 (AP_L1_Control, Park, Deyst & How 2004): L1 distance L1 = damping * period * V_g / pi;
on a leg A->B, Nu = Nu1 + Nu2 with Nu2 the angle of the ground velocity to the track and
Nu1 = asin(clamp(e_x / L1, +-0.7071)) (e_x the cross-track error, A_air x AB), plus a small
cross-track integrator; a_lat = 4 damping^2 V_g^2 / L1 * sin(clamp(Nu, +-pi/2)), positive is a
right turn. Behind A (beyond L1 and more than 135 deg off track) it flies to A; 3 s past B it
flies to B. Loiter: capture by L1 outside the circle, then a PD on radial error
(omega = 2 pi / period) plus the centripetal term. Bank = cos(pitch) atan(a_lat / g).

Waypoints complete within min(WP_RADIUS, L1) * turn / 90 deg (turn angle to the next leg, so a
straight continuation completes only at the finish line) or when the aircraft crosses the line
through the waypoint perpendicular to the leg. The altitude demand slides from the previous
waypoint's altitude to the next in proportion to the along-track progress (ArduPlane's glide
slope; below 20 m and climbing it climbs at once). This is the paper's baseline (section 1):
straight legs, L1 lateral tracking, TECS, switching at ||p - w_i|| < b.

NAV_LAND: glide along the line from the previous waypoint to the land point; flare when the
height above the land point falls to LAND_FLARE_ALT or to LAND_FLARE_SEC seconds of the sink
rate (idle throttle, TECS holds TECS_LAND_SINK, bank limited to LEVEL_ROLL_LIMIT); on the
ground: idle, the elevator holding LAND_PITCH_DEG (ArduPlane stays in the flare through
touchdown) and differential throttle the landing line's heading until the ground speed falls
below LAND_STOP_SPD.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from crosswind_sitl.autopilot.lateral import GRAVITY_MSS, clamp, wrap_pi
from crosswind_sitl.autopilot.mission import (
    MAV_CMD_DO_CHANGE_SPEED,
    MAV_CMD_NAV_LAND,
    MAV_CMD_NAV_LOITER_TIME,
    MAV_CMD_NAV_LOITER_TURNS,
    MAV_CMD_NAV_LOITER_UNLIM,
    MAV_CMD_NAV_RETURN_TO_LAUNCH,
    MAV_CMD_NAV_WAYPOINT,
    MissionItem,
    MissionStore,
)
from crosswind_sitl.autopilot.params import AutopilotParams

Point = tuple[float, float]

# How far the landing line is extended beyond the NAV_LAND point for L1 (m).
LAND_LINE_EXTENSION_M = 500.0


class L1Controller:
    """ArduPlane's L1 lateral guidance on local north/east coordinates (m, m/s, rad)."""

    __slots__ = (
        "_last_nu",
        "_params",
        "_xtrack_i",
        "bearing_error",
        "crosstrack_error",
        "l1_dist",
        "lat_acc",
        "nav_bearing",
        "target_bearing",
        "wp_circle",
    )

    def __init__(self, params: AutopilotParams) -> None:
        self._params = params
        self._xtrack_i = 0.0
        self._last_nu = 0.0
        self.lat_acc = 0.0
        self.l1_dist = 0.0
        self.nav_bearing = 0.0
        self.target_bearing = 0.0
        self.crosstrack_error = 0.0
        self.bearing_error = 0.0
        self.wp_circle = False

    def reset(self) -> None:
        self._xtrack_i = 0.0
        self._last_nu = 0.0

    def _ground_vector(self, vel: Point, yaw: float, floor: float) -> tuple[float, float, float]:
        vn, ve = vel
        gs = math.hypot(vn, ve)
        forwards = abs(wrap_pi(math.atan2(ve, vn) - yaw)) < math.pi / 2
        if gs < floor or not forwards:
            # Too slow or flying backwards: use the heading (ArduPlane's small yaw vector).
            gs = floor
            vn, ve = floor * math.cos(yaw), floor * math.sin(yaw)
        return vn, ve, gs

    def _prevent_indecision(self, nu: float, yaw: float) -> float:
        limit = 0.9 * math.pi
        if (abs(nu) > limit and abs(self._last_nu) > limit
                and abs(wrap_pi(self.target_bearing - yaw)) > math.radians(120.0)
                and nu * self._last_nu < 0.0):
            nu = self._last_nu
        return nu

    def update_waypoint(
        self, a: Point, b: Point, pos: Point, vel: Point, yaw: float, dt: float
    ) -> float:
        """Lateral acceleration (m/s^2, + right) to track the line a -> b."""
        p = self._params.values
        damping, period = p["NAVL1_DAMPING"], p["NAVL1_PERIOD"]
        k_l1 = 4.0 * damping * damping
        vn, ve, gs = self._ground_vector(vel, yaw, 0.1)
        self.target_bearing = math.atan2(b[1] - pos[1], b[0] - pos[0])
        self.l1_dist = l1 = max(damping * period * gs / math.pi, 0.0)
        abn, abe = b[0] - a[0], b[1] - a[1]
        ab_len = math.hypot(abn, abe)
        if ab_len < 1e-6:
            abn, abe = b[0] - pos[0], b[1] - pos[1]
            if math.hypot(abn, abe) < 1e-6:
                abn, abe = math.cos(yaw), math.sin(yaw)
        norm = math.hypot(abn, abe)
        abn, abe = abn / norm, abe / norm
        an, ae = pos[0] - a[0], pos[1] - a[1]
        self.crosstrack_error = an * abe - ae * abn
        wp_a_dist = math.hypot(an, ae)
        along = an * abn + ae * abe
        if wp_a_dist > l1 and along / max(wp_a_dist, 1.0) < -0.7071:
            un, ue = -an / wp_a_dist, -ae / wp_a_dist  # toward A
            nu = math.atan2(vn * ue - ve * un, vn * un + ve * ue)
            self.nav_bearing = math.atan2(ue, un)
        elif along > ab_len + gs * 3.0:
            bn, be = pos[0] - b[0], pos[1] - b[1]
            d = max(math.hypot(bn, be), 1e-6)
            un, ue = -bn / d, -be / d  # toward B
            nu = math.atan2(vn * ue - ve * un, vn * un + ve * ue)
            self.nav_bearing = math.atan2(ue, un)
        else:
            nu2 = math.atan2(vn * abe - ve * abn, vn * abn + ve * abe)
            sine_nu1 = clamp(self.crosstrack_error / max(l1, 0.1), -0.7071, 0.7071)
            nu1 = math.asin(sine_nu1)
            gain = p["NAVL1_XTRACK_I"]
            if gain <= 0.0:
                self._xtrack_i = 0.0
            elif abs(nu1) < math.radians(5.0):
                self._xtrack_i = clamp(self._xtrack_i + nu1 * gain * min(dt, 0.1), -0.1, 0.1)
            nu1 += self._xtrack_i
            nu = nu1 + nu2
            self.nav_bearing = wrap_pi(math.atan2(abe, abn) + nu1)
        # With x north, y east the cross products make Nu > 0 a right correction, so a_lat
        # keeps ArduPlane's sign: positive banks right.
        nu = self._prevent_indecision(nu, yaw)
        self._last_nu = nu
        nu = clamp(nu, -math.pi / 2, math.pi / 2)
        self.bearing_error = nu
        self.lat_acc = k_l1 * gs * gs / max(l1, 0.1) * math.sin(nu)
        self.wp_circle = False
        return self.lat_acc

    def update_loiter(
        self, center: Point, radius: float, direction: int, pos: Point, vel: Point, yaw: float
    ) -> float:
        """Lateral acceleration to circle ``center`` (direction +1 clockwise, -1 counter)."""
        p = self._params.values
        damping, period = p["NAVL1_DAMPING"], p["NAVL1_PERIOD"]
        radius = abs(radius)
        omega = 2.0 * math.pi / period
        kx, kv = omega * omega, 2.0 * damping * omega
        k_l1 = 4.0 * damping * damping
        vn, ve = vel
        gs = max(math.hypot(vn, ve), 1.0)
        self.target_bearing = math.atan2(center[1] - pos[1], center[0] - pos[0])
        self.l1_dist = damping * period * gs / math.pi
        an, ae = pos[0] - center[0], pos[1] - center[1]
        dist = math.hypot(an, ae)
        if dist > 0.1:
            un, ue = an / dist, ae / dist
        elif math.hypot(vn, ve) < 0.1:
            un, ue = math.cos(yaw), math.sin(yaw)
        else:
            un, ue = vn / math.hypot(vn, ve), ve / math.hypot(vn, ve)
        # Outward unit u: tangential speed u x v (+ clockwise), radial inbound speed -(v . u).
        xtrack_vel_cap = un * ve - ue * vn
        ltrack_vel_cap = -(vn * un + ve * ue)
        nu = self._prevent_indecision(math.atan2(xtrack_vel_cap, ltrack_vel_cap), yaw)
        self._last_nu = nu
        nu = clamp(nu, -math.pi / 2, math.pi / 2)
        # Capture: steer the velocity onto the inbound radial.
        lat_cap = k_l1 * gs * gs / self.l1_dist * math.sin(nu)
        xtrack_vel_circ = -ltrack_vel_cap
        xtrack_err_circ = dist - radius
        self.crosstrack_error = xtrack_err_circ
        pd = xtrack_err_circ * kx + xtrack_vel_circ * kv
        vel_tangent = xtrack_vel_cap * direction
        if ltrack_vel_cap < 0.0 and vel_tangent < 0.0:
            pd = max(pd, 0.0)
        ctr = vel_tangent * vel_tangent / max(0.5 * radius, radius + xtrack_err_circ)
        lat_circ = direction * (pd + ctr)
        self.nav_bearing = math.atan2(-ue, -un)
        if xtrack_err_circ > 0.0 and direction * lat_cap < direction * lat_circ:
            self.lat_acc = lat_cap
            self.wp_circle = False
            self.bearing_error = nu
        else:
            self.lat_acc = lat_circ
            self.wp_circle = True
            self.bearing_error = 0.0
        return self.lat_acc

    def turn_distance(self, wp_radius: float, turn_angle_deg: float) -> float:
        """Acceptance distance: min(WP_RADIUS, L1), scaled down linearly below 90 deg of turn."""
        d90 = min(wp_radius, self.l1_dist)
        turn = abs(turn_angle_deg)
        return d90 if turn >= 90.0 else d90 * turn / 90.0


class NavDemand(NamedTuple):
    """What AUTO (or RTL/LOITER) asks of the inner loops this step (built every step)."""

    lat_acc: float  # m/s^2, + right
    alt_dem_m: float  # above home
    flare: bool = False
    landing: bool = False  # on a NAV_LAND approach: no TECS underspeed
    on_ground_heading: float | None = None  # set after touchdown: steer this heading
    stopped: bool = False


def _finish_line_passed(a: Point, b: Point, pos: Point) -> bool:
    """Past the line through b perpendicular to a -> b (Location::past_interval_finish_line)."""
    abn, abe = b[0] - a[0], b[1] - a[1]
    if abn == 0.0 and abe == 0.0:
        return True
    return (pos[0] - b[0]) * abn + (pos[1] - b[1]) * abe > 0.0


def _bearing(a: Point, b: Point) -> float:
    return math.atan2(b[1] - a[1], b[0] - a[0])


class MissionRunner:
    """Flies the mission store's items from ``current_seq`` (AUTO)."""

    def __init__(self, params: AutopilotParams, mission: MissionStore, l1: L1Controller) -> None:
        self.params = params
        self.mission = mission
        self.l1 = l1
        self.current_seq = 0
        self.prev_wp: Point = (0.0, 0.0)
        self.prev_alt = 0.0
        self.speed_dem: float | None = None
        self.reached: list[int] = []
        self.messages: list[tuple[int, str]] = []
        self.complete = False
        self.wp_dist = 0.0
        self._loiter_start: float | None = None
        self._loiter_angle = 0.0
        self._last_angle: float | None = None
        self._flaring = False
        self._landed = False
        self._land_heading = 0.0
        self._turn_deg = 90.0
        self._revision = mission.revision

    # -- sequencing -----------------------------------------------------------------------------

    def start(self, seq: int, pos: Point, alt: float) -> None:
        """Begin at ``seq`` (the first NAV item at or after it) from the current position."""
        self.prev_wp, self.prev_alt = pos, alt
        self._revision = self.mission.revision
        self.complete = False
        self._flaring = self._landed = False
        self._run_do_items_from(seq)

    def _run_do_items_from(self, seq: int) -> None:
        items = self.mission.items
        seq = max(seq, 1)
        while seq < len(items) and not items[seq].is_nav:
            self._do_command(items[seq])
            seq += 1
        if seq >= len(items):
            self.complete = True
            self.current_seq = max(len(items) - 1, 0)
            self.messages.append((6, "Mission complete"))
            return
        self.current_seq = seq
        self._turn_deg = self._next_turn_deg(items[seq])  # fixed for the leg: compute once
        self._loiter_start = None
        self._loiter_angle = 0.0
        self._last_angle = None
        self.messages.append((6, f"Mission: {seq} {_NAMES.get(items[seq].command, 'CMD')}"))

    def _do_command(self, item: MissionItem) -> None:
        if item.command == MAV_CMD_DO_CHANGE_SPEED and int(item.param1) == 0 and item.param2 > 0:
            self.speed_dem = item.param2

    def _advance(self, pos: Point, alt: float) -> None:
        item = self.mission.items[self.current_seq]
        self.reached.append(self.current_seq)
        self.prev_wp = (item.north_m, item.east_m)
        self.prev_alt = item.alt_m
        self._run_do_items_from(self.current_seq + 1)

    def _next_turn_deg(self, item: MissionItem) -> float:
        nxt = self.mission.next_nav_index(self.current_seq + 1)
        if nxt is None:
            return 90.0
        n = self.mission.items[nxt]
        if n.command not in (MAV_CMD_NAV_WAYPOINT, MAV_CMD_NAV_LAND):
            return 90.0
        here = (item.north_m, item.east_m)
        b1 = _bearing(self.prev_wp, here)
        b2 = _bearing(here, (n.north_m, n.east_m))
        return abs(math.degrees(wrap_pi(b2 - b1)))

    # -- per step ---------------------------------------------------------------------------------

    def update(
        self, pos: Point, vel: Point, alt: float, climb: float, yaw: float, on_ground: bool,
        time_s: float, dt: float,
    ) -> NavDemand:
        if self.complete:
            raise RuntimeError("MissionRunner.update after completion: the caller switches mode")
        if self.mission.revision != self._revision:
            # A new upload in flight: keep flying the item at the current index if there is
            # still one (a shorter mission ends here).
            self._revision = self.mission.revision
            self._run_do_items_from(self.current_seq)
            if self.complete:
                return NavDemand(0.0, alt)
        item = self.mission.items[self.current_seq]
        target = (item.north_m, item.east_m)
        self.wp_dist = math.hypot(target[0] - pos[0], target[1] - pos[1])
        cmd = item.command
        if cmd == MAV_CMD_NAV_LAND:
            return self._land(item, pos, vel, alt, climb, yaw, on_ground, dt)
        if cmd in (MAV_CMD_NAV_LOITER_UNLIM, MAV_CMD_NAV_LOITER_TURNS, MAV_CMD_NAV_LOITER_TIME):
            return self._loiter(item, pos, vel, alt, yaw, time_s)
        if cmd == MAV_CMD_NAV_RETURN_TO_LAUNCH:
            self.reached.append(self.current_seq)
            self.complete = True
            return NavDemand(0.0, alt)
        lat = self.l1.update_waypoint(self.prev_wp, target, pos, vel, yaw, dt)
        alt_dem = self._glide_alt(item, pos, alt)
        radius = item.param2 if item.param2 > 0.0 else self.params["WP_RADIUS"]
        accept = self.l1.turn_distance(radius, self._turn_deg)
        seq, dist = self.current_seq, self.wp_dist
        if dist <= accept:
            self.messages.append((6, f"Reached waypoint #{seq} dist {dist:.0f}m"))
            self._advance(pos, alt)
        elif _finish_line_passed(self.prev_wp, target, pos):
            self.messages.append((6, f"Passed waypoint #{seq} dist {dist:.0f}m"))
            self._advance(pos, alt)
        return NavDemand(lat, alt_dem)

    def _glide_alt(self, item: MissionItem, pos: Point, alt: float) -> float:
        """ArduPlane's set_target_altitude_proportion: the previous waypoint's altitude blended
        into the next one's by the along-track progress (line_path_proportion, 0..1)."""
        dn, de = item.north_m - self.prev_wp[0], item.east_m - self.prev_wp[1]
        total2 = dn * dn + de * de
        climbing = item.alt_m > self.prev_alt
        if total2 < 1.0 or (climbing and alt < 20.0):
            return item.alt_m
        done = ((pos[0] - self.prev_wp[0]) * dn + (pos[1] - self.prev_wp[1]) * de) / total2
        return self.prev_alt + (item.alt_m - self.prev_alt) * clamp(done, 0.0, 1.0)

    def _loiter(
        self, item: MissionItem, pos: Point, vel: Point, alt: float, yaw: float, time_s: float
    ) -> NavDemand:
        radius = item.param3 if item.param3 != 0.0 else self.params["WP_LOITER_RAD"]
        direction = -1 if radius < 0 else 1
        center = (item.north_m, item.east_m)
        lat = self.l1.update_loiter(center, abs(radius), direction, pos, vel, yaw)
        if self.l1.wp_circle:
            angle = math.atan2(pos[1] - center[1], pos[0] - center[0])
            if self._last_angle is not None:
                self._loiter_angle += abs(wrap_pi(angle - self._last_angle))
            self._last_angle = angle
            if self._loiter_start is None:
                self._loiter_start = time_s
        done = False
        if item.command == MAV_CMD_NAV_LOITER_TURNS:
            done = self._loiter_angle >= 2.0 * math.pi * max(item.param1, 0.0)
        elif item.command == MAV_CMD_NAV_LOITER_TIME and self._loiter_start is not None:
            done = time_s - self._loiter_start >= item.param1
        if done:
            self._advance(pos, alt)
        return NavDemand(lat, item.alt_m)

    def _land(
        self, item: MissionItem, pos: Point, vel: Point, alt: float, climb: float, yaw: float,
        on_ground: bool, dt: float,
    ) -> NavDemand:
        p = self.params
        target = (item.north_m, item.east_m)
        line = _bearing(self.prev_wp, target)
        if on_ground or self._landed:
            if not self._landed:
                self._landed = True
                self._land_heading = line
                self.messages.append((6, f"Touchdown {math.hypot(*vel):.1f} m/s"))
            stopped = math.hypot(*vel) < p["LAND_STOP_SPD"]
            return NavDemand(0.0, item.alt_m, flare=True, on_ground_heading=self._land_heading,
                             stopped=stopped)
        # The landing line runs on past the land point (ArduPlane extends it) so that an
        # overshoot keeps going straight and down rather than turning back to the point.
        total = max(math.hypot(target[0] - self.prev_wp[0], target[1] - self.prev_wp[1]), 1.0)
        un, ue = (target[0] - self.prev_wp[0]) / total, (target[1] - self.prev_wp[1]) / total
        far = (target[0] + un * LAND_LINE_EXTENSION_M, target[1] + ue * LAND_LINE_EXTENSION_M)
        lat = self.l1.update_waypoint(self.prev_wp, far, pos, vel, yaw, dt)
        remaining = (target[0] - pos[0]) * un + (target[1] - pos[1]) * ue
        # The glide slope continues below the land point's altitude beyond it.
        slope_alt = item.alt_m + (self.prev_alt - item.alt_m) * min(remaining / total, 1.0)
        height = alt - item.alt_m
        sink = -climb
        if not self._flaring and (
            height <= p["LAND_FLARE_ALT"] or (sink > 0.0 and height <= sink * p["LAND_FLARE_SEC"])
        ):
            self._flaring = True
            self.messages.append((6, f"Flare {height:.1f}, {sink:.1f}"))
        if self._flaring:
            limit = GRAVITY_MSS * math.tan(math.radians(p["LEVEL_ROLL_LIMIT"]))
            return NavDemand(clamp(lat, -limit, limit), item.alt_m, flare=True, landing=True)
        return NavDemand(lat, slope_alt, landing=True)


_NAMES = {
    MAV_CMD_NAV_WAYPOINT: "WP",
    MAV_CMD_NAV_LAND: "LAND",
    MAV_CMD_NAV_LOITER_UNLIM: "LOITER_UNLIM",
    MAV_CMD_NAV_LOITER_TURNS: "LOITER_TURNS",
    MAV_CMD_NAV_LOITER_TIME: "LOITER_TIME",
    MAV_CMD_NAV_RETURN_TO_LAUNCH: "RTL",
}
