"""The air-mass frame: a local NED frame drifting with a steady wind (trochoidal paths, #7).

A circle flown at constant airspeed and bank is a circle in the air mass and a trochoid over
the ground. A leg drawn in the air mass (``Leg.air_mass``) is followed by moving the aircraft's
estimate into that frame (position minus the wind's drift since the epoch, velocity minus the
wind), running the paper's VF law there, and turning the air-relative course it asks for back
into the course over ground the autopilot holds (the wind triangle). Pure math: SI, NED,
radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from crosswind.guidance.geometry import GuidanceError, Vec3, wrap_pi
from crosswind.guidance.state import AircraftState

MIN_AIR_SPEED_MPS = 0.5
"""Below this air-relative speed the air course is undefined: the heading stands in."""


@dataclass(frozen=True, slots=True)
class AirMass:
    """A frame that coincides with the local NED frame at ``epoch_s`` and then moves with the
    wind (wind_north_mps, wind_east_mps: the velocity the air moves WITH, m/s)."""

    wind_north_mps: float
    wind_east_mps: float
    epoch_s: float

    def __post_init__(self) -> None:
        for name in ("wind_north_mps", "wind_east_mps", "epoch_s"):
            v = getattr(self, name)
            if not math.isfinite(v):
                raise GuidanceError(f"AirMass.{name} must be finite, got {v!r}")

    def position(self, position_ned: Vec3, time_s: float) -> Vec3:
        """A ground position at ``time_s`` in this frame (m)."""
        dt = time_s - self.epoch_s
        return (position_ned[0] - self.wind_north_mps * dt,
                position_ned[1] - self.wind_east_mps * dt, position_ned[2])

    def ground_position(self, position_ned: Vec3, time_s: float) -> Vec3:
        """The inverse of ``position``: where an air-mass point is over the ground at
        ``time_s`` (m)."""
        dt = time_s - self.epoch_s
        return (position_ned[0] + self.wind_north_mps * dt,
                position_ned[1] + self.wind_east_mps * dt, position_ned[2])

    def state(self, s: AircraftState) -> AircraftState:
        """The aircraft as seen in the air mass: drifted position, air-relative velocity (its
        course is then the air course, the heading without sideslip)."""
        v = s.velocity_ned
        return replace(s, position_ned=self.position(s.position_ned, s.time_s),
                       velocity_ned=(v[0] - self.wind_north_mps, v[1] - self.wind_east_mps, v[2]))

    def ground_course(self, air_course_rad: float, airspeed_mps: float,
                      near_rad: float) -> float:
        """Course over ground made good by flying ``air_course_rad`` at ``airspeed_mps`` in
        this wind (the wind triangle), unwrapped near ``near_rad``. With no ground speed left
        (wind = airspeed, straight downwind of the heading) the air course itself."""
        gn = airspeed_mps * math.cos(air_course_rad) + self.wind_north_mps
        ge = airspeed_mps * math.sin(air_course_rad) + self.wind_east_mps
        chi = air_course_rad if math.hypot(gn, ge) < MIN_AIR_SPEED_MPS else math.atan2(ge, gn)
        return near_rad + wrap_pi(chi - near_rad)


def wind_triangle(course_rad: float, airspeed_mps: float, wind_ne: tuple[float, float]
                  ) -> tuple[float, float, float] | None:
    """Making good ``course_rad`` at ``airspeed_mps`` in the wind ``wind_ne`` (m/s): (cross,
    s, v_g), the wind's component to the right of the course, the air speed's along-course
    part sqrt(V_a^2 - cross^2) and the ground speed w . t + s; None when the course cannot be
    made good (|cross| >= V_a, or no ground speed along it)."""
    tn, te = math.cos(course_rad), math.sin(course_rad)
    cross = -wind_ne[0] * te + wind_ne[1] * tn
    s2 = airspeed_mps * airspeed_mps - cross * cross
    if s2 <= 0.0:
        return None
    s = math.sqrt(s2)
    v_g = wind_ne[0] * tn + wind_ne[1] * te + s
    return None if v_g <= 0.0 else (cross, s, v_g)


def crab_heading(course_rad: float, airspeed_mps: float, wind_ne: tuple[float, float]
                 ) -> float | None:
    """The air course (heading, no sideslip) that makes good ``course_rad`` over the ground at
    ``airspeed_mps`` in the wind ``wind_ne`` (m/s), or None when none does (wind_triangle)."""
    triangle = wind_triangle(course_rad, airspeed_mps, wind_ne)
    return None if triangle is None else course_rad - math.asin(triangle[0] / airspeed_mps)


__all__ = ["MIN_AIR_SPEED_MPS", "AirMass", "crab_heading", "wind_triangle"]
