"""Window forecast at G (landing/predict.py) and the machine's early go-around on it."""

from __future__ import annotations

import math

import pytest
from kinematic import KinematicParams, PointMass, fly

from crosswind.guidance.features import WindFeatures
from crosswind.guidance.follow import VFGains, follow_line
from crosswind.guidance.geometry import GuidanceError
from crosswind.guidance.landing.machine import (
    EventKind,
    LandingPhase,
    MachineInputs,
    MachineState,
    WindowResult,
    transition,
)
from crosswind.guidance.landing.predict import (
    PredictConfig,
    PredictorState,
    forecast_window,
    lateral_at,
)
from crosswind.guidance.landing.spec import WindowLimits
from crosswind.guidance.primitives import Line
from crosswind.guidance.state import AircraftState

PAPER = VFGains()
LIMITS = WindowLimits()  # 6 m, 4 m, 3 m/s
CFG = PredictConfig()  # tau 1 s, horizon 5 s, persist 2 s, rate tau 1 s, margin 20 %
# F (0, 0) at 30 m to G (130, 0) at 15 m: 15 m of descent over 130 m.
F, G = (0.0, 0.0, -30.0), (130.0, 0.0, -15.0)
APPROACH = Line.through(F, G, 11.0)
SLOPE = -15.0 / 130.0


def on_approach(t: float, north: float, east: float = 0.0, above: float = 0.0,
                v: float = 11.0, airspeed: float = 11.0, climb: float = 0.0) -> AircraftState:
    """Flying north at ``v`` along the glide, ``above`` it, climbing ``climb`` m/s relative."""
    h = 30.0 + SLOPE * north + above
    vd = -(SLOPE * v + climb)
    return AircraftState(t, (north, east, -h), (v, 0.0, vd), airspeed)


def forecast(state: AircraftState, memory: PredictorState | None = None,
             cfg: PredictConfig = CFG) -> tuple[PredictorState, WindowResult, float, bool]:
    mem, fc = forecast_window(APPROACH, G, 11.0, state, LIMITS, PAPER, cfg,
                              memory or PredictorState())
    assert fc is not None
    return mem, fc.window, fc.time_to_go_s, fc.persistent_miss


def test_on_the_glide_at_the_gate_speed_everything_is_predicted_zero() -> None:
    _, w, t_go, persistent = forecast(on_approach(0.0, 20.0))
    assert t_go == pytest.approx(110.0 / 11.0)
    assert (w.lateral_m, w.height_m, w.airspeed_mps) == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)
    assert w.passed and not persistent


def test_height_rate_is_extrapolated_over_the_horizon_only() -> None:
    # 2 m above, 0.5 m/s climbing away from the glide: 2 + 0.5 * min(10 s, 5 s) = 4.5 m: over
    # the 4 m window but within its 20 % margin (4.8 m), so not a miss; 1 m/s gives 7 m.
    _, w, _, _ = forecast(on_approach(0.0, 20.0, above=2.0, climb=0.5))
    assert w.height_m == pytest.approx(4.5)
    assert w.passed
    _, w, _, _ = forecast(on_approach(0.0, 20.0, above=2.0, climb=1.0))
    assert not w.passed
    assert w.failures() == ("height 7.0 m > 4.8 m",)
    _, w, _, _ = forecast(on_approach(0.0, 20.0, above=2.0, climb=0.5),
                          cfg=PredictConfig(margin=0.0))
    assert w.failures() == ("height 4.5 m > 4.0 m",)


def test_airspeed_rate_comes_from_the_filtered_difference_of_two_updates() -> None:
    # 11 -> 12 m/s in 1 s: raw rate 1, filtered (1 - e^-1) = 0.632; bias 1 + 0.632 * 5.
    mem, _, _, _ = forecast(on_approach(0.0, 20.0))
    _, w, _, _ = forecast(on_approach(1.0, 31.0, airspeed=12.0), mem)
    assert w.airspeed_mps == pytest.approx(1.0 + (1.0 - math.exp(-1.0)) * 5.0)


def test_lateral_forecast_is_what_the_line_loop_flies() -> None:
    # 10 m right of a north line, flying parallel: the kinematic model (tau = 1 s, 11 m/s, no
    # wind) is the linearised loop's plant; after 10 s it has closed to lateral_at(10, 0, 10).
    line = Line((0.0, 0.0, -30.0), (1.0, 0.0, 0.0), 11.0)
    model = KinematicParams(airspeed_mps=11.0)
    trace = fly(model, PointMass(0.0, 0.0, 10.0, 30.0, 0.0),
                lambda s: follow_line(line, s, PAPER), 10.0 + model.dt_s)
    flown = trace[-1][1].crosstrack_error_m
    assert lateral_at(10.0, 0.0, 10.0, 11.0, 11.0, PAPER, 1.0) == pytest.approx(flown, rel=0.02)
    # And the pieces of the closed form: e(0) = e0, e'(0) = rate0 (numerically).
    assert lateral_at(10.0, -0.5, 0.0, 11.0, 11.0, PAPER, 1.0) == pytest.approx(10.0)
    h = 1e-6
    slope = (lateral_at(10.0, -0.5, h, 11.0, 11.0, PAPER, 1.0) - 10.0) / h
    assert slope == pytest.approx(-0.5, rel=1e-4)


