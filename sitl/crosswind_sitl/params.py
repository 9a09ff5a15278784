"""Plant parameters: frozen dataclasses and their loader from a YAML mapping.

The defaults are the nominal values of ``shared/plant-reference.md`` section 2 (see
``config/sitl/aircraft.yaml`` for the basis of each number). The loader checks every field
against a rule kept in the field's metadata and raises ``SitlConfigError`` naming the file, the
field, the rule and the value, e.g. ``aircraft.yaml: mass_kg: must be > 0, got -3``.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, TypeVar

Vec3 = tuple[float, float, float]


class SitlConfigError(ValueError):
    """A plant configuration value is missing, unknown or breaks its rule."""


def _num(default: float, *, gt: float | None = None, ge: float | None = None,
         le: float | None = None, lt: float | None = None) -> Any:
    """A float field with its validity rule (checked by the loader, not at construction)."""
    return field(default=default, metadata={"gt": gt, "ge": ge, "le": le, "lt": lt})


@dataclass(frozen=True, slots=True)
class MassProperties:
    """Inertia about the CG in body axes (kg m^2); I_xz couples roll and yaw."""

    Ixx: float = _num(30.0, gt=0.0)
    Iyy: float = _num(0.8, gt=0.0)
    Izz: float = _num(32.0, gt=0.0)
    Ixz: float = _num(0.0, ge=-5.0, le=5.0)


@dataclass(frozen=True, slots=True)
class AeroCoefficients:
    """Stability derivatives (per rad; rates non-dimensional p b/2V, q c/2V, r b/2V)."""

    CL0: float = _num(0.35, ge=-0.5, le=1.0)
    CL_alpha: float = _num(5.5, gt=0.0)
    CL_max: float = _num(1.3, gt=0.0)
    CL_min: float = _num(-0.8, lt=0.0)
    CL_alpha_post: float = _num(2.0, ge=0.0)  # lift loss slope beyond the stall
    CL_q: float = _num(0.0)
    CL_de: float = _num(0.10)
    CD0: float = _num(0.030, gt=0.0)
    oswald_e: float = _num(0.80, gt=0.0, le=1.0)
    Cm0: float = _num(0.015)
    Cm_alpha: float = _num(-0.55, lt=0.0)
    Cm_q: float = _num(-1.5, lt=0.0)
    Cm_de: float = _num(-0.20, lt=0.0)
    CY_beta: float = _num(-0.08, le=0.0)
    Cl_beta: float = _num(-0.12, lt=0.0)
    Cl_p: float = _num(-0.65, lt=0.0)
    Cl_r0: float = _num(0.02)  # C_lr = Cl_r0 + Cl_r_CL * C_L (strip theory)
    Cl_r_CL: float = _num(0.25)
    Cn_beta: float = _num(0.0015)
    Cn_p_CL: float = _num(-0.125)  # C_np = Cn_p_CL * C_L
    Cn_r0: float = _num(-0.075, le=0.0)  # lumped yaw damping (fuselage, fin, wing profile drag)
    Cn_r_CL2: float = _num(-0.06, le=0.0)  # induced-drag part of wing yaw damping, per C_L^2
    elevator_max_rad: float = _num(0.35, gt=0.0)


@dataclass(frozen=True, slots=True)
class PropulsionParams:
    """Two motors at y = -/+ arm_m (left, right):
    T = T0 (rho/rho0) delta^2 (1 - V/V_p) - rho V^2 CdA_w / 2 (propulsion.py)."""

    arm_m: float = _num(0.9, gt=0.0)
    static_thrust_n: float = _num(40.0, gt=0.0)
    pitch_speed_mps: float = _num(27.5, gt=0.0)
    windmill_drag_area_m2: float = _num(0.010, ge=0.0, le=0.5)  # CdA of one propeller disc
    # ESC brake: below brake_below_throttle the motor is stopped and held, and the disc's drag
    # area rises linearly to that of a stopped propeller at 0 (0: no brake, it freewheels)
    brake_drag_area_m2: float = _num(0.054, ge=0.0, le=0.5)
    brake_below_throttle: float = _num(0.03, ge=0.0, le=0.2)
    time_constant_s: float = _num(0.10, gt=0.0)
    eta_motor: float = _num(0.80, gt=0.0, le=1.0)
    eta_prop: float = _num(0.78, gt=0.0, le=1.0)


@dataclass(frozen=True, slots=True)
class GroundParams:
    """Tricycle gear (castering nose wheel), spring-damper struts, Coulomb friction."""

    gear_depth_m: float = _num(0.30, gt=0.0)  # wheel contact below the CG (body z)
    main_x_m: float = _num(-0.10, lt=0.0)  # main wheels behind the CG
    main_half_track_m: float = _num(0.80, gt=0.0)
    nose_x_m: float = _num(0.50, gt=0.0)
    fin_x_m: float = _num(-0.25, le=0.0)  # side-force centre of the gear-fin (aero uses it)
    static_deflection_m: float = _num(0.02, gt=0.0)
    damping_ratio: float = _num(0.6, gt=0.0)
    mu_roll: float = _num(0.05, ge=0.0, le=1.0)
    mu_side: float = _num(0.6, ge=0.0, le=1.5)
    friction_speed_mps: float = _num(0.1, gt=0.0)  # Coulomb friction regularisation
    substep_s: float = _num(0.02, gt=0.0)


@dataclass(frozen=True, slots=True)
class RunwayParams:
    """Runway rectangle on flat ground at the home altitude (NED z = 0)."""

    threshold_n_m: float = _num(150.0)
    threshold_e_m: float = _num(0.0)
    heading_deg: float = _num(0.0, ge=-360.0, le=360.0)
    length_m: float = _num(300.0, gt=0.0)
    width_m: float = _num(50.0, gt=0.0)


@dataclass(frozen=True, slots=True)
class CrashLimits:
    """Touchdown and ground-contact limits (plant-reference section 3)."""

    max_sink_mps: float = _num(2.1, gt=0.0)
    hard_sink_mps: float = _num(1.0, gt=0.0)
    max_roll_at_contact_deg: float = _num(5.0, gt=0.0)
    max_pitch_on_ground_deg: float = _num(15.0, gt=0.0)
    min_pitch_on_ground_deg: float = _num(-5.0, lt=0.0)


@dataclass(frozen=True, slots=True)
class AircraftParams:
    """Everything the aircraft blocks need; geometry in m, m^2, mass in kg."""

    mass_kg: float = _num(10.0, gt=0.0)
    wing_area_m2: float = _num(3.0, gt=0.0)
    span_m: float = _num(7.0, gt=0.0)
    chord_m: float = _num(0.43, gt=0.0)
    inertia: MassProperties = field(default_factory=MassProperties)
    aero: AeroCoefficients = field(default_factory=AeroCoefficients)
    propulsion: PropulsionParams = field(default_factory=PropulsionParams)
    ground: GroundParams = field(default_factory=GroundParams)
    runway: RunwayParams = field(default_factory=RunwayParams)
    crash: CrashLimits = field(default_factory=CrashLimits)

    @property
    def aspect_ratio(self) -> float:
        return self.span_m**2 / self.wing_area_m2


@dataclass(frozen=True, slots=True)
class TurbulenceScale:
    """Per-axis factors on the Dryden gusts (1: MIL-F-8785C as is). For sensitivity studies:
    which gust axis a result depends on (e.g. p 0: no roll gust). The noise streams are drawn
    the same whatever the factors, so a scaled run keeps the other axes' realisation."""

    u: float = _num(1.0, ge=0.0, le=5.0)
    v: float = _num(1.0, ge=0.0, le=5.0)
    w: float = _num(1.0, ge=0.0, le=5.0)
    p: float = _num(1.0, ge=0.0, le=5.0)
    q: float = _num(1.0, ge=0.0, le=5.0)
    r: float = _num(1.0, ge=0.0, le=5.0)


