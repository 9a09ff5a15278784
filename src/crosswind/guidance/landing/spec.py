"""Landing specification: waypoints A..J, runway, landing window, flare, aircraft limits.

The pattern of the paper's Fig. 4/5 and Table 6: A the start / re-landing waypoint, B..E the
four-sided pattern, E..F the start of the glide, F-G approach, G the landing-window gate, G-H
short approach, H-I the final glide, flare from I, touchdown, taxi to stop at J.

Frame: local NED about an origin whose datum is the runway altitude, so a waypoint's down is
``-(alt_amsl - runway_alt_amsl)`` and ``AircraftState.altitude_m`` is the height above the runway.
Glide angles here are positive when descending. Everything is validated at construction; errors
name the field path, the value and the rule ("waypoints.G.alt_amsl_m: must be finite, got 'abc'").
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping
from dataclasses import dataclass, field

from crosswind.guidance.geometry import GuidanceError, Vec3
from crosswind.guidance.landing.flare import FlareError, FlareProfile, make_flare

WAYPOINT_NAMES = ("A", "B", "C", "D", "E", "F", "G", "H", "I", "J")
"""Pattern waypoints in flying order."""

# E..J must lie on the runway's extended centreline: the glide and the rollout are straight.
CENTRELINE_TOLERANCE_M = 1.0


class SpecError(GuidanceError):
    """A landing specification that breaks a rule; the message names the field and the value."""


@dataclass(frozen=True, slots=True)
class Waypoint:
    """One pattern waypoint: NED position about the runway datum and its airspeed (m/s)."""

    name: str
    position_ned: Vec3
    airspeed_mps: float

    @property
    def altitude_m(self) -> float:
        """Height above the runway (m)."""
        return -self.position_ned[2]

    @property
    def ne(self) -> tuple[float, float]:
        return (self.position_ned[0], self.position_ned[1])


@dataclass(frozen=True, slots=True)
class Runway:
    """Runway rectangle: threshold (north, east), heading (rad, clockwise from north), size (m)."""

    threshold_ne: tuple[float, float]
    heading_rad: float
    length_m: float
    width_m: float

    def along_m(self, point: Vec3 | tuple[float, float]) -> float:
        """Distance past the threshold along the runway heading (m)."""
        dn, de = point[0] - self.threshold_ne[0], point[1] - self.threshold_ne[1]
        return dn * math.cos(self.heading_rad) + de * math.sin(self.heading_rad)

    def right_m(self, point: Vec3 | tuple[float, float]) -> float:
        """Signed offset right of the centreline (m)."""
        dn, de = point[0] - self.threshold_ne[0], point[1] - self.threshold_ne[1]
        return -dn * math.sin(self.heading_rad) + de * math.cos(self.heading_rad)

    def contains(self, point: Vec3 | tuple[float, float]) -> bool:
        """True when ``point`` lies on the runway surface (horizontally)."""
        a = self.along_m(point)
        return 0.0 <= a <= self.length_m and abs(self.right_m(point)) <= 0.5 * self.width_m


@dataclass(frozen=True, slots=True)
class WindowLimits:
    """Landing window checked at G (paper section 2): the three biases' magnitude limits."""

    lateral_m: float = 6.0
    height_m: float = 4.0
    airspeed_mps: float = 3.0


@dataclass(frozen=True, slots=True)
class FlareSpec:
    """Flare gain epsilon of eq. (22), in (0, 1), and the touchdown airspeed V_TD (m/s)."""

    gain: float = 0.5
    touchdown_airspeed_mps: float = 7.0


