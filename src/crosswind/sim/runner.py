"""The in-process closed loop: plant (crosswind_sitl) + the daemon's controller and encoder.

"One controller, two transports" (design.md): this runner builds the LandingController from the
daemon's parameter schema (param_schema defaults, CW_PAT_MODE from the scenario), encodes its
setpoints with the daemon's SetpointEncoder and hands each CommandRequest to the plant
autopilot's GUIDED handler as the MAVLink endpoint would a COMMAND_INT (x = y = 0, z the
altitude). The only differences from the daemon are the transport: no quantisation of
GLOBAL_POSITION_INT, no link latency, and the encoder's keep-alive in simulated seconds.

Guidance runs every 1 / telemetry_rate_hz of simulated time on the first physics step at or
after its due time, as the endpoint's stream schedule sends GLOBAL_POSITION_INT.
"""

from __future__ import annotations

import copy
import math
import struct
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from crosswind.guidance.controller import LandingController
from crosswind.guidance.landing.machine import TERMINAL_PHASES, LandingEvent, LandingPhase
from crosswind.guidance.landing.pattern import LandingPattern
from crosswind.guidance.state import AircraftState, height_from_range
from crosswind.guidance.wind import WindEstimate, WindTracker
from crosswind.service import param_schema as ps
from crosswind.service.config import PolicyConfig
from crosswind.service.landing_source import LoadedLanding, load_landing
from crosswind.service.setpoints import (
    AltitudeFrame,
    CommandRequest,
    SetpointEncoder,
)
from crosswind.sim.scenario import Scenario, ScenarioError, adapt_spec
from crosswind_sitl.simulator import SimConfig, Simulator, load_documents, merge_overrides

GUIDED = 15
MAV_RESULT_ACCEPTED = 0

FloatArray = npt.NDArray[np.float64]

SERIES = (
    "t",
    "truth_n", "truth_e", "truth_h", "truth_vd", "truth_airspeed", "truth_roll", "truth_course",
    "est_n", "est_e", "est_h", "est_vd", "est_airspeed", "est_roll", "est_course",
    "cmd_course", "cmd_alt", "cmd_airspeed", "thr_left", "thr_right", "on_ground",
)
"""The numeric columns of a flight record, one row per guidance update (truth_* may be NaN
when the transport does not carry them, e.g. SIMSTATE has no altitude). Angles in radians,
heights above the runway, on_ground 0/1 (truth when known, else the estimate)."""


@dataclass
class Flight:
    """A flown scenario: the time series, the controller's events and how the run ended.

    ``series`` holds the SERIES columns (numpy float arrays of equal length); ``phase`` and
    ``leg`` the controller's phase value and leg name per row ("" before engagement).
    """

    name: str
    pattern: LandingPattern
    diff_thr_max: float
    series: dict[str, FloatArray]
    phase: list[str]
    leg: list[str]
    events: list[LandingEvent] = field(default_factory=list)
    end_reason: str = ""
    crash_reason: str | None = None
    commands_sent: int = 0
    commands_refused: int | None = 0  # None: not observable (over MAVLink)
    engaged_at_s: float = 0.0
    wall_s: float = 0.0
    transport: str = "in-process"

    def __post_init__(self) -> None:
        lengths = {len(v) for v in self.series.values()} | {len(self.phase), len(self.leg)}
        if len(lengths) > 1:
            raise ValueError(f"flight record columns differ in length: {sorted(lengths)}")
        missing = [k for k in SERIES if k not in self.series]
        if missing:
            raise ValueError(f"flight record: missing columns {missing}")

    def __getitem__(self, key: str) -> FloatArray:
        return self.series[key]

    def __len__(self) -> int:
        return len(self.phase)


# --- set-up (shared with the demo) --------------------------------------------------------------


def prepare_landing(scenario: Scenario) -> LoadedLanding:
    """The daemon's landing source, moved to the scenario's site (scenario.Site)."""
    from crosswind.guidance.geometry import GuidanceError
    from crosswind.service.geodesy import LocalFrame
    from crosswind.service.landing_config import load_aircraft_limits
    from crosswind.service.landing_source import LandingFileError

    try:  # the scenario's aircraft: file first, so that its error is not put on landing:
        load_aircraft_limits(scenario.aircraft_file)
    except LandingFileError as exc:
        raise ScenarioError(f"{scenario.source}: aircraft: {exc}") from None
    try:
        loaded = load_landing(scenario.landing_file, scenario.aircraft_file)
        spec = adapt_spec(loaded.spec, scenario.site)
    except (LandingFileError, GuidanceError) as exc:
        raise ScenarioError(f"{scenario.source}: landing: {exc}") from None
    frame = LocalFrame(loaded.frame.lat_deg, loaded.frame.lon_deg, spec.runway_alt_amsl_m)
    return LoadedLanding(spec, loaded.limits, frame)


