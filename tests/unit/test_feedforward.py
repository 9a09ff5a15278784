"""Curvature feed-forward and bearing feasibility (guidance/feedforward.py), hand-derived."""

from __future__ import annotations

import math

import pytest

from crosswind.guidance.feedforward import (
    altitude_lead,
    curvature_lead,
    feasible_course,
    required_heading_rate,
    steady_orbit_offset,
)
from crosswind.guidance.follow import VFGains
from crosswind.guidance.geometry import GuidanceError
from crosswind.guidance.primitives import Helix, Line, Orbit
from crosswind.guidance.state import AircraftState
from crosswind.guidance.wind import WindEstimate, WindSource

PAPER = VFGains()


def wind(n: float, e: float, valid: bool = True) -> WindEstimate:
    return WindEstimate(n, e, valid, WindSource.AUTOPILOT)


def at(n: float, e: float, airspeed: float = 13.0) -> AircraftState:
    return AircraftState(0.0, (n, e, -100.0), (0.0, 13.0, 0.0), airspeed, heading_rad=math.pi / 2)


# --- required heading rate on a circle in wind -------------------------------------------------


def test_calm_rate_is_airspeed_over_radius() -> None:
    assert required_heading_rate(0.0, 100.0, 1, 13.0, None) == pytest.approx(0.13)
    assert required_heading_rate(0.0, 100.0, -1, 13.0, wind(0.0, 0.0)) == pytest.approx(-0.13)


@pytest.mark.parametrize(("w", "expected"), [
    # Tailwind W along the path course (north): c = 0, s = V_a, V_g = V_a + W:
    # psi_dot = (V_g / rho)(V_g / s) = 16^2 / (100 * 13).
    ((3.0, 0.0), 16.0**2 / 1300.0),
    # Headwind: V_g = 10: 10^2 / 1300.
    ((-3.0, 0.0), 10.0**2 / 1300.0),
    # Pure crosswind 5: s = 12 = V_g, so psi_dot = V_g / rho = 0.12.
    ((0.0, 5.0), 0.12),
])
def test_wind_corrects_the_rate_by_the_wind_triangle(w: tuple[float, float],
                                                     expected: float) -> None:
    assert required_heading_rate(0.0, 100.0, 1, 13.0, wind(*w)) == pytest.approx(expected)


def test_invalid_wind_is_calm_and_an_impossible_course_has_no_rate() -> None:
    assert required_heading_rate(0.0, 100.0, 1, 13.0, wind(3.0, 0.0, valid=False)) == \
        pytest.approx(0.13)
    assert required_heading_rate(0.0, 100.0, 1, 13.0, wind(0.0, 14.0)) is None  # c > V_a
    assert required_heading_rate(0.0, 100.0, 1, 13.0, wind(-14.0, 0.0)) is None  # V_g < 0


# --- the lead added to the VF command ----------------------------------------------------------


def test_lead_on_the_circle_is_tau_times_the_rate() -> None:
    # Clockwise orbit about the origin, aircraft at (100, 0): path course east (pi/2); calm.
    orbit = Orbit((0.0, 0.0, -100.0), 100.0, 1, 13.0)
    assert curvature_lead(orbit, at(100.0, 0.0), PAPER, None, 1.5) == pytest.approx(1.5 * 0.13)
    helix = Helix((0.0, 0.0), 100.0, -1, 0.0, -0.05, 100.0, 13.0)
    assert curvature_lead(helix, at(100.0, 0.0), PAPER, None, 1.0) == pytest.approx(-0.13)


def test_lead_fades_with_track_proximity() -> None:
    # k = 0.2 / 13; at d - rho = 65 m, k (d - rho) = 1: cos^2(atan 1) = 1/2.
    orbit = Orbit((0.0, 0.0, -100.0), 100.0, 1, 13.0)
    assert curvature_lead(orbit, at(165.0, 0.0), PAPER, None, 1.0) == pytest.approx(0.065)


def test_lines_get_no_lead_and_a_negative_tau_is_refused() -> None:
    line = Line((0.0, 0.0, -100.0), (1.0, 0.0, 0.0), 13.0)
    assert curvature_lead(line, at(0.0, 5.0), PAPER, wind(0.0, 5.0), 1.0) == 0.0
    with pytest.raises(GuidanceError, match=r"course_tau_s must be a finite number >= 0, got -1"):
        curvature_lead(line, at(0.0, 5.0), PAPER, None, -1.0)


def test_steady_orbit_offset_is_the_fixed_point_of_the_lag_balance() -> None:
    e = steady_orbit_offset(12.5, 80.0, 1.0, PAPER)
    assert math.atan(0.2 / 12.5 * e) == pytest.approx(12.5 / (80.0 + e))
    assert steady_orbit_offset(12.5, 1.0, 10.0, PAPER) == math.inf  # lag beyond 90 deg


