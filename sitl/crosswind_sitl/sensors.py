"""Sensor models: what the autopilot's estimator sees of the true state.

``Sensors(params, seed, home_alt_amsl_m).update(truth, dt) -> SensorReadings``. Each sensor has its
own seeded stream (``random.Random`` seeded by a string, which hashes the same way on every run) so
that switching one sensor off does not change the noise of the others. Plain floats throughout:
this runs every physics step (see bench/bench_sitl.py).

Error models (defaults in config/sitl/sensors.yaml, chosen for a small u-blox M8/M9 class
receiver, an MS5611 barometer, an MS4525 pitot and a MEMS IMU):
- GPS: white noise plus a first-order Gauss-Markov error (multipath / ionosphere: the part no
  filter can remove, which sets the paper's 2.1-3.5 m lateral estimation error, section 5),
  velocity noise, a fixed latency, an update rate, and a loss switch (``set_gps_enabled``).
- Barometer: white noise plus a bounded Gauss-Markov drift (thermal), altitude above home.
- Pitot: differential pressure 0.5 rho V^2 times a scale error plus noise and offset; it reports
  indicated (equivalent) airspeed sqrt(2 dp / rho0), the sqrt law of a real pitot.
- IMU: gyro and accelerometer white noise plus a constant turn-on bias drawn from the seed.
- Magnetometer heading: white noise plus a constant bias (uncompensated soft iron).
- Rangefinder: a downward lidar at the CG (Benewake TF02 / Lightware class): the slant range
  along the body z axis to the flat ground, white noise, an update rate, no return (NaN) outside
  [min_m, max_m] or with the beam beyond max_tilt_deg. Nothing of the plant reads it; it only
  reaches a companion over MAVLink (DISTANCE_SENSOR), as ArduPilot forwards its rangefinder.
- Weight on wheels: the gear switch, passed through (the estimator's on_ground).
"""

from __future__ import annotations

import math
import random
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any, TypeVar, get_type_hints

from crosswind_sitl.atmosphere import RHO0, density
from crosswind_sitl.params import SitlConfigError, as_float
from crosswind_sitl.types import TruthState, Vec3

T = TypeVar("T")


def load_section(cls: type[T], mapping: Mapping[str, Any] | None, where: str) -> T:
    """Build the frozen params dataclass ``cls`` from ``mapping``; unknown keys and wrong types
    raise SitlConfigError naming ``where.key``. Missing keys keep the dataclass defaults. Field
    types are the annotations: bool takes true / false, int a whole number, float any finite
    number."""
    if mapping is None:
        mapping = {}
    if not isinstance(mapping, Mapping):
        raise SitlConfigError(f"{where}: must be a mapping, got {type(mapping).__name__}")
    known = {f.name for f in fields(cls)}  # type: ignore[arg-type]
    hints = get_type_hints(cls)
    kwargs: dict[str, Any] = {}
    for key, value in mapping.items():
        if key not in known:
            raise SitlConfigError(f"{where}.{key}: unknown key (known: {', '.join(sorted(known))})")
        hint = hints[key]
        if hint is bool:
            if not isinstance(value, bool):
                raise SitlConfigError(f"{where}.{key}: must be true or false, got {value!r}")
        elif hint is int:
            if (isinstance(value, bool) or not isinstance(value, (int, float))
                    or (isinstance(value, float) and not value.is_integer())):
                raise SitlConfigError(f"{where}.{key}: must be a whole number, got {value!r}")
            value = int(value)
        elif hint is float:
            x = as_float(value)
            if x is None:
                raise SitlConfigError(f"{where}.{key}: must be a number, got {value!r}")
            if not math.isfinite(x):
                raise SitlConfigError(f"{where}.{key}: must be finite, got {value!r}")
            value = x
        kwargs[key] = value
    try:
        return cls(**kwargs)
    except SitlConfigError as exc:
        raise SitlConfigError(f"{where}.{exc}") from None


def _check(name: str, value: float, rule: str, ok: bool) -> None:
    if not ok:
        raise SitlConfigError(f"{name}: must be {rule}, got {value!r}")


