"""Height above the runway from a downward rangefinder after G (our addition; the paper flies
the estimated height all the way down).

The autopilot flies its altitude targets on its own height estimate (barometer and GPS), whose
error grows with the flight: the bundled plant's barometer drifts by ~0.8 m (Gauss-Markov,
300 s) and the GPS height by ~3 m, and campaign landings touched down without a flare with the
estimate 1.5-2 m above the truth (docs/campaigns.md, third and fourth rounds). With
``WindFeatures.range_landing`` the controller keeps the offset of the estimated height above
the rangefinder's, low-pass filtered over RANGE_TAU_S, from the window at G to touchdown; the
flare and balk decisions use the estimate minus the offset and the height commands above the
runway get the offset added, so the autopilot's own loop flies the corrected profile
(ArduPlane corrects its landing height the same way with RNGFND_LANDING); the runway target at
the flare's end stays the runway, the autopilot's cue to land (controller.step). The offset
starts at 0 and is filtered, so the command never steps when the return first appears; a
return with no believable offset (RANGE_MAX_OFFSET_M) is ignored, and without a return the
last offset is held.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from crosswind.guidance.landing.machine import LandingPhase
from crosswind.guidance.state import AircraftState

RANGE_PHASES = frozenset({LandingPhase.LAND_NO_RETURN, LandingPhase.SHORT_APPROACH,
                          LandingPhase.FLARING})
"""From the window at G to touchdown: where the correction applies."""

RANGE_TAU_S = 1.0
"""Time constant of the offset filter (s): the offset is the slow drift of the height estimate,
the range's own noise is centimetres; G is ~12 s of flight before the flare."""

RANGE_MAX_OFFSET_M = 6.0
"""An offset beyond this is not the estimate's error (a few metres at most) but an obstacle, a
ditch or a bad return: that sample is ignored."""


@dataclass(frozen=True, slots=True)
class HeightOffset:
    """offset_m: filtered estimated height minus rangefinder height (m; positive when the
    estimate reads high). time_s: the state time of the last sample taken (None before)."""

    offset_m: float = 0.0
    time_s: float | None = None


def update_offset(memory: HeightOffset, aircraft: AircraftState) -> HeightOffset:
    """``memory`` after one state: filtered towards the new return, held without one (no
    return, on the ground, an unbelievable offset)."""
    r = aircraft.range_height_m
    if r is None or aircraft.on_ground or not math.isfinite(r):
        return memory
    raw = aircraft.altitude_m - r
    if abs(raw) > RANGE_MAX_OFFSET_M:
        return memory
    if memory.time_s is None:
        a = 1.0 - math.exp(-0.1 / RANGE_TAU_S)  # the first sample counts as one 10 Hz step
    else:
        a = 1.0 - math.exp(-max(aircraft.time_s - memory.time_s, 0.0) / RANGE_TAU_S)
    return HeightOffset(memory.offset_m + a * (raw - memory.offset_m), aircraft.time_s)


def corrected(aircraft: AircraftState, memory: HeightOffset) -> AircraftState:
    """``aircraft`` with its height lowered by the offset: the height above the runway."""
    if memory.offset_m == 0.0:
        return aircraft
    n, e, d = aircraft.position_ned
    return replace(aircraft, position_ned=(n, e, d + memory.offset_m))
