"""Angle and vector helpers shared by every guidance module (NED, radians)."""

from __future__ import annotations

import math
from dataclasses import dataclass

Vec3 = tuple[float, float, float]
"""A NED vector (north, east, down) in metres or metres per second."""

TWO_PI = 2.0 * math.pi


class GuidanceError(ValueError):
    """Base class of the guidance package's errors: the message names the field and the rule."""


def wrap_pi(angle_rad: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return (angle_rad + math.pi) % TWO_PI - math.pi


def wrap_2pi(angle_rad: float) -> float:
    """Wrap an angle to [0, 2 pi)."""
    w = angle_rad % TWO_PI
    # -1e-17 % 2pi rounds to exactly 2pi in floating point; keep the interval half-open.
    return 0.0 if w >= TWO_PI else w


def unwrap_toward(angle_rad: float, reference_rad: float) -> float:
    """Return ``angle + 2 pi k`` closest to ``reference`` (eq. 5: |chi_q - chi| <= pi)."""
    return reference_rad + wrap_pi(angle_rad - reference_rad)


def require_finite(name: str, value: float) -> float:
    """Return ``value`` or raise GuidanceError naming ``name`` when it is NaN or infinite."""
    if not math.isfinite(value):
        raise GuidanceError(f"{name} must be finite, got {value!r}")
    return value


def require_at_least(name: str, value: float, low: float, *, strict: bool = False) -> float:
    """Return ``value`` or raise GuidanceError naming ``name`` unless it is a finite number
    >= ``low`` (> with ``strict``)."""
    if not (math.isfinite(value) and (value > low if strict else value >= low)):
        raise GuidanceError(f"{name} must be a finite number {'>' if strict else '>='} {low:g}, "
                            f"got {value!r}")
    return value


def require_positive(name: str, value: float) -> float:
    """Return ``value`` or raise GuidanceError when it is not a finite number > 0."""
    require_finite(name, value)
    if value <= 0.0:
        raise GuidanceError(f"{name} must be > 0, got {value!r}")
    return value


def add(a: Vec3, b: Vec3) -> Vec3:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def sub(a: Vec3, b: Vec3) -> Vec3:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def scale(a: Vec3, k: float) -> Vec3:
    return (a[0] * k, a[1] * k, a[2] * k)


def dot(a: Vec3, b: Vec3) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def norm(a: Vec3) -> float:
    return math.sqrt(dot(a, a))


def horizontal_distance(a: Vec3, b: Vec3) -> float:
    """Distance between two points projected on the north-east plane (m)."""
    return math.hypot(a[0] - b[0], a[1] - b[1])


def unit(a: Vec3, name: str = "vector") -> Vec3:
    """Unit vector along ``a``; a zero or non-finite vector is refused."""
    n = norm(a)
    if not math.isfinite(n) or n == 0.0:
        raise GuidanceError(f"{name} must be a finite non-zero vector, got {a!r}")
    return (a[0] / n, a[1] / n, a[2] / n)


def course_vector(course_rad: float) -> Vec3:
    """Horizontal unit vector of a course (clockwise from north)."""
    return (math.cos(course_rad), math.sin(course_rad), 0.0)


@dataclass(frozen=True, slots=True)
class HalfPlane:
    """H(z, q) = {p : (p - z) . q >= 0}: crossed once the aircraft is on the normal's side.

    Used for waypoint and Dubins segment switching (section 4.1, H1..H3).
    """

    point: Vec3
    normal: Vec3

    def crossed(self, position: Vec3) -> bool:
        """True when ``position`` lies in the half-plane (on or past the boundary)."""
        return dot(sub(position, self.point), self.normal) >= 0.0

    def signed_distance(self, position: Vec3) -> float:
        """(p - z) . q / |q| in metres: negative before the plane, positive past it."""
        return dot(sub(position, self.point), self.normal) / norm(self.normal)