@pytest.mark.parametrize("kbar", [0.5, 0.1])  # under- and overdamped
def test_closed_form_matches_a_numerical_solution(kbar: float) -> None:
    gains = VFGains(chi_inf_rad=math.pi / 2, kbar_line=kbar)
    a = kbar / 13.0
    w2 = 13.0 * a / 1.0
    e, v, dt = 5.0, 1.0, 1e-4
    for _ in range(round(8.0 / dt)):  # semi-implicit Euler of e'' = -e'/tau - w2 e
        v += (-v - w2 * e) * dt
        e += v * dt
    assert lateral_at(5.0, 1.0, 8.0, 13.0, 13.0, gains, 1.0) == pytest.approx(e, abs=2e-3)


def test_a_miss_counts_only_after_it_persisted() -> None:
    # 12 m off, flying parallel: the loop cannot close it to 6 m in the 10 s to go.
    mem, w, _, persistent = forecast(on_approach(0.0, 20.0, east=12.0))
    assert not w.passed and not persistent
    mem, _, _, persistent = forecast(on_approach(1.9, 40.9, east=12.0), mem)
    assert not persistent
    mem, _, _, persistent = forecast(on_approach(2.0, 42.0, east=12.0), mem)
    assert persistent
    mem, w, _, persistent = forecast(on_approach(2.5, 47.5), mem)  # back on the line
    assert w.passed and not persistent and mem.miss_since_s is None


def test_no_forecast_past_g_or_when_not_moving_towards_it() -> None:
    assert forecast_window(APPROACH, G, 11.0, on_approach(0.0, 140.0), LIMITS, PAPER, CFG,
                           PredictorState())[1] is None
    still = on_approach(0.0, 20.0, v=0.5)
    assert forecast_window(APPROACH, G, 11.0, still, LIMITS, PAPER, CFG,
                           PredictorState())[1] is None
    with pytest.raises(GuidanceError, match=r"PredictConfig\.persist_s must be .* > 0"):
        PredictConfig(persist_s=0.0)
    with pytest.raises(GuidanceError, match=r"PredictConfig\.margin must be .* >= 0, got -0.1"):
        PredictConfig(margin=-0.1)
    # The controller's copy is refused when it is built, not at the first forecast on final.
    with pytest.raises(GuidanceError, match=r"WindFeatures\.predict_margin must be .* >= 0"):
        WindFeatures(predict_margin=-0.1)


# --- the machine input -------------------------------------------------------------------------

MISS = WindowResult(7.9, 1.0, 0.5, False, LIMITS)


def test_predicted_miss_in_approach_goes_around_early_with_the_reason() -> None:
    s = MachineState(LandingPhase.APPROACH, 1, 3, 0.0)
    new, (ev,) = transition(s, MachineInputs(10.0, route_start_done=True, approach_started=True,
                                             predicted_miss=MISS))
    assert new.phase is LandingPhase.GO_AROUND and new.attempt == 1
    assert ev.kind is EventKind.WINDOW_PREDICTED_MISS and ev.window is None
    assert ev.reason == ("window predicted to be missed at G (lateral 7.9 m > 6.0 m): "
                         "go around early to A")


def test_predicted_miss_on_the_last_attempt_hands_back_and_is_ignored_elsewhere() -> None:
    last = MachineState(LandingPhase.APPROACH, 3, 3, 0.0)
    new, (ev,) = transition(last, MachineInputs(1.0, True, True, predicted_miss=MISS))
    assert new.phase is LandingPhase.HAND_BACK and ev.kind is EventKind.HAND_BACK
    assert "hand back early" in ev.reason
    pattern = MachineState(LandingPhase.PATTERN, 1, 3, 0.0)
    assert transition(pattern, MachineInputs(1.0, True, False, predicted_miss=MISS)) == \
        (pattern, ())


def test_the_measured_window_wins_over_the_forecast() -> None:
    s = MachineState(LandingPhase.APPROACH, 1, 3, 0.0)
    met = WindowResult(1.0, 1.0, 0.0, True, LIMITS)
    new, (ev,) = transition(s, MachineInputs(1.0, True, True, gate_window=met,
                                             predicted_miss=MISS))
    assert new.phase is LandingPhase.LAND_NO_RETURN and ev.kind is EventKind.WINDOW_PASSED
