"""Sensors and estimator on an exact kinematic truth (coordinated flight, steady wind).

The truth here is not the 6-DOF plant: it is a coordinated level turn / straight line whose
rates and specific force are derived by hand, so that every estimator error is the estimator's.
"""

from __future__ import annotations

import dataclasses
import math
import statistics
from collections.abc import Callable
from typing import Any

import pytest

from crosswind_sitl.atmosphere import G0, density
from crosswind_sitl.estimator import (
    Estimator,
    EstimatorParams,
    euler_from_quat,
    load_estimator_params,
    quat_from_euler,
)
from crosswind_sitl.params import SitlConfigError
from crosswind_sitl.sensors import (
    AirspeedParams,
    BaroParams,
    GpsParams,
    ImuParams,
    MagParams,
    RangefinderParams,
    SensorParams,
    SensorReadings,
    Sensors,
    load_sensor_params,
)
from crosswind_sitl.types import EstimatedState, TruthState, Vec3

DT = 0.02
HOME_ALT = 550.0


class Kinematic:
    """Coordinated level flight at constant airspeed: yaw rate g tan(phi) / V, body rates
    q = psi_dot sin(phi), r = psi_dot cos(phi), specific force (0, 0, -g / cos(phi))."""

    def __init__(self, airspeed: float = 13.0, heading: float = 0.0, alt: float = 30.0,
                 wind: tuple[float, float] = (0.0, 0.0)) -> None:
        self.v, self.psi, self.alt, self.wind = airspeed, heading, alt, wind
        self.n = self.e = 0.0
        self.t = 0.0
        self.bank = 0.0

    def step(self, dt: float, bank: float = 0.0) -> TruthState:
        p = (bank - self.bank) / dt
        self.bank = bank
        psi_dot = G0 * math.tan(bank) / self.v
        self.psi += psi_dot * dt
        vn = self.v * math.cos(self.psi) + self.wind[0]
        ve = self.v * math.sin(self.psi) + self.wind[1]
        self.n += vn * dt
        self.e += ve * dt
        self.t += dt
        return self.truth(p, psi_dot)

    def truth(self, p: float = 0.0, psi_dot: float = 0.0) -> TruthState:
        phi = self.bank
        return TruthState(
            time_s=self.t, position_ned=(self.n, self.e, -self.alt),
            velocity_ned=(self.v * math.cos(self.psi) + self.wind[0],
                          self.v * math.sin(self.psi) + self.wind[1], 0.0),
            quaternion=quat_from_euler(phi, 0.0, self.psi),
            euler_rad=(phi, 0.0, (self.psi + math.pi) % (2 * math.pi) - math.pi),
            omega_body=(p, psi_dot * math.sin(phi), psi_dot * math.cos(phi)),
            accel_body=(0.0, 0.0, -G0 / math.cos(phi)), airspeed_mps=self.v, alpha_rad=0.0,
            beta_rad=0.0, wind_ned=(self.wind[0], self.wind[1], 0.0), thrust_n=(3.0, 3.0),
            throttle=(0.5, 0.5), on_ground=False)


def quiet_params() -> SensorParams:
    """Every noise, bias and drift off: the sensors report the (delayed) truth."""
    return SensorParams(
        gps=GpsParams(horizontal_sigma_m=0.0, vertical_sigma_m=0.0, horizontal_drift_sigma_m=0.0,
                      vertical_drift_sigma_m=0.0, velocity_sigma_mps=0.0),
        baro=BaroParams(sigma_m=0.0, drift_sigma_m=0.0),
        airspeed=AirspeedParams(pressure_sigma_pa=0.0, pressure_offset_pa=0.0, scale=1.0),
        imu=ImuParams(0.0, 0.0, 0.0, 0.0), mag=MagParams(sigma_rad=0.0, bias_rad=0.0),
        rangefinder=RangefinderParams(sigma_m=0.0))


