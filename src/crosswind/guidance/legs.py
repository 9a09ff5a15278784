"""A leg: one primitive to follow and the rule that ends it.

The path manager (manager.py) and the landing pattern (landing/) both produce sequences of legs;
``leg_complete`` is the one switching test they share (section 4.1 half-planes, or the baseline's
acceptance distance b around a waypoint).
"""

from __future__ import annotations

from dataclasses import dataclass

from crosswind.guidance.airmass import AirMass
from crosswind.guidance.geometry import GuidanceError, HalfPlane, Vec3, horizontal_distance
from crosswind.guidance.primitives import Primitive
from crosswind.guidance.state import AircraftState


@dataclass(frozen=True, slots=True)
class Leg:
    """Follow ``primitive`` until ``exit_plane`` is crossed or ``target`` is within
    ``acceptance_radius_m`` (horizontally). At least one rule must be given; with both, either
    ends the leg.

    name: for logs and reports, e.g. "A-B", "arc C", "helix E-F", "approach F-G".
    arm_first: the exit plane counts only after the aircraft has been on its negative side
    during this leg (the paper's states 1 -> 2 and 4 -> 5 of section 4.1): needed for arcs longer
    than pi, whose exit plane is already "crossed" when the arc begins. The manager keeps the
    armed flag; ``leg_complete`` takes it.
    air_mass: the leg (primitive, exit plane, target) is drawn in this drifting frame, not over
    the ground (airmass.py; the trochoidal entry); None: over the ground.
    """

    name: str
    primitive: Primitive
    exit_plane: HalfPlane | None = None
    target: Vec3 | None = None
    acceptance_radius_m: float | None = None
    arm_first: bool = False
    air_mass: AirMass | None = None

    def __post_init__(self) -> None:
        if self.exit_plane is None and self.target is None:
            raise GuidanceError(f"leg {self.name!r} needs an exit_plane or a target")
        if self.target is not None and (
            self.acceptance_radius_m is None or not self.acceptance_radius_m > 0.0
        ):
            raise GuidanceError(
                f"leg {self.name!r}: acceptance_radius_m must be > 0 with a target, "
                f"got {self.acceptance_radius_m!r}"
            )


def seen_by(leg: Leg, state: AircraftState) -> AircraftState:
    """The aircraft in the frame ``leg`` is drawn in (the air mass, or the ground as is)."""
    return state if leg.air_mass is None else leg.air_mass.state(state)


def leg_armed(leg: Leg, position_ned: Vec3, armed: bool) -> bool:
    """The armed flag after this update: set once the aircraft is before the exit plane."""
    if armed or not leg.arm_first or leg.exit_plane is None:
        return True
    return not leg.exit_plane.crossed(position_ned)


def leg_complete(leg: Leg, position_ned: Vec3, armed: bool = True) -> bool:
    """True when the aircraft at ``position_ned`` has finished ``leg``.

    ``armed`` (see Leg.arm_first) gates the exit plane; the acceptance distance is never gated.
    """
    if leg.exit_plane is not None and armed and leg.exit_plane.crossed(position_ned):
        return True
    if leg.target is not None and leg.acceptance_radius_m is not None:
        return horizontal_distance(position_ned, leg.target) < leg.acceptance_radius_m
    return False
