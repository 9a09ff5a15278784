"""Placing the pattern for the wind: circuit side and final-leg length (our addition).

Side. The final turn (the corner or helix at E) turns from the base leg D-E onto the runway
course. With the circuit on the side the crosswind blows TOWARDS, the base leg is flown into the
wind: the final turn starts at the lowest ground speed of the circuit and the drift in the turn
holds the aircraft back onto the final track. On the other side the base leg has a tailwind,
the turn is entered fast and the aircraft is carried through the final track and away from it
(kinematic model, plain VF, 7 m/s crosswind, tau 1 s: 2.5 m against 13.9 m of lateral error in
the helix; the paper's Table 6 circuit right of a north runway with its eastward wind is the
good side). ``side_for_wind`` picks that side; ``mirror_spec`` mirrors a pattern across the
runway centreline (the runway and E..J stay where they are).

Final length. After the final turn the VF line law has to remove the turn's exit error before
G. We predict that error as the steady orbit offset of plain VF at the worst ground speed
(feedforward.steady_orbit_offset; about 1 m when the curvature feed-forward is on), and the
distance the line loop needs to bring it to half the lateral window from the slow pole of its
linearised dynamics (predict.py) at the along-track ground speed of the final. When the final
from the end of the turn (F', or E for the straight pattern) to G is shorter, D and E move
back along the runway by the shortfall.

Glide (``shallow_final``). The aircraft has no flaps or spoilers: on a final steeper than the
glide it makes at idle it cannot hold the approach speed, and with the throttle at idle the
differential thrust it steers with is small (thrust goes as the throttle squared, and the
motor on the inside of a correction clips at zero). The paper's Table 6 final is 7.6 deg E-F
and 6.6 deg F-G; the bundled SITL aircraft glides at ~3 deg at idle (TECS_SINK_MIN 0.6 m/s
at 13 m/s). ``shallow_final`` keeps G (the window) and every height, and moves F back from G,
then E (with D, so the base leg keeps its shape) back from F, until neither leg is steeper
than the limit (7 m/s crosswind, 60 draws per mode: airspeed bias at G +1.5 -> +0.5 m/s at
4 deg; docs/campaigns.md "Fourth round").

Crab (``crab_speeds``). Course over ground is what the autopilot holds; once the crosswind
nears the airspeed the crab angle nears 90 deg, the along-track ground speed nears zero and a
gust swings the course over ground by tens of degrees, so the course loop turns the aircraft
into the wind and off the final (8 m/s crosswind at 11 m/s: the crab is 47 deg). The approach
airspeeds of E, F and G are raised, at planning time and from the valid wind estimate, to at
least crosswind / sin(max crab), within the airspeed limit; the window at G then checks the
raised airspeed.
"""

from __future__ import annotations

import math
from dataclasses import replace

from crosswind.guidance.feedforward import steady_orbit_offset
from crosswind.guidance.follow import VFGains
from crosswind.guidance.geometry import GuidanceError
from crosswind.guidance.landing.pattern import LandingPattern, PatternMode, build_pattern
from crosswind.guidance.landing.spec import AircraftLimits, LandingSpec, Waypoint
from crosswind.guidance.wind import WindEstimate, usable

MIN_CROSSWIND_MPS = 1.0
"""Below this crosswind the side is left as configured: the wind's direction barely matters."""

MAX_EXTENSION_M = 500.0
"""The final is never lengthened by more than this (the pattern must stay near the runway)."""

FF_EXIT_ERROR_M = 1.0
"""Exit error of the final turn assumed with the curvature feed-forward on (kinematic model:
0.3 m in 6 m/s of wind; 1 m leaves room for a real course loop)."""


def pattern_side(spec: LandingSpec) -> int:
    """+1 when the circuit (B, C, D) is right of the runway centreline, -1 when left."""
    rw = spec.runway
    offset = sum(rw.right_m(spec.wp(n).position_ned) for n in ("B", "C", "D"))
    return 1 if offset >= 0.0 else -1


def crosswind_right_mps(spec: LandingSpec, wind: WindEstimate) -> float:
    """The wind component blowing towards the right of the runway (m/s)."""
    h = spec.runway.heading_rad
    return -wind.north_mps * math.sin(h) + wind.east_mps * math.cos(h)


def side_for_wind(spec: LandingSpec, wind: WindEstimate | None) -> int:
    """The side the crosswind blows towards (module docstring); the spec's side when the wind
    is invalid or its crosswind below MIN_CROSSWIND_MPS."""
    w = usable(wind)
    if w is None:
        return pattern_side(spec)
    cross = crosswind_right_mps(spec, w)
    if abs(cross) < MIN_CROSSWIND_MPS:
        return pattern_side(spec)
    return 1 if cross > 0.0 else -1