@dataclass(frozen=True, slots=True)
class GpsParams:
    rate_hz: float = 5.0
    latency_s: float = 0.15
    horizontal_sigma_m: float = 0.6  # white, per fix
    vertical_sigma_m: float = 1.2
    horizontal_drift_sigma_m: float = 2.2  # Gauss-Markov, stationary sigma per axis
    vertical_drift_sigma_m: float = 3.0
    drift_tau_s: float = 120.0
    velocity_sigma_mps: float = 0.12
    num_sats: int = 14  # GPS_RAW_INT satellites_visible (uint8)
    enabled: bool = True

    def __post_init__(self) -> None:
        _check("rate_hz", self.rate_hz, "in (0, 50]", 0.0 < self.rate_hz <= 50.0)
        _check("latency_s", self.latency_s, "in [0, 1]", 0.0 <= self.latency_s <= 1.0)
        _check("drift_tau_s", self.drift_tau_s, "> 0", self.drift_tau_s > 0.0)
        _check("num_sats", self.num_sats, "in [0, 255]", 0 <= self.num_sats <= 255)
        for name in ("horizontal_sigma_m", "vertical_sigma_m", "horizontal_drift_sigma_m",
                     "vertical_drift_sigma_m", "velocity_sigma_mps"):
            v = getattr(self, name)
            _check(name, v, ">= 0", v >= 0.0)


@dataclass(frozen=True, slots=True)
class BaroParams:
    rate_hz: float = 10.0
    sigma_m: float = 0.25
    drift_sigma_m: float = 0.8  # Gauss-Markov stationary sigma
    drift_tau_s: float = 300.0

    def __post_init__(self) -> None:
        _check("rate_hz", self.rate_hz, "in (0, 200]", 0.0 < self.rate_hz <= 200.0)
        _check("sigma_m", self.sigma_m, ">= 0", self.sigma_m >= 0.0)
        _check("drift_sigma_m", self.drift_sigma_m, ">= 0", self.drift_sigma_m >= 0.0)
        _check("drift_tau_s", self.drift_tau_s, "> 0", self.drift_tau_s > 0.0)


@dataclass(frozen=True, slots=True)
class AirspeedParams:
    rate_hz: float = 10.0
    pressure_sigma_pa: float = 1.5
    pressure_offset_pa: float = 0.3  # residual after the zero-offset calibration
    scale: float = 1.08  # true dp / dp assumed by the calibration (ARSPD_RATIO error)

    def __post_init__(self) -> None:
        _check("rate_hz", self.rate_hz, "in (0, 200]", 0.0 < self.rate_hz <= 200.0)
        _check("pressure_sigma_pa", self.pressure_sigma_pa, ">= 0", self.pressure_sigma_pa >= 0.0)
        _check("scale", self.scale, "in [0.5, 2]", 0.5 <= self.scale <= 2.0)


@dataclass(frozen=True, slots=True)
class ImuParams:
    gyro_sigma_rps: float = 0.003  # per sample at the physics rate
    gyro_bias_sigma_rps: float = 0.002  # turn-on bias, drawn once per seed
    accel_sigma_mps2: float = 0.05
    accel_bias_sigma_mps2: float = 0.03

    def __post_init__(self) -> None:
        for name in ("gyro_sigma_rps", "gyro_bias_sigma_rps", "accel_sigma_mps2",
                     "accel_bias_sigma_mps2"):
            v = getattr(self, name)
            _check(name, v, ">= 0", v >= 0.0)


@dataclass(frozen=True, slots=True)
class MagParams:
    rate_hz: float = 10.0
    sigma_rad: float = 0.01
    bias_rad: float = 0.01

    def __post_init__(self) -> None:
        _check("rate_hz", self.rate_hz, "in (0, 200]", 0.0 < self.rate_hz <= 200.0)
        _check("sigma_rad", self.sigma_rad, ">= 0", self.sigma_rad >= 0.0)