def parameter_values(scenario: Scenario, landing: LoadedLanding) -> dict[str, float]:
    """The daemon's parameter defaults, the scenario's ``parameters`` over them (each within
    its schema range) and CW_PAT_MODE from the scenario's mode."""
    try:
        specs = {s.name: s for s in ps.build_specs(landing.spec, landing.limits, PolicyConfig())}
    except ValueError as exc:  # a file value outside its parameter's range
        raise ScenarioError(f"{scenario.source}: landing: {exc}") from None
    values = ps.defaults(list(specs.values()))
    for name, value in scenario.parameters.items():
        spec = specs.get(name)
        if spec is None:
            raise ScenarioError(f"{scenario.source}: parameters.{name}: {value!r}: unknown "
                                f"parameter (known: {', '.join(sorted(specs))})")
        if not spec.min <= value <= spec.max:
            raise ScenarioError(f"{scenario.source}: parameters.{name}: {value!r}: must be "
                                f"within [{spec.min:g}, {spec.max:g}] {spec.unit}")
        values[name] = float(value)
    values["CW_PAT_MODE"] = float(ps.PATTERN_MODES.index(scenario.mode))
    return values


def make_controller(values: dict[str, float], landing: LoadedLanding,
                    wind: WindEstimate | None = None) -> LandingController:
    """Exactly the daemon's Daemon._start_landing construction (param_schema's builder)."""
    return ps.make_landing_controller(ps.landing_settings(values, landing.spec, landing.limits),
                                      wind)


def make_encoder(values: dict[str, float], landing: LoadedLanding,
                 home_amsl_m: float) -> SetpointEncoder:
    """The daemon's setpoint stream (param_schema's builder), relative altitudes."""
    return ps.make_encoder(values, ps.landing_settings(values, landing.spec, landing.limits),
                           AltitudeFrame.RELATIVE, home_amsl_m)


_NOISE_WORDS = ("sigma", "bias", "offset")


def _quiet(sensors: dict[str, Any]) -> dict[str, Any]:
    """Sensor noise off: every sigma, bias and offset 0, scale errors 1 (rates and latencies
    kept, so the estimator still sees delayed, sampled data)."""
    out: dict[str, Any] = {}
    for name, block in sensors.items():
        if isinstance(block, dict):
            out[name] = {k: (0.0 if any(w in k for w in _NOISE_WORDS) else
                             1.0 if k == "scale" else v) for k, v in block.items()}
        else:
            out[name] = block
    return out


def plant_documents(scenario: Scenario, landing: LoadedLanding) -> dict[str, Any]:
    """The plant's merged configuration for the scenario (SimConfig.from_mapping input; the
    demo writes it out as a config directory for crosswind-sitl).

    Home is the landing file's origin at the runway altitude, so the plant's NED about home is
    the pattern frame; the plant's runway rectangle (its crash rule) is the landing file's.
    The scenario's plant_overrides come last. The plant directory's files must be valid on
    their own and the overrides valid over them: a ScenarioError names the file (``plant:
    <file path>: key: ...``) or the override (``plant_overrides: ...``) that the plant's loader
    refuses.
    """
    from crosswind_sitl.params import SitlConfigError

    try:
        files = load_documents(scenario.plant_dir)
    except SitlConfigError as exc:
        raise ScenarioError(f"{scenario.source}: plant: {exc}") from None
    if scenario.plant_overrides:  # over the files alone: what is refused is the overrides'
        try:
            SimConfig.from_mapping(merge_overrides(files, scenario.plant_overrides,
                                                   new_keys=True))
        except SitlConfigError as exc:
            raise ScenarioError(f"{scenario.source}: plant_overrides: refused by the plant: "
                                f"{exc}") from None
    doc = copy.deepcopy(files)
    doc["home"] = {"lat_deg": landing.frame.lat_deg, "lon_deg": landing.frame.lon_deg,
                   "alt_amsl_m": landing.spec.runway_alt_amsl_m}
    i = scenario.initial
    doc["initial"] = {"on_ground": False, "position_ned": [i.north_m, i.east_m, -i.altitude_m],
                      "course_deg": i.course_deg, "airspeed_mps": i.airspeed_mps, "mode": "FBWA"}
    w = scenario.wind
    wind = dict(doc.get("wind") or {})
    wind.update(speed_mps=w.speed_mps, direction_from_deg=w.direction_from_deg,
                turbulence=w.turbulence_w20_mps is not None,
                w20_mps=w.turbulence_w20_mps or 0.0, gust=w.gust is not None)
    if w.gust is not None:
        wind.update(gust_start_s=w.gust.start_s, gust_duration_s=w.gust.duration_s,
                    gust_n_mps=w.gust.north_mps, gust_e_mps=w.gust.east_mps,
                    gust_d_mps=w.gust.down_mps)
    doc["wind"] = wind
    if not scenario.sensor_noise:
        doc["sensors"] = _quiet(dict(doc.get("sensors") or {}))
    rw = landing.spec.runway
    aircraft = dict(doc.get("aircraft") or {})
    aircraft["runway"] = {"threshold_n_m": rw.threshold_ne[0], "threshold_e_m": rw.threshold_ne[1],
                          "heading_deg": math.degrees(rw.heading_rad), "length_m": rw.length_m,
                          "width_m": rw.width_m}
    doc["aircraft"] = aircraft
    return merge_overrides(doc, scenario.plant_overrides, new_keys=True)