def mirror_spec(spec: LandingSpec) -> LandingSpec:
    """The same pattern mirrored across the runway centreline."""
    rw = spec.runway
    r_n, r_e = -math.sin(rw.heading_rad), math.cos(rw.heading_rad)
    wps = []
    for w in spec.waypoints:
        off = rw.right_m(w.position_ned)
        p = w.position_ned
        wps.append(replace(w, position_ned=(p[0] - 2.0 * off * r_n, p[1] - 2.0 * off * r_e,
                                            p[2])))
    return replace(spec, waypoints=tuple(wps), name=f"{spec.name} (mirrored)")


def place_side(spec: LandingSpec, wind: WindEstimate | None) -> LandingSpec:
    """``spec`` on the side ``side_for_wind`` chooses (mirrored when needed)."""
    return spec if side_for_wind(spec, wind) == pattern_side(spec) else mirror_spec(spec)


def settling_distance_m(
    exit_error_m: float, tolerance_m: float, ground_speed_mps: float, airspeed_mps: float,
    gains: VFGains, course_tau_s: float,
) -> float:
    """Along-track distance for the line loop e'' + e'/tau + (V_g a / tau) e = 0 to bring
    ``exit_error_m`` down to ``tolerance_m`` on its slow pole (0 when already within it)."""
    if exit_error_m <= tolerance_m:
        return 0.0
    a = gains.chi_inf_rad * (2.0 / math.pi) * gains.kbar_line / max(airspeed_mps,
                                                                    gains.v_min_mps)
    w2 = ground_speed_mps * a / course_tau_s
    disc = 1.0 / course_tau_s**2 - 4.0 * w2
    # Underdamped: the envelope decays at 1 / (2 tau); overdamped: the slow pole.
    rate = 0.5 / course_tau_s if disc <= 0.0 else 0.5 * (1.0 / course_tau_s - math.sqrt(disc))
    return ground_speed_mps * math.log(exit_error_m / tolerance_m) / rate


def final_shortfall_m(
    spec: LandingSpec, final_start_along_m: float, radius_m: float | None,
    wind: WindEstimate | None, gains: VFGains, course_tau_s: float, feedforward: bool,
    fallback_wind_mps: float,
) -> float:
    """How much longer the final from ``final_start_along_m`` (along the runway, where the final
    turn ends) to G must be for the predicted exit error to settle (module docstring). Without
    a valid wind the exit error is sized for ``fallback_wind_mps`` (the configured maximum) and
    the final flown in calm air."""
    w = usable(wind)
    wn, we = (0.0, 0.0) if w is None else w.vector
    speed = math.hypot(wn, we) if w is not None else fallback_wind_mps
    g = spec.wp("G")
    v_a = spec.wp("F").airspeed_mps
    h = spec.runway.heading_rad
    head = wn * math.cos(h) + we * math.sin(h)
    cross = crosswind_right_mps(spec, w) if w is not None else 0.0
    v_final = head + math.sqrt(max(v_a * v_a - cross * cross, 1.0))
    if feedforward:
        exit_error = FF_EXIT_ERROR_M
    elif radius_m is None:
        exit_error = 0.0  # straight pattern: no turn offset to settle (its corner is a switch)
    else:
        exit_error = steady_orbit_offset(v_a + speed, radius_m, course_tau_s, gains)
    need = settling_distance_m(exit_error, 0.5 * spec.window.lateral_m, max(v_final, 1.0), v_a,
                               gains, course_tau_s)
    have = spec.runway.along_m(g.position_ned) - final_start_along_m
    return max(0.0, need - have)


def _moved(w: Waypoint, dn: float, de: float) -> Waypoint:
    p = w.position_ned
    return replace(w, position_ned=(p[0] + dn, p[1] + de, p[2]))


def _back_from(anchor: Waypoint, w: Waypoint, tan_glide: float) -> tuple[float, float]:
    """The horizontal shift that puts ``w`` on its bearing from ``anchor`` just far enough
    for the descent from ``w`` to ``anchor`` to be no steeper than atan(tan_glide)."""
    dn = w.position_ned[0] - anchor.position_ned[0]
    de = w.position_ned[1] - anchor.position_ned[1]
    d = math.hypot(dn, de)
    need = (w.altitude_m - anchor.altitude_m) / tan_glide
    if d <= 0.0 or need <= d:
        return (0.0, 0.0)
    k = need / d - 1.0
    return (dn * k, de * k)


