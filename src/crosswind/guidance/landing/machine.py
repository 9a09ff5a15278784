"""The landing state machine (section 4.2): one Enum of phases and ONE transition function.

ENTRY -> PATTERN -> APPROACH -> (window at G) LAND_NO_RETURN -> SHORT_APPROACH -> FLARING ->
TAXI -> STOPPED; a missed window -> GO_AROUND -> PATTERN (attempt + 1), and a missed window on
the last allowed attempt -> HAND_BACK (ask the operator / autopilot for a safe hand-back).
Beyond the paper (its G is a point of no return): a balked landing, wings not level near the
runway (``balk``, off unless the controller's feature is on), goes around from SHORT_APPROACH
or FLARING the same way, because a wing tip on the runway is worse than a second attempt.

The inputs are levels, not edges (e.g. "the entry legs are done"), computed by the controller
from its leg progression, so a transition that is not taken in one update is taken in the
next. One transition at most per call: every phase, LAND_NO_RETURN included, is visible for
at least one update.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

from crosswind.guidance.landing.spec import WindowLimits
from crosswind.guidance.primitives import Line
from crosswind.guidance.state import AircraftState

STOP_SPEED_MPS = 0.5
"""Ground speed below which the taxiing aircraft counts as stopped."""


class LandingPhase(Enum):
    ENTRY = "entry"
    PATTERN = "pattern"
    APPROACH = "approach"
    LAND_NO_RETURN = "land_no_return"
    SHORT_APPROACH = "short_approach"
    FLARING = "flaring"
    TAXI = "taxi"
    STOPPED = "stopped"
    GO_AROUND = "go_around"
    HAND_BACK = "hand_back"


TERMINAL_PHASES = frozenset({LandingPhase.STOPPED, LandingPhase.HAND_BACK})
BALKABLE_PHASES = frozenset({LandingPhase.SHORT_APPROACH, LandingPhase.FLARING})
"""Between G and touchdown: where a balked landing (MachineInputs.balk) goes around."""


class EventKind(Enum):
    ENTRY_COMPLETE = "entry_complete"
    APPROACH_STARTED = "approach_started"
    WINDOW_PASSED = "window_passed"
    WINDOW_FAILED = "window_failed"
    WINDOW_PREDICTED_MISS = "window_predicted_miss"
    BALKED_LANDING = "balked_landing"
    SHORT_APPROACH = "short_approach"
    FLARE = "flare"
    TOUCHDOWN = "touchdown"
    STOPPED = "stopped"
    GO_AROUND_COMPLETE = "go_around_complete"
    HAND_BACK = "hand_back"


@dataclass(frozen=True, slots=True)
class WindowResult:
    """The landing window at G: the three biases (signed), the decision and the limits used.

    lateral_m: positive right of the approach line; height_m: positive above h_G;
    airspeed_mps: positive faster than G's airspeed.
    """

    lateral_m: float
    height_m: float
    airspeed_mps: float
    passed: bool
    limits: WindowLimits

    def failures(self) -> tuple[str, ...]:
        """Which of the three limits are exceeded, e.g. ("lateral 8.0 m > 6.0 m",)."""
        out = []
        for name, v, lim, unit in (("lateral", self.lateral_m, self.limits.lateral_m, "m"),
                                   ("height", self.height_m, self.limits.height_m, "m"),
                                   ("airspeed", self.airspeed_mps, self.limits.airspeed_mps,
                                    "m/s")):
            if not abs(v) <= lim:
                out.append(f"{name} {abs(v):.1f} {unit} > {lim:.1f} {unit}")
        return tuple(out)


def check_window(
    approach: Line, gate_altitude_m: float, gate_airspeed_mps: float, state: AircraftState,
    limits: WindowLimits,
) -> WindowResult:
    """The window check at G: |lateral| <= limits.lateral_m, |height| <= limits.height_m,
    |airspeed| <= limits.airspeed_mps (paper section 2; 6 m, 4 m, 3 m/s by default)."""
    chi = approach.course_rad
    p, r = state.position_ned, approach.origin
    lateral = -math.sin(chi) * (p[0] - r[0]) + math.cos(chi) * (p[1] - r[1])
    height = state.altitude_m - gate_altitude_m
    dv = state.airspeed_mps - gate_airspeed_mps
    passed = (abs(lateral) <= limits.lateral_m and abs(height) <= limits.height_m
              and abs(dv) <= limits.airspeed_mps)
    return WindowResult(lateral, height, dv, passed, limits)


@dataclass(frozen=True, slots=True)
class LandingEvent:
    """A phase change with its reason (and the window result at G, when there is one)."""

    kind: EventKind
    phase_from: LandingPhase
    phase_to: LandingPhase
    reason: str
    time_s: float
    window: WindowResult | None = None


@dataclass(frozen=True, slots=True)
class MachineState:
    """Phase, the current landing attempt (1-based), the allowed attempts, and since when."""

    phase: LandingPhase = LandingPhase.ENTRY
    attempt: int = 1
    max_attempts: int = 3
    phase_since_s: float = 0.0


@dataclass(frozen=True, slots=True)
class MachineInputs:
    """What the controller observed at ``time_s`` (levels, see the module docstring).

    route_start_done: the entry (or go-around) legs are flown: the aircraft is at A.
    approach_started: the leg after E is active. gate_window: the window result once G's
    half-plane has been crossed on this attempt (None before). flare_reached: the flare start
    (I) is crossed or the aircraft is at or below the flare height. predicted_miss: from F on,
    the window forecast at G (landing/predict.py) has missed for long enough to go around now
    (None: no forecast, or it passes; the controller leaves it None when the feature is off).
    balk: why the landing must be balked now (e.g. "roll 6.2 deg > 4.0 deg at 1.3 m"), or None.
    """

    time_s: float
    route_start_done: bool = False
    approach_started: bool = False
    gate_window: WindowResult | None = None
    flare_reached: bool = False
    on_ground: bool = False
    ground_speed_mps: float = math.inf
    predicted_miss: WindowResult | None = None
    balk: str | None = None


def _to(
    s: MachineState, phase: LandingPhase, kind: EventKind, reason: str, t: float,
    window: WindowResult | None = None, attempt: int | None = None,
) -> tuple[MachineState, tuple[LandingEvent, ...]]:
    new = MachineState(phase, s.attempt if attempt is None else attempt, s.max_attempts, t)
    return new, (LandingEvent(kind, s.phase, phase, reason, t, window),)


def _abort(
    s: MachineState, t: float, kind: EventKind, cause: str, *, how: str = "",
    early: bool = False, window: WindowResult | None = None,
) -> tuple[MachineState, tuple[LandingEvent, ...]]:
    """Go around to A for ``cause`` (event ``kind``), or hand back on the last attempt."""
    when = " early" if early else ""
    if s.attempt >= s.max_attempts:
        return _to(s, LandingPhase.HAND_BACK, EventKind.HAND_BACK,
                   f"{cause} on attempt {s.attempt} of {s.max_attempts}: {how}hand back{when}",
                   t, window)
    return _to(s, LandingPhase.GO_AROUND, kind, f"{cause}: {how}go around{when} to A", t, window)


def transition(
    s: MachineState, i: MachineInputs
) -> tuple[MachineState, tuple[LandingEvent, ...]]:
    """The one transition function: the next machine state and the events of this step."""
    P, t = LandingPhase, i.time_s
    if s.phase is P.ENTRY and i.route_start_done:
        return _to(s, P.PATTERN, EventKind.ENTRY_COMPLETE, "entry path flown: at A", t)
    if s.phase is P.GO_AROUND and i.route_start_done:
        return _to(s, P.PATTERN, EventKind.GO_AROUND_COMPLETE,
                   f"back at A: attempt {s.attempt + 1} of {s.max_attempts}", t,
                   attempt=s.attempt + 1)
    if s.phase is P.PATTERN and i.approach_started:
        return _to(s, P.APPROACH, EventKind.APPROACH_STARTED, "past E: approach", t)
    if s.phase is P.APPROACH and i.gate_window is not None:
        w = i.gate_window
        if w.passed:
            return _to(s, P.LAND_NO_RETURN, EventKind.WINDOW_PASSED,
                       f"window met at G (lateral {w.lateral_m:+.1f} m, height "
                       f"{w.height_m:+.1f} m, airspeed {w.airspeed_mps:+.1f} m/s)", t, w)
        return _abort(s, t, EventKind.WINDOW_FAILED,
                      f"window missed at G ({', '.join(w.failures())})", window=w)
    if s.phase is P.APPROACH and i.predicted_miss is not None:
        # The forecast is not the window: it goes in the reason, never in ``window`` (which
        # reports what was measured at G).
        why = ", ".join(i.predicted_miss.failures())
        return _abort(s, t, EventKind.WINDOW_PREDICTED_MISS,
                      f"window predicted to be missed at G ({why})", early=True)
    if s.phase is P.LAND_NO_RETURN:
        return _to(s, P.SHORT_APPROACH, EventKind.SHORT_APPROACH, "committed: short approach", t)
    if s.phase in (P.SHORT_APPROACH, P.FLARING) and i.on_ground:
        return _to(s, P.TAXI, EventKind.TOUCHDOWN, "on the ground: idle throttle, taxi", t)
    if s.phase in BALKABLE_PHASES and i.balk is not None:
        return _abort(s, t, EventKind.BALKED_LANDING, f"balked landing ({i.balk})",
                      how="climb straight ahead, ")
    if s.phase is P.SHORT_APPROACH and i.flare_reached:
        return _to(s, P.FLARING, EventKind.FLARE, "flare height and speed reached", t)
    if s.phase is P.TAXI and i.ground_speed_mps < STOP_SPEED_MPS:
        return _to(s, P.STOPPED, EventKind.STOPPED,
                   f"ground speed {i.ground_speed_mps:.2f} m/s < {STOP_SPEED_MPS} m/s", t)
    return s, ()