@dataclass(frozen=True, slots=True)
class RangefinderParams:
    enabled: bool = True
    rate_hz: float = 20.0
    sigma_m: float = 0.05
    min_m: float = 0.1
    max_m: float = 20.0
    max_tilt_deg: float = 40.0  # beyond this the beam's return is lost (off-axis reflection)

    def __post_init__(self) -> None:
        _check("rate_hz", self.rate_hz, "in (0, 200]", 0.0 < self.rate_hz <= 200.0)
        _check("sigma_m", self.sigma_m, ">= 0", self.sigma_m >= 0.0)
        _check("min_m", self.min_m, ">= 0", self.min_m >= 0.0)
        _check("max_m", self.max_m, f"> min_m ({self.min_m!r})", self.max_m > self.min_m)
        _check("max_tilt_deg", self.max_tilt_deg, "in (0, 90)", 0.0 < self.max_tilt_deg < 90.0)


@dataclass(frozen=True, slots=True)
class SensorParams:
    gps: GpsParams = GpsParams()
    baro: BaroParams = BaroParams()
    airspeed: AirspeedParams = AirspeedParams()
    imu: ImuParams = ImuParams()
    mag: MagParams = MagParams()
    rangefinder: RangefinderParams = RangefinderParams()


def load_sensor_params(mapping: Mapping[str, Any] | None, where: str = "sensors") -> SensorParams:
    """SensorParams from the ``sensors`` section of config/sitl/sensors.yaml."""
    mapping = {} if mapping is None else mapping
    if not isinstance(mapping, Mapping):
        raise SitlConfigError(f"{where}: must be a mapping, got {type(mapping).__name__}")
    parts: dict[str, type[Any]] = {"gps": GpsParams, "baro": BaroParams,
                                   "airspeed": AirspeedParams, "imu": ImuParams, "mag": MagParams,
                                   "rangefinder": RangefinderParams}
    for key, value in mapping.items():
        if key not in parts:
            raise SitlConfigError(f"{where}.{key}: unknown sensor (known: {', '.join(parts)})")
        if value is None:  # a sensor with every line commented out: not silently its defaults
            raise SitlConfigError(f"{where}.{key}: must be a mapping, got null")
    built: dict[str, Any] = {k: load_section(cls, mapping.get(k), f"{where}.{k}")
                             for k, cls in parts.items()}
    return SensorParams(**built)


@dataclass(frozen=True, slots=True)
class SensorReadings:
    """One physics step's sensor outputs. IMU and weight-on-wheels are fresh every step; the other
    sensors hold their last sample and flag ``*_fresh`` on the step a new one arrives. GPS values
    are valid ``latency_s`` before ``time_s`` (the estimator compensates with its own delay)."""

    time_s: float
    gyro_body: Vec3
    accel_body: Vec3
    gps_fresh: bool
    gps_fix: bool  # 3-D fix; False while the GPS is lost
    gps_position_ned: Vec3
    gps_velocity_ned: Vec3
    gps_num_sats: int
    baro_fresh: bool
    baro_alt_m: float  # above home
    airspeed_fresh: bool
    diff_pressure_pa: float
    indicated_airspeed_mps: float  # EAS: sqrt(2 dp / rho0)
    mag_fresh: bool
    heading_rad: float
    weight_on_wheels: bool
    range_fresh: bool = False
    range_m: float = math.nan  # slant range along body z; NaN: no return (or no rangefinder)


class _Clock:
    """Fires on the first update and then every ``1/rate`` seconds of simulated time (phase
    kept, so the rate does not drift when the period is not a multiple of the step)."""

    __slots__ = ("next_s", "period_s")

    def __init__(self, rate_hz: float) -> None:
        self.period_s = 1.0 / rate_hz
        self.next_s = -math.inf

    def due(self, t: float) -> bool:
        if self.next_s == -math.inf:
            self.next_s = t + self.period_s
            return True
        if t + 1e-9 < self.next_s:
            return False
        self.next_s += self.period_s
        if self.next_s <= t:  # after a long step, do not fire a burst of catch-up samples
            self.next_s = t + self.period_s
        return True