def shallow_final(spec: LandingSpec, max_glide_rad: float) -> LandingSpec:
    """``spec`` with F, then E and D, moved back so that neither E-F nor F-G descends more
    steeply than ``max_glide_rad`` (module docstring); ``spec`` itself when both already
    are. G, the short approach after it and every height stay where they are."""
    if not 0.0 < max_glide_rad < math.radians(30.0):
        raise GuidanceError(f"max_glide: must be within (0, 30) deg, got "
                            f"{math.degrees(max_glide_rad)!r} deg")
    t = math.tan(max_glide_rad)
    wp = {w.name: w for w in spec.waypoints}
    f_shift = _back_from(wp["G"], wp["F"], t)
    f_new = _moved(wp["F"], *f_shift)
    # E first follows F, then moves back from it for its own leg.
    e_follow = _moved(wp["E"], *f_shift)
    e_extra = _back_from(f_new, e_follow, t)
    e_shift = (f_shift[0] + e_extra[0], f_shift[1] + e_extra[1])
    if f_shift == (0.0, 0.0) and e_shift == (0.0, 0.0):
        return spec
    shift = {"F": f_shift, "E": e_shift, "D": e_shift}
    return replace(spec, waypoints=tuple(_moved(w, *shift[w.name]) if w.name in shift else w
                                         for w in spec.waypoints))


CRAB_WAYPOINTS = ("E", "F", "G")
"""The waypoints whose airspeed ``crab_speeds`` may raise: the final up to the window (after G
the flare's deceleration to the touchdown airspeed is the pattern's)."""


def crab_speeds(spec: LandingSpec, wind: WindEstimate | None, max_crab_rad: float,
                airspeed_max_mps: float) -> LandingSpec:
    """``spec`` with the airspeeds of CRAB_WAYPOINTS raised to crosswind / sin(max_crab_rad),
    at most ``airspeed_max_mps`` (module docstring); ``spec`` itself when none is raised or
    the wind is invalid."""
    if not 0.0 < max_crab_rad < math.radians(90.0):
        raise GuidanceError(f"max_crab: must be within (0, 90) deg, got "
                            f"{math.degrees(max_crab_rad)!r} deg")
    w = usable(wind)
    if w is None:
        return spec
    floor = min(abs(crosswind_right_mps(spec, w)) / math.sin(max_crab_rad), airspeed_max_mps)
    if all(spec.wp(n).airspeed_mps >= floor for n in CRAB_WAYPOINTS):
        return spec
    return replace(spec, waypoints=tuple(
        replace(wp, airspeed_mps=max(wp.airspeed_mps, floor)) if wp.name in CRAB_WAYPOINTS
        else wp for wp in spec.waypoints))


def extend_final(spec: LandingSpec, extra_m: float) -> LandingSpec:
    """D and E moved back along the runway by ``extra_m`` (capped at MAX_EXTENSION_M)."""
    d = min(max(extra_m, 0.0), MAX_EXTENSION_M)
    if d == 0.0:
        return spec
    h = spec.runway.heading_rad
    dn, de = -d * math.cos(h), -d * math.sin(h)
    return replace(spec, waypoints=tuple(_moved(w, dn, de) if w.name in ("D", "E") else w
                                         for w in spec.waypoints))


def settled_pattern(
    pattern: LandingPattern, limits: AircraftLimits, mode: PatternMode, radius_m: float | None,
    acceptance_radius_m: float, gains: VFGains, course_tau_s: float, feedforward: bool,
    wind: WindEstimate | None,
) -> LandingPattern:
    """``pattern`` with a final long enough to settle (final_shortfall_m, extend_final); the
    original one when it already is, or when the longer pattern cannot be built (its radius
    rules fail)."""
    spec = pattern.spec
    ends = [s.end for s in pattern.segments if s.kind == "helix"]
    start = spec.runway.along_m(ends[0] if ends else spec.wp("E").position_ned)
    short = final_shortfall_m(spec, start, pattern.radius_m, wind, gains, course_tau_s,
                              feedforward, limits.max_wind_mps)
    if short <= 0.0:
        return pattern
    try:
        return build_pattern(extend_final(spec, short), limits, mode, radius_m,
                             acceptance_radius_m=acceptance_radius_m)
    except GuidanceError:
        return pattern


__all__ = [
    "crab_speeds",
    "crosswind_right_mps",
    "extend_final",
    "final_shortfall_m",
    "mirror_spec",
    "pattern_side",
    "place_side",
    "settled_pattern",
    "settling_distance_m",
    "shallow_final",
    "side_for_wind",
]
