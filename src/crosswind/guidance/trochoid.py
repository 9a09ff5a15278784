"""Wind-frame (trochoidal) Dubins connections for the entry and the go-around (issue #7).

Section 4.1's Dubins path is drawn over the ground with arcs of R_min (eq. 12), sized for the
fastest ground speed any arc may meet (airspeed plus wind): in a strong wind the aircraft then
flies circles that need the full bank only downwind and far less elsewhere, and it still
saturates the bank wherever the wind is worse than planned. Drawn in the air mass instead
(airmass.py), every arc is a constant-bank circle at the airspeed (a trochoid over the ground)
and needs a radius sized for the airspeed alone.

The goal pose A drifts upwind in the air mass: reaching it after flight time T means reaching
A - w T with the heading that makes good A's course (the crab). T solves
L(T) / V_a = T, L the air-mass Dubins length of one word to the drifted goal (McGee and
Hedrick's fixed-point formulation); L(T) - V_a T falls for |w| < V_a, so a coarse scan finds
the first sign change and bisection the time, word by word; the earliest arrival is flown.
The wind is the valid estimate at planning, held for the path; an error in it shifts the
arrival by the wind error times T, which the pattern's first leg (followed over the ground)
takes up.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

from crosswind.guidance.airmass import MIN_AIR_SPEED_MPS, AirMass, crab_heading
from crosswind.guidance.dubins import DubinsPath, Pose2D, path_for_word
from crosswind.guidance.dubins_words import TIE_ORDER
from crosswind.guidance.feedforward import curvature_lead
from crosswind.guidance.follow import VFGains, follow
from crosswind.guidance.landing.entry import joins_directly, path_legs, turn_radius
from crosswind.guidance.legs import Leg
from crosswind.guidance.state import AircraftState, GuidanceCommand
from crosswind.guidance.wind import WindEstimate, usable

if TYPE_CHECKING:
    from crosswind.guidance.landing.pattern import LandingPattern

SCAN_STEP_S = 1.0
"""Arrival-time scan step (s): finer than any word change the drift makes in a second."""
MAX_ARRIVAL_S = 900.0
"""No wind-frame path when A cannot be reached within this (s): the ground path is flown."""
ARRIVAL_TOL_S = 0.05
"""A solution must close L / V_a = T this well (s): a jump of the shortest word is no
solution, and the scan goes on past it."""


@dataclass(frozen=True, slots=True)
class WindFramePath:
    """A Dubins path in ``air_mass`` that meets the drifting goal: arrival_s after the epoch
    at the airspeed it was planned for."""

    path: DubinsPath
    air_mass: AirMass
    arrival_s: float


def air_radius(pattern: LandingPattern, radius_m: float | None = None) -> float:
    """Turn radius in the air mass (m): ``radius_m`` (default the pattern's radius, else its
    R_min) at the same bank with eq. (12)'s worst ground speed replaced by the airspeed,
    R (V_a / V_g)^2; no smaller than the aircraft's min_turn_radius_m floor."""
    m = pattern.min_radius
    r = turn_radius(pattern, radius_m)
    v_air = pattern.spec.wp("A").airspeed_mps
    scale = (v_air / m.ground_speed_mps) ** 2 if m.ground_speed_mps > v_air else 1.0
    return max(r * scale, m.floor_m)


def plan_to_drifting_goal(
    start: Pose2D, goal: Pose2D, wind_ne: tuple[float, float], airspeed_mps: float,
    radius_m: float, epoch_s: float,
) -> WindFramePath | None:
    """The air-mass Dubins path from ``start`` (ground position at ``epoch_s``, air course) to
    ground pose ``goal`` (its course over the ground) that arrives first, or None: no heading
    makes good the goal's course, or no word reaches the goal within MAX_ARRIVAL_S.

    Each word is solved on its own: the shortest word's length jumps where the word changes
    (CCC to CSC near the start) and an arc's length jumps by 2 pi R where its angle wraps, so
    the time is sought per word and a root is kept only where L / V_a = T closes."""
    heading = crab_heading(goal.course, airspeed_mps, wind_ne)
    if heading is None:
        return None
    wn, we = wind_ne
    best: tuple[float, DubinsPath] | None = None
    for word in TIE_ORDER:
        found = _first_arrival(start, goal, heading, wind_ne, airspeed_mps, radius_m, word,
                               MAX_ARRIVAL_S if best is None else best[0])
        if found is not None and (best is None or found[0] < best[0]):
            best = found
    return None if best is None else WindFramePath(best[1], AirMass(wn, we, epoch_s), best[0])


