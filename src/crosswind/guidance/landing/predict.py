"""Predicting the landing window at G from F on (our addition to the paper's section 4.2 check).

On the approach line F-G the three biases of the window are forecast at the time to go
t_go = (distance along the line to G) / (ground speed along it):

- lateral: the VF line law (eqs. 6-7) with a first-order course loop of time constant tau is,
  linearised, e'' + e' / tau + (V_g a / tau) e = 0 with a = chi_inf (2 / pi) kbar / max(V_a,
  V_min); its exact solution from the current e and e' = v . n (n the line's right normal)
  gives e(t_go). This models our own loop, so it is used over the whole t_go.
- height (above h_G) and airspeed: the autopilot's loops are not modelled, so the current bias
  to the glide line (resp. G's airspeed) plus its rate is extrapolated over min(t_go, horizon):
  a transient rate is not trusted further than that.

A predicted miss is one beyond the window by more than ``margin`` (a fraction of each limit),
reported only after it has persisted for ``persist_s`` (one bad sample is noise, not a reason
to go around). The margin is there because the height and airspeed extrapolations know
nothing of the autopilot's loops: on the kinematic model, an altitude loop lagging the glide by
a steady 4.1-4.4 m is forecast at 4.4 m while the window measures 3.7 m at G (its lag shrinks
as the airspeed falls towards G's), and without a margin that flight went around needlessly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from crosswind.guidance.follow import VFGains
from crosswind.guidance.geometry import Vec3, require_at_least
from crosswind.guidance.landing.machine import WindowResult
from crosswind.guidance.landing.spec import WindowLimits
from crosswind.guidance.primitives import Line
from crosswind.guidance.state import AircraftState

_MIN_ALONG_SPEED_MPS = 1.0


@dataclass(frozen=True, slots=True)
class PredictConfig:
    """course_tau_s: the autopilot's course-loop time constant tau; horizon_s: how far a height
    or airspeed rate is extrapolated; persist_s: how long a miss must be predicted before it
    counts; rate_tau_s: low-pass time constant of the airspeed rate; margin: how far beyond
    each window limit (a fraction of it) the forecast must be to count as a miss."""

    course_tau_s: float = 1.0
    horizon_s: float = 5.0
    persist_s: float = 2.0
    rate_tau_s: float = 1.0
    margin: float = 0.2

    def __post_init__(self) -> None:
        for name in ("course_tau_s", "horizon_s", "persist_s", "rate_tau_s"):
            require_at_least(f"PredictConfig.{name}", getattr(self, name), 0.0, strict=True)
        require_at_least("PredictConfig.margin", self.margin, 0.0)

    def miss_limits(self, window: WindowLimits) -> WindowLimits:
        """The window widened by the margin: what a forecast must exceed to be a miss."""
        k = 1.0 + self.margin
        return WindowLimits(window.lateral_m * k, window.height_m * k, window.airspeed_mps * k)


@dataclass(frozen=True, slots=True)
class PredictorState:
    """Memory between updates: last time and airspeed, filtered airspeed rate, and since when
    a miss has been predicted without interruption (None: the last prediction passed)."""

    time_s: float | None = None
    airspeed_mps: float = 0.0
    airspeed_rate: float = 0.0
    miss_since_s: float | None = None


@dataclass(frozen=True, slots=True)
class WindowForecast:
    """The predicted biases at G judged against the margin-widened window
    (PredictConfig.miss_limits, so ``window.failures()`` names the rule that was broken), the
    time to go, and whether the miss has persisted."""

    window: WindowResult
    time_to_go_s: float
    persistent_miss: bool


def lateral_at(e0: float, rate0: float, t: float, ground_speed: float, airspeed: float,
               gains: VFGains, tau: float) -> float:
    """e(t) of e'' + e'/tau + w2 e = 0, w2 = V_g a / tau (module docstring), from e0, rate0."""
    a = gains.chi_inf_rad * (2.0 / math.pi) * gains.kbar_line / max(airspeed, gains.v_min_mps)
    w2 = ground_speed * a / tau
    disc = 1.0 / (tau * tau) - 4.0 * w2
    if disc > 1e-12:
        root = math.sqrt(disc)
        r1, r2 = 0.5 * (-1.0 / tau + root), 0.5 * (-1.0 / tau - root)
        c1 = (rate0 - r2 * e0) / (r1 - r2)
        return c1 * math.exp(r1 * t) + (e0 - c1) * math.exp(r2 * t)
    sigma = -0.5 / tau
    if disc < -1e-12:
        wd = 0.5 * math.sqrt(-disc)
        return math.exp(sigma * t) * (e0 * math.cos(wd * t)
                                      + (rate0 - sigma * e0) / wd * math.sin(wd * t))
    return (e0 + (rate0 - sigma * e0) * t) * math.exp(sigma * t)


