"""The landing report on synthetic flight records whose numbers are derived by hand.

Rows every 0.1 s for 10 s (101 rows), DIFF_THR_MAX 0.25, on the ground from row 80 (t 8.0 s).
"""

from __future__ import annotations

import json
import math
import pathlib

import numpy as np
import pytest

from crosswind.guidance.landing.machine import EventKind, LandingEvent, LandingPhase, WindowResult
from crosswind.guidance.landing.pattern import LandingPattern
from crosswind.sim.plots import write_plots
from crosswind.sim.report import build_report, format_text, saturated_mask, to_json
from crosswind.sim.runner import (
    SERIES,
    Flight,
    FloatArray,
    make_controller,
    parameter_values,
    prepare_landing,
)
from crosswind.sim.scenario import load_scenario

REPO = pathlib.Path(__file__).resolve().parents[2]
N = 101
DT = 0.1


@pytest.fixture(scope="module")
def pattern() -> LandingPattern:
    s = load_scenario(REPO / "config" / "scenarios" / "demo_ll_3ms.yaml")
    landing = prepare_landing(s)
    p = make_controller(parameter_values(s, landing), landing).pattern
    assert p.spec.runway.heading_rad == 0.0  # the hand derivations below assume north
    return p


def _flight(pattern: LandingPattern, events: list[LandingEvent],
            truth: bool = True) -> Flight:
    thr_n = pattern.spec.runway.threshold_ne[0]
    g = pattern.spec.wp("G")
    col: dict[str, FloatArray] = {k: np.zeros(N) for k in SERIES}
    col["t"] = np.arange(N, dtype=float) * DT
    col["thr_left"][:] = col["thr_right"][:] = 0.5
    col["thr_left"][10:30], col["thr_right"][10:30] = 0.75, 0.25  # |l - r| / 2 = 0.25: 2.0 s
    col["thr_left"][50:55], col["thr_right"][50:55] = 1.0, 0.6  # left clipped at 1: 0.5 s
    col["thr_left"][60:65] = col["thr_right"][60:65] = 0.0  # idle, no differential: not counted
    col["thr_left"][70:73], col["thr_right"][70:73] = 0.2, 0.0  # right clipped at 0: 0.3 s
    col["thr_left"][85:91], col["thr_right"][85:91] = 0.75, 0.25  # on the ground: not counted
    col["on_ground"][80:] = 1.0
    col["truth_n"][:] = thr_n - 100.0
    col["truth_n"][80], col["truth_e"][80] = thr_n + 120.0, 2.0  # touchdown point
    col["truth_n"][100], col["truth_e"][100] = thr_n + 180.0, -1.0  # stop point
    col["truth_vd"][79], col["truth_airspeed"][79] = 1.2, 8.5  # last airborne row
    col["truth_e"][30] = 2.5  # at the window check: 2.5 m right of the approach line
    col["truth_h"][30], col["truth_airspeed"][30] = g.altitude_m + 1.5, g.airspeed_mps + 0.4
    col["truth_roll"][40], col["truth_roll"][90] = 0.2, 0.5  # row 90 is on the ground
    for k in ("n", "e", "h", "vd", "airspeed", "roll"):
        col[f"est_{k}"] = col[f"truth_{k}"] + 0.0
    if not truth:
        for k in ("n", "e", "h", "vd", "airspeed", "roll", "course"):
            col[f"truth_{k}"][:] = math.nan
    phases = ["approach"] * 31 + ["land_no_return"] + ["short_approach"] * 48 + ["taxi"] * 20 \
        + ["stopped"]
    return Flight("synthetic", pattern, 0.25, col, phases, ["x"] * N, events,
                  end_reason="stopped")


def _window(pattern: LandingPattern, passed: bool, t: float) -> LandingEvent:
    w = WindowResult(1.0, 0.5, 0.2, passed, pattern.spec.window)
    to = LandingPhase.LAND_NO_RETURN if passed else LandingPhase.GO_AROUND
    kind = EventKind.WINDOW_PASSED if passed else EventKind.WINDOW_FAILED
    return LandingEvent(kind, LandingPhase.APPROACH, to, "r", t, w)


def test_saturation_counts_limit_and_clipped_motor_airborne_only(pattern: LandingPattern) -> None:
    f = _flight(pattern, [])
    mask = saturated_mask(f)
    assert np.flatnonzero(mask).tolist() == [*range(10, 30), *range(50, 55), *range(70, 73)]
    r = build_report(f)
    assert r.saturated_s == pytest.approx(2.8)  # (20 + 5 + 3) rows x 0.1 s
    assert r.airborne_s == pytest.approx(8.0)  # rows 0..79