def start_estimate(truth: TruthState) -> EstimatedState:
    return EstimatedState(truth.time_s, truth.position_ned, truth.velocity_ned, truth.euler_rad,
                          truth.omega_body, truth.airspeed_mps, truth.wind_ned, False)


def wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


Pairs = list[tuple[TruthState, EstimatedState]]


def fly(seconds: float, sensors: Sensors, est: Estimator, kin: Kinematic,
        bank: Callable[[float], float] = lambda t: 0.0,
        events: Callable[[float, Sensors], None] | None = None) -> Pairs:
    """Step truth -> sensors -> estimator; return the (truth, estimate) pairs."""
    out: Pairs = []
    for _ in range(round(seconds / DT)):
        tr = kin.step(DT, bank(kin.t))
        if events:
            events(kin.t, sensors)
        e = est.update(sensors.update(tr, DT), DT)
        out.append((tr, e))
    return out


def errors(pairs: Pairs) -> tuple[float, float, float, float, float]:
    """RMS errors: altitude, airspeed, cross-track (perpendicular to the ground track), attitude
    (the larger of roll and pitch) and heading."""
    alt: list[float] = []
    spd: list[float] = []
    lat: list[float] = []
    att: list[float] = []
    hdg: list[float] = []
    for tr, e in pairs:
        alt.append(e.position_ned[2] - tr.position_ned[2])
        spd.append(e.airspeed_mps - tr.airspeed_mps)
        course = math.atan2(tr.velocity_ned[1], tr.velocity_ned[0])
        dn = e.position_ned[0] - tr.position_ned[0]
        de = e.position_ned[1] - tr.position_ned[1]
        lat.append(-math.sin(course) * dn + math.cos(course) * de)
        att.append(max(abs(e.euler_rad[0] - tr.euler_rad[0]),
                       abs(e.euler_rad[1] - tr.euler_rad[1])))
        hdg.append(wrap(e.euler_rad[2] - tr.euler_rad[2]))

    def rms(xs: list[float]) -> float:
        return math.sqrt(statistics.fmean(x * x for x in xs))

    return rms(alt), rms(spd), rms(lat), math.degrees(rms(att)), math.degrees(rms(hdg))


def make(params: SensorParams | None = None, est_params: EstimatorParams | None = None,
         seed: int = 1, **kin: Any) -> tuple[Sensors, Estimator, Kinematic]:
    k = Kinematic(**kin)
    s = Sensors(params or SensorParams(), seed, HOME_ALT)
    e = Estimator(est_params or EstimatorParams(), HOME_ALT, start_estimate(k.truth()))
    return s, e, k


# ---------------------------------------------------------------- sensors


def test_gps_delivers_rate_hz_fixes_per_second() -> None:
    s, _, k = make(quiet_params())
    fresh = sum(s.update(k.step(DT), DT).gps_fresh for _ in range(500))  # 10 s
    assert fresh == 50  # 5 Hz


def test_gps_reports_the_position_of_latency_seconds_ago() -> None:
    s, _, k = make(quiet_params())  # 13 m/s north
    lags = []
    for _ in range(200):
        tr = k.step(DT)
        r = s.update(tr, DT)
        if r.gps_fresh and tr.time_s > 1.0:
            lags.append((tr.position_ned[0] - r.gps_position_ned[0]) / 13.0)
    # Latency 0.15 s sampled on a 0.02 s grid: the newest truth at least 0.15 s old is 0.16 s.
    assert lags and all(0.15 - 1e-9 <= lag <= 0.15 + DT + 1e-9 for lag in lags)


def test_gps_loss_switch_stops_fixes_and_recovery_restores_them() -> None:
    s, _, k = make(quiet_params())
    for _ in range(50):
        s.update(k.step(DT), DT)
    s.set_gps_enabled(False)
    lost = [s.update(k.step(DT), DT) for _ in range(100)]
    assert not any(r.gps_fresh or r.gps_fix for r in lost)
    assert all(r.gps_num_sats == 0 for r in lost)
    s.set_gps_enabled(True)
    back = [s.update(k.step(DT), DT) for _ in range(20)]
    assert any(r.gps_fresh and r.gps_fix for r in back)