class _GaussMarkov:
    """First-order Gauss-Markov process with stationary sigma, discretised exactly."""

    __slots__ = ("rng", "sigma", "tau", "x")

    def __init__(self, rng: random.Random, sigma: float, tau: float) -> None:
        self.rng, self.sigma, self.tau = rng, sigma, tau
        self.x = rng.gauss(0.0, sigma) if sigma > 0.0 else 0.0

    def step(self, dt: float) -> float:
        if self.sigma > 0.0:
            a = math.exp(-dt / self.tau)
            self.x = a * self.x + self.sigma * math.sqrt(1.0 - a * a) * self.rng.gauss(0.0, 1.0)
        return self.x


class Sensors:
    """All sensors of the plant. ``update`` once per physics step with the new truth."""

    def __init__(self, params: SensorParams, seed: int = 0, home_alt_amsl_m: float = 0.0) -> None:
        self.params = params
        self.home_alt_amsl_m = home_alt_amsl_m
        self._seed = seed
        self.reset()

    def reset(self) -> None:
        p, s = self.params, self._seed
        self._rng_gps = random.Random(f"gps:{s}")
        self._rng_baro = random.Random(f"baro:{s}")
        self._rng_pitot = random.Random(f"pitot:{s}")
        self._rng_imu = random.Random(f"imu:{s}")
        self._rng_mag = random.Random(f"mag:{s}")
        self._rng_range = random.Random(f"range:{s}")
        g, imu = p.gps, p.imu
        self._gps_drift = [_GaussMarkov(self._rng_gps, sig, g.drift_tau_s) for sig in
                           (g.horizontal_drift_sigma_m, g.horizontal_drift_sigma_m,
                            g.vertical_drift_sigma_m)]
        self._baro_drift = _GaussMarkov(self._rng_baro, p.baro.drift_sigma_m, p.baro.drift_tau_s)
        r = self._rng_imu
        self._gyro_bias = tuple(r.gauss(0.0, imu.gyro_bias_sigma_rps) for _ in range(3))
        self._accel_bias = tuple(r.gauss(0.0, imu.accel_bias_sigma_mps2) for _ in range(3))
        self._mag_bias = p.mag.bias_rad
        self._clk_gps = _Clock(g.rate_hz)
        self._clk_baro = _Clock(p.baro.rate_hz)
        self._clk_pitot = _Clock(p.airspeed.rate_hz)
        self._clk_mag = _Clock(p.mag.rate_hz)
        self._clk_range = _Clock(p.rangefinder.rate_hz)
        self.gps_enabled = g.enabled
        # Truth history for the GPS latency: (time, position, velocity), newest last.
        self._history: deque[tuple[float, Vec3, Vec3]] = deque()
        self._last: SensorReadings | None = None

    def set_gps_enabled(self, enabled: bool) -> None:
        """The loss switch: while disabled the receiver reports no fix and no fresh samples."""
        self.gps_enabled = enabled

    @property
    def last(self) -> SensorReadings | None:
        """The readings of the last update (None before the first)."""
        return self._last

    def update(self, truth: TruthState, dt: float) -> SensorReadings:
        """Sample every sensor due at ``truth.time_s``; the others hold their last value."""
        p = self.params
        t = truth.time_s
        last = self._last
        # IMU every step.
        rg, gi, ai = self._rng_imu.gauss, p.imu.gyro_sigma_rps, p.imu.accel_sigma_mps2
        gb, ab = self._gyro_bias, self._accel_bias
        w, f = truth.omega_body, truth.accel_body
        gyro = (w[0] + gb[0] + rg(0.0, gi), w[1] + gb[1] + rg(0.0, gi), w[2] + gb[2] + rg(0.0, gi))
        accel = (f[0] + ab[0] + rg(0.0, ai), f[1] + ab[1] + rg(0.0, ai),
                 f[2] + ab[2] + rg(0.0, ai))

        gps = self._update_gps(truth)
        if gps is not None:
            gps_fresh = True
            gps_fix, gps_pos, gps_vel, sats = gps
        elif last is not None:
            gps_fresh = False
            gps_fix = last.gps_fix and self.gps_enabled
            gps_pos, gps_vel = last.gps_position_ned, last.gps_velocity_ned
            sats = last.gps_num_sats if gps_fix else 0
        else:
            gps_fresh, gps_fix, gps_pos, gps_vel, sats = False, False, (0.0,) * 3, (0.0,) * 3, 0

        baro_fresh = self._clk_baro.due(t)
        if baro_fresh:
            drift = self._baro_drift.step(self._clk_baro.period_s)
            baro = -truth.position_ned[2] + drift + self._rng_baro.gauss(0.0, p.baro.sigma_m)
        else:
            baro = last.baro_alt_m if last is not None else -truth.position_ned[2]

        pitot_fresh = self._clk_pitot.due(t)
        if pitot_fresh:
            a = p.airspeed
            rho = density(self.home_alt_amsl_m - truth.position_ned[2])
            dp = (0.5 * rho * truth.airspeed_mps**2 * a.scale + a.pressure_offset_pa
                  + self._rng_pitot.gauss(0.0, a.pressure_sigma_pa))
            # A pitot cannot read negative airspeed: the sqrt law clips at zero like ArduPilot.
            ias = math.sqrt(2.0 * dp / RHO0) if dp > 0.0 else 0.0
        elif last is not None:
            dp, ias = last.diff_pressure_pa, last.indicated_airspeed_mps
        else:
            dp, ias = 0.0, 0.0

        mag_fresh = self._clk_mag.due(t)
        if mag_fresh:
            hdg = truth.euler_rad[2] + self._mag_bias + self._rng_mag.gauss(0.0, p.mag.sigma_rad)
            hdg = (hdg + math.pi) % (2.0 * math.pi) - math.pi
        else:
            hdg = last.heading_rad if last is not None else truth.euler_rad[2]

        range_fresh = p.rangefinder.enabled and self._clk_range.due(t)
        rng = (self._range(truth) if range_fresh else
               last.range_m if last is not None else math.nan)

        out = SensorReadings(t, gyro, accel, gps_fresh, gps_fix, gps_pos, gps_vel, sats,
                             baro_fresh, baro, pitot_fresh, dp, ias, mag_fresh, hdg,
                             truth.on_ground, range_fresh, rng)
        self._last = out
        return out

    def _range(self, truth: TruthState) -> float:
        """One lidar sample: the distance along body z to the ground plane z = 0, or NaN."""
        r = self.params.rangefinder
        cos_tilt = math.cos(truth.euler_rad[0]) * math.cos(truth.euler_rad[1])
        noise = self._rng_range.gauss(0.0, r.sigma_m)  # drawn every sample: one stream per rate
        if cos_tilt < math.cos(math.radians(r.max_tilt_deg)):
            return math.nan
        d = -truth.position_ned[2] / cos_tilt + noise
        return d if r.min_m <= d <= r.max_m else math.nan

    def _update_gps(self, truth: TruthState) -> tuple[bool, Vec3, Vec3, int] | None:
        g = self.params.gps
        t = truth.time_s
        hist = self._history
        hist.append((t, truth.position_ned, truth.velocity_ned))
        # Keep just enough history to look back by the latency.
        while len(hist) > 1 and hist[1][0] <= t - g.latency_s + 1e-9:
            hist.popleft()
        if not self._clk_gps.due(t):
            return None
        if not self.gps_enabled:
            return None
        _, pos, vel = hist[0]
        r = self._rng_gps.gauss
        per = self._clk_gps.period_s
        dn, de, dd = (d.step(per) for d in self._gps_drift)
        hs, vs, ss = g.horizontal_sigma_m, g.vertical_sigma_m, g.velocity_sigma_mps
        p_meas = (pos[0] + dn + r(0.0, hs), pos[1] + de + r(0.0, hs), pos[2] + dd + r(0.0, vs))
        v_meas = (vel[0] + r(0.0, ss), vel[1] + r(0.0, ss), vel[2] + r(0.0, 1.5 * ss))
        return True, p_meas, v_meas, int(g.num_sats)