@dataclass(frozen=True, slots=True)
class AircraftLimits:
    """What the planner may ask of the aircraft.

    max_bank_rad phi_max and max_wind_mps size the minimum turn radius, eq. (12);
    min_turn_radius_m is a floor on top of it. max_glide_rad bounds the helix's descent (our
    reading of d_EF in eq. 21, see pattern.py).
    """

    airspeed_min_mps: float = 8.0
    airspeed_max_mps: float = 18.0
    max_bank_rad: float = math.radians(20.0)
    min_turn_radius_m: float = 40.0
    max_wind_mps: float = 8.0
    max_glide_rad: float = math.radians(10.0)

    def __post_init__(self) -> None:
        _positive("airspeed_min_mps", self.airspeed_min_mps)
        _positive("airspeed_max_mps", self.airspeed_max_mps)
        if self.airspeed_max_mps <= self.airspeed_min_mps:
            raise SpecError(
                f"airspeed_max_mps: must be > airspeed_min_mps = {self.airspeed_min_mps!r}, "
                f"got {self.airspeed_max_mps!r}"
            )
        if not 0.0 < self.max_bank_rad < math.radians(80.0):
            raise SpecError(f"max_bank: must be within (0, 80) deg, got "
                            f"{math.degrees(self.max_bank_rad)!r} deg")
        _non_negative("min_turn_radius_m", self.min_turn_radius_m)
        _non_negative("max_wind_mps", self.max_wind_mps)
        if not 0.0 < self.max_glide_rad < math.radians(30.0):
            raise SpecError(f"max_glide: must be within (0, 30) deg, got "
                            f"{math.degrees(self.max_glide_rad)!r} deg")


@dataclass(frozen=True, slots=True)
class LandingSpec:
    """A validated landing pattern definition (see the module docstring)."""

    name: str
    waypoints: tuple[Waypoint, ...]
    runway: Runway
    runway_alt_amsl_m: float = 0.0
    window: WindowLimits = field(default_factory=WindowLimits)
    flare: FlareSpec = field(default_factory=FlareSpec)
    max_attempts: int = 3

    def __post_init__(self) -> None:
        validate_spec(self)

    def wp(self, name: str) -> Waypoint:
        """The waypoint called ``name`` (A..J)."""
        return self.waypoints[WAYPOINT_NAMES.index(name)]

    def distance_m(self, a: str, b: str) -> float:
        """Horizontal distance between two waypoints (m), e.g. l_DE = distance_m("D", "E")."""
        pa, pb = self.wp(a).position_ned, self.wp(b).position_ned
        return math.hypot(pb[0] - pa[0], pb[1] - pa[1])

    def glide_angle_rad(self, a: str, b: str) -> float:
        """Descent angle from waypoint a to b (positive descending)."""
        drop = self.wp(a).altitude_m - self.wp(b).altitude_m
        return math.atan2(drop, self.distance_m(a, b))

    @property
    def gamma_app_rad(self) -> float:
        """Approach glide angle gamma_app, F to G."""
        return self.glide_angle_rad("F", "G")

    @property
    def gamma_sapp_rad(self) -> float:
        """Short-approach glide angle gamma_sapp, G to H (usually |gamma_app| > |gamma_sapp|)."""
        return self.glide_angle_rad("G", "H")

    def flare_profile(self) -> FlareProfile:
        """The flare from I along the runway heading (see flare.py for the reading of eq. 22)."""
        return make_flare(self.wp("I").position_ned, self.runway.heading_rad,
                          self.wp("H").altitude_m, self.glide_angle_rad("H", "I"), self.flare.gain)

    @property
    def l_de_m(self) -> float:
        """Length of DE, l_DE of eqs. (14) and (21)."""
        return self.distance_m("D", "E")

    @property
    def h_ef_m(self) -> float:
        """Height lost from E to F, h_EF of eq. (14)."""
        return self.wp("E").altitude_m - self.wp("F").altitude_m


# --- validation -----------------------------------------------------------------------------


def _finite(path: str, value: float) -> float:
    if not math.isfinite(value):
        raise SpecError(f"{path}: must be finite, got {value!r}")
    return value


def _positive(path: str, value: float) -> float:
    if not (math.isfinite(value) and value > 0.0):
        raise SpecError(f"{path}: must be a finite number > 0, got {value!r}")
    return value


def _non_negative(path: str, value: float) -> float:
    if not (math.isfinite(value) and value >= 0.0):
        raise SpecError(f"{path}: must be a finite number >= 0, got {value!r}")
    return value


def _course(a: Waypoint, b: Waypoint) -> float:
    return math.atan2(b.position_ned[1] - a.position_ned[1], b.position_ned[0] - a.position_ned[0])