def make_simulator(scenario: Scenario, landing: LoadedLanding) -> Simulator:
    from crosswind_sitl.params import SitlConfigError

    try:
        config = SimConfig.from_mapping(plant_documents(scenario, landing))
        sim = Simulator(config, seed=scenario.seed)
    except SitlConfigError as exc:
        raise ScenarioError(f"{scenario.source}: plant: {exc}") from None
    # As MavlinkEndpoint.for_simulator does for crosswind-sitl: the same wind calls, so the
    # two transports draw the same turbulence.
    w = config.wind
    sim.set_wind(w.speed_mps, w.direction_from_deg, w.w20_mps if w.turbulence else 0.0)
    return sim


def aircraft_state(sim: Simulator) -> AircraftState:
    """What the daemon's TelemetryAssembler builds from the endpoint's messages: the estimate."""
    est = sim.estimate
    yaw = math.remainder(est.euler_rad[2], 2.0 * math.pi)
    # The rangefinder's slant range as DISTANCE_SENSOR carries it, levelled with the
    # estimated attitude as the assembler does (NaN: no return).
    slant = sim.readings.range_m if sim.readings is not None else math.nan
    rng = (height_from_range(slant, est.euler_rad[0], est.euler_rad[1])
           if math.isfinite(slant) else None)
    return AircraftState(time_s=sim.time_s, position_ned=est.position_ned,
                         velocity_ned=est.velocity_ned, airspeed_mps=est.airspeed_mps,
                         heading_rad=yaw, roll_rad=est.euler_rad[0], pitch_rad=est.euler_rad[1],
                         on_ground=est.on_ground, range_height_m=rng)


def send_commands(autopilot: Any, requests: list[CommandRequest]) -> int:
    """Hand each request to the autopilot as the endpoint hands it a COMMAND_INT; the number
    refused. COMMAND_INT carries params 1-4, x, y (0: unused by GUIDED_CHANGE_*) and z, the
    altitude in ``frame``; the endpoint passes (p1..p4, x, y, z) as params and z again, and
    guided.py reads z, not param7, when is_int is set."""
    refused = 0
    for r in requests:
        # The wire carries params and z as float32: round them as the link would.
        p1, p2, p3, p4, z = (_f32(v) for v in (r.param1, r.param2, r.param3, r.param4, r.z))
        result = autopilot.handle_command(r.command, (p1, p2, p3, p4, 0.0, 0.0, z), r.frame,
                                          0, 0, z, True)
        refused += result != MAV_RESULT_ACCEPTED
    return refused


def _f32(value: float) -> float:
    return float(struct.unpack("<f", struct.pack("<f", value))[0])


# --- the loop ------------------------------------------------------------------------------------


class _Recorder:
    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled
        self.rows: list[tuple[float, ...]] = []
        self.phase: list[str] = []
        self.leg: list[str] = []

    def add(self, sim: Simulator, cmd: tuple[float, float, float], phase: str, leg: str) -> None:
        if not self.enabled:
            return
        tr, est = sim.truth, sim.estimate
        c = sim.command
        self.rows.append((
            sim.time_s,
            tr.position_ned[0], tr.position_ned[1], -tr.position_ned[2], tr.velocity_ned[2],
            tr.airspeed_mps, tr.euler_rad[0], math.atan2(tr.velocity_ned[1], tr.velocity_ned[0]),
            est.position_ned[0], est.position_ned[1], -est.position_ned[2], est.velocity_ned[2],
            est.airspeed_mps, est.euler_rad[0],
            math.atan2(est.velocity_ned[1], est.velocity_ned[0]),
            cmd[0], cmd[1], cmd[2], c.throttle_left, c.throttle_right, float(tr.on_ground),
        ))
        self.phase.append(phase)
        self.leg.append(leg)

    def series(self) -> dict[str, FloatArray]:
        data = np.asarray(self.rows, dtype=float).reshape(-1, len(SERIES))
        return {k: data[:, j].copy() for j, k in enumerate(SERIES)}