@dataclass(frozen=True, slots=True)
class WindParams:
    """Steady wind (direction it blows FROM, clockwise from north), Dryden, discrete gust."""

    speed_mps: float = _num(0.0, ge=0.0, le=40.0)
    direction_from_deg: float = _num(0.0, ge=-360.0, le=360.0)
    turbulence: bool = False
    w20_mps: float = _num(0.0, ge=0.0, le=30.0)  # wind at 20 ft; light 7.7, moderate 15.4
    gust: bool = False
    gust_start_s: float = _num(0.0, ge=0.0)
    gust_duration_s: float = _num(2.0, gt=0.0)
    gust_n_mps: float = _num(0.0)
    gust_e_mps: float = _num(0.0)
    gust_d_mps: float = _num(0.0)
    turbulence_scale: TurbulenceScale = field(default_factory=TurbulenceScale)
    #: p_g from MIL-F-8785C's own spectrum instead of plant-reference section 4's JSBSim form
    #: (wind.py); a sensitivity study of the roll gust, off by default
    roll_gust_8785c: bool = False

    @property
    def direction_from_rad(self) -> float:
        return math.radians(self.direction_from_deg)


T = TypeVar("T")


def as_float(value: Any) -> float | None:
    """``value`` as a float (an integer beyond any float: inf), or None when it is not a number
    (YAML's true / false are not numbers)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    try:
        return float(value)
    except OverflowError:
        return math.inf


def kind(value: Any) -> str:
    """The YAML-ish name of ``value``'s type, for an error: null, list, str, ..."""
    return "null" if value is None else type(value).__name__


