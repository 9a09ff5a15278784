"""The switches of the wind-aware features beyond the paper (issue #7), one frozen dataclass
the controller reads: every switch off is the paper's guidance (controller.py)."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from crosswind.guidance.geometry import GuidanceError, require_at_least
from crosswind.guidance.landing.predict import PredictConfig

BALK_ROLL_CAP_RAD = math.radians(15.0)
"""The height-grown balk limit stops here (the unstable-approach limit of the tuned set)."""


@dataclass(frozen=True, slots=True)
class WindFeatures:
    """The wind-aware features (beyond the paper), each OFF by default: with every switch off
    the controller behaves exactly as the paper's guidance.

    wind_radius: size R_min of eq. (12) with the valid wind estimate at planning time instead
        of the configured max wind. feedforward: curvature feed-forward on orbits and helices
        (feedforward.py) with the course-loop time constant course_tau_s.
        feasibility: once the wind reaches the airspeed, limit the course command to the
        feasible downwind cone shrunk by feasibility_buffer_mps (entry, circuit and go-around
        only: from E on the runway track is the only one; against the commanded airspeed; a
        valid wind that strong comes from the autopilot's WIND message, wind.py).
        place_for_wind: circuit side from the wind and a final long enough to settle
        (landing/placement.py). predict_window: from F on, go around early when the forecast
        at G misses the window widened by predict_margin (a fraction) for predict_persist_s
        (landing/predict.py). balk_roll_rad: balked landing,
        go around (climbing straight ahead first) when the roll exceeds this in the flare, or
        below the flare start height between G and the flare; 0 is off. The tips clear the
        runway to ~5 deg, and the differential-thrust roll loop needs seconds to level the
        wings.
        rollout_s: with the feed-forward, follow the next leg once a curved leg's exit onto a
        line is within rollout_s of ground speed: the bank takes that long to come off (roll
        loop), so a lead that stops at the tangent point carries the turn past the line.
        altitude_lead_s: command the height the line or helix has this many seconds of ground
        speed ahead (the autopilot's height loop lags a descending target); 0 is off.
        unstable_roll_rad: unstable approach, go around (as a balked landing) when the roll
        exceeds this on the short approach above the flare height, between G and the flare:
        in strong crosswind and turbulence the slow roll loop can start a growing bank
        oscillation there, which balk_roll_rad only catches metres above the runway; 0 is off.
        max_final_glide_rad: move F, E and D back until neither E-F nor F-G is steeper than
        this (landing/placement.py shallow_final): a final steeper than the idle glide keeps
        the throttle, and with it the differential thrust, at idle; 0 is off.
        glide_min_crosswind_mps: apply max_final_glide_rad only when the valid planning-time
        wind has at least this crosswind (|component across the runway|); without a valid
        estimate the spec's own final is flown. 0: whatever the wind. The shallower final
        makes the pattern ~50 s longer, which helps only where steering authority is short.
        max_crab_rad: raise the approach airspeeds of E, F and G at planning time so that the
        valid wind's crosswind needs no more crab than this (landing/placement.py
        crab_speeds); 0 is off.
        balk_roll_per_m: with balk_roll_rad, the balk limit grows by this (rad per metre of
        height above the runway) up to BALK_ROLL_CAP_RAD: the tips clear the runway to ~5 deg
        on the ground but to ~20 deg a metre up, and the flare starts 3-6 m up; 0 is the flat
        limit. Meant with range_landing (the height from the rangefinder): on a height
        estimate 1.5-2 m high it would allow the wider limit just above the runway.
        balk_slope_max_crosswind_mps: apply balk_roll_per_m only when the valid planning-time
        wind has less crosswind than this (|component across the runway|); with more, or
        without a valid estimate, the flat limit. 0: whatever the wind. The wider limit lands
        more in light wind at no cost in crashes, but from ~2 m/s of gusty crosswind the
        approaches it lets on balk later or touch down with a wing low (docs/campaigns.md,
        the counterfactual balk table).
        range_landing: after G (short approach and flare), take the height above the runway
        from the downward rangefinder when it has a valid return (AircraftState.
        range_height_m): the offset of the estimated height from it is filtered
        (RANGE_TAU_S) and removed from the flare and balk decisions and added to the height
        commands, which the autopilot flies on its own estimate (as ArduPlane's
        RNGFND_LANDING corrects its landing height). Assumes the ground under the short
        approach is level with the runway.
        trochoidal: draw the entry and go-around Dubins paths in the air mass of the valid
        planning-time wind (trochoid.py: constant-bank arcs sized for the airspeed, trochoids
        over the ground; after a balk, from the end of its climb-out); without a valid
        estimate, or when no wind-frame path reaches A, the ground path of section 4.1.
    """

    wind_radius: bool = False
    feedforward: bool = False
    course_tau_s: float = 1.0
    feasibility: bool = False
    feasibility_buffer_mps: float = 1.5
    place_for_wind: bool = False
    predict_window: bool = False
    predict_horizon_s: float = 5.0
    predict_persist_s: float = 2.0
    predict_margin: float = 0.2
    balk_roll_rad: float = 0.0
    balk_roll_per_m: float = 0.0
    balk_slope_max_crosswind_mps: float = 0.0
    rollout_s: float = 2.0
    altitude_lead_s: float = 0.0
    unstable_roll_rad: float = 0.0
    max_final_glide_rad: float = 0.0
    glide_min_crosswind_mps: float = 0.0
    max_crab_rad: float = 0.0
    range_landing: bool = False
    trochoidal: bool = False

    def __post_init__(self) -> None:
        for name in ("course_tau_s", "predict_horizon_s", "predict_persist_s"):
            require_at_least(f"WindFeatures.{name}", getattr(self, name), 0.0, strict=True)
        for name in ("feasibility_buffer_mps", "rollout_s", "altitude_lead_s",
                     "predict_margin", "glide_min_crosswind_mps", "balk_roll_per_m",
                     "balk_slope_max_crosswind_mps"):
            require_at_least(f"WindFeatures.{name}", getattr(self, name), 0.0)
        for name, top_deg in (("balk_roll_rad", 45.0), ("unstable_roll_rad", 45.0),
                              ("max_final_glide_rad", 30.0), ("max_crab_rad", 90.0)):
            r = getattr(self, name)
            if not (math.isfinite(r) and 0.0 <= r < math.radians(top_deg)):
                raise GuidanceError(f"WindFeatures.{name} must be within [0, {top_deg:g} deg), "
                                    f"got {r!r}")

    def balk_limit_rad(self, height_m: float) -> float:
        """The balk roll limit at ``height_m`` above the runway (balk_roll_per_m); 0 (no
        balk) while balk_roll_rad is off."""
        if not self.balk_roll_rad:
            return 0.0
        grown = self.balk_roll_rad + self.balk_roll_per_m * max(height_m, 0.0)
        return min(grown, max(self.balk_roll_rad, BALK_ROLL_CAP_RAD))

    def glide_applies(self, crosswind_mps: float | None) -> bool:
        """Whether the pattern is planned with the shallow final: max_final_glide_rad is on
        and, with glide_min_crosswind_mps, the valid planning-time estimate's crosswind
        ``crosswind_mps`` (None: no valid estimate) blows at least that hard."""
        if self.max_final_glide_rad <= 0.0:
            return False
        if self.glide_min_crosswind_mps <= 0.0:
            return True
        return crosswind_mps is not None and abs(crosswind_mps) >= self.glide_min_crosswind_mps

    def scheduled(self, crosswind_mps: float | None) -> WindFeatures:
        """The features a landing planned in ``crosswind_mps`` (the valid estimate's
        component across the runway; None: none valid) flies: these, with the balk slope
        dropped when balk_slope_max_crosswind_mps rules it out. The slope is meant only for
        light wind, so an unknown wind gets the flat limit."""
        xw = self.balk_slope_max_crosswind_mps
        if self.balk_roll_per_m <= 0.0 or xw <= 0.0:
            return self
        if crosswind_mps is not None and abs(crosswind_mps) < xw:
            return self
        return replace(self, balk_roll_per_m=0.0)

    @property
    def predict_config(self) -> PredictConfig:
        return PredictConfig(self.course_tau_s, self.predict_horizon_s, self.predict_persist_s,
                             margin=self.predict_margin)


def plan_summary(flown: WindFeatures, crosswind_mps: float | None, shallow_final: bool) -> str:
    """One line for the operator's log: the planning-time crosswind (``crosswind_mps`` towards
    the runway's right, None: no valid estimate) and what the wind-scheduled features ``flown``
    (already ``scheduled``) chose from it, so a landing's record says which limits it flew.
    Degrees and m/s: this is text for people."""
    parts = ["no valid wind estimate at planning" if crosswind_mps is None else
             f"planning crosswind {abs(crosswind_mps):.1f} m/s from the "
             f"{'left' if crosswind_mps >= 0.0 else 'right'}"]
    if flown.max_final_glide_rad > 0.0:
        parts.append(f"final no steeper than {math.degrees(flown.max_final_glide_rad):.1f} deg"
                     if shallow_final else "the configured final (glide limit not applied)")
    if flown.balk_roll_rad > 0.0:
        slope = (f"+ {math.degrees(flown.balk_roll_per_m):.1f} deg/m"
                 if flown.balk_roll_per_m > 0.0 else "flat")
        parts.append(f"balk limit {math.degrees(flown.balk_roll_rad):.1f} deg {slope}")
    if flown.trochoidal:
        parts.append("entry and go-around over the ground" if crosswind_mps is None else
                     "entry and go-around in the air mass")
    return ", ".join(parts)