def _first_arrival(
    start: Pose2D, goal: Pose2D, heading: float, wind_ne: tuple[float, float],
    airspeed_mps: float, radius_m: float, word: str, until_s: float,
) -> tuple[float, DubinsPath] | None:
    """The first time T <= until_s at which ``word`` reaches the drifted goal, and its path."""
    def gap(t: float) -> tuple[float | None, DubinsPath | None]:
        end = Pose2D(goal.north - wind_ne[0] * t, goal.east - wind_ne[1] * t, heading)
        path = path_for_word(start, end, radius_m, word)
        return (None, None) if path is None else (path.length / airspeed_mps - t, path)

    t0, (g0, _) = 0.0, gap(0.0)
    while t0 < until_s:
        t1 = t0 + SCAN_STEP_S
        g1, p1 = gap(t1)
        if g0 is not None and g1 is not None and p1 is not None and g0 > 0.0 >= g1:
            lo, hi, g_hi, path = t0, t1, g1, p1
            for _ in range(40):
                mid = 0.5 * (lo + hi)
                gm, pm = gap(mid)
                if gm is None or pm is None:
                    break  # the word is lost inside the bracket: no root here
                if gm > 0.0:
                    lo = mid
                else:
                    hi, g_hi, path = mid, gm, pm
            if abs(g_hi) <= ARRIVAL_TOL_S and hi <= until_s:
                return hi, path
        t0, g0 = t1, g1
    return None


def wind_frame_entry_legs(
    pattern: LandingPattern, state: AircraftState, wind: WindEstimate | None,
    radius_m: float | None = None, *, prefix: str = "entry", allow_direct_join: bool = True,
) -> tuple[Leg, ...] | None:
    """entry.entry_legs drawn in the air mass of the valid ``wind`` (epoch: the state's time):
    level at A's height and airspeed, arcs of air_radius. None when there is no valid wind or
    no wind-frame path (the caller flies the ground path); () when the aircraft joins A-B
    directly."""
    w = usable(wind)
    if w is None:
        return None
    a = pattern.spec.wp("A")
    # Joining A-B directly is decided as for the ground path, so that "starting at A" means
    # the same with either (a smaller loop is still a loop).
    if allow_direct_join and joins_directly(pattern, state, turn_radius(pattern, radius_m)):
        return ()
    r = air_radius(pattern, radius_m)
    air = AirMass(w.north_mps, w.east_mps, state.time_s).state(state)
    course = air.course_rad if air.ground_speed_mps >= MIN_AIR_SPEED_MPS else state.heading_rad
    start = Pose2D(state.position_ned[0], state.position_ned[1], course)
    goal = Pose2D(a.position_ned[0], a.position_ned[1], pattern.start_course_rad)
    plan = plan_to_drifting_goal(start, goal, w.vector, a.airspeed_mps, r, state.time_s)
    if plan is None:
        return None
    return path_legs(plan.path, a.altitude_m, a.airspeed_mps, f"{prefix} (air mass)",
                     plan.air_mass)


def follow_in_air(leg: Leg, state: AircraftState, gains: VFGains,
                  lead_tau_s: float | None = None) -> GuidanceCommand:
    """The VF command of an air-mass leg: the law run on the aircraft as seen in the air mass,
    the air course it asks for (plus the curvature lead of an arc flown at the airspeed, with
    ``lead_tau_s``; feedforward.py) turned into the course over ground that makes it good."""
    assert leg.air_mass is not None
    air = leg.air_mass.state(state)
    cmd, _ = follow(leg.primitive, air, gains)
    chi = cmd.course_rad
    if lead_tau_s is not None:
        chi += curvature_lead(leg.primitive, air, gains, None, lead_tau_s)
    return replace(cmd, course_rad=leg.air_mass.ground_course(chi, state.airspeed_mps,
                                                              state.course_rad))


def anchored(route: tuple[Leg, ...], index: int, time_s: float) -> tuple[Leg, ...]:
    """``route`` with the air mass of leg ``index`` (if any) starting at ``time_s``: a path
    planned from a point the aircraft reaches later (the end of a balk's climb-out) is drawn
    relative to its start, so its frame begins to drift when the aircraft begins it. Every leg
    sharing that air mass moves with it."""
    mass = route[index].air_mass
    if mass is None or mass.epoch_s == time_s:
        return route
    moved = replace(mass, epoch_s=time_s)
    return tuple(replace(leg, air_mass=moved) if leg.air_mass is mass else leg
                 for leg in route)


__all__ = [
    "ARRIVAL_TOL_S",
    "MAX_ARRIVAL_S",
    "WindFramePath",
    "air_radius",
    "anchored",
    "follow_in_air",
    "plan_to_drifting_goal",
    "wind_frame_entry_legs",
]