def forecast_window(
    approach: Line, gate_ned: Vec3, gate_airspeed_mps: float, state: AircraftState,
    limits: WindowLimits, gains: VFGains, config: PredictConfig, memory: PredictorState,
) -> tuple[PredictorState, WindowForecast | None]:
    """The forecast at the gate ``gate_ned`` (G, on ``approach``, the F-G line) from the current
    state, and the updated memory. None when G is behind the aircraft or it is not moving
    towards G along the line (no time to go)."""
    t = state.time_s
    v_a = state.airspeed_mps
    rate = memory.airspeed_rate
    if memory.time_s is not None and t > memory.time_s:
        dt = t - memory.time_s
        raw = (v_a - memory.airspeed_mps) / dt
        rate += (1.0 - math.exp(-dt / config.rate_tau_s)) * (raw - rate)
    q_n, q_e, q_d = approach.direction
    qh = math.hypot(q_n, q_e)
    u_n, u_e = q_n / qh, q_e / qh
    p, r = state.position_ned, approach.origin
    along = (p[0] - r[0]) * u_n + (p[1] - r[1]) * u_e
    slope = -q_d / qh  # metres of climb per metre along (negative: descending)
    h_line = -r[2] + slope * along  # the glide line ends at h_G at G: bias to it = bias at G
    along_g = (gate_ned[0] - r[0]) * u_n + (gate_ned[1] - r[1]) * u_e
    v_along = state.velocity_ned[0] * u_n + state.velocity_ned[1] * u_e
    to_go = along_g - along
    if not (math.isfinite(to_go) and to_go > 0.0 and v_along > _MIN_ALONG_SPEED_MPS):
        return PredictorState(t, v_a, rate, None), None
    t_go = to_go / v_along
    e0 = -u_e * (p[0] - r[0]) + u_n * (p[1] - r[1])
    e_rate = -u_e * state.velocity_ned[0] + u_n * state.velocity_ned[1]
    lateral = lateral_at(e0, e_rate, t_go, v_along, v_a, gains, config.course_tau_s)
    h_rate = -state.velocity_ned[2] - slope * v_along
    t_x = min(t_go, config.horizon_s)
    height = (state.altitude_m - h_line) + h_rate * t_x
    airspeed = (v_a - gate_airspeed_mps) + rate * t_x
    wide = config.miss_limits(limits)
    passed = (abs(lateral) <= wide.lateral_m and abs(height) <= wide.height_m
              and abs(airspeed) <= wide.airspeed_mps)
    since = None if passed else (t if memory.miss_since_s is None else memory.miss_since_s)
    mem = PredictorState(t, v_a, rate, since)
    persistent = since is not None and t - since >= config.persist_s
    return mem, WindowForecast(WindowResult(lateral, height, airspeed, passed, wide), t_go,
                               persistent)


__all__ = ["PredictConfig", "PredictorState", "WindowForecast", "forecast_window", "lateral_at"]
