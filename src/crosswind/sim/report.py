"""The landing report of a flight record: window at G, go-arounds, touchdown, stop, saturation.

Computed from a ``Flight`` alone (in-process or rebuilt from the demo's MAVLink logs), so the
two transports are reported the same way. Definitions:

- Window at G (paper section 2): the controller's decision on its estimate (the event), and
  the same three biases of the TRUE state at that update (check_window on the truth columns;
  NaN where the transport has no truth, e.g. SIMSTATE carries no altitude or airspeed).
- Touchdown: the first row on the ground after an airborne row; the point is that row's
  position along / right of the runway threshold; airspeed and sink rate are the last airborne
  row's (sink = +down velocity).
- Differential throttle saturated, airborne rows only: |left - right| / 2 at DIFF_THR_MAX, or a
  motor clipped at 0 or 1 while a differential is applied (one motor clipping changes the total
  thrust, paper section 1). Each row counts for the time to the next row.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from crosswind.guidance.landing.machine import BALKABLE_PHASES, LandingPhase, check_window
from crosswind.guidance.primitives import Line
from crosswind.guidance.state import AircraftState
from crosswind.sim.runner import Flight, FloatArray

SATURATION_TOL = 2e-3
"""Throttle tolerance of the saturation test: SERVO_OUTPUT_RAW carries 1 us of 1000 us."""


@dataclass(frozen=True)
class Biases:
    """Signed biases at G: lateral (m, + right of the approach), height (m, + above h_G),
    airspeed (m/s, + faster than V_G)."""

    lateral_m: float
    height_m: float
    airspeed_mps: float


@dataclass(frozen=True)
class WindowCheck:
    time_s: float
    passed: bool
    estimate: Biases
    truth: Biases
    failures: tuple[str, ...]


@dataclass(frozen=True)
class Touchdown:
    time_s: float
    along_m: float
    right_m: float
    airspeed_mps: float
    sink_mps: float
    on_runway: bool


@dataclass(frozen=True)
class StopPoint:
    time_s: float
    along_m: float
    right_m: float
    on_runway: bool


@dataclass(frozen=True)
class LandingReport:
    name: str
    transport: str
    case: int
    radius_m: float | None
    duration_s: float
    end_reason: str
    final_phase: str
    windows: tuple[WindowCheck, ...]
    go_arounds: int
    early: int  # go-arounds / hand-backs before G on the window forecast (CW_WIN_PREDICT)
    balked: int  # go-arounds / hand-backs from between G and touchdown (CW_BALK_ROLL)
    touchdown: Touchdown | None
    crash_reason: str | None
    stop: StopPoint | None
    saturated_s: float
    airborne_s: float
    max_bank_deg: float
    commands_sent: int
    commands_refused: int | None
    engaged_at_s: float


_BALK_TO = frozenset({LandingPhase.GO_AROUND, LandingPhase.HAND_BACK})


def _pick(flight: Flight, key: str) -> FloatArray:
    """The truth column where it is known, else the estimate (row by row)."""
    truth, est = flight[f"truth_{key}"], flight[f"est_{key}"]
    return np.where(np.isnan(truth), est, truth)


def _row(flight: Flight, t: float) -> int:
    return int(np.argmin(np.abs(flight["t"] - t)))


def _truth_window(flight: Flight, t: float) -> Biases:
    p = flight.pattern
    approach = p.legs[p.gate_index].primitive
    assert isinstance(approach, Line)
    g = p.spec.wp("G")
    i = _row(flight, t)
    s = AircraftState(t, (float(flight["truth_n"][i]), float(flight["truth_e"][i]),
                          -float(flight["truth_h"][i])), (0.0, 0.0, 0.0),
                      float(flight["truth_airspeed"][i]))
    w = check_window(approach, g.altitude_m, g.airspeed_mps, s, p.spec.window)
    return Biases(w.lateral_m, w.height_m, w.airspeed_mps)


def saturated_mask(flight: Flight) -> np.ndarray:
    """Rows where the differential throttle is saturated (module docstring)."""
    left, right = flight["thr_left"], flight["thr_right"]
    diff = np.abs(left - right) / 2.0
    at_limit = diff >= flight.diff_thr_max - SATURATION_TOL
    clipped = ((np.minimum(left, right) <= SATURATION_TOL)
               | (np.maximum(left, right) >= 1.0 - SATURATION_TOL)) & (diff > SATURATION_TOL)
    airborne = flight["on_ground"] < 0.5
    return np.asarray((at_limit | clipped) & airborne, dtype=bool)


def _row_durations(t: FloatArray) -> FloatArray:
    return np.append(np.diff(t), 0.0) if len(t) else t


def _touchdown(flight: Flight) -> Touchdown | None:
    ground = flight["on_ground"] >= 0.5
    idx = np.flatnonzero(ground[1:] & ~ground[:-1])
    if len(idx) == 0:
        return None
    i = int(idx[0]) + 1
    rw = flight.pattern.spec.runway
    n, e = _pick(flight, "n"), _pick(flight, "e")
    point = (float(n[i]), float(e[i]))
    return Touchdown(float(flight["t"][i]), rw.along_m(point), rw.right_m(point),
                     float(_pick(flight, "airspeed")[i - 1]), float(_pick(flight, "vd")[i - 1]),
                     rw.contains(point))


def _stop(flight: Flight) -> StopPoint | None:
    if not len(flight) or flight["on_ground"][-1] < 0.5:
        return None
    rw = flight.pattern.spec.runway
    point = (float(_pick(flight, "n")[-1]), float(_pick(flight, "e")[-1]))
    return StopPoint(float(flight["t"][-1]), rw.along_m(point), rw.right_m(point),
                     rw.contains(point))


def build_report(flight: Flight) -> LandingReport:
    """Everything the text and JSON reports show (definitions in the module docstring)."""
    windows = []
    for ev in flight.events:
        if ev.window is None:
            continue
        w = ev.window
        windows.append(WindowCheck(ev.time_s, w.passed,
                                   Biases(w.lateral_m, w.height_m, w.airspeed_mps),
                                   _truth_window(flight, ev.time_s), w.failures()))
    t = flight["t"]
    dt = _row_durations(t)
    airborne = flight["on_ground"] < 0.5
    roll = _pick(flight, "roll")[airborne]
    p = flight.pattern
    return LandingReport(
        name=flight.name, transport=flight.transport, case=int(p.case), radius_m=p.radius_m,
        # From engagement: an in-process record may start earlier (FBWA before GUIDED).
        duration_s=float(t[-1] - max(t[0], flight.engaged_at_s)) if len(t) else 0.0,
        end_reason=flight.end_reason,
        final_phase=next((ph for ph in reversed(flight.phase) if ph), ""),
        windows=tuple(windows),
        go_arounds=sum(ev.phase_to is LandingPhase.GO_AROUND for ev in flight.events),
        balked=sum(ev.phase_from in BALKABLE_PHASES and ev.phase_to in _BALK_TO
                   for ev in flight.events),
        # Before G the only abort is the forecast's: the window itself is checked at G.
        early=sum(ev.phase_from is LandingPhase.APPROACH and ev.phase_to in _BALK_TO
                  and ev.window is None for ev in flight.events),
        touchdown=_touchdown(flight),
        crash_reason=flight.crash_reason,
        stop=_stop(flight),
        saturated_s=float(np.sum(dt[saturated_mask(flight)])),
        airborne_s=float(np.sum(dt[airborne])),
        max_bank_deg=float(np.degrees(np.nanmax(np.abs(roll)))) if len(roll) else math.nan,
        commands_sent=flight.commands_sent,
        commands_refused=flight.commands_refused,
        engaged_at_s=flight.engaged_at_s,
    )


# --- output ----------------------------------------------------------------------------------


def _f(v: float, fmt: str = "+.1f") -> str:
    return "-" if v is None or not math.isfinite(v) else format(v, fmt)


def format_text(r: LandingReport) -> str:
    """One screen: the decision at G first, then touchdown, stop and the throttle."""
    radius = "-" if r.radius_m is None else f"{r.radius_m:.0f} m"
    lines = [
        f"landing report: {r.name} ({r.transport}), CASE {r.case}, radius {radius}",
        f"flown {r.duration_s:.1f} s from engagement at {r.engaged_at_s:.1f} s; "
        f"ended: {r.end_reason} (phase {r.final_phase or '-'})",
    ]
    if not r.windows:
        lines.append("window at G: not reached")
    for k, w in enumerate(r.windows, 1):
        e, t = w.estimate, w.truth
        decision = "LAND (window met)" if w.passed else "GO AROUND (" + ", ".join(w.failures) + ")"
        lines += [
            f"window at G #{k} at {w.time_s:.1f} s: {decision}",
            f"   {'':9}{'lateral m':>11}{'height m':>10}{'airspeed m/s':>14}",
            f"   estimate {_f(e.lateral_m):>10}{_f(e.height_m):>10}{_f(e.airspeed_mps):>14}",
            f"   truth    {_f(t.lateral_m):>10}{_f(t.height_m):>10}{_f(t.airspeed_mps):>14}",
        ]
    balked = f" ({r.balked} balked after G)" if r.balked else ""
    early = f" ({r.early} early, on the window forecast)" if r.early else ""
    lines.append(f"go-arounds: {r.go_arounds}{early}{balked}")
    td = r.touchdown
    if td is None:
        lines.append("touchdown: none")
    else:
        where = "on the runway" if td.on_runway else "OFF the runway"
        lines.append(f"touchdown at {td.time_s:.1f} s: {td.along_m:.1f} m past the threshold, "
                     f"{td.right_m:+.1f} m right ({where}); airspeed {td.airspeed_mps:.1f} m/s, "
                     f"sink {td.sink_mps:.2f} m/s")
    if r.crash_reason:
        lines.append(f"CRASH: {r.crash_reason}")
    if r.stop is not None:
        where = "on the runway" if r.stop.on_runway else "OFF the runway"
        lines.append(f"stopped at {r.stop.time_s:.1f} s: {r.stop.along_m:.1f} m past the "
                     f"threshold, {r.stop.right_m:+.1f} m right ({where})")
    share = 100.0 * r.saturated_s / r.airborne_s if r.airborne_s > 0 else 0.0
    lines += [
        f"differential throttle saturated: {r.saturated_s:.1f} s of {r.airborne_s:.1f} s "
        f"airborne ({share:.0f} %); max bank {_f(r.max_bank_deg, '.1f')} deg",
        f"setpoint commands: {r.commands_sent} sent, "
        + ("refusals not observable" if r.commands_refused is None
           else f"{r.commands_refused} refused"),
    ]
    return "\n".join(lines)


def _clean(v: Any) -> Any:
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_clean(x) for x in v]
    return v


def to_json(r: LandingReport) -> str:
    """The report as JSON (NaN, i.e. not measured, becomes null)."""
    return json.dumps(_clean(asdict(r)), indent=1)


__all__ = ["Biases", "LandingReport", "StopPoint", "Touchdown", "WindowCheck", "build_report",
           "format_text", "saturated_mask", "to_json"]
