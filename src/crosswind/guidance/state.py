"""The guidance core's inputs and outputs: an estimated aircraft state and a command.

The service builds ``AircraftState`` from telemetry (the MAVLink layer knows messages, the
guidance core knows none). Positions are local NED about the pattern origin; altitude is
``-position_ned[2]`` above the origin's datum (the runway for landing patterns).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from crosswind.guidance.geometry import Vec3


@dataclass(frozen=True, slots=True)
class AircraftState:
    """Estimated state of the aircraft at ``time_s``.

    position_ned: m, local NED about the origin. velocity_ned: ground velocity, m/s.
    airspeed_mps: indicated/true airspeed the autopilot controls, m/s.
    heading_rad / roll_rad / pitch_rad: attitude, radians (heading clockwise from north).
    on_ground: the autopilot reports the aircraft landed.
    range_height_m: height of the aircraft above the ground under it from a downward
    rangefinder (tilt-corrected, ``height_from_range``), m; None without a valid return.
    """

    time_s: float
    position_ned: Vec3
    velocity_ned: Vec3
    airspeed_mps: float
    heading_rad: float = 0.0
    roll_rad: float = 0.0
    pitch_rad: float = 0.0
    on_ground: bool = False
    range_height_m: float | None = None

    @property
    def altitude_m(self) -> float:
        """Height above the local datum (m), positive up."""
        return -self.position_ned[2]

    @property
    def ground_speed_mps(self) -> float:
        """Horizontal ground speed (m/s)."""
        return math.hypot(self.velocity_ned[0], self.velocity_ned[1])

    @property
    def course_rad(self) -> float:
        """Course over ground chi (clockwise from north); the heading when nearly stationary."""
        if self.ground_speed_mps < 0.5:
            return self.heading_rad
        return math.atan2(self.velocity_ned[1], self.velocity_ned[0])


@dataclass(frozen=True, slots=True)
class GuidanceCommand:
    """What a follower asks of the autopilot, and the errors that produced it (for logs).

    course_rad: commanded course over ground chi_c, unwrapped near the current course.
    altitude_m: commanded height above the local datum h_c.
    airspeed_mps: commanded airspeed.
    crosstrack_error_m: signed lateral error e_py (positive right of the path).
    altitude_error_m: h_c - h (positive: the aircraft is below the path).
    """

    course_rad: float
    altitude_m: float
    airspeed_mps: float
    crosstrack_error_m: float
    altitude_error_m: float


def height_from_range(slant_m: float, roll_rad: float, pitch_rad: float) -> float:
    """Height above flat ground from a body-down rangefinder's slant range (m): the beam runs
    along body z, so the vertical is slant cos(roll) cos(pitch)."""
    return slant_m * math.cos(roll_rad) * math.cos(pitch_rad)
