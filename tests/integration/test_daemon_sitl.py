"""``crosswind run`` flying the SITL plant over UDP loopback, watched by a GCS on the plant's TCP
endpoint: the L-L landing in a 3 m/s crosswind, a GCS mode change mid-approach, and restarts
after a SIGKILL (hand_back and replan start-up policies).

The plant runs 8x faster than the wall clock (conftest.SPEEDUP), starting 150 m south of A
at 30 m, flying north. The daemon reaches the plant only through MAVLink; what it did is read
back from its decision log and its .tlog, what the aircraft did from the GCS's SIMSTATE (the
plant's truth) and heartbeats. The runway is the landing file's rectangle (the plant's is the
same: config/sitl/aircraft.yaml): threshold 150 m north of A, 300 m long, 50 m wide.
"""

from __future__ import annotations

import re
import signal
import time
from pathlib import Path
from typing import Any

import pytest

from crosswind.mavlink.params import ParamStore

from .conftest import (
    AUTO,
    GUIDED,
    LOITER,
    RTL,
    RUNWAY_N,
    DaemonProc,
    Gcs,
    Plant,
    Rig,
    assert_not_crashed,
    assert_stopped_on_runway,
    tail,
    tlog_messages,
    wait_until,
)

pytestmark = pytest.mark.integration

GUIDED_CHANGES = {43000, 43001, 43002}
G_HEIGHT_M, G_AIRSPEED = 15.0, 11.0  # G: 565 m AMSL over a 550 m runway; 11 m/s


def engaged(rig: Rig, **policies: Any) -> tuple[Plant, Gcs, DaemonProc]:
    """Plant, GCS and a daemon that requests GUIDED itself and engages."""
    plant = rig.plant()
    gcs = rig.gcs(plant)
    daemon = rig.daemon(plant, engage="request_guided", **policies)
    wait_until(lambda: gcs.has_text("landing engaged"), "the daemon to engage", 30.0)
    return plant, gcs, daemon


def guided_changes_after(messages: list[Any], index: int) -> int:
    return sum(1 for m in messages[index:] if m.get_type() == "COMMAND_INT"
               and m.get_srcComponent() == 191 and m.command in GUIDED_CHANGES)


def new_files(daemon: DaemonProc, pattern: str, before: set[Path]) -> list[Path]:
    return [p for p in daemon.logs(pattern) if p not in before]


def test_ll_landing_in_crosswind_meets_the_window_at_g_and_stops_on_the_runway(
        sitl_rig: Rig) -> None:
    _, gcs, daemon = engaged(sitl_rig)
    wait_until(lambda: gcs.has_text("window at G"), "the window check at G", 90.0)
    (window,) = [t for t in gcs.statustexts() if t.startswith("window at G")]
    records = daemon.decisions()
    (at_g,) = [r for r in records if any("window" in e and "at G" in e for e in r["events"])]
    lateral, height, airspeed = at_g["e"], at_g["h"] - G_HEIGHT_M, at_g["airspeed"] - G_AIRSPEED
    biases = f"lateral {lateral:+.1f} m, height {height:+.1f} m, airspeed {airspeed:+.1f} m/s"
    assert window.endswith(": land"), f"{window} ({biases})"
    assert abs(lateral) <= 6.0 and abs(height) <= 4.0 and abs(airspeed) <= 3.0, biases
    wait_until(lambda: gcs.has_text("landed and stopped"), "the stop on the runway", 60.0)
    lo, hi = RUNWAY_N
    records = daemon.decisions()
    touchdown = next(r for r in records if r["phase"] == "taxi")  # the daemon's estimate
    assert lo <= touchdown["n"] <= hi, f"touched down {touchdown['n']:.1f} m north of A"
    # "landed and stopped" is the daemon's word, from the autopilot's estimate: a wreck on
    # the runway is landed and stopped too. The plant's heartbeats tell a crash.
    assert_not_crashed(gcs)
    # The daemon declares the stop on its own (noisy) estimate below 0.5 m/s, so the aircraft
    # may still be rolling out the last decimetres: it must come to rest within a few seconds.
    assert_stopped_on_runway(gcs, 10.0)
    assert records[-1]["phase"] in ("taxi", "stopped")


def test_with_the_air_mass_switch_the_entry_flies_in_the_wind_and_still_meets_g(
        sitl_rig: Rig) -> None:
    # CW_TROCHOID on the autopilot's WIND message (CW_WIND_SRC 1), set in the parameter store
    # before start-up: the plant starts 150 m south of A, so the daemon flies an entry, drawn
    # in the air mass of the 3 m/s crosswind; it must still join A-B and pass the window.
    state = sitl_rig.tmp / "state-air"
    state.mkdir(parents=True)
    ParamStore(state / "params.json").save({"CW_TROCHOID": 1.0, "CW_WIND_SRC": 1.0})
    plant = sitl_rig.plant()
    gcs = sitl_rig.gcs(plant)
    daemon = sitl_rig.daemon(plant, state_dir=state, engage="request_guided")
    wait_until(lambda: gcs.has_text("window at G"), "the window check at G", 120.0)
    assert "entry and go-around in the air mass" in daemon.log.read_text()
    legs = [r["leg"] for r in daemon.decisions()]
    assert any(leg.startswith("entry (air mass)") for leg in legs), sorted(set(legs))
    assert "A-B" in legs
    (window,) = [t for t in gcs.statustexts() if t.startswith("window at G")]
    assert window.endswith(": land"), window