def validate_spec(spec: LandingSpec) -> None:
    """Check the geometry rules; raise SpecError naming the field, the value and the rule."""
    names = tuple(w.name for w in spec.waypoints)
    if names != WAYPOINT_NAMES:
        raise SpecError(f"waypoints: must be exactly {', '.join(WAYPOINT_NAMES)} in order, "
                        f"got {', '.join(names)}")
    for w in spec.waypoints:
        for i, c in enumerate(w.position_ned):
            _finite(f"waypoints.{w.name}.position[{i}]", c)
        if w.name == "J":
            _non_negative("waypoints.J.airspeed_mps", w.airspeed_mps)
        else:
            _positive(f"waypoints.{w.name}.airspeed_mps", w.airspeed_mps)
    rw = spec.runway
    _finite("runway.threshold_north_m", rw.threshold_ne[0])
    _finite("runway.threshold_east_m", rw.threshold_ne[1])
    _finite("runway.heading", rw.heading_rad)
    _positive("runway.length_m", rw.length_m)
    _positive("runway.width_m", rw.width_m)
    _finite("runway.alt_amsl_m", spec.runway_alt_amsl_m)
    _positive("window.lateral_m", spec.window.lateral_m)
    _positive("window.height_m", spec.window.height_m)
    _positive("window.airspeed_mps", spec.window.airspeed_mps)
    if not 0.0 < spec.flare.gain < 1.0:
        raise SpecError(f"flare.gain: must be within (0, 1) (epsilon of eq. 22), "
                        f"got {spec.flare.gain!r}")
    _positive("flare.touchdown_airspeed_mps", spec.flare.touchdown_airspeed_mps)
    if isinstance(spec.max_attempts, bool) or not isinstance(spec.max_attempts, int) \
            or spec.max_attempts < 1:
        raise SpecError(f"max_attempts: must be an integer >= 1, got {spec.max_attempts!r}")
    _validate_geometry(spec)


def _validate_geometry(spec: LandingSpec) -> None:
    wps = spec.waypoints
    for a, b in itertools.pairwise(wps):
        if math.hypot(b.position_ned[0] - a.position_ned[0],
                      b.position_ned[1] - a.position_ned[1]) < 1.0:
            raise SpecError(f"waypoints.{b.name}: must be at least 1 m (horizontally) from "
                            f"{a.name}, got {b.ne!r} and {a.ne!r}")
    # Corners B..E: a real turn, not a reversal (a fillet of a reversal does not exist).
    for i in range(1, 5):
        turn = abs(math.remainder(_course(wps[i], wps[i + 1]) - _course(wps[i - 1], wps[i]),
                                  2.0 * math.pi))
        if not math.radians(1.0) <= turn <= math.radians(179.0):
            raise SpecError(f"waypoints.{wps[i].name}: the turn there must be within [1, 179] deg, "
                            f"got {math.degrees(turn):.1f} deg")
    rw = spec.runway
    glide = wps[4:]  # E..J: on the extended centreline, in order along the runway heading
    for w in glide:
        off = rw.right_m(w.position_ned)
        if abs(off) > CENTRELINE_TOLERANCE_M:
            raise SpecError(f"waypoints.{w.name}: must lie on the runway centreline (within "
                            f"{CENTRELINE_TOLERANCE_M} m), got {off:.1f} m off it")
    for a, b in itertools.pairwise(glide):
        if rw.along_m(b.position_ned) <= rw.along_m(a.position_ned):
            raise SpecError(f"waypoints.{b.name}: must be past {a.name} along the runway heading, "
                            f"got {rw.along_m(b.position_ned):.1f} m <= "
                            f"{rw.along_m(a.position_ned):.1f} m from the threshold")
        if b.altitude_m > a.altitude_m:
            raise SpecError(f"waypoints.{b.name}.altitude: must not be above {a.name} "
                            f"({a.altitude_m:.1f} m above the runway), got {b.altitude_m:.1f} m")
    if spec.wp("F").altitude_m <= spec.wp("G").altitude_m:
        raise SpecError("waypoints.G.altitude: the approach F-G must descend, got "
                        f"F {spec.wp('F').altitude_m:.1f} m and G {spec.wp('G').altitude_m:.1f} m")
    for name in ("I", "J"):
        if not rw.contains(spec.wp(name).position_ned):
            raise SpecError(f"waypoints.{name}: must be on the runway (touchdown area), got "
                            f"{rw.along_m(spec.wp(name).position_ned):.1f} m past the threshold "
                            f"of a {rw.length_m:.1f} m runway")
    if abs(spec.wp("J").altitude_m) > 0.5:
        raise SpecError(f"waypoints.J.altitude: must be on the runway (0 m above it), got "
                        f"{spec.wp('J').altitude_m:.1f} m")
    try:
        profile = spec.flare_profile()
    except FlareError as exc:
        raise SpecError(f"flare.gain: {exc}") from None
    td = profile.touchdown_ned
    if not rw.contains(td) or rw.along_m(td) > rw.along_m(spec.wp("J").position_ned):
        raise SpecError(f"flare.gain: the flare touches down {rw.along_m(td):.1f} m past the "
                        f"threshold, which must be on the runway and before J "
                        f"({rw.along_m(spec.wp('J').position_ned):.1f} m)")


