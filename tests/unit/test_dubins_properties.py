"""Dubins planner: properties over random pose pairs, including the degenerate ones
(coincident poses, goals on the start circle, poses within 2R and 4R)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from crosswind.guidance.dubins import (
    ALL_WORDS,
    CSC_WORDS,
    DubinsPath,
    Pose2D,
    path_for_word,
    shortest_path,
)
from crosswind.guidance.geometry import wrap_pi

SETTINGS = settings(max_examples=300, deadline=None)
POS_TOL = 1e-6
ANGLE_TOL = 1e-6

coord = st.floats(-2000.0, 2000.0, allow_nan=False)
course = st.floats(-4 * math.pi, 4 * math.pi, allow_nan=False)
radius = st.floats(1.0, 500.0, allow_nan=False)

Case = tuple[Pose2D, Pose2D, float]


KINDS = ("free", "near", "on_circle", "coincident")


@st.composite
def cases(draw: st.DrawFn, kinds: tuple[str, ...] = KINDS) -> Case:
    """A start, an end and a radius; by default a quarter of the draws each of: independent
    poses, an end within 4R, an end on a start circle (tangent to it), the start itself (plus
    whole turns)."""
    r = draw(radius)
    start = Pose2D(draw(coord), draw(coord), draw(course))
    kind = draw(st.sampled_from(kinds))
    if kind == "free":
        end = Pose2D(draw(coord), draw(coord), draw(course))
    elif kind == "near":
        offset = st.floats(-4 * r, 4 * r, allow_nan=False)
        end = Pose2D(start.north + draw(offset), start.east + draw(offset), draw(course))
    elif kind == "on_circle":
        d = draw(st.sampled_from([1, -1]))
        turn = draw(st.floats(0.0, 2 * math.pi, allow_nan=False))
        cn = start.north - d * r * math.sin(start.course)
        ce = start.east + d * r * math.cos(start.course)
        chi = start.course + d * turn
        end = Pose2D(cn + d * r * math.sin(chi), ce - d * r * math.cos(chi), chi)
    else:
        end = Pose2D(start.north, start.east, start.course + 2 * math.pi * draw(st.integers(-2, 2)))
    return start, end, r


def approx_rel(value: float) -> object:
    return pytest.approx(value, rel=1e-9, abs=1e-9)


def pose_error(reached: Pose2D, goal: Pose2D) -> tuple[float, float]:
    return (math.hypot(reached.north - goal.north, reached.east - goal.east),
            abs(wrap_pi(reached.course - goal.course)))


def feasible(start: Pose2D, end: Pose2D, r: float) -> list[DubinsPath]:
    paths = [path_for_word(start, end, r, w) for w in ALL_WORDS]
    return [p for p in paths if p is not None]


def step_for(path: DubinsPath) -> float:
    # R/20 resolves the arcs; the floor keeps very long paths under ~20,000 rows.
    return max(path.radius / 20.0, path.length / 20_000.0)


@SETTINGS
@given(cases())
def test_shortest_path_reaches_the_goal_pose(case: Case) -> None:
    start, end, r = case
    path = shortest_path(start, end, r)
    for reached in (path.segments[2].end, path.point_at(path.length)):
        dp, dchi = pose_error(reached, end)
        assert dp < POS_TOL and dchi < ANGLE_TOL
    last = path.sample(step_for(path))[-1]
    dp, dchi = pose_error(Pose2D(float(last[0]), float(last[1]), float(last[2])), end)
    assert dp < POS_TOL and dchi < ANGLE_TOL


@SETTINGS
@given(cases())
def test_every_feasible_word_reaches_the_goal_pose(case: Case) -> None:
    start, end, r = case
    paths = feasible(start, end, r)
    assert {p.word for p in paths} >= {"LSL", "RSR"}  # same-turn CSC words always exist
    for path in paths:
        dp, dchi = pose_error(path.segments[2].end, end)
        assert dp < POS_TOL and dchi < ANGLE_TOL, path.word


@SETTINGS
@given(cases())
def test_sampled_path_is_continuous_and_never_tighter_than_r(case: Case) -> None:
    start, end, r = case
    path = shortest_path(start, end, r)
    step = step_for(path)
    pts = path.sample(step)
    tol = 1e-9 * (1.0 + abs(start.north) + abs(start.east) + path.length)
    assert pts[0].tolist() == pytest.approx([start.north, start.east, start.course], abs=tol)
    moves = np.hypot(np.diff(pts[:, 0]), np.diff(pts[:, 1]))
    turns = np.abs(np.diff(pts[:, 2]))
    assert np.all(moves <= step + tol)  # no jump in position, also across segment junctions
    assert np.all(turns <= step / r + 1e-9)  # curvature at most 1/R, no course jump


@SETTINGS
@given(cases(), st.floats(0.0, 1.0))
def test_arc_points_lie_on_their_circle_tangent_to_the_course(case: Case, frac: float) -> None:
    start, end, r = case
    for path in feasible(start, end, r):
        for seg in path.segments:
            pose = seg.point_at(frac * seg.length_m)
            if seg.centre is None:
                assert seg.kind == "S" and seg.direction == 0
                continue
            rn, re = pose.north - seg.centre[0], pose.east - seg.centre[1]
            assert math.hypot(rn, re) == approx_rel(r)
            # The radius is perpendicular to the course and the centre is on the turn side.
            along = rn * math.cos(pose.course) + re * math.sin(pose.course)
            right = -rn * math.sin(pose.course) + re * math.cos(pose.course)
            assert abs(along) < 1e-6 * r
            assert right * seg.direction < 0  # centre on the right for R (+1)


@SETTINGS
@given(cases())
# A goal 1.4e-8 m ahead at R 500 m: its left circle is within LENGTH_TOL R (5e-8 m) of the
# start's, so LSL is taken as one circle and the plan is 0 m long (it once failed here).
@example((Pose2D(0.0, 0.0, 0.3), Pose2D(1.4e-8 * math.cos(0.3), 1.4e-8 * math.sin(0.3), 0.3),
          500.0))
def test_length_is_at_least_the_straight_line_distance(case: Case) -> None:
    start, end, r = case
    path = shortest_path(start, end, r)
    gap = math.hypot(end.north - start.north, end.east - start.east)
    # The planner's own slack scales with R: centre distances within 1e-10 R are one circle,
    # lengths within 1e-9 R a tie (dubins_words); a fixed 1e-9 m is tighter than it is.
    assert path.length >= gap - 1e-9 * (r + gap)


@SETTINGS
@given(cases())
def test_shortest_is_no_longer_than_any_feasible_word(case: Case) -> None:
    start, end, r = case
    best = shortest_path(start, end, r)
    for path in feasible(start, end, r):
        assert best.length <= path.length + 1e-9 * r, path.word
    assert best.length <= shortest_path(start, end, r, words=CSC_WORDS).length + 1e-9 * r


@SETTINGS
@given(cases())
def test_segment_lengths_are_non_negative_and_sum_to_the_length(case: Case) -> None:
    start, end, r = case
    for path in feasible(start, end, r):
        assert all(x >= 0.0 for x in path.segment_lengths)
        assert sum(path.segment_lengths) == approx_rel(path.length)
        assert tuple(s.length_m for s in path.segments) == path.segment_lengths
        arcs = [s.length_m for s in path.segments if s.kind != "S"]
        assert all(a < 2 * math.pi * r for a in arcs)  # arc angles in [0, 2 pi)
        assert "".join(s.kind for s in path.segments) == path.word


@SETTINGS
@given(cases())
def test_sampled_polyline_length_matches_the_length(case: Case) -> None:
    start, end, r = case
    path = shortest_path(start, end, r)
    step = step_for(path)
    pts = path.sample(step)
    polyline = float(np.sum(np.hypot(np.diff(pts[:, 0]), np.diff(pts[:, 1]))))
    # Chords fall short of an arc by (step / 2R)^2 / 6 relative at most; never exceed it.
    shortfall = (step / (2 * r)) ** 2 / 6
    tol = 1e-9 * (1.0 + path.length)
    assert polyline <= path.length + tol
    assert polyline >= path.length * (1 - shortfall) - tol


@SETTINGS
@given(cases(kinds=("on_circle", "coincident")))
def test_coincident_and_on_circle_goals_need_no_full_loop(case: Case) -> None:
    start, end, r = case
    path = shortest_path(start, end, r)
    # Flying the start circle to any point on it takes less than one turn.
    assert path.length < 2 * math.pi * r + 1e-9 * r
