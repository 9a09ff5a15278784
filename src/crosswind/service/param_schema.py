"""crosswind's tunables as MAVLink parameters of its component (prefix CW_, REAL32).

One schema feeds the parameter server, the landing controller's configuration and the
generated reference (docs/parameters.md via ``crosswind params doc``). Defaults come from the
configuration files (landing pattern, aircraft limits, daemon policies), so the files stay the
source of truth until a ground station changes a value; changed values persist in the state
directory and win on the next start.

When a change takes effect: GEOMETRY parameters (pattern, gains, window, flare, limits) are
read when a landing pattern is planned, so during a landing they are stored and take effect at
the next pattern, never mid-approach. LIVE parameters take effect at once.

The wind-aware features beyond the paper (CW_WIND_SRC, CW_WIND_RMIN, CW_FF_*, CW_FEAS_*,
CW_WIND_PLACE, CW_WIN_PREDICT, CW_PRED_*, CW_ALT_LEAD, CW_BALK_*, CW_UNSTAB_ROLL, CW_GLIDE_*,
CW_CRAB_MAX, CW_RNG_LAND, CW_TROCHOID) are switches, all OFF by default until a campaign shows
they help; with them off the guidance is the paper's.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from crosswind.guidance.controller import LandingController, WindFeatures, make_config
from crosswind.guidance.follow import VFGains
from crosswind.guidance.landing.pattern import DEFAULT_ACCEPTANCE_M, PatternMode
from crosswind.guidance.landing.spec import (
    AircraftLimits,
    FlareSpec,
    LandingSpec,
    WindowLimits,
)
from crosswind.guidance.wind import WindEstimate, WindTracker
from crosswind.mavlink.params import ParamSpec
from crosswind.service.config import FinalPhasePolicy, HandBack, PolicyConfig
from crosswind.service.setpoints import AltitudeFrame, EncoderConfig, SetpointEncoder

NEXT_PATTERN = "at the next landing pattern (stored at once, never applied mid-approach)"
LIVE = "immediately"

PATTERN_MODES = (PatternMode.STRAIGHT, PatternMode.HELIX, PatternMode.LL, PatternMode.AUTO)
HAND_BACKS = (HandBack.LEAVE, HandBack.LOITER, HandBack.RTL)
FINAL_POLICIES = (FinalPhasePolicy.COMPANION, FinalPhasePolicy.AUTOPILOT)
WIND_SOURCES = ("none", "autopilot", "estimator")
"""CW_WIND_SRC: 0 no wind (the features fall back to calm air and CW_WIND_MAX), 1 the
autopilot's WIND message when valid, else crosswind's own estimate, 2 only the own estimate."""


def _p(name: str, default: float, lo: float, hi: float, unit: str, text: str,
       when: str = NEXT_PATTERN) -> ParamSpec:
    return ParamSpec(name, float(default), lo, hi, unit, text, when_effective=when,
                     integer=name in _WHOLE)


#: switches, enumerations and counts: a ground station's 0.5 is refused, not rounded later
_WHOLE = frozenset({
    "CW_ENABLE", "CW_PAT_MODE", "CW_MAX_ATTEMPT", "CW_FINAL_POL", "CW_HANDBACK",
    "CW_MAX_REFUSE", "CW_WIND_SRC", "CW_WIND_RMIN", "CW_FF_ENABLE", "CW_FEAS_ENABLE",
    "CW_WIND_PLACE", "CW_WIN_PREDICT", "CW_RNG_LAND", "CW_TROCHOID",
})


def build_specs(spec: LandingSpec, limits: AircraftLimits, policies: PolicyConfig
                ) -> list[ParamSpec]:
    """The parameter table, with defaults taken from the loaded configuration."""
    g = VFGains()
    f = WindFeatures()
    return [
        _p("CW_ENABLE", 1, 0, 1, "", "1: crosswind may engage in GUIDED; 0: passive (clearing "
           "it while landing applies the hand-back)", LIVE),
        _p("CW_PAT_MODE", 3, 0, 3, "", "landing pattern: 0 straight-line (CASE 0), 1 single "
           "helix (CASE 1), 2 L-L (CASE 2), 3 auto by the radius rules"),
        _p("CW_PAT_RADIUS", 0, 0, 1000, "m", "arc / helix radius; 0: chosen from eqs. 12, 14, 21"),
        _p("CW_ACCEPT_R", DEFAULT_ACCEPTANCE_M, 1, 200, "m",
           "waypoint acceptance distance b of the straight-line pattern"),
        _p("CW_BANK_MAX", math.degrees(limits.max_bank_rad), 5, 45, "deg",
           "bank limit phi_max: sizes R_min (eq. 12) and the CHANGE_HEADING accel limit"),
        _p("CW_WIND_MAX", limits.max_wind_mps, 0, 20, "m/s",
           "wind the turn radii are sized for (ground speed = airspeed + this)"),
        _p("CW_RADIUS_MIN", limits.min_turn_radius_m, 0, 500, "m", "floor on the turn radius"),
        _p("CW_VF_CHI_INF", math.degrees(g.chi_inf_rad), 1, 90, "deg",
           "VF approach angle chi_inf (eq. 6)"),
        _p("CW_VF_KLINE", g.kbar_line, 0.001, 2, "1/s", "VF line gain kbar (eq. 7)"),
        _p("CW_VF_KORBIT", g.kbar_orbit, 0.001, 2, "1/s", "VF orbit / helix gain kbar"),
        _p("CW_VF_VMIN", g.v_min_mps, 1, 30, "m/s", "V_min of the gain schedule (eq. 7)"),
        _p("CW_WIN_LAT", spec.window.lateral_m, 0.5, 50, "m", "window at G: lateral bias"),
        _p("CW_WIN_HGT", spec.window.height_m, 0.5, 50, "m", "window at G: height bias"),
        _p("CW_WIN_ASPD", spec.window.airspeed_mps, 0.2, 10, "m/s",
           "window at G: airspeed bias"),
        _p("CW_FLARE_GAIN", spec.flare.gain, 0.05, 0.95, "", "flare gain epsilon (eq. 22)"),
        _p("CW_V_TD", spec.flare.touchdown_airspeed_mps, 3, 20, "m/s", "touchdown airspeed"),
        _p("CW_MAX_ATTEMPT", spec.max_attempts, 1, 10, "",
           "landing attempts (go-arounds + 1) before the hand-back"),
        _p("CW_FINAL_POL", FINAL_POLICIES.index(policies.final_phase), 0, 1, "",
           "after LAND_NO_RETURN: 0 companion flares and taxis, 1 DO_LAND_START to the autopilot"),
        _p("CW_HANDBACK", HAND_BACKS.index(policies.hand_back), 0, 2, "",
           "hand-back: 0 leave the mode, 1 LOITER, 2 RTL", LIVE),
        _p("CW_TLM_TIMEOUT", policies.telemetry_timeout_s, 0.2, 30, "s",
           "telemetry silence after which crosswind stops commanding and hands back", LIVE),
        _p("CW_MAX_REFUSE", policies.max_refusals, 1, 1000, "",
           "refused setpoint commands (FAILED / DENIED) before the hand-back", LIVE),
        _p("CW_KEEPALIVE", 1.0, 0.1, 10, "s", "re-send unchanged setpoints this often", LIVE),
        _p("CW_DB_CRS", 0.5, 0, 10, "deg", "course dead-band of the setpoint stream", LIVE),
        _p("CW_DB_ALT", 0.2, 0, 10, "m", "altitude dead-band of the setpoint stream", LIVE),
        _p("CW_DB_ASPD", 0.1, 0, 5, "m/s", "airspeed dead-band of the setpoint stream", LIVE),
        *_wind_specs(f),
    ]


def _wind_specs(f: WindFeatures) -> list[ParamSpec]:
    """The wind-aware features (module docstring): switches default off."""
    return [
        _p("CW_WIND_SRC", 0, 0, 2, "", "wind the features use: 0 none, 1 autopilot WIND "
           "message else own estimate, 2 own estimate only (never an invalid one)"),
        _p("CW_WIND_RMIN", int(f.wind_radius), 0, 1, "", "1: size R_min (eq. 12) with the "
           "estimated wind instead of CW_WIND_MAX"),
        _p("CW_FF_ENABLE", int(f.feedforward), 0, 1, "", "1: curvature feed-forward on arcs "
           "and helices (course lead, wind-corrected ground speed)"),
        _p("CW_FF_TAU", f.course_tau_s, 0.1, 10, "s", "time constant of the autopilot's course "
           "loop (feed-forward lead, window forecast, final length)"),
        _p("CW_FF_ROLLOUT", f.rollout_s, 0, 10, "s", "with the feed-forward: start rolling "
           "out onto a line this long before the arc ends (0 at the tangent point)"),
        _p("CW_ALT_LEAD", f.altitude_lead_s, 0, 10, "s", "height command this far ahead "
           "on the glide (the autopilot's height lag); 0 off"),
        _p("CW_FEAS_ENABLE", int(f.feasibility), 0, 1, "", "1: once the wind reaches the "
           "airspeed, limit the course command to bearings the aircraft can make good (before "
           "E: entry, circuit, go-around; such a wind is valid only from the autopilot's "
           "WIND, CW_WIND_SRC 1)"),
        _p("CW_FEAS_BUF", f.feasibility_buffer_mps, 0, 5, "m/s",
           "bearing feasibility: airspeed margin the feasible cone is shrunk by"),
        _p("CW_WIND_PLACE", int(f.place_for_wind), 0, 1, "", "1: circuit on the side the "
           "crosswind blows towards; final lengthened to settle"),
        _p("CW_WIN_PREDICT", int(f.predict_window), 0, 1, "", "1: from F on, go around early "
           "when the window forecast at G misses"),
        _p("CW_PRED_HOR", f.predict_horizon_s, 0.5, 30, "s",
           "window forecast: height / airspeed rates extrapolated at most this far"),
        _p("CW_PRED_PERS", f.predict_persist_s, 0.1, 30, "s",
           "window forecast: a miss must persist this long before the go-around"),
        _p("CW_PRED_MARG", f.predict_margin, 0, 2, "",
           "window forecast: a miss is beyond the window by this fraction of each limit"),
        _p("CW_BALK_ROLL", math.degrees(f.balk_roll_rad), 0, 30, "deg", "balked landing: "
           "in the flare or below its height, go around straight ahead when |roll| exceeds this "
           "(0 off)"),
        _p("CW_BALK_SLOPE", math.degrees(f.balk_roll_per_m), 0, 10, "deg/m", "balked "
           "landing: CW_BALK_ROLL grows by this per metre of height, to 15 deg (use with "
           "CW_RNG_LAND)"),
        _p("CW_BALK_SLP_XW", f.balk_slope_max_crosswind_mps, 0, 30, "m/s", "CW_BALK_SLOPE "
           "only when the planning-time wind estimate's crosswind is below this (0: any wind; "
           "no valid estimate: the flat limit)"),
        _p("CW_UNSTAB_ROLL", math.degrees(f.unstable_roll_rad), 0, 40, "deg", "unstable "
           "approach: between G and the flare, above its height, go around straight ahead when "
           "|roll| exceeds this (0 off)"),
        _p("CW_GLIDE_MAX", math.degrees(f.max_final_glide_rad), 0, 15, "deg", "steepest "
           "glide of the final E-F-G: F, E and D move back along it until no leg is steeper "
           "(0 off)"),
        _p("CW_GLIDE_XW", f.glide_min_crosswind_mps, 0, 30, "m/s", "CW_GLIDE_MAX only "
           "when the planning-time wind estimate's crosswind is at least this (0: any wind)"),
        _p("CW_CRAB_MAX", math.degrees(f.max_crab_rad), 0, 80, "deg", "approach airspeeds "
           "of E, F, G raised so the planning-time crosswind needs no more crab (0 off)"),
        _p("CW_RNG_LAND", int(f.range_landing), 0, 1, "", "1: from G to touchdown, correct "
           "the height by a downward rangefinder (DISTANCE_SENSOR) when it has a return"),
        _p("CW_TROCHOID", int(f.trochoidal), 0, 1, "", "1: entry and go-around Dubins paths "
           "in the air mass of the estimated wind (constant-bank arcs, trochoids over ground)"),
    ]


def _index(name: str, values: Mapping[str, float], n: int) -> int:
    i = round(values[name])
    if not 0 <= i < n:
        raise ValueError(f"{name}: {values[name]!r} is not one of 0..{n - 1}")
    return i


@dataclass(frozen=True)
class LandingSettings:
    """What a landing pattern is planned with: the configuration files under the parameters."""

    spec: LandingSpec
    limits: AircraftLimits
    gains: VFGains
    mode: PatternMode
    radius_m: float | None
    acceptance_radius_m: float
    final_phase: FinalPhasePolicy
    features: WindFeatures = dataclasses.field(default_factory=WindFeatures)
    wind_source: str = "none"


def landing_settings(values: Mapping[str, float], spec: LandingSpec,
                     limits: AircraftLimits) -> LandingSettings:
    """Apply the current parameter values to the configured spec and limits."""
    v = values
    new_limits = dataclasses.replace(
        limits,
        max_bank_rad=math.radians(v["CW_BANK_MAX"]),
        max_wind_mps=v["CW_WIND_MAX"],
        min_turn_radius_m=v["CW_RADIUS_MIN"],
    )
    new_spec = dataclasses.replace(
        spec,
        window=WindowLimits(v["CW_WIN_LAT"], v["CW_WIN_HGT"], v["CW_WIN_ASPD"]),
        flare=FlareSpec(v["CW_FLARE_GAIN"], v["CW_V_TD"]),
        max_attempts=round(v["CW_MAX_ATTEMPT"]),
    )
    gains = VFGains(math.radians(v["CW_VF_CHI_INF"]), v["CW_VF_KLINE"], v["CW_VF_KORBIT"],
                    v["CW_VF_VMIN"])
    radius = v["CW_PAT_RADIUS"]
    return LandingSettings(
        spec=new_spec,
        limits=new_limits,
        gains=gains,
        mode=PATTERN_MODES[_index("CW_PAT_MODE", v, len(PATTERN_MODES))],
        radius_m=radius if radius > 0 else None,
        acceptance_radius_m=v["CW_ACCEPT_R"],
        final_phase=FINAL_POLICIES[_index("CW_FINAL_POL", v, len(FINAL_POLICIES))],
        features=wind_features(v),
        wind_source=(WIND_SOURCES[_index("CW_WIND_SRC", v, len(WIND_SOURCES))]
                     if "CW_WIND_SRC" in v else "none"),
    )


def wind_features(values: Mapping[str, float]) -> WindFeatures:
    """The WindFeatures switches from the CW_* values (all off when a value is absent, so
    stores written before these parameters existed keep the paper's behaviour)."""
    def on(name: str) -> bool:
        return name in values and _index(name, values, 2) == 1

    d = WindFeatures()
    return WindFeatures(
        wind_radius=on("CW_WIND_RMIN"),
        feedforward=on("CW_FF_ENABLE"),
        course_tau_s=values.get("CW_FF_TAU", d.course_tau_s),
        feasibility=on("CW_FEAS_ENABLE"),
        feasibility_buffer_mps=values.get("CW_FEAS_BUF", d.feasibility_buffer_mps),
        place_for_wind=on("CW_WIND_PLACE"),
        predict_window=on("CW_WIN_PREDICT"),
        predict_horizon_s=values.get("CW_PRED_HOR", d.predict_horizon_s),
        predict_persist_s=values.get("CW_PRED_PERS", d.predict_persist_s),
        predict_margin=values.get("CW_PRED_MARG", d.predict_margin),
        balk_roll_rad=math.radians(values.get("CW_BALK_ROLL", 0.0)),
        balk_roll_per_m=math.radians(values.get("CW_BALK_SLOPE", 0.0)),
        balk_slope_max_crosswind_mps=values.get("CW_BALK_SLP_XW",
                                                d.balk_slope_max_crosswind_mps),
        unstable_roll_rad=math.radians(values.get("CW_UNSTAB_ROLL", 0.0)),
        max_final_glide_rad=math.radians(values.get("CW_GLIDE_MAX", 0.0)),
        glide_min_crosswind_mps=values.get("CW_GLIDE_XW", d.glide_min_crosswind_mps),
        max_crab_rad=math.radians(values.get("CW_CRAB_MAX", 0.0)),
        range_landing=on("CW_RNG_LAND"),
        trochoidal=on("CW_TROCHOID"),
        rollout_s=values.get("CW_FF_ROLLOUT", d.rollout_s),
        altitude_lead_s=values.get("CW_ALT_LEAD", d.altitude_lead_s),
    )


def hand_back_of(values: Mapping[str, float]) -> HandBack:
    return HAND_BACKS[_index("CW_HANDBACK", values, len(HAND_BACKS))]


def defaults(specs: list[ParamSpec]) -> dict[str, float]:
    return {s.name: s.default for s in specs}


def make_landing_controller(settings: LandingSettings, wind: WindEstimate | None = None
                            ) -> LandingController:
    """The one construction of the landing controller from the parameters: the daemon, the
    in-process runner and the plan checks all use it, so they cannot drift apart."""
    s = settings
    return LandingController(make_config(
        s.spec, s.limits, s.mode, s.gains, radius_m=s.radius_m,
        acceptance_radius_m=s.acceptance_radius_m, features=s.features, wind=wind))


#: LIVE parameters of the setpoint stream, applied to a running stream's EncoderConfig.
ENCODER_PARAMS: dict[str, Callable[[EncoderConfig, float], EncoderConfig]] = {
    "CW_DB_CRS": lambda c, v: dataclasses.replace(c, course_deadband_deg=v),
    "CW_DB_ALT": lambda c, v: dataclasses.replace(c, altitude_deadband_m=v),
    "CW_DB_ASPD": lambda c, v: dataclasses.replace(c, airspeed_deadband_mps=v),
    "CW_KEEPALIVE": lambda c, v: dataclasses.replace(c, keepalive_s=v),
}


def make_encoder(values: Mapping[str, float], settings: LandingSettings, frame: AltitudeFrame,
                 home_amsl_m: float) -> SetpointEncoder:
    """The one construction of the setpoint stream from the parameters (the daemon's and the
    in-process runner's): dead-bands and keep-alive from CW_DB_* / CW_KEEPALIVE, airspeed
    clamp from the aircraft limits, altitudes from the runway datum (home: NaN until known)."""
    config = EncoderConfig(
        course_deadband_deg=values["CW_DB_CRS"], altitude_deadband_m=values["CW_DB_ALT"],
        airspeed_deadband_mps=values["CW_DB_ASPD"], keepalive_s=values["CW_KEEPALIVE"],
        altitude_frame=frame, airspeed_min_mps=settings.limits.airspeed_min_mps,
        airspeed_max_mps=settings.limits.airspeed_max_mps)
    return SetpointEncoder(config, datum_amsl_m=settings.spec.runway_alt_amsl_m,
                           home_amsl_m=home_amsl_m)


def wind_for(settings: LandingSettings, tracker: WindTracker) -> WindEstimate | None:
    """The wind handed to the guidance per CW_WIND_SRC (None: the features assume calm air)."""
    if settings.wind_source == "none":
        return None
    return tracker.current(use_autopilot=settings.wind_source == "autopilot")


def startup_state(values: Mapping[str, float], load_warnings: Sequence[str],
                  state_dir: Path) -> tuple[bool, list[str]]:
    """After a (re)start: whether crosswind may engage (a CW_ENABLE 0 stored before the restart
    still holds) and the STATUSTEXTs that tell the ground station what the store held, short
    of the state directory the log names."""
    enabled = values["CW_ENABLE"] >= 0.5
    texts = [f"crosswind: {w.replace(f'{state_dir}/', '')}" for w in load_warnings]
    if not enabled:
        texts.append("crosswind: CW_ENABLE is 0 (stored): it will not engage until CW_ENABLE "
                     "is set to 1")
    return enabled, texts