def test_touchdown_and_stop_points_against_the_runway(pattern: LandingPattern) -> None:
    r = build_report(_flight(pattern, []))
    td = r.touchdown
    assert td is not None
    assert (td.time_s, td.along_m, td.right_m) == pytest.approx((8.0, 120.0, 2.0))
    assert (td.airspeed_mps, td.sink_mps) == pytest.approx((8.5, 1.2))
    assert td.on_runway
    assert r.stop is not None and r.stop.on_runway
    assert (r.stop.along_m, r.stop.right_m) == pytest.approx((180.0, -1.0))
    assert r.max_bank_deg == pytest.approx(math.degrees(0.2))  # the ground row's 0.5 ignored


def test_touchdown_short_of_the_threshold_and_stop_beside_the_runway_are_off_it(
        pattern: LandingPattern) -> None:
    rw = pattern.spec.runway
    assert (rw.length_m, rw.width_m) == (300.0, 50.0)  # edges 25 m either side of the centre
    f = _flight(pattern, [])
    thr_n = rw.threshold_ne[0]
    f.series["truth_n"][80], f.series["truth_e"][80] = thr_n - 15.0, 2.0  # 15 m short
    f.series["truth_n"][100], f.series["truth_e"][100] = thr_n + 40.0, 30.0  # 5 m past the edge
    r = build_report(f)
    assert r.touchdown is not None and r.stop is not None
    assert (r.touchdown.along_m, r.touchdown.right_m) == pytest.approx((-15.0, 2.0))
    assert (r.stop.along_m, r.stop.right_m) == pytest.approx((40.0, 30.0))
    assert not r.touchdown.on_runway and not r.stop.on_runway
    text = format_text(r)
    assert "touchdown at 8.0 s: -15.0 m past the threshold, +2.0 m right (OFF the runway)" in text
    assert "stopped at 10.0 s: 40.0 m past the threshold, +30.0 m right (OFF the runway)" in text
    doc = json.loads(to_json(r))
    assert doc["touchdown"]["on_runway"] is False and doc["stop"]["on_runway"] is False


def test_window_estimate_from_the_event_truth_from_the_record(pattern: LandingPattern) -> None:
    r = build_report(_flight(pattern, [_window(pattern, True, 3.0),
                                       _window(pattern, False, 3.5)]))
    assert len(r.windows) == 2 and r.go_arounds == 1
    w = r.windows[0]
    assert w.passed and (w.estimate.lateral_m, w.estimate.height_m) == (1.0, 0.5)
    t = w.truth
    assert (t.lateral_m, t.height_m, t.airspeed_mps) == pytest.approx((2.5, 1.5, 0.4))
    text = format_text(r)
    assert "window at G #1 at 3.0 s: LAND (window met)" in text
    assert "touchdown at 8.0 s: 120.0 m past the threshold, +2.0 m right (on the runway)" in text


def test_go_arounds_are_told_apart_early_on_the_forecast_at_g_and_balked(
        pattern: LandingPattern) -> None:
    P = LandingPhase
    forecast = LandingEvent(EventKind.WINDOW_PREDICTED_MISS, P.APPROACH, P.GO_AROUND,
                            "window predicted to be missed at G (lateral 9.0 m > 6.0 m): go "
                            "around early to A", 2.0)
    last = LandingEvent(EventKind.HAND_BACK, P.APPROACH, P.HAND_BACK, "predicted ... hand back "
                        "early", 6.0)
    balk = LandingEvent(EventKind.BALKED_LANDING, P.FLARING, P.GO_AROUND, "balked", 5.0)
    r = build_report(_flight(pattern, [forecast, _window(pattern, False, 3.5), balk, last]))
    assert (r.go_arounds, r.early, r.balked) == (3, 2, 1)  # the hand-back is no go-around
    assert "go-arounds: 3 (2 early, on the window forecast) (1 balked after G)" in format_text(r)
    assert json.loads(to_json(r))["early"] == 2


def test_without_truth_columns_the_report_uses_the_estimate_and_says_unknown(
        pattern: LandingPattern) -> None:
    r = build_report(_flight(pattern, [_window(pattern, True, 3.0)], truth=False))
    assert r.touchdown is not None and r.touchdown.along_m == pytest.approx(120.0)
    assert math.isnan(r.windows[0].truth.height_m)
    doc = json.loads(to_json(r))
    assert doc["windows"][0]["truth"]["height_m"] is None
    assert doc["touchdown"]["sink_mps"] == pytest.approx(1.2)
    truth_line = next(x for x in format_text(r).splitlines() if x.strip().startswith("truth"))
    assert truth_line.split() == ["truth", "-", "-", "-"]


def test_a_flight_without_gate_or_touchdown(pattern: LandingPattern) -> None:
    f = _flight(pattern, [])
    f.series["on_ground"][:] = 0.0
    r = build_report(f)
    assert r.touchdown is None and r.stop is None and not r.windows
    assert "window at G: not reached" in format_text(r)


def test_plots_are_three_pngs(pattern: LandingPattern, tmp_path: pathlib.Path) -> None:
    paths = write_plots(_flight(pattern, [_window(pattern, False, 3.0)]), tmp_path / "p")
    assert [p.name for p in paths] == ["track.png", "profile.png", "lateral.png"]
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
