"""Landing: the spec (A..J, runway, window, flare), the pattern generator (CASE 0/1/2, section
4.2 and Fig. 18), the flare of eq. (22), the Dubins entry and the landing state machine."""

from crosswind.guidance.landing.entry import entry_legs
from crosswind.guidance.landing.flare import FlareProfile, flare_path_angle, make_flare
from crosswind.guidance.landing.machine import (
    EventKind,
    LandingEvent,
    LandingPhase,
    MachineInputs,
    MachineState,
    WindowResult,
    check_window,
    transition,
)
from crosswind.guidance.landing.pattern import (
    LandingPattern,
    PatternCase,
    PatternError,
    PatternMode,
    build_pattern,
    min_radius,
    radius_ranges,
)
from crosswind.guidance.landing.sample import sample_pattern
from crosswind.guidance.landing.spec import (
    AircraftLimits,
    LandingSpec,
    SpecError,
    spec_from_runway,
)
from crosswind.guidance.landing.spec_mapping import spec_from_mapping

__all__ = [
    "AircraftLimits",
    "EventKind",
    "FlareProfile",
    "LandingEvent",
    "LandingPattern",
    "LandingPhase",
    "LandingSpec",
    "MachineInputs",
    "MachineState",
    "PatternCase",
    "PatternError",
    "PatternMode",
    "SpecError",
    "WindowResult",
    "build_pattern",
    "check_window",
    "entry_legs",
    "flare_path_angle",
    "make_flare",
    "min_radius",
    "radius_ranges",
    "sample_pattern",
    "spec_from_mapping",
    "spec_from_runway",
    "transition",
]
