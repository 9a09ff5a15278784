"""Wind-aware corrections of a VF course command: curvature feed-forward and bearing feasibility.

Curvature feed-forward (orbits and helices). The autopilot's course loop turns the heading at a
rate proportional to the course error (ArduPlane's GUIDED course hold: a PID on the course
error gives the bank, and the bank the heading rate g tan(phi) / V_a): psi_dot = (chi_c - chi)
/ tau, tau the loop's time constant. On a circle of radius rho flown at ground speed V_g the
course must turn at chi_dot = lambda V_g / rho, so plain VF settles where its convergence term
supplies tau psi_dot: the steady orbit offset (paper Table 2: 6.5 m; kinematic model, tau = 1 s:
8.65 m). Leading the command by tau psi_dot removes that offset.

In a wind w the ground speed varies around the circle and so does the heading rate a given
course rate needs. With t the path tangent, c = w x t (crosswind), s = sqrt(V_a^2 - c^2) (the
air speed's along-track part) and V_g = w . t + s, differentiating the wind triangle
V_g t = V_a h + w gives psi_dot = chi_dot V_g / s (NPFG writes the same ratio as 1 + w.t / s).
The lead is faded in with the track proximity cos^2(atan(k (d - rho))) of the orbit field, so
that far from the circle the field alone steers.

Bearing feasibility (as PX4's NPFG). A course t can be made good only if the crosswind |w x t|
stays below V_a and, when the wind W exceeds V_a, the course is downwind: inside the cone of
half-angle asin(V_a / W) about the downwind direction. Below V_a every course is feasible and
nothing changes (a final into a headwind just short of the airspeed is slow, not impossible).
From W >= V_a on, a course outside the cone is replaced by an edge of the cone shrunk to
asin((V_a - buffer) / W): at the true edge the wind triangle has s = 0 and the course no longer
responds to the heading, so the buffer keeps gain in the course loop. The edge is the one on
the side of the current course (hysteresis: a command near straight upwind would otherwise
flip between the two edges from one update to the next). The command then never asks for a
track the aircraft cannot make good.

Altitude lead (lines and helices). The autopilot's height loop (TECS on a continuously updated
GUIDED_CHANGE_ALTITUDE target) lags a descending target by roughly its time constant, so on
the glide the aircraft sits sink rate x lag above the path of eq. (4) / eq. (18): at G that is
a steady part of the height bias the window checks. Commanding the path's height lead_s of
ground speed further on removes it.
"""

from __future__ import annotations

import math

from crosswind.guidance.airmass import wind_triangle
from crosswind.guidance.follow import VFGains
from crosswind.guidance.geometry import require_at_least, wrap_pi
from crosswind.guidance.primitives import Helix, Line, Orbit, Primitive
from crosswind.guidance.state import AircraftState
from crosswind.guidance.wind import WindEstimate, usable


def _circle(primitive: Primitive) -> tuple[float, float, float, int] | None:
    """(centre north, centre east, radius, lambda) of a curved primitive; None for a line."""
    if isinstance(primitive, Line):
        return None
    if isinstance(primitive, Orbit):
        return primitive.centre[0], primitive.centre[1], primitive.radius_m, primitive.direction
    assert isinstance(primitive, Helix)
    return primitive.centre_ne[0], primitive.centre_ne[1], primitive.radius_m, primitive.direction


def required_heading_rate(
    path_course_rad: float, radius_m: float, direction: int, airspeed_mps: float,
    wind: WindEstimate | None,
) -> float | None:
    """psi_dot (rad/s, signed by lambda) that flies the circle's course rate lambda V_g / rho at
    this point of the circle; None when the course is infeasible in this wind (c >= V_a or
    V_g <= 0). An invalid or absent wind counts as calm."""
    w = usable(wind)
    triangle = wind_triangle(path_course_rad, airspeed_mps, (0.0, 0.0) if w is None else w.vector)
    if triangle is None:
        return None
    _, s, v_g = triangle
    return direction * (v_g / radius_m) * (v_g / s)