# --- bearing feasibility -----------------------------------------------------------------------


def test_wind_below_the_airspeed_leaves_every_course() -> None:
    # 12.5 m/s against 13: within the buffer, but straight upwind still makes 0.5 m/s good.
    for w in (11.0, 12.5):
        for course in (0.0, 1.0, math.pi, -math.pi / 2, -2.0):
            assert feasible_course(course, course, 13.0, wind(0.0, w), 1.5) == course


def test_wind_near_the_airspeed_limits_the_course_to_the_downwind_cone() -> None:
    # 14 m/s blowing east, V_a 13, buffer 1.5: half-angle asin(11.5 / 14) = 55.2 deg about
    # east. A northward command (90 deg off downwind) becomes 90 - 55.2 = 34.8 deg; one at
    # 80 deg (10 deg off) is kept; a southward one becomes 90 + 55.2 = 145.2 deg.
    half = math.asin(11.5 / 14.0)
    w = wind(0.0, 14.0)
    assert feasible_course(0.0, 0.0, 13.0, w, 1.5) == pytest.approx(math.pi / 2 - half)
    assert feasible_course(math.radians(80), 0.0, 13.0, w, 1.5) == math.radians(80)
    assert feasible_course(math.pi, math.pi, 13.0, w, 1.5) == pytest.approx(math.pi / 2 + half)


def test_a_command_upwind_keeps_the_edge_on_the_side_of_the_current_course() -> None:
    # Straight upwind (west) in 14 m/s blowing east: both edges are 124.8 deg away; the one on
    # the current course's side is kept, whichever way rounding tips the command.
    half = math.asin(11.5 / 14.0)
    w = wind(0.0, 14.0)
    for command in (-math.pi / 2 + 1e-9, -math.pi / 2 - 1e-9):
        assert feasible_course(command, 1.2, 13.0, w, 1.5) == pytest.approx(math.pi / 2 - half)
        assert feasible_course(command, 1.9, 13.0, w, 1.5) == pytest.approx(math.pi / 2 + half)


def test_the_limited_course_is_unwrapped_near_the_current_course() -> None:
    # Current course 2 pi (north, one turn on): the limited 34.8 deg comes back as 2 pi + it.
    half = math.asin(11.5 / 14.0)
    out = feasible_course(2 * math.pi, 2 * math.pi, 13.0, wind(0.0, 14.0), 1.5)
    assert out == pytest.approx(2 * math.pi + math.pi / 2 - half)


def test_buffer_at_the_airspeed_leaves_only_the_downwind_course_and_invalid_wind_nothing() -> None:
    assert feasible_course(0.0, 0.0, 13.0, wind(0.0, 14.0), 13.0) == pytest.approx(math.pi / 2)
    assert feasible_course(0.0, 0.0, 13.0, wind(0.0, 14.0, valid=False), 1.5) == 0.0
    with pytest.raises(GuidanceError, match=r"buffer_mps must be a finite number >= 0"):
        feasible_course(0.0, 0.0, 13.0, None, math.nan)


# --- altitude lead on the glide -----------------------------------------------------------------


def test_altitude_lead_is_the_glide_height_lost_over_the_lead_time() -> None:
    # F (50 m N, 30 m up) to G (180 m N, 15 m up): 15 m over 130 m; 11 m/s for 2 s = 22 m.
    glide = Line.through((50.0, 0.0, -30.0), (180.0, 0.0, -15.0), 11.0)
    assert altitude_lead(glide, 11.0, 2.0) == pytest.approx(-15.0 / 130.0 * 22.0)
    climb = Line.through((0.0, 0.0, -15.0), (0.0, 100.0, -25.0), 11.0)
    assert altitude_lead(climb, 10.0, 1.0) == pytest.approx(1.0)
    level = Line.through((0.0, 0.0, -30.0), (100.0, 0.0, -30.0), 11.0)
    assert altitude_lead(level, 11.0, 2.0) == 0.0


def test_altitude_lead_on_a_helix_follows_its_path_angle_and_orbits_get_none() -> None:
    helix = Helix((0.0, 0.0), 100.0, 1, 0.0, math.radians(-5.0), 50.0, 12.0)
    assert altitude_lead(helix, 12.0, 1.5) == pytest.approx(math.tan(math.radians(-5.0)) * 18.0)
    assert altitude_lead(Orbit((0.0, 0.0, -50.0), 100.0, 1, 12.0), 12.0, 1.5) == 0.0
    assert altitude_lead(helix, 12.0, 0.0) == 0.0


@pytest.mark.parametrize("bad", [-0.5, math.nan, math.inf])
def test_altitude_lead_refuses_a_bad_lead_time(bad: float) -> None:
    glide = Line.through((50.0, 0.0, -30.0), (180.0, 0.0, -15.0), 11.0)
    with pytest.raises(GuidanceError, match="lead_s"):
        altitude_lead(glide, 11.0, bad)
