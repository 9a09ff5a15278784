"""The autopilot's parameter table: ArduPlane names, defaults, ranges and units.

One table feeds the YAML loader (config/sitl/autopilot.yaml), the MAVLink parameter protocol
(the endpoint reads ``names()``, ``get`` and ``set``) and the controllers, which read values by
name on every update. Names are ArduPlane's where ArduPlane has the parameter (NAVL1_*, TECS_*,
LAND_*, AIRSPEED_*, GUIDED_*, ROLL_LIMIT_DEG, ...); the differential-throttle roll loop has no
ArduPlane counterpart (ArduPlane rolls with ailerons) and uses DTHR_* names. All names fit the
16 characters of PARAM_VALUE.param_id.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any


class AutopilotConfigError(ValueError):
    """A parameter name, value or range is wrong; the message names the field and the rule."""


@dataclass(frozen=True, slots=True)
class ParamSpec:
    """One parameter: default, inclusive range, unit and a one-line description."""

    name: str
    default: float
    minimum: float
    maximum: float
    unit: str
    description: str


def _p(name: str, default: float, lo: float, hi: float, unit: str, text: str) -> ParamSpec:
    return ParamSpec(name, default, lo, hi, unit, text)


PARAM_SPECS: tuple[ParamSpec, ...] = (
    # Navigation (AP_L1_Control, waypoints, loiter, RTL)
    _p("NAVL1_PERIOD", 17.0, 1.0, 60.0, "s", "L1 period: larger is gentler tracking"),
    _p("NAVL1_DAMPING", 0.75, 0.6, 1.0, "", "L1 damping ratio"),
    _p("NAVL1_XTRACK_I", 0.02, 0.0, 0.1, "", "L1 cross-track integrator gain"),
    _p("WP_RADIUS", 90.0, 1.0, 500.0, "m", "waypoint acceptance radius (limited by L1 distance)"),
    _p("WP_LOITER_RAD", 60.0, -500.0, 500.0, "m", "loiter radius; negative: counter-clockwise"),
    _p("RTL_ALTITUDE", 50.0, -1.0, 1000.0, "m", "RTL altitude above home; -1 keeps current"),
    _p("ROLL_LIMIT_DEG", 25.0, 5.0, 60.0, "deg", "bank angle limit of every navigation mode"),
    _p("PTCH_LIM_MAX_DEG", 15.0, 0.0, 45.0, "deg", "maximum pitch demand"),
    _p("PTCH_LIM_MIN_DEG", -15.0, -45.0, 0.0, "deg", "minimum pitch demand"),
    # GUIDED heading controller (ArduPlane g2.guidedHeading, an AC_PID on heading error)
    _p("GUIDED_P", 5000.0, 0.0, 100000.0, "cdeg/rad", "bank per heading error in GUIDED"),
    _p("GUIDED_I", 0.0, 0.0, 100000.0, "cdeg/rad/s", "integral of heading error in GUIDED"),
    _p("GUIDED_D", 0.0, 0.0, 100000.0, "cdeg.s/rad", "heading error rate gain in GUIDED"),
    _p("GUIDED_IMAX", 1000.0, 0.0, 4500.0, "cdeg", "GUIDED heading integrator limit"),
    # Airspeed envelope
    _p("AIRSPEED_MIN", 9.0, 5.0, 30.0, "m/s", "minimum commanded airspeed (flight envelope)"),
    _p("AIRSPEED_MAX", 18.0, 5.0, 40.0, "m/s", "maximum commanded airspeed"),
    _p("AIRSPEED_CRUISE", 13.0, 5.0, 40.0, "m/s", "cruise airspeed (no other demand)"),
    # Throttle
    _p("THR_MAX", 100.0, 0.0, 100.0, "%", "maximum base throttle"),
    _p("THR_MIN", 0.0, 0.0, 100.0, "%", "minimum base throttle in flight (the floor that keeps"
       " the differential's yaw authority; the flare and the ground still idle)"),
    _p("TRIM_THROTTLE", 40.0, 0.0, 100.0, "%", "base throttle at cruise (TECS feed-forward)"),
    # Differential-throttle roll loop (no ArduPlane counterpart: this aircraft has no aileron)
    _p("DIFF_THR_MAX", 0.25, 0.0, 0.5, "", "differential throttle limit (paper: 0.25)"),
    _p("DTHR_RLL_P", 0.8, 0.0, 10.0, "1/rad", "differential throttle per roll error"),
    _p("DTHR_RLL_I", 0.1, 0.0, 10.0, "1/(rad.s)", "differential throttle per integrated error"),
    _p("DTHR_RLL_D", 0.3, 0.0, 10.0, "s/rad", "differential throttle per roll rate"),
    _p("DTHR_RLL_IMAX", 0.1, 0.0, 0.5, "", "roll integrator limit"),
    _p("DTHR_YAW_D", 0.3, 0.0, 10.0, "s/rad", "yaw-rate damping (weak lateral damping)"),
    _p("DTHR_STEER_P", 0.5, 0.0, 10.0, "1/rad", "taxi: differential throttle per heading error"),
    _p("DTHR_STEER_D", 0.3, 0.0, 10.0, "s/rad", "taxi: differential throttle per yaw rate"),
    # Pitch loop (pitch demand -> elevator; elevator positive is nose down)
    _p("PTCH2ELEV_P", 1.0, 0.0, 10.0, "rad/rad", "elevator per pitch error"),
    _p("PTCH2ELEV_I", 0.3, 0.0, 10.0, "1/s", "elevator per integrated pitch error"),
    _p("PTCH2ELEV_D", 0.15, 0.0, 10.0, "s", "elevator per pitch rate"),
    _p("PTCH2ELEV_IMAX", 0.15, 0.0, 0.5, "rad", "pitch integrator limit"),
    _p("ELEV_TRIM_DEG", 0.0, -20.0, 20.0, "deg", "elevator at level cruise (feed-forward)"),
    _p("ELEV_MAX_DEG", 20.0, 1.0, 40.0, "deg", "elevator travel limit"),
    # TECS (AP_TECS names; rates in m/s)
    _p("TECS_TIME_CONST", 3.0, 1.0, 20.0, "s", "time constant of the energy loops"),
    _p("TECS_CLMB_MAX", 2.0, 0.1, 20.0, "m/s", "maximum climb rate demand"),
    _p("TECS_SINK_MAX", 2.5, 0.1, 20.0, "m/s", "maximum sink rate demand"),
    _p("TECS_SINK_MIN", 0.6, 0.1, 10.0, "m/s", "sink rate at idle throttle and cruise speed"),
    _p("TECS_THR_DAMP", 0.5, 0.0, 5.0, "s", "total energy rate damping"),
    _p("TECS_PTCH_DAMP", 0.3, 0.0, 5.0, "s", "energy balance rate damping"),
    _p("TECS_INTEG_GAIN", 0.1, 0.0, 1.0, "1/s", "integrator gain of both energy loops"),
    _p("TECS_SPDWEIGHT", 1.0, 0.0, 2.0, "", "0: pitch holds height, 2: pitch holds speed"),
    _p("TECS_RLL2THR", 10.0, 0.0, 50.0, "m/s", "energy rate demand added per (1/cos(roll) - 1)"),
    _p("TECS_LAND_SINK", 0.4, 0.0, 2.0, "m/s", "sink rate held in the flare"),
    _p("TECS_LAND_SPDWGT", 1.0, 0.0, 2.0, "", "TECS_SPDWEIGHT on the final descent to the"
       " runway (ArduPlane: -1 ramps it; here a fixed weight): lower puts height first"),
    # Landing (ArduPlane AP_Landing, deep-stall omitted)
    _p("LAND_FLARE_ALT", 3.0, 0.0, 30.0, "m", "flare below this height above the land point"),
    _p("LAND_FLARE_SEC", 2.0, 0.0, 10.0, "s", "flare when this many seconds from touchdown"),
    _p("LAND_PITCH_DEG", 3.0, -20.0, 20.0, "deg", "minimum pitch in the flare"),
    _p("LAND_OPTIONS", 0.0, 0.0, 1.0, "bitmask", "ArduPlane's bit 0 only: 1 holds THR_MIN instead"
       " of idle in the flare and the GUIDED final descent (two-sided differential thrust)"),
    _p("LEVEL_ROLL_LIMIT", 5.0, 0.0, 45.0, "deg", "bank limit in the flare (tip clearance)"),
    _p("LAND_DISARMDELAY", 20.0, 0.0, 127.0, "s", "disarm this long after landing (0: never)"),
    _p("LAND_STOP_SPD", 0.5, 0.0, 5.0, "m/s", "ground speed counted as stopped after landing"),
)

_SPECS_BY_NAME: dict[str, ParamSpec] = {s.name: s for s in PARAM_SPECS}


def param_spec(name: str) -> ParamSpec:
    """The spec of ``name``; an unknown name is an AutopilotConfigError."""
    try:
        return _SPECS_BY_NAME[name]
    except KeyError:
        raise AutopilotConfigError(f"unknown autopilot parameter {name!r}") from None


def _check(spec: ParamSpec, value: float) -> str | None:
    """Why ``value`` is refused for ``spec``, or None when it is accepted."""
    if not math.isfinite(value):
        return f"{spec.name} must be finite, got {value!r}"
    if not spec.minimum <= value <= spec.maximum:
        return (
            f"{spec.name} must be within [{spec.minimum}, {spec.maximum}] {spec.unit}".rstrip()
            + f", got {value!r}"
        )
    if spec.unit == "bitmask" and value != int(value):
        return f"{spec.name} is a bitmask: must be a whole number, got {value!r}"
    return None


class AutopilotParams:
    """Parameter values by ArduPlane name; ``set`` refuses unknown names and out-of-range values.

    ``version`` grows on every accepted change so that a block can re-derive cached gains.
    """

    __slots__ = ("_values", "version")

    def __init__(self, overrides: Mapping[str, float] | None = None) -> None:
        self._values: dict[str, float] = {s.name: float(s.default) for s in PARAM_SPECS}
        self.version = 0
        for name, value in (overrides or {}).items():
            spec = param_spec(name)
            reason = _check(spec, float(value))
            if reason is not None:
                raise AutopilotConfigError(reason)
            self._values[name] = float(value)
        self._check_envelope()

    def _check_envelope(self) -> None:
        lo, hi = self._values["AIRSPEED_MIN"], self._values["AIRSPEED_MAX"]
        cruise = self._values["AIRSPEED_CRUISE"]
        if not lo <= cruise <= hi:
            raise AutopilotConfigError(
                f"AIRSPEED_CRUISE must be within AIRSPEED_MIN..AIRSPEED_MAX [{lo}, {hi}], "
                f"got {cruise!r}"
            )

    def __getitem__(self, name: str) -> float:
        return self._values[name]

    @property
    def values(self) -> Mapping[str, float]:
        """The live name -> value mapping (``set`` updates it in place): the controllers read
        it on every step, where a plain dict lookup is several times cheaper than a call."""
        return self._values

    def get(self, name: str) -> float | None:
        """The value of ``name``, or None when there is no such parameter."""
        return self._values.get(name)

    def set(self, name: str, value: float) -> bool:
        """Set ``name`` to ``value``; False (and no change) when unknown or out of range."""
        spec = _SPECS_BY_NAME.get(name)
        if spec is None or _check(spec, float(value)) is not None:
            return False
        self._values[name] = float(value)
        self.version += 1
        return True

    def explain(self, name: str, value: float) -> str | None:
        """Why ``set(name, value)`` would be refused, or None when it would be accepted."""
        spec = _SPECS_BY_NAME.get(name)
        if spec is None:
            return f"unknown autopilot parameter {name!r}"
        return _check(spec, float(value))

    def names(self) -> list[str]:
        """All parameter names in table order (the MAVLink param_index order)."""
        return [s.name for s in PARAM_SPECS]

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def __len__(self) -> int:
        return len(PARAM_SPECS)

    def as_dict(self) -> dict[str, float]:
        return dict(self._values)


def load_autopilot_params(mapping: Mapping[str, Any] | None) -> AutopilotParams:
    """Build AutopilotParams from config/sitl/autopilot.yaml's mapping.

    The mapping holds ``params: {NAME: value}``; a flat ``{NAME: value}`` mapping is accepted
    too. Unknown names, non-numbers and out-of-range values raise AutopilotConfigError.
    """
    if mapping is None:
        return AutopilotParams()
    if not isinstance(mapping, Mapping):
        raise AutopilotConfigError(f"autopilot config must be a mapping, got {type(mapping)!r}")
    table = mapping.get("params", mapping)
    if not isinstance(table, Mapping):
        raise AutopilotConfigError(f"autopilot 'params' must be a mapping, got {table!r}")
    values: dict[str, float] = {}
    for name, value in table.items():
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise AutopilotConfigError(
                f"autopilot parameter {name!r} must be a number, got {value!r}"
            )
        values[str(name)] = float(value)
    return AutopilotParams(values)
