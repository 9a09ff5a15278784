"""Joining the pattern from anywhere: a Dubins path (section 4.1) to A with its course to B.

Used to engage the landing from the aircraft's current pose and, after a go-around, to climb
back to A. The legs fly at A's height and airspeed (the go-around climbs there).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from crosswind.guidance.airmass import AirMass
from crosswind.guidance.dubins import DubinsPath, Pose2D, shortest_path
from crosswind.guidance.geometry import HalfPlane, course_vector, wrap_pi
from crosswind.guidance.legs import Leg
from crosswind.guidance.primitives import Line, Orbit, Primitive
from crosswind.guidance.state import AircraftState

if TYPE_CHECKING:
    from crosswind.guidance.landing.pattern import LandingPattern

MIN_SEGMENT_M = 0.5
"""Dubins segments shorter than this are dropped: nothing to fly."""

DIRECT_JOIN_COURSE_RAD = math.radians(30.0)
"""Within half a turn radius of A and this close to A's course, join A-B directly: a Dubins
path between two nearly equal poses is a full loop (e.g. for a 13 deg wind-crab course error)."""


def entry_legs(
    pattern: LandingPattern,
    state: AircraftState,
    radius: float | None = None,
    *,
    prefix: str = "entry",
    allow_direct_join: bool = True,
) -> tuple[Leg, ...]:
    """Legs of the shortest Dubins path from the aircraft's pose to A (course towards B).

    radius: turn radius (m); default the pattern's radius, else its R_min (eq. 12). Empty when
    the aircraft is already at A on course (allow_direct_join: within R/2 of A and
    DIRECT_JOIN_COURSE_RAD of its course; a go-around passes False to always fly back to A).
    Arcs longer than pi R arm their exit plane first.
    """
    r = turn_radius(pattern, radius)
    if allow_direct_join and joins_directly(pattern, state, r):
        return ()
    a = pattern.spec.wp("A")
    start = Pose2D(state.position_ned[0], state.position_ned[1], state.course_rad)
    end = Pose2D(a.position_ned[0], a.position_ned[1], pattern.start_course_rad)
    return path_legs(shortest_path(start, end, r), a.altitude_m, a.airspeed_mps, prefix)


def turn_radius(pattern: LandingPattern, radius_m: float | None = None) -> float:
    """The entry / go-around turn radius over the ground (m): ``radius_m`` when given, else the
    pattern's radius, else its R_min (eq. 12)."""
    if radius_m is not None:
        return radius_m
    return pattern.radius_m or pattern.min_radius.radius_m


def joins_directly(pattern: LandingPattern, state: AircraftState, radius_m: float) -> bool:
    """Within half a turn radius of A and DIRECT_JOIN_COURSE_RAD of its course: fly A-B."""
    a = pattern.spec.wp("A")
    near = math.hypot(state.position_ned[0] - a.position_ned[0],
                      state.position_ned[1] - a.position_ned[1]) <= 0.5 * radius_m
    return near and (abs(wrap_pi(state.course_rad - pattern.start_course_rad))
                     <= DIRECT_JOIN_COURSE_RAD)


def path_legs(path: DubinsPath, height_m: float, airspeed_mps: float, prefix: str,
              air_mass: AirMass | None = None) -> tuple[Leg, ...]:
    """One leg per Dubins segment (shorter than MIN_SEGMENT_M dropped), level at ``height_m``;
    the path and the legs are drawn in ``air_mass`` when given (trochoid.py). Arcs longer
    than pi R arm their exit plane first."""
    h, v, r = height_m, airspeed_mps, path.radius
    legs: list[Leg] = []
    for k, seg in enumerate(path.segments):
        if seg.length_m < MIN_SEGMENT_M:
            continue
        p0 = (seg.start.north, seg.start.east, -h)
        p1 = (seg.end.north, seg.end.east, -h)
        prim: Primitive
        if seg.centre is None:
            prim = Line.through(p0, p1, v)
        else:
            prim = Orbit((seg.centre[0], seg.centre[1], -h), r, seg.direction, v)
        # An arc longer than pi R starts past its exit plane: arm first. So does the first
        # arc, which starts at the aircraft: a half circle (a U-turn onto a goal 2R abeam)
        # starts ON its plane, where rounding decides "longer than pi R" and crossed() counts
        # the boundary as crossed, so the entry ended before it was flown. Arming an arc
        # under pi R at its start is harmless: it starts before its plane (as manager.py).
        arm = seg.length_m > math.pi * r or (seg.centre is not None and not legs)
        legs.append(Leg(f"{prefix} {k + 1} {seg.kind}", prim,
                        HalfPlane(p1, course_vector(seg.end.course)),
                        arm_first=arm, air_mass=air_mass))
    return tuple(legs)
