"""Wind estimate and estimator (guidance/wind.py): the filter, its validity rules, selection."""

from __future__ import annotations

import math

import pytest

from crosswind.guidance.geometry import GuidanceError
from crosswind.guidance.state import AircraftState
from crosswind.guidance.wind import (
    NO_WIND,
    WindEstimate,
    WindFilterConfig,
    WindFilterState,
    WindSource,
    WindTracker,
    autopilot_wind,
    heading_spread_rad,
    select_wind,
    update_wind,
    wind_estimate,
)

CFG = WindFilterConfig()  # T = 10 s, 50 samples, 30 deg spread, 1 m/s innovation
WIND = (2.0, -3.0)


def flying(t: float, heading: float, airspeed: float = 13.0, wind: tuple[float, float] = WIND,
           measured_airspeed: float | None = None, on_ground: bool = False) -> AircraftState:
    """Ground velocity from the true airspeed and wind; ``measured_airspeed`` what the
    autopilot reports (a scale error when it differs)."""
    vel = (airspeed * math.cos(heading) + wind[0], airspeed * math.sin(heading) + wind[1], 0.0)
    return AircraftState(t, (0.0, 0.0, -100.0), vel,
                         airspeed if measured_airspeed is None else measured_airspeed,
                         heading_rad=heading, on_ground=on_ground)


def run(states: list[AircraftState], cfg: WindFilterConfig = CFG) -> WindFilterState:
    fs = WindFilterState()
    for s in states:
        fs = update_wind(cfg, fs, s)
    return fs


def circle(n: int, rate: float = 0.157, dt: float = 0.1) -> list[AircraftState]:
    return [flying(k * dt, rate * k * dt) for k in range(n)]


def test_circling_in_a_steady_wind_recovers_it_exactly_and_is_valid() -> None:
    # Every measurement v_g - V_a (cos psi, sin psi) is exactly the wind: the low-pass of a
    # constant is that constant.
    est = wind_estimate(CFG, run(circle(200)))
    assert (est.north_mps, est.east_mps) == pytest.approx(WIND)
    assert est.valid and est.source is WindSource.ESTIMATOR
    assert est.speed_mps == pytest.approx(math.hypot(*WIND))


def test_fewer_samples_than_the_minimum_is_not_valid() -> None:
    assert not wind_estimate(CFG, run(circle(CFG.min_samples - 1))).valid
    assert wind_estimate(CFG, run(circle(CFG.min_samples))).valid


def test_low_pass_reaches_63_percent_of_a_step_after_one_time_constant() -> None:
    # 100 samples at 0.1 s after a calm start = 10 s = T: 1 - e^-1 of the 4 m/s step.
    calm = [flying(k * 0.1, 0.0, wind=(0.0, 0.0)) for k in range(10)]
    step = [flying(0.9 + k * 0.1, 0.0, wind=(4.0, 0.0)) for k in range(1, 101)]
    fs = run(calm + step)
    assert fs.north_mps == pytest.approx(4.0 * (1.0 - math.exp(-1.0)), rel=1e-6)


def test_heading_spread_of_a_steady_turn_is_that_of_a_filtered_rotating_phasor() -> None:
    # A unit phasor turning at w through a first-order filter settles at length
    # 1 / sqrt(1 + (w T)^2); the circular spread is sqrt(-2 ln R) = sqrt(ln(1 + (w T)^2)).
    # w = 0.157 rad/s (80 m circle at 12.5 m/s), T = 10 s: R = 0.537, spread 1.11 rad.
    fs = run(circle(1200))
    assert heading_spread_rad(fs) == pytest.approx(math.sqrt(math.log(1 + 1.57**2)), rel=0.02)
    assert heading_spread_rad(run([flying(k * 0.1, 0.3) for k in range(100)])) == 0.0


def test_straight_leg_with_a_consistent_airspeed_is_valid() -> None:
    # One heading (no spread) but every sample agrees: innovation 0 <= 1 m/s.
    fs = run([flying(k * 0.1, 0.3) for k in range(100)])
    assert heading_spread_rad(fs) == 0.0
    assert wind_estimate(CFG, fs).valid


def test_straight_leg_with_a_jumping_airspeed_is_not_valid_until_the_headings_spread() -> None:
    # The reported airspeed alternates 13 +- 2.5 m/s: each sample's wind is 2.5 m/s off along
    # the heading, the innovation RMS ~ 2.5 m/s > 1 m/s. Turning then gives heading spread.
    noisy = [flying(k * 0.1, 0.3, measured_airspeed=13.0 + (2.5 if k % 2 else -2.5))
             for k in range(200)]
    fs = run(noisy)
    assert math.sqrt(fs.innovation_sq) > 2.0
    assert not wind_estimate(CFG, fs).valid
    turning = [flying(20.0 + k * 0.1, 0.3 + 0.157 * k * 0.1,
                      measured_airspeed=13.0 + (2.5 if k % 2 else -2.5)) for k in range(400)]
    fs2 = fs
    for s in turning:
        fs2 = update_wind(CFG, fs2, s)
    assert heading_spread_rad(fs2) >= CFG.min_heading_spread_rad
    assert wind_estimate(CFG, fs2).valid