# --- a pattern placed from a runway -----------------------------------------------------------


@dataclass(frozen=True, slots=True)
class RunwayOffset:
    """A waypoint relative to the runway: metres past the threshold along the heading, metres
    right of the centreline, height above the runway, and its airspeed."""

    along_m: float
    right_m: float
    height_m: float
    airspeed_mps: float


PAPER_OFFSETS: Mapping[str, RunwayOffset] = {
    # Table 6 relative to its runway as config/landing/paper_table6.yaml places it: threshold
    # at X = 150 m, runway altitude 550 m, heading 0. (These were once relative to X = 100 m,
    # the file's old threshold; left there when the file moved it, a runway-frame pattern had
    # G 80 m past the threshold and J at the very end of a 300 m runway, with no room for the
    # rollout after the real touchdown.)
    "A": RunwayOffset(-150.0, 0.0, 30.0, 13.0),
    "B": RunwayOffset(150.0, 0.0, 50.0, 13.0),
    "C": RunwayOffset(150.0, 250.0, 50.0, 13.0),
    "D": RunwayOffset(-250.0, 250.0, 50.0, 13.0),
    "E": RunwayOffset(-250.0, 0.0, 50.0, 12.0),
    "F": RunwayOffset(-100.0, 0.0, 30.0, 12.0),
    "G": RunwayOffset(30.0, 0.0, 15.0, 11.0),
    "H": RunwayOffset(100.0, 0.0, 10.0, 9.5),
    "I": RunwayOffset(150.0, 0.0, 3.0, 7.0),
    "J": RunwayOffset(250.0, 0.0, 0.0, 0.5),
}
"""The paper's pattern (Table 6) in runway-relative offsets, right of the runway."""


def runway_to_ned(
    threshold_ne: tuple[float, float], heading_rad: float, along_m: float, right_m: float
) -> tuple[float, float]:
    """Rotate a runway-relative offset by the runway heading: (north, east) of the point."""
    c, s = math.cos(heading_rad), math.sin(heading_rad)
    return (threshold_ne[0] + along_m * c - right_m * s,
            threshold_ne[1] + along_m * s + right_m * c)


def spec_from_runway(
    threshold_ne: tuple[float, float],
    heading_rad: float,
    *,
    length_m: float = 300.0,
    width_m: float = 50.0,
    runway_alt_amsl_m: float = 0.0,
    offsets: Mapping[str, RunwayOffset] = PAPER_OFFSETS,
    side: int = 1,
    name: str = "runway-pattern",
    window: WindowLimits | None = None,
    flare: FlareSpec | None = None,
    max_attempts: int = 3,
) -> LandingSpec:
    """Place a pattern from a runway (threshold NED north/east, heading) instead of fixed
    coordinates. ``side`` +1 flies the pattern right of the runway (right-hand circuit, as the
    paper), -1 mirrors it to the left. Geodetic thresholds are converted at the service edge."""
    if side not in (1, -1):
        raise SpecError(f"side: must be +1 (right) or -1 (left), got {side!r}")
    missing = [n for n in WAYPOINT_NAMES if n not in offsets]
    if missing:
        raise SpecError(f"offsets.{missing[0]}: required waypoint offset is missing")
    waypoints = []
    for n in WAYPOINT_NAMES:
        o = offsets[n]
        north, east = runway_to_ned(threshold_ne, heading_rad, o.along_m, side * o.right_m)
        waypoints.append(Waypoint(n, (north, east, -o.height_m), o.airspeed_mps))
    return LandingSpec(
        name=name,
        waypoints=tuple(waypoints),
        runway=Runway(threshold_ne, heading_rad, length_m, width_m),
        runway_alt_amsl_m=runway_alt_amsl_m,
        window=window or WindowLimits(),
        flare=flare or FlareSpec(),
        max_attempts=max_attempts,
    )
