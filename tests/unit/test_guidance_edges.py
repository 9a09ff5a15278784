"""Edge cases an integrator meets on a real airfield, beyond the north runway at the origin:
exact geometric coincidences (a goal one turn diameter away) and runway headings that are
not 0."""

from __future__ import annotations

import math

import pytest

from crosswind.guidance.controller import initial_state, make_config, step
from crosswind.guidance.landing.entry import turn_radius
from crosswind.guidance.landing.machine import LandingPhase
from crosswind.guidance.landing.spec import AircraftLimits, spec_from_runway
from crosswind.guidance.state import AircraftState


@pytest.mark.parametrize("heading_deg", [0.0, 90.0, 137.0, 180.0, 270.0])
@pytest.mark.parametrize("side", [1, -1])
def test_entry_u_turn_onto_a_one_turn_diameter_abeam_flies_the_half_circle(
        heading_deg: float, side: int) -> None:
    # Abeam A by exactly 2R, flying the reverse of A's course: the shortest path to A is one
    # half circle, which starts ON its exit plane (its end course is the reverse of the start
    # course). Counted as crossed at the start, the entry was "flown" at once: ENTRY_COMPLETE
    # 247 m from A, and the circuit flown from there with 247 m of cross-track on A-B and 117 m
    # in arc B (kinematic model, runway heading 270).
    spec = spec_from_runway((150.0, 0.0), math.radians(heading_deg), runway_alt_amsl_m=550.0)
    config = make_config(spec, AircraftLimits())
    r = turn_radius(config.pattern)
    a, c0 = spec.wp("A").position_ned, config.pattern.start_course_rad
    pos = (a[0] - side * 2.0 * r * math.sin(c0), a[1] + side * 2.0 * r * math.cos(c0), -30.0)
    chi = c0 + math.pi
    aircraft = AircraftState(0.0, pos, (13.0 * math.cos(chi), 13.0 * math.sin(chi), 0.0), 13.0,
                             chi)
    cs = initial_state(config, aircraft)
    assert cs.route_start == 1  # the half circle
    after, out = step(config, cs, aircraft)
    assert after.leg_index == 0
    assert out.setpoints.phase is LandingPhase.ENTRY
    assert out.events == ()
