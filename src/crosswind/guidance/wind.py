"""Wind knowledge for the guidance: an estimate with a validity flag, and a pure estimator.

The wind triangle (NED, horizontal): ground velocity = air velocity + wind, with the air
velocity V_a (cos psi, sin psi) along the heading psi (no sideslip). One measurement of the wind
is therefore ``v_ground - V_a (cos psi, sin psi)``; the estimator low-pass filters it (first
order, time constant ``time_constant_s``) and says when the result can be trusted:

- enough samples since the last reset (a track gap or the ground resets it);
- observability: an airspeed scale error (IAS for TAS, a calibration) maps entirely onto the
  wind component along a constant heading, so the estimate is trusted once the headings flown
  are spread (circular spread of the filtered heading vector >= ``min_heading_spread_rad``), or,
  on a straight leg, once the measurements agree with the filtered value (RMS innovation below
  ``max_innovation_mps``: a steady wind and a consistent airspeed);
- magnitude below the airspeed: a wind at or above it would make the aircraft fly backwards
  along some course, which from this estimator (ground velocity minus airspeed along the
  heading) is far more likely a failed airspeed sensor than the truth.

The autopilot's wind is another matter: ArduPilot's EKF gates the airspeed it fuses on its
innovations and estimates the wind as a state, so a wind at or above the airspeed from it is a
strong wind, the very case the bearing feasibility (feedforward.py) exists for. It is trusted
up to AUTOPILOT_WIND_MAX_RATIO times the airspeed; only beyond that is it taken as lost.

The autopilot's own wind (ArduPilot's WIND message, from its EKF) is preferred when present
(``select_wind``). The service hands both in; no I/O here. Guidance never steers on an
estimate whose ``valid`` is False.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from enum import Enum

from crosswind.guidance.geometry import GuidanceError
from crosswind.guidance.state import AircraftState


class WindSource(Enum):
    NONE = "none"
    AUTOPILOT = "autopilot"
    ESTIMATOR = "estimator"


@dataclass(frozen=True, slots=True)
class WindEstimate:
    """The horizontal wind the air mass moves WITH (NED, m/s: north_mps > 0 blows northwards)."""

    north_mps: float
    east_mps: float
    valid: bool
    source: WindSource

    def __post_init__(self) -> None:
        for name in ("north_mps", "east_mps"):
            v = getattr(self, name)
            if not math.isfinite(v):
                raise GuidanceError(f"WindEstimate.{name} must be finite, got {v!r}")

    @property
    def speed_mps(self) -> float:
        return math.hypot(self.north_mps, self.east_mps)

    @property
    def vector(self) -> tuple[float, float]:
        return (self.north_mps, self.east_mps)


NO_WIND = WindEstimate(0.0, 0.0, False, WindSource.NONE)
"""Nothing known: every wind-aware feature falls back to its wind-free behaviour."""


def usable(wind: WindEstimate | None) -> WindEstimate | None:
    """``wind`` when it may be steered on (valid), else None."""
    return wind if wind is not None and wind.valid else None


@dataclass(frozen=True, slots=True)
class WindFilterConfig:
    """Estimator tunables (see the module docstring for the validity rules)."""

    time_constant_s: float = 10.0
    min_samples: int = 50
    min_heading_spread_rad: float = math.radians(30.0)
    max_innovation_mps: float = 1.0
    max_gap_s: float = 2.0
    min_airspeed_mps: float = 3.0

    def __post_init__(self) -> None:
        for name in ("time_constant_s", "min_heading_spread_rad", "max_innovation_mps",
                     "max_gap_s", "min_airspeed_mps"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise GuidanceError(f"WindFilterConfig.{name} must be a finite number > 0, "
                                    f"got {v!r}")
        if self.min_samples < 1:
            raise GuidanceError(f"WindFilterConfig.min_samples must be >= 1, got "
                                f"{self.min_samples!r}")


@dataclass(frozen=True, slots=True)
class WindFilterState:
    """Filtered wind, filtered heading unit vector, filtered squared innovation, bookkeeping."""

    north_mps: float = 0.0
    east_mps: float = 0.0
    heading_cos: float = 0.0
    heading_sin: float = 0.0
    innovation_sq: float = 0.0
    samples: int = 0
    time_s: float | None = None
    airspeed_mps: float = 0.0


def update_wind(
    config: WindFilterConfig, fs: WindFilterState, state: AircraftState
) -> WindFilterState:
    """Fold one aircraft state into the filter. On the ground, below ``min_airspeed_mps``, or
    after a gap (or a clock going back) the filter restarts: those samples say nothing of the
    wind aloft."""
    t = state.time_s
    v_a = state.airspeed_mps
    if state.on_ground or not v_a >= config.min_airspeed_mps:
        return WindFilterState()
    fresh = fs.time_s is None or not 0.0 < t - fs.time_s <= config.max_gap_s or fs.samples == 0
    c, s = math.cos(state.heading_rad), math.sin(state.heading_rad)
    w_n = state.velocity_ned[0] - v_a * c
    w_e = state.velocity_ned[1] - v_a * s
    if fresh:
        return WindFilterState(w_n, w_e, c, s, 0.0, 1, t, v_a)
    assert fs.time_s is not None
    dt = t - fs.time_s
    # First-order low-pass, exact for a step held over dt: alpha = 1 - exp(-dt / T).
    alpha = 1.0 - math.exp(-dt / config.time_constant_s)
    innov_sq = (w_n - fs.north_mps) ** 2 + (w_e - fs.east_mps) ** 2
    return WindFilterState(
        fs.north_mps + alpha * (w_n - fs.north_mps),
        fs.east_mps + alpha * (w_e - fs.east_mps),
        fs.heading_cos + alpha * (c - fs.heading_cos),
        fs.heading_sin + alpha * (s - fs.heading_sin),
        fs.innovation_sq + alpha * (innov_sq - fs.innovation_sq),
        fs.samples + 1,
        t,
        fs.airspeed_mps + alpha * (v_a - fs.airspeed_mps),
    )


def heading_spread_rad(fs: WindFilterState) -> float:
    """Circular standard deviation sqrt(-2 ln R) of the filtered heading vector (R its length):
    0 for one constant heading, growing as the headings flown spread (inf for a full circle)."""
    r = math.hypot(fs.heading_cos, fs.heading_sin)
    if r <= 0.0:
        return math.inf
    return math.sqrt(max(0.0, -2.0 * math.log(min(r, 1.0))))


def wind_estimate(config: WindFilterConfig, fs: WindFilterState) -> WindEstimate:
    """The filter's estimate with its validity flag (module docstring)."""
    if fs.samples == 0:
        return replace(NO_WIND, source=WindSource.ESTIMATOR)
    enough = fs.samples >= config.min_samples
    observable = (heading_spread_rad(fs) >= config.min_heading_spread_rad
                  or math.sqrt(fs.innovation_sq) <= config.max_innovation_mps)
    below_airspeed = math.hypot(fs.north_mps, fs.east_mps) < fs.airspeed_mps
    return WindEstimate(fs.north_mps, fs.east_mps, enough and observable and below_airspeed,
                        WindSource.ESTIMATOR)