def test_baro_white_noise_has_its_configured_sigma() -> None:
    p = dataclasses.replace(quiet_params(), baro=BaroParams(rate_hz=50.0, sigma_m=0.5,
                                                            drift_sigma_m=0.0))
    s, _, k = make(p)
    errs = [r.baro_alt_m - 30.0 for r in (s.update(k.step(DT), DT) for _ in range(4000))]
    assert statistics.fmean(errs) == pytest.approx(0.0, abs=0.05)
    assert statistics.pstdev(errs) == pytest.approx(0.5, rel=0.08)


def test_pitot_reads_equivalent_airspeed_by_the_sqrt_law() -> None:
    # At 3,000 m above sea level rho = 0.909: EAS = TAS sqrt(rho / rho0) = 13 * 0.8614 = 11.20.
    s = Sensors(quiet_params(), 1, home_alt_amsl_m=3000.0)
    k = Kinematic(alt=0.0)
    r = s.update(k.step(DT), DT)
    assert r.airspeed_fresh
    assert r.indicated_airspeed_mps == pytest.approx(13.0 * math.sqrt(0.9091 / 1.225), rel=1e-3)
    # A 21 % pressure scale error is a 10 % airspeed error (sqrt law).
    p = dataclasses.replace(quiet_params(), airspeed=AirspeedParams(
        pressure_sigma_pa=0.0, pressure_offset_pa=0.0, scale=1.21))
    r2 = Sensors(p, 1, home_alt_amsl_m=3000.0).update(k.step(DT), DT)
    assert r2.indicated_airspeed_mps == pytest.approx(1.1 * r.indicated_airspeed_mps, rel=1e-9)
    assert r2.diff_pressure_pa == pytest.approx(0.5 * density(3000.0) * 13.0**2 * 1.21)


def test_gyro_bias_is_constant_per_seed_and_differs_between_seeds() -> None:
    p = dataclasses.replace(quiet_params(), imu=ImuParams(0.0, 0.01, 0.0, 0.0))
    k = Kinematic()
    biases = []
    for seed in (1, 1, 2):
        s = Sensors(p, seed, HOME_ALT)
        b = [s.update(k.truth(), DT).gyro_body for _ in range(3)]
        assert b[0] == b[1] == b[2]
        biases.append(b[0])
    assert biases[0] == biases[1] != biases[2]


def test_losing_gps_does_not_change_the_other_sensors_noise() -> None:
    def run(loss: bool) -> list[tuple[Vec3, float, float]]:
        s, _, k = make(SensorParams(), seed=5)
        if loss:
            s.set_gps_enabled(False)
        return [(r.gyro_body, r.baro_alt_m, r.indicated_airspeed_mps)
                for r in (s.update(k.step(DT), DT) for _ in range(100))]

    assert run(True) == run(False)


def test_rangefinder_reads_the_slant_range_and_no_return_beyond_range_or_tilt() -> None:
    s, _, k = make(quiet_params(), alt=8.0)
    r = s.update(k.step(DT, math.radians(30.0)), DT)
    assert r.range_fresh and r.range_m == pytest.approx(8.0 / math.cos(math.radians(30.0)))
    fresh = sum(s.update(k.step(DT, math.radians(30.0)), DT).range_fresh for _ in range(50))
    assert fresh == 20  # 20 Hz over 1 s
    high, _, kh = make(quiet_params(), alt=25.0)  # beyond max_m 20
    assert math.isnan(high.update(kh.step(DT), DT).range_m)
    tilted, _, kt = make(quiet_params(), alt=5.0)  # 45 deg of bank, beyond max_tilt_deg 40
    assert math.isnan(tilted.update(kt.step(DT, math.radians(45.0)), DT).range_m)
    off = dataclasses.replace(quiet_params(), rangefinder=RangefinderParams(enabled=False))
    so, _, ko = make(off, alt=8.0)
    assert not any(math.isfinite(so.update(ko.step(DT), DT).range_m) for _ in range(10))