def test_wind_at_or_above_the_airspeed_is_not_valid() -> None:
    # A failed airspeed sensor reading 3 m/s while flying 13 m/s east with no wind: the
    # "wind" is 10 m/s, above the 3 m/s airspeed.
    fs = run([flying(k * 0.1, math.pi / 2, wind=(0.0, 0.0), measured_airspeed=3.0)
              for k in range(100)])
    est = wind_estimate(CFG, fs)
    assert est.speed_mps == pytest.approx(10.0)
    assert not est.valid


def test_ground_and_track_gaps_restart_the_filter() -> None:
    fs = run(circle(100))
    assert fs.samples == 100
    assert update_wind(CFG, fs, flying(10.0, 0.0, on_ground=True)) == WindFilterState()
    gap = update_wind(CFG, fs, flying(9.9 + CFG.max_gap_s + 0.1, 0.0))
    assert gap.samples == 1
    back = update_wind(CFG, fs, flying(5.0, 0.0))  # the clock went back (autopilot reboot)
    assert back.samples == 1
    assert not wind_estimate(CFG, WindFilterState()).valid


def test_autopilot_wind_is_preferred_when_valid_else_ours_else_nothing() -> None:
    ours = WindEstimate(1.0, 1.0, True, WindSource.ESTIMATOR)
    ap = autopilot_wind((0.0, 5.0, 0.0), 13.0)
    assert ap == WindEstimate(0.0, 5.0, True, WindSource.AUTOPILOT)
    assert select_wind(ap, ours) is ap
    # The autopilot's wind at or above the airspeed is the strong wind the feasibility is for;
    # twice the airspeed is a lost estimate, as is any wind on the ground (no airspeed).
    strong = autopilot_wind((0.0, 14.0, 0.0), 13.0)
    assert strong == WindEstimate(0.0, 14.0, True, WindSource.AUTOPILOT)
    for bad_ap in (autopilot_wind((0.0, 26.0, 0.0), 13.0), autopilot_wind((0.0, 3.0, 0.0), 0.0),
                   autopilot_wind((0.0, 3.0, 0.0), None)):
        assert bad_ap is not None and not bad_ap.valid
        assert select_wind(bad_ap, ours) is ours
    assert select_wind(None, WindEstimate(1.0, 1.0, False, WindSource.ESTIMATOR)) is NO_WIND
    assert autopilot_wind(None, 13.0) is None
    assert autopilot_wind((math.nan, 0.0, 0.0), 13.0) is None


def test_tracker_folds_states_and_selects_by_source() -> None:
    tr = WindTracker()
    for s in circle(100):
        tr.update(s, (0.0, 6.0, 0.0))
    assert tr.current().source is WindSource.AUTOPILOT
    own = tr.current(use_autopilot=False)
    assert own.source is WindSource.ESTIMATOR and own.vector == pytest.approx(WIND)


def test_errors_name_the_field_and_the_rule() -> None:
    with pytest.raises(GuidanceError, match=r"WindEstimate\.east_mps must be finite"):
        WindEstimate(0.0, math.inf, True, WindSource.AUTOPILOT)
    with pytest.raises(GuidanceError, match=r"WindFilterConfig\.time_constant_s must be .* > 0"):
        WindFilterConfig(time_constant_s=0.0)
    with pytest.raises(GuidanceError, match=r"min_samples must be >= 1"):
        WindFilterConfig(min_samples=0)


def test_a_strong_autopilot_wind_reaches_the_bearing_feasibility_through_the_tracker() -> None:
    """The daemon's path (WindTracker -> select_wind -> feasible_course): 14 m/s from the north
    at 13 m/s of airspeed. Before, the tracker marked it invalid and the feature never acted;
    our own estimator still refuses it (a failed airspeed sensor is the likelier cause)."""
    from crosswind.guidance.feedforward import feasible_course

    tr = WindTracker()
    for k in range(100):
        tr.update(flying(0.1 * k, math.pi, wind=(-14.0, 0.0)), (-14.0, 0.0, 0.0))
    assert not tr.estimated.valid
    w = tr.current()
    assert w.valid and w.source is WindSource.AUTOPILOT
    # Asked for north (upwind): the edge of the cone about south, shrunk by the 1.5 m/s buffer.
    edge = math.pi - math.asin(11.5 / 14.0)
    assert abs(feasible_course(0.0, 0.5, 13.0, w, 1.5)) == pytest.approx(edge)