# AUTO without a mission ends the (empty) mission at once and switches to RTL, as ArduPlane
# does ("Mission complete, changing mode to RTL"): the plant may report either.
@pytest.mark.parametrize(("gcs_mode", "plant_modes"), [(LOITER, {LOITER}), (AUTO, {AUTO, RTL})])
def test_gcs_mode_change_mid_approach_makes_the_daemon_passive(
        sitl_rig: Rig, gcs_mode: int, plant_modes: set[int]) -> None:
    _, gcs, daemon = engaged(sitl_rig)
    wait_until(lambda: gcs.has_text("pattern -> approach"), "the approach", 90.0)
    gcs.set_mode(gcs_mode)
    wait_until(lambda: gcs.plant_mode() in plant_modes, f"the plant in {plant_modes}", 10.0)
    seen = len(gcs.of_type("HEARTBEAT", component=1))
    wait_until(lambda: len(gcs.of_type("HEARTBEAT", component=1)) >= seen + 16,
               "16 more plant heartbeats (16 s simulated)", 30.0)
    assert daemon.stop(signal.SIGTERM) == 0
    assert gcs.plant_mode() in plant_modes  # passive: no hand-back, no GUIDED request
    messages = tlog_messages(daemon.logs("crosswind-*.tlog")[-1])
    changed = next(i for i, m in enumerate(messages)
                   if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1
                   and m.custom_mode in plant_modes)
    assert guided_changes_after(messages, 0) > 0  # it did command before
    assert guided_changes_after(messages, changed) == 0, tail(daemon.log)
    mode_requests = [m for m in messages if m.get_type() == "COMMAND_LONG"
                     and m.get_srcComponent() == 191 and m.command == 176]
    assert len(mode_requests) == 1 and mode_requests[0].param2 == GUIDED  # its request only
    log = daemon.log.read_text()
    assert re.search(r"mode changed to (\d+) by someone else: passive", log), tail(daemon.log)
    assert "hand-back" not in log


def kill_mid_pattern(rig: Rig, **policies: Any) -> tuple[Plant, Gcs, DaemonProc, set[Path]]:
    """Engage, fly into the pattern (leg B-C or later), SIGKILL the daemon: the plant stays in
    GUIDED on its last (stale) targets, which never time out."""
    plant, gcs, first = engaged(rig)
    wait_until(lambda: any(r["leg"] in ("B-C", "arc C", "C-D") for r in first.decisions()),
               "the B-C leg", 60.0)
    first.kill()
    assert gcs.plant_mode() == GUIDED
    before = set(first.logs("*"))
    time.sleep(1.1)  # new log files: their names carry the start time to the second
    return plant, gcs, first, before


def test_restart_after_sigkill_hands_back_under_the_default_policy(sitl_rig: Rig) -> None:
    plant, gcs, first, before = kill_mid_pattern(sitl_rig)
    second = sitl_rig.daemon(plant, state_dir=first.state_dir)  # on_startup_in_guided default
    wait_until(lambda: gcs.plant_mode() == LOITER, "the hand-back to LOITER", 30.0)
    assert gcs.has_text("already in GUIDED at start: handing back")
    seen = len(gcs.of_type("HEARTBEAT", component=1))
    wait_until(lambda: len(gcs.of_type("HEARTBEAT", component=1)) >= seen + 8,
               "8 more plant heartbeats", 30.0)
    assert second.stop() == 0
    (tlog,) = new_files(second, "crosswind-*.tlog", before)
    assert guided_changes_after(tlog_messages(tlog), 0) == 0  # never a stale setpoint
    assert gcs.plant_mode() == LOITER


def test_restart_after_sigkill_plans_a_fresh_entry_under_replan(sitl_rig: Rig) -> None:
    plant, gcs, first, before = kill_mid_pattern(sitl_rig)
    old = first.decisions()[-1]
    second = sitl_rig.daemon(plant, state_dir=first.state_dir, on_startup_in_guided="replan")

    def records() -> list[dict[str, Any]]:
        files = new_files(second, "decisions-*.jsonl", before)
        return second.decisions(files[0]) if files else []

    wait_until(lambda: len(records()) >= 5, "the new process's first decisions", 30.0)
    fresh = records()[0]
    assert fresh["phase"] == "entry" and fresh["leg"].startswith("entry"), (fresh, old)
    assert old["phase"] == "pattern"  # what a resumed landing would have continued
    assert gcs.plant_mode() == GUIDED  # re-planned, not handed back
    assert len([t for t in gcs.statustexts() if "landing engaged" in t]) == 2
    assert second.stop() == 0
    assert gcs.has_text("shutdown while commanding")
    wait_until(lambda: gcs.plant_mode() == LOITER, "the hand-back at SIGTERM", 10.0)
    assert re.search(r"hand-back loiter: mode 12 -> ACCEPTED", second.log.read_text())
