"""Wind at the aircraft: steady vector + Dryden turbulence (MIL-F-8785C) + a discrete gust.

Dryden (plant-reference section 4). Below 1 000 ft AGL (h, L in ft):
L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2, sigma_w = 0.1 W20,
sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4; above 2 000 ft L = 1 750 ft and sigma
from the 8785C Fig. 7 table (light / moderate / severe by W20 = 15 / 30 / 45 kt), linear in
between. Longitudinal: first-order H_u, discretised exactly. Lateral and vertical:
H(s) ~ (1 + sqrt(3) tau s) / (1 + tau s)^2, tau = L/V, discretised by zero-order hold on unit
white noise; the output is scaled by the discrete system's stationary standard deviation so the
sample sigma equals the table's whatever the pi convention. Rotational: p_g first order
(sigma_p = 1.9 sigma_w / sqrt(L_w b), tau_p = sqrt(L_w b) / (2.6 V)),
q_g = (s/V) / (1 + (4b/(pi V)) s) w_g, r_g = -(s/V) / (1 + (3b/(pi V)) s) v_g. These rates
ADD to the body rates the aero sees (a gust gradient acts like a body rotation).
Turbulence axes follow MIL-F-8785C low altitude: u along the mean wind, v to its right, w down;
r_g uses v_g, right only flying downwind (as JSBSim; docs/plant.md, known gaps).
Deterministic under the seed: one numpy Generator per axis, spawned from the seed.
``roll_gust_8785c`` (wind.yaml, off) draws p_g from MIL-F-8785C's own spectrum instead (smaller
sigma_p near the runway, longer correlation 4b / (pi V)): a sensitivity study of the roll gust.
``turbulence_scale`` (wind.yaml; 1 on every axis) multiplies each gust after it is drawn, q_g
and r_g from the unscaled w_g and v_g, so that a sensitivity study can remove one axis and
keep the others' realisation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import pairwise

import numpy as np

from crosswind_sitl.params import WindParams
from crosswind_sitl.types import WindSample

FT = 0.3048
KT = 0.514_444
_LOW_FT, _HIGH_FT = 1_000.0, 2_000.0
_MIN_FT = 10.0  # MIL-HDBK-1797 low-altitude model lower limit
_L_HIGH_M = 1_750.0 * FT
# 8785C Fig. 7 sigma (m/s) at 1 750 / 3 750 / 7 500 ft for light / moderate / severe (J1)
_HIGH_ALT_FT = (1_750.0, 3_750.0, 7_500.0)
_HIGH_SIGMA = {15.0: (2.1, 2.3, 2.0), 30.0: (2.9, 3.2, 3.1), 45.0: (5.4, 7.0, 7.2)}
_SQRT3 = math.sqrt(3.0)
_BUFFER = 1_024


@dataclass(frozen=True, slots=True)
class WindInputs:
    """What the wind block needs from the aircraft each step."""

    altitude_agl_m: float
    airspeed_mps: float
    time_s: float


@dataclass(frozen=True, slots=True)
class DrydenScales:
    """Turbulence scale lengths (m) and intensities (m/s) at one height."""

    L_u: float
    L_v: float
    L_w: float
    sigma_u: float
    sigma_v: float
    sigma_w: float


def _low_altitude(h_ft: float, w20_mps: float) -> DrydenScales:
    h_ft = max(h_ft, _MIN_FT)
    k = 0.177 + 0.000823 * h_ft
    L_w = h_ft * FT
    L_uv = L_w / k**1.2
    sigma_w = 0.1 * w20_mps
    sigma_uv = sigma_w / k**0.4
    return DrydenScales(L_uv, L_uv, L_w, sigma_uv, sigma_uv, sigma_w)


def _high_altitude_sigma(h_ft: float, w20_mps: float) -> float:
    def at_level(row: tuple[float, float, float]) -> float:
        if h_ft <= _HIGH_ALT_FT[0]:
            return row[0]
        for (h0, h1), (s0, s1) in zip(pairwise(_HIGH_ALT_FT), pairwise(row), strict=True):
            if h_ft <= h1:
                return s0 + (s1 - s0) * (h_ft - h0) / (h1 - h0)
        return row[-1]

    w20_kt = w20_mps / KT
    points = [(0.0, 0.0)] + [(kt, at_level(row)) for kt, row in _HIGH_SIGMA.items()]
    for (k0, s0), (k1, s1) in pairwise(points):
        if w20_kt <= k1:
            return s0 + (s1 - s0) * (w20_kt - k0) / (k1 - k0)
    return points[-1][1] * w20_kt / points[-1][0]


def dryden_scales(altitude_agl_m: float, w20_mps: float) -> DrydenScales:
    """MIL-F-8785C scale lengths and intensities at ``altitude_agl_m`` for wind ``w20_mps``."""
    h_ft = altitude_agl_m / FT
    if h_ft <= _LOW_FT:
        return _low_altitude(h_ft, w20_mps)
    sigma_high = _high_altitude_sigma(max(h_ft, _HIGH_FT), w20_mps)
    if h_ft >= _HIGH_FT:
        return DrydenScales(_L_HIGH_M, _L_HIGH_M, _L_HIGH_M, sigma_high, sigma_high, sigma_high)
    low = _low_altitude(_LOW_FT, w20_mps)
    f = (h_ft - _LOW_FT) / (_HIGH_FT - _LOW_FT)

    def mix(a: float, b: float) -> float:
        return a + (b - a) * f

    return DrydenScales(mix(low.L_u, _L_HIGH_M), mix(low.L_v, _L_HIGH_M),
                        mix(low.L_w, _L_HIGH_M), mix(low.sigma_u, sigma_high),
                        mix(low.sigma_v, sigma_high), mix(low.sigma_w, sigma_high))


class _Noise:
    """Unit normal draws from one Generator, buffered (a scalar draw costs ~1 us)."""

    __slots__ = ("_buf", "_gen", "_i")

    def __init__(self, gen: np.random.Generator) -> None:
        self._gen = gen
        self._buf: list[float] = []
        self._i = 0

    def __call__(self) -> float:
        if self._i >= len(self._buf):
            self._buf = self._gen.standard_normal(_BUFFER).tolist()
            self._i = 0
        x = self._buf[self._i]
        self._i += 1
        return x


class _DrydenSecondOrder:
    """(1 + sqrt(3) tau s)/(1 + tau s)^2 as two cascaded lags, ZOH on unit white noise,
    output normalised to unit stationary variance."""

    __slots__ = ("x1", "x2")

    def __init__(self) -> None:
        self.x1 = 0.0
        self.x2 = 0.0

    def step(self, dt: float, tau: float, eta: float) -> float:
        ratio = dt / tau
        a = math.exp(-ratio)
        c = ratio * a
        g1, g2 = 1.0 - a, 1.0 - a - c
        x1 = self.x1
        self.x1 = a * x1 + g1 * eta
        self.x2 = c * x1 + a * self.x2 + g2 * eta
        # stationary covariance of the discrete system (2x2 Lyapunov, closed form)
        one_a2 = 1.0 - a * a
        p11 = g1 * g1 / one_a2
        p12 = (a * c * p11 + g1 * g2) / one_a2
        p22 = (c * c * p11 + 2.0 * a * c * p12 + g2 * g2) / one_a2
        k2 = 1.0 - _SQRT3
        var = 3.0 * p11 + 2.0 * _SQRT3 * k2 * p12 + k2 * k2 * p22
        return (_SQRT3 * self.x1 + k2 * self.x2) / math.sqrt(var)


def _roll_gust_8785c(sc: DrydenScales, span_m: float, v_mps: float) -> tuple[float, float]:
    """(tau_p s, sigma_p rad/s) of MIL-F-8785C's p_g spectrum,
    Phi_p(Omega) = sigma_w^2 / L_w * 0.8 (pi L_w / 4b)^(1/3) / (1 + (4b Omega / pi)^2):
    a first-order lag of time constant 4b / (pi V), variance its integral over Omega."""
    b, lw = span_m, sc.L_w
    shape = (math.pi * lw / (4.0 * b)) ** (1.0 / 3.0)
    variance = sc.sigma_w ** 2 * 0.8 * math.pi ** 2 / (8.0 * b * lw) * shape
    return 4.0 * b / (math.pi * v_mps), math.sqrt(variance)


class WindModel:
    """The wind block: ``update(WindInputs, dt) -> WindSample``."""

    def __init__(self, params: WindParams, seed: int, span_m: float = 7.0) -> None:
        self._params = params
        self._span = span_m
        streams = np.random.SeedSequence(seed).spawn(4)
        self._noise = [_Noise(np.random.Generator(np.random.PCG64(s))) for s in streams]
        self._v = _DrydenSecondOrder()
        self._w = _DrydenSecondOrder()
        self._u = 0.0
        self._p = 0.0
        self._zq = 0.0  # low-passed w_g for q_g
        self._zr = 0.0  # low-passed v_g for r_g
        self._speed = params.speed_mps
        self._dir_from = params.direction_from_rad
        self._w20 = params.w20_mps if params.turbulence else 0.0

    # -- live changes (SIM_WIND_SPD / SIM_WIND_DIR / SIM_WIND_TURB) ------------------------
    def set_steady(self, speed_mps: float, dir_from_rad: float) -> None:
        """Steady wind of ``speed_mps`` blowing FROM ``dir_from_rad`` (clockwise from north)."""
        if not speed_mps >= 0.0 or not math.isfinite(speed_mps):
            raise ValueError(f"set_steady: speed_mps must be >= 0, got {speed_mps!r}")
        self._speed, self._dir_from = speed_mps, dir_from_rad

    def set_turbulence(self, w20_mps: float | None = None, sigma_mps: float | None = None
                       ) -> None:
        """Turbulence by W20 (wind at 20 ft) or by the low-altitude sigma_w = 0.1 W20;
        0 switches it off."""
        if (w20_mps is None) == (sigma_mps is None):
            raise ValueError("set_turbulence: give exactly one of w20_mps or sigma_mps")
        value = w20_mps if w20_mps is not None else 10.0 * (sigma_mps or 0.0)
        if not value >= 0.0 or not math.isfinite(value):
            raise ValueError(f"set_turbulence: must be >= 0, got {w20_mps or sigma_mps!r}")
        self._w20 = value

    @property
    def steady_ned(self) -> tuple[float, float, float]:
        to = self._dir_from + math.pi
        return self._speed * math.cos(to), self._speed * math.sin(to), 0.0

    # -- stepping -------------------------------------------------------------------------
    def update(self, inputs: WindInputs, dt: float) -> WindSample:
        """Advance the turbulence by ``dt`` and return the wind at the aircraft."""
        sn, se, sd = self.steady_ned
        gn = ge = gd = 0.0
        pg = qg = rg = 0.0
        if self._w20 > 0.0:
            ug, vg, wg, pg, qg, rg = self._turbulence(inputs, dt)
            k = self._params.turbulence_scale
            ug, vg, wg, pg, qg, rg = ug * k.u, vg * k.v, wg * k.w, pg * k.p, qg * k.q, rg * k.r
            to = self._dir_from + math.pi
            cn, ce = math.cos(to), math.sin(to)
            gn, ge, gd = ug * cn - vg * ce, ug * ce + vg * cn, wg
        p = self._params
        if p.gust and p.gust_start_s <= inputs.time_s <= p.gust_start_s + p.gust_duration_s:
            shape = 0.5 * (1.0 - math.cos(2.0 * math.pi * (inputs.time_s - p.gust_start_s)
                                          / p.gust_duration_s))
            gn += shape * p.gust_n_mps
            ge += shape * p.gust_e_mps
            gd += shape * p.gust_d_mps
        return WindSample((sn + gn, se + ge, sd + gd), (pg, qg, rg))

    def _turbulence(self, inputs: WindInputs, dt: float
                    ) -> tuple[float, float, float, float, float, float]:
        sc = dryden_scales(inputs.altitude_agl_m, self._w20)
        # frozen turbulence is swept past at the airspeed; floor it so a parked aircraft
        # still sees the field evolve (and no time constant becomes infinite)
        v = max(inputs.airspeed_mps, 2.0)
        nu, nv, nw, np_ = self._noise
        a = math.exp(-v * dt / sc.L_u)
        self._u = a * self._u + math.sqrt(1.0 - a * a) * nu()
        ug = sc.sigma_u * self._u
        vg = sc.sigma_v * self._v.step(dt, sc.L_v / v, nv())
        wg = sc.sigma_w * self._w.step(dt, sc.L_w / v, nw())
        b = self._span
        if self._params.roll_gust_8785c:
            tau_p, sigma_p = _roll_gust_8785c(sc, b, v)
            a = math.exp(-dt / tau_p)
        else:
            root = math.sqrt(sc.L_w * b)
            a, sigma_p = math.exp(-dt * v * 2.6 / root), 1.9 * sc.sigma_w / root
        self._p = a * self._p + math.sqrt(1.0 - a * a) * np_()
        pg = sigma_p * self._p
        tau_q = 4.0 * b / (math.pi * v)
        a = math.exp(-dt / tau_q)
        self._zq = a * self._zq + (1.0 - a) * wg
        qg = (wg - self._zq) / (v * tau_q)
        tau_r = 3.0 * b / (math.pi * v)
        a = math.exp(-dt / tau_r)
        self._zr = a * self._zr + (1.0 - a) * vg
        rg = -(vg - self._zr) / (v * tau_r)
        return ug, vg, wg, pg, qg, rg


__all__ = ["DrydenScales", "WindInputs", "WindModel", "dryden_scales"]