def test_rangefinder_noise_has_its_sigma_and_its_own_stream() -> None:
    noisy = dataclasses.replace(quiet_params(), rangefinder=RangefinderParams(
        rate_hz=50.0, sigma_m=0.1))
    s, _, k = make(noisy, alt=10.0)
    errs = [r.range_m - 10.0 for r in (s.update(k.step(DT), DT) for _ in range(3000))]
    assert statistics.pstdev(errs) == pytest.approx(0.1, rel=0.1)

    def others(rangefinder: bool) -> list[tuple[Vec3, float, float]]:
        p = dataclasses.replace(SensorParams(),
                                rangefinder=RangefinderParams(enabled=rangefinder))
        s, _, k = make(p, seed=5)
        return [(r.gyro_body, r.baro_alt_m, r.indicated_airspeed_mps)
                for r in (s.update(k.step(DT), DT) for _ in range(100))]

    assert others(True) == others(False)


def test_sensor_config_errors_name_the_key_path() -> None:
    with pytest.raises(SitlConfigError, match=r"sensors\.gps\.rate_hz: must be in \(0, 50\]"):
        load_sensor_params({"gps": {"rate_hz": 0}})
    with pytest.raises(SitlConfigError, match=r"sensors\.baro\.sigma: unknown key"):
        load_sensor_params({"baro": {"sigma": 1.0}})
    with pytest.raises(SitlConfigError, match=r"sensors\.lidar: unknown sensor"):
        load_sensor_params({"lidar": {}})
    with pytest.raises(SitlConfigError, match=r"estimator\.wind_tau_s: must be a number"):
        load_estimator_params({"wind_tau_s": "slow"})
    with pytest.raises(SitlConfigError,
                       match=r"sensors\.rangefinder\.max_m: must be > min_m \(0\.5\), got 0\.2"):
        load_sensor_params({"rangefinder": {"min_m": 0.5, "max_m": 0.2}})
    assert load_sensor_params({"gps": {"rate_hz": 10}}).gps.rate_hz == 10.0


# ---------------------------------------------------------------- estimator


def test_exact_sensors_and_matched_delay_give_an_exact_estimate() -> None:
    s, e, k = make(quiet_params())
    pairs = fly(60.0, s, e, k, bank=lambda t: math.radians(10.0) if t > 20 else 0.0)
    alt, spd, lat, att, hdg = errors(pairs[500:])
    assert alt < 0.05 and spd < 0.01 and lat < 0.3 and att < 0.2 and hdg < 0.2


def test_gps_delay_compensation_removes_the_along_track_lag() -> None:
    def along_error(delay: float) -> float:
        s, e, k = make(quiet_params(), EstimatorParams(gps_delay_s=delay))
        pairs = fly(30.0, s, e, k)
        return statistics.fmean(tr.position_ned[0] - est.position_ned[0] for tr, est in pairs[500:])

    # Without compensation the fix is fused as if current: the estimate lags by ~V * latency
    # (13 m/s * 0.15 s = 2 m) reduced by the velocity fusion; with it the lag is gone.
    assert along_error(0.0) > 0.5
    assert abs(along_error(0.15)) < 0.2


