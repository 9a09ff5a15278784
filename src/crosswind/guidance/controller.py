"""LandingController: aircraft state -> setpoints and landing events (design.md data flow).

Internally: the landing state machine (landing/machine.py), leg progression along a route
(entry or go-around Dubins legs, then the pattern legs; legs.leg_complete / leg_armed) and the
VF followers (follow.py). All logic is in the pure functions ``initial_state`` and ``step``;
the class only keeps the latest frozen ControllerState between calls. What does not change
during a landing (the planned pattern, gains, switched-on features) is planned once by
planning.make_config. No clock: time is ``AircraftState.time_s``. The same controller runs
in the simulator and in the daemon.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from crosswind.guidance.features import WindFeatures as WindFeatures
from crosswind.guidance.feedforward import altitude_lead, curvature_lead, feasible_course
from crosswind.guidance.follow import follow
from crosswind.guidance.geometry import HalfPlane, course_vector, unwrap_toward
from crosswind.guidance.landing.entry import entry_legs
from crosswind.guidance.landing.machine import (
    BALKABLE_PHASES,
    EventKind,
    LandingEvent,
    LandingPhase,
    MachineInputs,
    MachineState,
    WindowResult,
    check_window,
    transition,
)
from crosswind.guidance.landing.pattern import LandingPattern
from crosswind.guidance.landing.predict import PredictorState, forecast_window
from crosswind.guidance.landing.range_height import (
    RANGE_PHASES,
    HeightOffset,
    corrected,
    update_offset,
)
from crosswind.guidance.legs import Leg, leg_armed, leg_complete, seen_by
from crosswind.guidance.planning import DEFAULT_FLARE_BANK_RAD, ControllerConfig, make_config
from crosswind.guidance.primitives import Line
from crosswind.guidance.state import AircraftState, GuidanceCommand
from crosswind.guidance.trochoid import anchored, follow_in_air, wind_frame_entry_legs
from crosswind.guidance.wind import WindEstimate, usable

_FOLLOWED = frozenset({
    LandingPhase.ENTRY, LandingPhase.PATTERN, LandingPhase.APPROACH,
    LandingPhase.LAND_NO_RETURN, LandingPhase.SHORT_APPROACH, LandingPhase.GO_AROUND,
})


@dataclass(frozen=True, slots=True)
class Setpoints:
    """What the service sends to the autopilot, and the errors behind it (for logs).

    altitude_m: above the runway datum (the local origin's). throttle_idle: on the ground, ask
    for idle base throttle. crosstrack_m: positive right of the path; altitude_error_m:
    commanded minus actual height; airspeed_error_mps: commanded minus actual airspeed.
    """

    course_rad: float
    altitude_m: float
    airspeed_mps: float
    phase: LandingPhase
    throttle_idle: bool
    max_bank_rad: float
    crosstrack_m: float
    altitude_error_m: float
    airspeed_error_mps: float
    leg: str


@dataclass(frozen=True, slots=True)
class ControllerOutput:
    setpoints: Setpoints
    events: tuple[LandingEvent, ...]


@dataclass(frozen=True, slots=True)
class ControllerState:
    """Machine state plus route progress: route = start legs (entry or go-around) + pattern.

    route_start: how many start legs precede the pattern; leg_index: the active leg; armed:
    its exit-plane gate (Leg.arm_first); helix_memory: the helix follower's travelled angle;
    gate_window: the window result once G is crossed on this attempt; predictor: the window
    forecast's memory (WindFeatures.predict_window); height_offset: the rangefinder's height
    correction from G to touchdown (WindFeatures.range_landing; None elsewhere).
    """

    machine: MachineState
    route: tuple[Leg, ...]
    route_start: int
    leg_index: int = 0
    armed: bool = False
    helix_memory: float | None = None
    gate_window: WindowResult | None = None
    predictor: PredictorState = field(default_factory=PredictorState)
    height_offset: HeightOffset | None = None


BALK_CLIMB_OUT_M = 200.0
"""A balked landing flies this far straight ahead along the runway heading, climbing to A's
height at the airspeed it has (at least the touchdown airspeed), before it turns back to A: a
turn near the runway would put a wing tip on it, and asking a slow aircraft near the ground for
A's speed makes the height loop trade height for it first."""
BALK_LEG = "balk climb-out"


def _start_route(
    config: ControllerConfig, aircraft: AircraftState, prefix: str, balked: bool = False
) -> tuple[tuple[Leg, ...], int]:
    climb: tuple[Leg, ...] = ()
    if balked:
        a, rw = config.pattern.spec.wp("A"), config.pattern.spec.runway
        u = course_vector(rw.heading_rad)
        p0 = (aircraft.position_ned[0], aircraft.position_ned[1], -a.altitude_m)
        p1 = (p0[0] + BALK_CLIMB_OUT_M * u[0], p0[1] + BALK_CLIMB_OUT_M * u[1], p0[2])
        v = max(aircraft.airspeed_mps, config.pattern.spec.flare.touchdown_airspeed_mps)
        climb = (Leg(BALK_LEG, Line.through(p0, p1, v), HalfPlane(p1, u)),)
        aircraft = replace(aircraft, position_ned=p1, velocity_ned=(u[0] * v, u[1] * v, 0.0))
    join = prefix == "entry"
    # In the air mass when asked; after a climb-out, from its end (_advance anchors the air
    # mass when the aircraft gets there).
    entry = wind_frame_entry_legs(config.pattern, aircraft, config.air_wind,
                                  config.turn_radius_m, prefix=prefix, allow_direct_join=join)
    if entry is None:
        entry = entry_legs(config.pattern, aircraft, config.turn_radius_m, prefix=prefix,
                           allow_direct_join=join)
    start = climb + entry
    return start + config.pattern.legs, len(start)


def initial_state(config: ControllerConfig, aircraft: AircraftState) -> ControllerState:
    """ENTRY with a Dubins path from the aircraft's current pose to A."""
    route, n = _start_route(config, aircraft, "entry")
    return ControllerState(
        MachineState(LandingPhase.ENTRY, 1, config.pattern.spec.max_attempts, aircraft.time_s),
        route, n,
    )


def _advance(
    config: ControllerConfig, cs: ControllerState, aircraft: AircraftState
) -> ControllerState:
    """Switch legs past every exit the aircraft has crossed (the last leg is held); check the
    window when the leg ending at G completes."""
    idx, armed, memory, window = cs.leg_index, cs.armed, cs.helix_memory, cs.gate_window
    route, gate = cs.route, cs.route_start + config.pattern.gate_index
    mass = route[idx].air_mass
    if mass is not None and aircraft.time_s < mass.epoch_s:  # the clock went back (reboot)
        route = anchored(route, idx, aircraft.time_s)
    while idx < len(route) - 1:
        leg = route[idx]
        pos = seen_by(leg, aircraft).position_ned
        armed = leg_armed(leg, pos, armed)
        if not leg_complete(leg, pos, armed):
            break
        if idx == gate and window is None:
            window = _window(config, aircraft)
        idx, armed, memory = idx + 1, False, None
        if leg.air_mass is None:  # an air-mass path after a balk's climb-out starts now
            route = anchored(route, idx, aircraft.time_s)
    return replace(cs, route=route, leg_index=idx, armed=armed, helix_memory=memory,
                   gate_window=window)


def _window(config: ControllerConfig, aircraft: AircraftState) -> WindowResult:
    p = config.pattern
    g = p.spec.wp("G")
    approach = p.legs[p.gate_index].primitive
    assert isinstance(approach, Line)
    return check_window(approach, g.altitude_m, g.airspeed_mps, aircraft, p.spec.window)


def _forecast(
    config: ControllerConfig, cs: ControllerState, aircraft: AircraftState
) -> tuple[ControllerState, WindowResult | None]:
    """From F on (the approach F-G leg, before G is checked): update the forecast; the
    predicted window when its miss has persisted."""
    p = config.pattern
    on_final = (cs.machine.phase is LandingPhase.APPROACH and cs.gate_window is None
                and cs.leg_index == cs.route_start + p.gate_index)
    if not (config.features.predict_window and on_final):
        return (cs if cs.predictor == PredictorState() else replace(cs, predictor=PredictorState()),
                None)
    approach = p.legs[p.gate_index].primitive
    assert isinstance(approach, Line)
    g = p.spec.wp("G")
    memory, fc = forecast_window(approach, g.position_ned, g.airspeed_mps, aircraft,
                                 p.spec.window, config.gains, config.features.predict_config,
                                 cs.predictor)
    miss = fc.window if fc is not None and fc.persistent_miss else None
    return replace(cs, predictor=memory), miss


def _inputs(
    config: ControllerConfig, cs: ControllerState, aircraft: AircraftState,
    predicted_miss: WindowResult | None = None,
) -> MachineInputs:
    p, k = config.pattern, cs.route_start
    low = aircraft.altitude_m <= p.flare.start_altitude_m
    return MachineInputs(
        time_s=aircraft.time_s,
        route_start_done=cs.leg_index >= k,
        approach_started=cs.leg_index >= k + p.approach_index,
        gate_window=cs.gate_window,
        flare_reached=cs.leg_index >= k + p.flare_index or low,
        on_ground=aircraft.on_ground,
        ground_speed_mps=aircraft.ground_speed_mps,
        predicted_miss=predicted_miss,
        balk=_balk(config, cs, aircraft),
    )


def _balk(config: ControllerConfig, cs: ControllerState, aircraft: AircraftState) -> str | None:
    """Why the landing must be balked now (WindFeatures.balk_roll_rad, unstable_roll_rad), or
    None."""
    f = config.features
    if aircraft.on_ground or cs.machine.phase not in BALKABLE_PHASES:
        return None
    h = aircraft.altitude_m
    # In the flare at any height (it starts at I along the track, and an aircraft still high
    # there is no safer with a wing down); before it, below the flare height. Above that
    # height on the short approach the (wider) unstable-approach limit applies.
    flaring = cs.machine.phase is LandingPhase.FLARING
    if flaring or h <= config.pattern.flare.start_altitude_m:
        limit, where = f.balk_limit_rad(h), ""
    else:
        limit, where = f.unstable_roll_rad, " on the short approach"
    if not limit or abs(aircraft.roll_rad) <= limit:
        return None
    return (f"roll {math.degrees(aircraft.roll_rad):+.1f} deg beyond "
            f"{math.degrees(limit):.1f} deg{where} at {h:.1f} m")


def step(
    config: ControllerConfig, cs: ControllerState, aircraft: AircraftState,
    wind: WindEstimate | None = None,
) -> tuple[ControllerState, ControllerOutput]:
    """One guidance update: progress, transition, then the setpoints of the (new) phase.
    ``wind``: the current estimate, used by the switched-on features only when valid."""
    if cs.machine.phase not in (LandingPhase.HAND_BACK, LandingPhase.STOPPED):
        cs = _advance(config, cs, aircraft)
    cs, miss = _forecast(config, cs, aircraft)
    cs = _range(config, cs, aircraft)
    seen = aircraft if cs.height_offset is None else corrected(aircraft, cs.height_offset)
    machine, events = transition(cs.machine, _inputs(config, cs, seen, miss))
    cs = replace(cs, machine=machine)
    if cs.height_offset is not None and machine.phase not in RANGE_PHASES:
        cs, seen = replace(cs, height_offset=None), aircraft
    if machine.phase is LandingPhase.GO_AROUND and events:
        balked = events[0].kind is EventKind.BALKED_LANDING
        route, n = _start_route(config, aircraft, "go-around", balked)
        cs = replace(cs, route=route, route_start=n, leg_index=0, armed=False,
                     helix_memory=None, gate_window=None)
    elif events and events[0].phase_from is LandingPhase.GO_AROUND:
        cs = replace(cs, gate_window=None)
    cs, sp = _setpoints(config, cs, seen, usable(wind))
    if cs.height_offset is not None and not sp.throttle_idle and sp.altitude_m > 0.0:
        # The autopilot flies the target on its own estimate: shift it by the offset. Not the
        # runway itself (the flare's end, h_c = 0): that target is the autopilot's cue to land
        # (the plant's GUIDED flare holds a sink rate once the target is at the runway), and a
        # shifted 0 would be a hold a few centimetres up that its height loop dives at.
        sp = replace(sp, altitude_m=sp.altitude_m + cs.height_offset.offset_m)
    return cs, ControllerOutput(sp, events)


def _range(config: ControllerConfig, cs: ControllerState, aircraft: AircraftState
           ) -> ControllerState:
    """The rangefinder offset updated in RANGE_PHASES (started at 0 on entering them)."""
    if not config.features.range_landing or cs.machine.phase not in RANGE_PHASES:
        return cs
    return replace(cs, height_offset=update_offset(cs.height_offset or HeightOffset(), aircraft))


def _shaped(
    config: ControllerConfig, leg: Leg, aircraft: AircraftState, cmd: GuidanceCommand,
    wind: WindEstimate | None, before_g: bool, to_final: bool,
) -> GuidanceCommand:
    """The follower's command with the switched-on course and height corrections
    (feedforward.py); ``to_final``: before the approach (entry, circuit, go-around)."""
    f = config.features
    course = cmd.course_rad
    if f.feedforward:
        course += curvature_lead(leg.primitive, aircraft, config.gains, wind, f.course_tau_s)
    # Only on the way to the final (entry, circuit, go-around), not from E on nor on a balk's
    # climb-out: there the runway track is the only one, and a wind the aircraft cannot crab
    # against is the window's or the balk's to answer, not a turn off the centreline. Against
    # the commanded airspeed, not the measured one: a gust that drops the airspeed below the
    # wind for a moment must not flip the command to the cone's edge (the campaigns' finals
    # at 7-8 m/s did exactly that once the autopilot's strong wind counted as valid).
    if f.feasibility and to_final and leg.name != BALK_LEG:
        course = feasible_course(course, aircraft.course_rad, cmd.airspeed_mps, wind,
                                 f.feasibility_buffer_mps)
    lead_m = 0.0
    # Only up to G: past it the glide to the flare is the paper's (a lower short approach
    # meets the flare with more sink and lands nose-down).
    if f.altitude_lead_s > 0.0 and before_g:
        lead_m = altitude_lead(leg.primitive, aircraft.ground_speed_mps, f.altitude_lead_s)
    if course == cmd.course_rad and lead_m == 0.0:
        return cmd
    return replace(cmd, course_rad=course, altitude_m=cmd.altitude_m + lead_m,
                   altitude_error_m=cmd.altitude_error_m + lead_m)


def _followed_leg(config: ControllerConfig, cs: ControllerState, aircraft: AircraftState) -> Leg:
    """The current leg, or with the feed-forward on the next one when it is a line whose start
    the aircraft reaches within ``rollout_s`` (WindFeatures): turn anticipation."""
    leg = cs.route[cs.leg_index]
    f = config.features
    if not f.feedforward or f.rollout_s == 0.0 or cs.leg_index + 1 >= len(cs.route):
        return leg
    nxt = cs.route[cs.leg_index + 1]
    if (isinstance(leg.primitive, Line) or not isinstance(nxt.primitive, Line)
            or leg.exit_plane is None or not cs.armed or leg.air_mass is not None):
        return leg
    remaining = -leg.exit_plane.signed_distance(aircraft.position_ned)
    return nxt if 0.0 <= remaining < aircraft.ground_speed_mps * f.rollout_s else leg


def _setpoints(
    config: ControllerConfig, cs: ControllerState, aircraft: AircraftState,
    wind: WindEstimate | None = None,
) -> tuple[ControllerState, Setpoints]:
    phase = cs.machine.phase
    p = config.pattern
    leg = cs.route[cs.leg_index]
    if phase in _FOLLOWED:
        leg = _followed_leg(config, cs, aircraft)
        current = leg is cs.route[cs.leg_index]
        if leg.air_mass is not None:  # an entry / go-around leg drawn in the air mass
            f = config.features
            cmd, memory = follow_in_air(leg, aircraft, config.gains,
                                        f.course_tau_s if f.feedforward else None), None
        else:
            cmd, memory = follow(leg.primitive, aircraft, config.gains,
                                 cs.helix_memory if current else None)
            cmd = _shaped(config, leg, aircraft, cmd, wind,
                          cs.leg_index <= cs.route_start + config.pattern.gate_index,
                          cs.leg_index < cs.route_start + config.pattern.approach_index)
        memory = memory if current else cs.helix_memory
        # A balked landing keeps the wings level (the flare's bank limit) until it is back
        # above the flare height: a bank near the runway puts a tip on it.
        low_balk = (leg.name == BALK_LEG and aircraft.altitude_m <= p.flare.start_altitude_m)
        bank = config.flare_max_bank_rad if low_balk else config.max_bank_rad
        return replace(cs, helix_memory=memory), Setpoints(
            cmd.course_rad, cmd.altitude_m, cmd.airspeed_mps, phase, False, bank,
            cmd.crosstrack_error_m, cmd.altitude_error_m,
            cmd.airspeed_mps - aircraft.airspeed_mps, leg.name)
    if phase is LandingPhase.FLARING:
        # Lateral: keep following the runway line; vertical: the flare curve (flare.py).
        # No shaping here: the flare follows the runway line (no curvature to feed forward),
        # and steering off the runway towards a feasible bearing at flare height is worse
        # than a crab the aircraft cannot hold.
        cmd, _ = follow(leg.primitive, aircraft, config.gains, None)
        h_c = p.flare.altitude_at(p.flare.distance_past_start(aircraft.position_ned))
        v_c = p.spec.flare.touchdown_airspeed_mps
        return cs, Setpoints(cmd.course_rad, h_c, v_c, phase, False, config.flare_max_bank_rad,
                             cmd.crosstrack_error_m, h_c - aircraft.altitude_m,
                             v_c - aircraft.airspeed_mps, leg.name)
    rw = p.spec.runway
    if phase is LandingPhase.HAND_BACK:
        # Hold the current course and climb to A's height at A's speed until the operator or
        # the autopilot takes over.
        a = p.spec.wp("A")
        return cs, Setpoints(aircraft.course_rad, a.altitude_m, a.airspeed_mps, phase, False,
                             config.max_bank_rad, 0.0, a.altitude_m - aircraft.altitude_m,
                             a.airspeed_mps - aircraft.airspeed_mps, "hand back")
    # TAXI / STOPPED: idle throttle, differential throttle holds the runway heading.
    course = unwrap_toward(rw.heading_rad, aircraft.heading_rad)
    v_c = p.spec.wp("J").airspeed_mps if phase is LandingPhase.TAXI else 0.0
    return cs, Setpoints(course, 0.0, v_c, phase, True, config.flare_max_bank_rad,
                         rw.right_m(aircraft.position_ned), -aircraft.altitude_m,
                         v_c - aircraft.ground_speed_mps, "taxi")


class LandingController:
    """Stateful wrapper over ``initial_state`` / ``step``: ``update(state) -> ControllerOutput``.

    ``config`` is the planned landing (planning.make_config); the first update plans the entry
    from the aircraft's pose. Deterministic: the same states in give the same setpoints and
    events out.
    """

    def __init__(self, config: ControllerConfig) -> None:
        self.config = config
        self._state: ControllerState | None = None

    @property
    def pattern(self) -> LandingPattern:
        return self.config.pattern

    @property
    def state(self) -> ControllerState | None:
        """The latest controller state (None before the first update)."""
        return self._state

    @property
    def phase(self) -> LandingPhase:
        return LandingPhase.ENTRY if self._state is None else self._state.machine.phase

    def update(self, state: AircraftState, wind: WindEstimate | None = None) -> ControllerOutput:
        """One step; ``wind`` is the current estimate (see ``step``)."""
        if self._state is None:
            self._state = initial_state(self.config, state)
        self._state, out = step(self.config, self._state, state, wind)
        return out


__all__ = [
    "DEFAULT_FLARE_BANK_RAD",
    "ControllerConfig",
    "ControllerOutput",
    "ControllerState",
    "LandingController",
    "Setpoints",
    "WindFeatures",
    "initial_state",
    "make_config",
    "step",
]