def run_scenario(scenario: Scenario, *, record: bool = True, guided_at_s: float = 0.0,
                 engage_at_s: float | None = None) -> Flight:
    """Fly ``scenario`` in process and return the flight record.

    guided_at_s: when the autopilot is switched from FBWA to GUIDED; engage_at_s (default the
    same): the first guidance update. The demo's daemon engages some seconds into the run; the
    in-process vs MAVLink comparison passes its times here. With ``record=False`` the series
    are empty (events, end and counters are kept): the benchmark's fast path.
    """
    wall0 = time.perf_counter()
    landing = prepare_landing(scenario)
    values = parameter_values(scenario, landing)
    settings = ps.landing_settings(values, landing.spec, landing.limits)
    try:
        controller = make_controller(values, landing)  # a trial plan: a bad scenario fails here
    except ValueError as exc:
        raise ScenarioError(f"{scenario.source}: mode: {scenario.mode.value!r}: cannot plan: "
                            f"{exc}") from None
    sim = make_simulator(scenario, landing)
    encoder = make_encoder(values, landing, sim.config.home_alt_amsl_m)
    engage_at = guided_at_s if engage_at_s is None else engage_at_s
    interval = 1.0 / scenario.telemetry_rate_hz
    max_refuse = values["CW_MAX_REFUSE"]
    rec = _Recorder(record)
    wind_tracker = WindTracker()
    engaged = False
    events: list[LandingEvent] = []
    sent = refused = 0
    end = "time limit"
    guided = False
    next_due = sim.time_s
    cmd = (math.nan, math.nan, math.nan)
    phase, leg = "", ""
    while True:
        if not guided and sim.time_s >= guided_at_s - 1e-9:
            sim.autopilot.set_mode(GUIDED)
            guided = True
        if sim.time_s >= next_due - 1e-9:
            next_due += interval
            if next_due <= sim.time_s:  # a long step: restart the schedule from now
                next_due = sim.time_s + interval
            state = aircraft_state(sim)
            wind_tracker.update(state, sim.estimate.wind_ned)  # as the daemon, every fix
            if guided and sim.time_s >= engage_at - 1e-9:
                if not engaged:  # the daemon plans when it engages, with the wind it has then
                    controller = make_controller(values, landing,
                                                 ps.wind_for(settings, wind_tracker))
                    engaged = True
                out = controller.update(state, ps.wind_for(settings, wind_tracker))
                events.extend(out.events)
                sp = out.setpoints
                phase, leg = sp.phase.value, sp.leg
                cmd = (sp.course_rad, sp.altitude_m, sp.airspeed_mps)
                if sp.phase not in TERMINAL_PHASES:
                    requests = encoder.encode(sim.time_s, sp.course_rad, sp.altitude_m,
                                              sp.airspeed_mps, sp.max_bank_rad)
                    sent += len(requests)
                    refused += send_commands(sim.autopilot, requests)
            rec.add(sim, cmd, phase, leg)
            if phase == LandingPhase.STOPPED.value:
                end = "stopped"
                break
            if phase == LandingPhase.HAND_BACK.value:
                end = "hand back"
                break
            if refused >= max_refuse:
                end = f"hand back: {refused} refused commands (CW_MAX_REFUSE)"
                break
        if sim.truth.crashed:
            rec.add(sim, cmd, phase, leg)
            end = "crash"
            break
        if sim.time_s >= scenario.duration_s - 1e-9:
            break
        sim.step()
    return Flight(
        name=scenario.name, pattern=controller.pattern,
        diff_thr_max=float(sim.autopilot.params["DIFF_THR_MAX"]),
        series=rec.series(), phase=rec.phase, leg=rec.leg, events=events, end_reason=end,
        crash_reason=sim.truth.crash_reason, commands_sent=sent, commands_refused=refused,
        engaged_at_s=engage_at, wall_s=time.perf_counter() - wall0,
    )


__all__ = ["SERIES", "Flight", "aircraft_state", "make_controller", "make_encoder",
           "make_simulator", "parameter_values", "plant_documents", "prepare_landing",
           "run_scenario", "send_commands"]