AUTOPILOT_WIND_MAX_RATIO = 2.0
"""The autopilot's wind is invalid from this many times the airspeed on: the aircraft would be
blown backwards at the airspeed or more, within 30 deg of downwind at best; an estimator
saying so has lost the airspeed, not found the wind."""


def autopilot_wind(
    wind_ned: tuple[float, float, float] | None, airspeed_mps: float | None
) -> WindEstimate | None:
    """The autopilot's wind (NED vector the air moves with) as an estimate; None when absent.
    Valid while flying (airspeed > 0) and below AUTOPILOT_WIND_MAX_RATIO x the airspeed: at
    or above the airspeed it is the strong wind the bearing feasibility is for (before, the
    estimator's below-the-airspeed rule here left that feature nothing to act on)."""
    if wind_ned is None:
        return None
    n, e = float(wind_ned[0]), float(wind_ned[1])
    if not (math.isfinite(n) and math.isfinite(e)):
        return None
    ok = (airspeed_mps is not None and airspeed_mps > 0.0
          and math.hypot(n, e) < AUTOPILOT_WIND_MAX_RATIO * airspeed_mps)
    return WindEstimate(n, e, ok, WindSource.AUTOPILOT)


def select_wind(autopilot: WindEstimate | None, estimated: WindEstimate | None) -> WindEstimate:
    """Prefer the autopilot's valid wind, then our valid estimate, else NO_WIND."""
    for w in (autopilot, estimated):
        if w is not None and w.valid:
            return w
    return NO_WIND


class WindTracker:
    """Stateful convenience over the pure functions for the service loop: fold every accepted
    state in (so the estimate has its samples before a landing is engaged), remember the
    autopilot's latest wind, and select on demand."""

    def __init__(self, config: WindFilterConfig | None = None) -> None:
        self.config = config or WindFilterConfig()
        self.filter = WindFilterState()
        self.autopilot: WindEstimate | None = None

    def update(
        self, state: AircraftState, autopilot_wind_ned: tuple[float, float, float] | None = None
    ) -> None:
        self.filter = update_wind(self.config, self.filter, state)
        self.autopilot = autopilot_wind(autopilot_wind_ned, state.airspeed_mps)

    @property
    def estimated(self) -> WindEstimate:
        return wind_estimate(self.config, self.filter)

    def current(self, *, use_autopilot: bool = True) -> WindEstimate:
        """``select_wind`` of the autopilot's wind (unless ``use_autopilot`` is False) and ours."""
        return select_wind(self.autopilot if use_autopilot else None, self.estimated)


__all__ = [
    "NO_WIND",
    "WindEstimate",
    "WindFilterConfig",
    "WindFilterState",
    "WindSource",
    "WindTracker",
    "autopilot_wind",
    "heading_spread_rad",
    "select_wind",
    "update_wind",
    "usable",
    "wind_estimate",
]
