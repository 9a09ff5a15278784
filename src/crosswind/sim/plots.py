"""Plots of a flight record, in the spirit of the paper's Figs. 22 and 24 (matplotlib, Agg).

track.png: the 2D track (truth and estimate) against the planned path (pattern legs sampled),
waypoints and the runway; profile.png: height along the flight against the commanded height;
lateral.png: course command and response, bank, differential throttle (with DIFF_THR_MAX).
"""

from __future__ import annotations

import math
import pathlib
from typing import Any

import numpy as np

from crosswind.atomicfile import atomic_savefig
from crosswind.guidance.landing.sample import sample_pattern
from crosswind.sim.runner import Flight


def _pyplot() -> Any:
    # Agg before pyplot: no display, and no GUI toolkit is imported.
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _events(ax: Any, flight: Flight) -> None:
    for ev in flight.events:
        ax.axvline(ev.time_s, color="0.75", lw=0.8, zorder=0)


def plot_track(flight: Flight, path: pathlib.Path) -> pathlib.Path:
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 7.5))
    ref = sample_pattern(flight.pattern, 5.0)
    # East on x, north on y: the map view of the paper's figures.
    ax.plot([p.east for p in ref], [p.north for p in ref], "k--", lw=1.0, label="planned path")
    ax.plot(flight["est_e"], flight["est_n"], color="tab:orange", lw=0.8, label="estimate")
    if not np.all(np.isnan(flight["truth_n"])):
        ax.plot(flight["truth_e"], flight["truth_n"], color="tab:blue", lw=1.2, label="truth")
    rw = flight.pattern.spec.runway
    c, s = math.cos(rw.heading_rad), math.sin(rw.heading_rad)
    corners = [(a, r) for a, r in ((0, -1), (1, -1), (1, 1), (0, 1), (0, -1))]
    ax.plot([rw.threshold_ne[1] + a * rw.length_m * s + r * rw.width_m / 2 * c
             for a, r in corners],
            [rw.threshold_ne[0] + a * rw.length_m * c - r * rw.width_m / 2 * s
             for a, r in corners], color="tab:green", lw=1.5, label="runway")
    for w in flight.pattern.spec.waypoints:
        ax.plot(w.position_ned[1], w.position_ned[0], "k.", ms=4)
        ax.annotate(w.name, (w.position_ned[1], w.position_ned[0]), xytext=(4, 4),
                    textcoords="offset points", fontsize=8)
    for ev in flight.events:
        if ev.window is not None:
            i = int(np.argmin(np.abs(flight["t"] - ev.time_s)))
            ax.plot(flight["est_e"][i], flight["est_n"][i], "o", mfc="none",
                    color="tab:green" if ev.window.passed else "tab:red", ms=10,
                    label="window at G: " + ("met" if ev.window.passed else "missed"))
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, lw=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(f"{flight.name}: track (CASE {int(flight.pattern.case)}, {flight.transport})")
    return _save(fig, path)


def plot_profile(flight: Flight, path: pathlib.Path) -> pathlib.Path:
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(9, 4))
    t = flight["t"]
    ax.plot(t, flight["cmd_alt"], "k--", lw=1.0, label="commanded height")
    ax.plot(t, flight["est_h"], color="tab:orange", lw=0.8, label="estimate")
    if not np.all(np.isnan(flight["truth_h"])):
        ax.plot(t, flight["truth_h"], color="tab:blue", lw=1.2, label="truth")
    _events(ax, flight)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("height above runway (m)")
    ax.grid(True, lw=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(f"{flight.name}: altitude profile")
    return _save(fig, path)


def plot_lateral(flight: Flight, path: pathlib.Path) -> pathlib.Path:
    plt = _pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    t = flight["t"]
    ax = axes[0]
    # Unwrapped, the command drawn next to the response: no 0/360 jumps.
    course = np.unwrap(flight["est_course"])
    cmd = course + np.remainder(flight["cmd_course"] - course + math.pi, 2 * math.pi) - math.pi
    ax.plot(t, np.degrees(cmd), "k.", ms=1.5, label="course command")
    ax.plot(t, np.degrees(course), color="tab:orange", lw=0.8, label="course (estimate)")
    ax.set_ylabel("course (deg)")
    ax.legend(loc="best", fontsize=8)
    ax = axes[1]
    roll = flight["truth_roll"] if not np.all(np.isnan(flight["truth_roll"])) else flight[
        "est_roll"]
    ax.plot(t, np.degrees(roll), color="tab:blue", lw=1.0)
    ax.set_ylabel("bank (deg)")
    ax = axes[2]
    diff = (flight["thr_left"] - flight["thr_right"]) / 2.0
    ax.plot(t, diff, color="tab:purple", lw=0.8, label="(left - right) / 2")
    for sign in (1, -1):
        ax.axhline(sign * flight.diff_thr_max, color="tab:red", lw=0.8, ls=":")
    ax.set_ylabel("differential throttle")
    ax.set_xlabel("time (s)")
    ax.legend(loc="best", fontsize=8)
    for ax in axes:
        ax.grid(True, lw=0.3)
        _events(ax, flight)
    axes[0].set_title(f"{flight.name}: course, bank and differential throttle")
    return _save(fig, path)


def _save(fig: Any, path: pathlib.Path) -> pathlib.Path:
    """Rendered in memory, then replaced atomically: a failed write keeps the old plot."""
    import matplotlib.pyplot as plt

    try:
        fig.tight_layout()
        return atomic_savefig(fig, path, dpi=110)
    finally:
        fig.clf()
        plt.close(fig)


def write_plots(flight: Flight, out_dir: str | pathlib.Path) -> list[pathlib.Path]:
    """track.png, profile.png and lateral.png into ``out_dir`` (created); their paths."""
    d = pathlib.Path(out_dir)
    return [plot_track(flight, d / "track.png"), plot_profile(flight, d / "profile.png"),
            plot_lateral(flight, d / "lateral.png")]


__all__ = ["plot_lateral", "plot_profile", "plot_track", "write_plots"]