def test_coordinated_turn_attitude_stays_within_paper_error() -> None:
    # Without the centripetal term the accelerometer says "level" in a turn and the filter
    # would pull the 15 deg bank toward zero; with it the error stays in the paper's 0.5-2 deg.
    s, e, k = make(seed=3)
    pairs = fly(120.0, s, e, k, bank=lambda t: math.radians(15.0) if t > 10 else 0.0)
    roll_err = [math.degrees(abs(est.euler_rad[0] - tr.euler_rad[0])) for tr, est in pairs[1500:]]
    assert max(roll_err) < 2.0
    assert statistics.fmean(roll_err) < 1.0


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_noisy_straight_and_turning_flight_errors_are_in_the_papers_range(seed: int) -> None:
    s, e, k = make(seed=seed, wind=(0.0, 3.0))
    bank = lambda t: math.radians(10.0) if 100 < t < 160 else 0.0  # noqa: E731
    pairs = fly(240.0, s, e, k, bank=bank)
    alt, spd, lat, att, hdg = errors(pairs[500:])
    # Paper section 5: altitude 0.4-1.8 m, airspeed 0.5-1.2 m/s, lateral 2.1-3.5 m,
    # attitude 0.5-2 deg. Our sensors are a little better on airspeed (see sensors.yaml).
    # Lower bounds: the errors come from the sensor models, which must not become perfect.
    assert 0.2 < alt < 1.8
    assert 0.3 < spd < 1.2
    assert 0.8 < lat < 3.5
    assert 0.1 < att < 2.0
    assert hdg < 3.0


def test_wind_estimate_converges_to_the_crosswind() -> None:
    s, e, k = make(seed=4, wind=(0.0, 3.0))
    pairs = fly(90.0, s, e, k)
    w = pairs[-1][1].wind_ned
    assert w[0] == pytest.approx(0.0, abs=0.5)
    assert w[1] == pytest.approx(3.0, abs=0.5)


def test_gps_loss_dead_reckons_flags_gps_ok_and_recovers() -> None:
    def events(t: float, sensors: Sensors) -> None:
        if abs(t - 90.0) < DT / 2:
            sensors.set_gps_enabled(False)
        if abs(t - 120.0) < DT / 2:
            sensors.set_gps_enabled(True)

    s, e, k = make(seed=6, wind=(0.0, 3.0))
    # A turn before the loss, straight while lost: the 4 % airspeed scale error the wind
    # estimate absorbed then stays consistent with the heading (a turn while lost would add
    # up to twice that error times the time lost: a known limit without airspeed autocal).
    pairs = fly(135.0, s, e, k, bank=lambda t: math.radians(8.0) if 40 < t < 65 else 0.0,
                events=events)
    by_t = {round(tr.time_s, 2): (tr, est) for tr, est in pairs}
    assert by_t[89.0][1].gps_ok
    assert not by_t[91.5][1].gps_ok  # timeout 1 s
    tr, est = by_t[119.98]
    # 30 s on airspeed + frozen wind: error from wind and airspeed-scale errors, not from
    # double-integrated accelerometer bias (0.03 m/s^2 over 30 s alone would be 13 m).
    drift = math.dist(tr.position_ned[:2], est.position_ned[:2])
    assert drift < 10.0
    tr, est = by_t[130.0]
    assert est.gps_ok
    assert math.dist(tr.position_ned[:2], est.position_ned[:2]) < 5.0


def test_gyro_bias_is_learned_so_roll_does_not_drift() -> None:
    p = dataclasses.replace(quiet_params(), imu=ImuParams(0.0, 0.0, 0.0, 0.0))
    s, e, k = make(p)
    bias = 0.02  # rad/s on the roll gyro: 1.1 deg/s, would be 200 deg in 180 s uncorrected
    real_update = s.update

    def biased(truth: TruthState, dt: float) -> SensorReadings:
        r = real_update(truth, dt)
        g = r.gyro_body
        return dataclasses.replace(r, gyro_body=(g[0] + bias, g[1], g[2]))

    s.update = biased  # type: ignore[method-assign,unused-ignore]
    pairs = fly(180.0, s, e, k)
    assert abs(math.degrees(pairs[-1][1].euler_rad[0])) < 0.5
    assert e.gyro_bias[0] == pytest.approx(bias, rel=0.1)


def test_quaternion_euler_round_trip() -> None:
    for angles in [(0.1, -0.2, 3.0), (-0.5, 0.3, -2.0), (0.0, 0.0, 0.0)]:
        assert euler_from_quat(quat_from_euler(*angles)) == pytest.approx(angles, abs=1e-12)