def curvature_lead(
    primitive: Primitive, state: AircraftState, gains: VFGains, wind: WindEstimate | None,
    course_tau_s: float,
) -> float:
    """Course lead (rad) to add to the VF command on ``primitive``: tau psi_dot (module
    docstring), faded with track proximity; 0 on lines and where the course is infeasible."""
    require_at_least("course_tau_s", course_tau_s, 0.0)
    circle = _circle(primitive)
    if circle is None or course_tau_s == 0.0:
        return 0.0
    c_n, c_e, rho, lam = circle
    dn, de = state.position_ned[0] - c_n, state.position_ned[1] - c_e
    d = math.hypot(dn, de)
    chi_p = math.atan2(de, dn) + lam * 0.5 * math.pi  # path course at the closest point
    rate = required_heading_rate(chi_p, rho, lam, state.airspeed_mps, wind)
    if rate is None:
        return 0.0
    k = gains.kbar_orbit / max(state.airspeed_mps, gains.v_min_mps)
    proximity = math.cos(math.atan(k * (d - rho))) ** 2
    return course_tau_s * rate * proximity


def steady_orbit_offset(
    speed_mps: float, radius_m: float, course_tau_s: float, gains: VFGains
) -> float:
    """Radial offset e (m, outside) at which plain VF's convergence term atan(k e), k = kbar /
    max(V, V_min), supplies the course lag tau V / (rho + e) of the course loop on a circle:
    the steady orbit error the feed-forward removes (fixed-point iteration)."""
    k = gains.kbar_orbit / max(speed_mps, gains.v_min_mps)
    e = 0.0
    for _ in range(100):
        lag = course_tau_s * speed_mps / (radius_m + e)
        if lag >= 0.5 * math.pi:
            return math.inf
        e = math.tan(lag) / k
    return e


def feasible_course(
    course_rad: float, reference_rad: float, airspeed_mps: float, wind: WindEstimate | None,
    buffer_mps: float,
) -> float:
    """``course_rad`` limited to the courses the aircraft can make good (module docstring),
    unwrapped to within pi of ``reference_rad`` (the current course). Unchanged when the wind
    is invalid, absent or below the airspeed."""
    require_at_least("buffer_mps", buffer_mps, 0.0)
    w = usable(wind)
    if w is None:
        return course_rad
    speed = w.speed_mps
    if speed <= 0.0 or speed < airspeed_mps:
        return course_rad
    downwind = math.atan2(w.east_mps, w.north_mps)
    v_eff = airspeed_mps - buffer_mps
    half = math.asin(v_eff / speed) if v_eff > 0.0 else 0.0
    off = wrap_pi(course_rad - downwind)
    if abs(off) <= half:
        return course_rad
    ref_off = wrap_pi(reference_rad - downwind)
    side = ref_off if abs(ref_off) > 1e-9 else off
    limited = downwind + math.copysign(half, side)
    return reference_rad + wrap_pi(limited - reference_rad)


def altitude_lead(primitive: Primitive, ground_speed_mps: float, lead_s: float) -> float:
    """Metres to add to the follower's height command: the path's height change over the next
    ``lead_s`` of ground speed (negative on a descent; 0 on orbits; module docstring)."""
    require_at_least("lead_s", lead_s, 0.0)
    if isinstance(primitive, Line):
        q_n, q_e, q_d = primitive.direction
        slope = -q_d / math.hypot(q_n, q_e)  # dh / d(along-track), eq. (4)
    elif isinstance(primitive, Helix):
        slope = math.tan(primitive.path_angle_rad)  # eq. (18): h = h_0 + t R tan(gamma_h)
    else:
        return 0.0
    return slope * max(ground_speed_mps, 0.0) * lead_s


__all__ = [
    "altitude_lead", "curvature_lead", "feasible_course", "required_heading_rate",
    "steady_orbit_offset",
]