def _check_number(value: Any, meta: Mapping[str, Any], where: str) -> float:
    x = as_float(value)
    if x is None:
        raise SitlConfigError(f"{where}: must be a number, got {value!r}")
    if not math.isfinite(x):
        raise SitlConfigError(f"{where}: must be finite, got {value!r}")
    for key, op in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")):
        bound = meta.get(key)
        if bound is None:
            continue
        holds = {"gt": x > bound, "ge": x >= bound, "lt": x < bound, "le": x <= bound}[key]
        if not holds:
            raise SitlConfigError(f"{where}: must be {op} {bound:g}, got {value!r}")
    return x


def at(source: str, path: str) -> str:
    """``source: path``, either part left out when empty: the head of an error message."""
    return ": ".join(part for part in (source, path) if part)


def load_dataclass(cls: type[T], mapping: Any, source: str, prefix: str = "") -> T:
    """Build the frozen dataclass ``cls`` from ``mapping``; absent keys keep their default.

    Nested dataclass fields take nested mappings (a nested key present with no value is an
    error, not its defaults). Unknown keys are errors (typos must not be silently ignored).
    Errors read ``source: prefix.key: ...``; ``source`` is the file (empty for a document that
    has none) and ``prefix`` the key path of ``mapping`` inside it."""
    where = at(source, prefix.rstrip("."))
    if mapping is None and not prefix:
        mapping = {}
    if not isinstance(mapping, Mapping):
        raise SitlConfigError(f"{where}: must be a mapping, got {kind(mapping)}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(str(k) for k in mapping if k not in fields)
    if unknown:
        raise SitlConfigError(f"{where}: unknown key(s) {', '.join(unknown)}; "
                              f"known: {', '.join(fields)}")
    values: dict[str, Any] = {}
    for name, f in fields.items():
        if name not in mapping:
            continue
        raw = mapping[name]
        hint = hints[name]
        here = at(source, f"{prefix}{name}")
        if dataclasses.is_dataclass(hint):
            values[name] = load_dataclass(typing.cast(type, hint), raw, source,
                                          f"{prefix}{name}.")
        elif hint is bool:
            if not isinstance(raw, bool):
                raise SitlConfigError(f"{here}: must be true or false, got {raw!r}")
            values[name] = raw
        elif hint is float:
            values[name] = _check_number(raw, f.metadata, here)
        else:  # pragma: no cover - only reachable if a new field type is added
            raise TypeError(f"{cls.__name__}.{name}: unsupported field type {hint!r}")
    return cls(**values)


def _cross_checks(p: AircraftParams, source: str) -> None:
    a = p.aero
    if a.CL_max <= a.CL0:
        raise SitlConfigError(f"{source}: aero.CL_max: must be > aero.CL0 ({a.CL0:g}), "
                              f"got {a.CL_max:g}")
    if p.ground.gear_depth_m >= p.span_m / 2:
        raise SitlConfigError(f"{source}: ground.gear_depth_m: must be < span_m / 2, "
                              f"got {p.ground.gear_depth_m:g}")
    if p.crash.hard_sink_mps > p.crash.max_sink_mps:
        raise SitlConfigError(f"{source}: crash.hard_sink_mps: must be <= crash.max_sink_mps "
                              f"({p.crash.max_sink_mps:g}), got {p.crash.hard_sink_mps:g}")


def load_aircraft_params(mapping: Any, source: str = "aircraft.yaml") -> AircraftParams:
    """AircraftParams from a parsed ``config/sitl/aircraft.yaml`` mapping."""
    params = load_dataclass(AircraftParams, mapping, source)
    _cross_checks(params, source)
    return params


def load_wind_params(mapping: Any, source: str = "wind.yaml") -> WindParams:
    """WindParams from a parsed ``config/sitl/wind.yaml`` mapping."""
    return load_dataclass(WindParams, mapping, source)


__all__ = [
    "AeroCoefficients", "AircraftParams", "CrashLimits", "GroundParams", "MassProperties",
    "PropulsionParams", "RunwayParams", "SitlConfigError", "TurbulenceScale", "WindParams",
    "as_float", "at", "kind", "load_aircraft_params", "load_dataclass", "load_wind_params",
]
