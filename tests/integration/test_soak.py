"""Soak: consecutive SITL landings, each with a fault drawn at random, none may end badly.

Each landing is a fresh plant, proxy and daemon (request_guided) flown until its first
decision at G, or until the fault ends the engagement. The fault comes from a seeded draw:
link impairments (loss, latency, duplicates, reordering, corruption), a telemetry blackout, a
GCS taking over, a burst of 500 m position jumps, or the autopilot denying speeds. Whatever
happens the outcome must be the defined one for that fault (landed or went around; handed
back; passive), the daemon alive and leaving with exit 0, and the aircraft never on the
ground beside the runway or short of it (an overrun past its end is counted). CI runs SHORT;
CROSSWIND_FULL=1 runs FULL of them and writes the result into docs/reliability.md.

Also here: the reliability table's renderer (tests/reliability_table.py), which the soak and
every other recording test feed.
"""

from __future__ import annotations

import datetime as dt
import os
import random
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from .conftest import (
    LANDING,
    ORIGIN,
    RUNWAY_E,
    RUNWAY_HALF_WIDTH,
    RUNWAY_N,
    Rig,
    assert_not_crashed,
    wait_until,
)
from .faultproxy import Direction, Faults
from .faults import FAST, GUIDED, LOITER, Flight, Injector, fly

if TYPE_CHECKING:
    from conftest import Reliability

FULL_RUN = os.environ.get("CROSSWIND_FULL") == "1"
FULL, SHORT = 30, 3
COMMAND = "CROSSWIND_FULL=1 .venv/bin/python -m pytest -q tests/integration/test_soak.py"
_RUNWAY = LANDING["runway"]  # along +X (heading 0) from its threshold (conftest)
FLYING = {"landed", "went around"}


@dataclass(frozen=True)
class Fault:
    name: str
    expected: frozenset[str]  # the outcomes that are correct for it
    inject: Callable[[Flight], None]  # called once the landing is in the pattern


def impair(**kw: float) -> Callable[[Flight], None]:
    def go(flight: Flight) -> None:
        # Latencies are given in the aircraft's time: the plant runs FAST times the wall clock.
        faults = Faults(**{k: v / FAST if k.endswith("_s") else v for k, v in kw.items()})
        for d in Direction:
            flight.proxy.set_faults(d, faults)
    return go


def blackout(flight: Flight) -> None:
    flight.proxy.blackout(True, Direction.DOWN)
    wait_until(lambda: "telemetry lost" in flight.daemon_log(), "the telemetry timeout", 15.0)
    flight.proxy.blackout(False)


def gcs_takes_over(flight: Flight) -> None:
    flight.gcs.set_mode(LOITER)


def jumps(flight: Flight) -> None:
    injector = Injector("GLOBAL_POSITION_INT",
                        lambda m: setattr(m, "lat", m.lat + 44_966), 10)
    flight.proxy.set_rewrite(Direction.DOWN, injector)
    injector.arm()
    wait_until(injector.done, "10 position jumps", 20.0)
    hit = {t / 1000.0 for t in injector.hit_times_ms}
    assert [r for r in flight.records() if r["t"] in hit] == []


def denied_speeds(flight: Flight) -> None:
    flight.gcs.send(mavlink2.MAVLink_param_set_message(
        1, 1, b"AIRSPEED_MIN", 17.0, mavlink2.MAV_PARAM_TYPE_REAL32))


def fault_menu(rng: random.Random) -> Fault:
    """One fault, drawn: the link impairments get random strengths."""
    loss, delay = rng.choice((0.02, 0.05, 0.1, 0.2)), rng.choice((0.02, 0.05, 0.1, 0.2))
    menu = [
        Fault("none", frozenset(FLYING), lambda f: None),
        Fault(f"{loss:.0%} loss + {delay * 1000:.0f} ms latency", frozenset(FLYING),
              impair(loss=loss, delay_s=delay, jitter_s=delay / 2)),
        Fault("5 % duplicates + 5 % reordering", frozenset(FLYING),
              impair(duplicate=0.05, reorder=0.05)),
        Fault("2 % corrupted datagrams", frozenset(FLYING), impair(corrupt=0.02)),
        Fault("telemetry blackout past CW_TLM_TIMEOUT", frozenset({"handed back"}), blackout),
        Fault("GCS selects LOITER", frozenset({"passive"}), gcs_takes_over),
        Fault("10 position jumps of 500 m", frozenset(FLYING), jumps),
        Fault("speeds DENIED (AIRSPEED_MIN 17)", frozenset({"handed back"}), denied_speeds),
    ]
    return rng.choice(menu)


def outcome(flight: Flight) -> str | None:
    """The landing's outcome: the first decisive line of the daemon's log, None while there
    is none (a met window decides only with the stop on the runway, or a later hand-back)."""
    met = False
    for line in flight.daemon_log().splitlines():
        if "engagement active -> handed_back" in line:
            return "handed back"
        if "by someone else: passive" in line:
            return "passive"
        if "window at G:" in line:
            if line.endswith(": go around"):
                return "went around"
            if line.endswith(": hand back"):
                continue  # the last attempt missed: the hand-back line follows
            met = True
        if met and "landed and stopped" in line:
            return "landed"
    return None


def ground_track(flight: Flight) -> list[tuple[float, float]]:
    """(north, east) of every position the autopilot reported within 1 m of the ground
    (home is the runway datum), in order."""
    out = []
    for s in flight.gcs.of_type("GLOBAL_POSITION_INT", component=1):
        if s.relative_alt < 1000:
            north, east, _ = ORIGIN.to_ned(s.lat / 1e7, s.lon / 1e7, 550.0)
            out.append((north, east))
    return out


def off_runway(track: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Ground positions that are a crash: a touchdown short of the threshold or beside the
    runway, or a roll off its side. A roll past the far end is an overrun, counted apart."""
    bad = [(n, e) for n, e in track if abs(e - RUNWAY_E) > RUNWAY_HALF_WIDTH]
    if track and not RUNWAY_N[0] <= track[0][0] <= RUNWAY_N[1]:
        bad.insert(0, track[0])
    return bad


def fly_one(rig: Rig, request: pytest.FixtureRequest, seed: int,
            fault: Fault) -> tuple[str, float]:
    """One landing with ``fault``: its outcome and how far it rolled past the runway end."""
    flight = fly(rig, request, seed=seed)
    flight.wait_phase({"pattern"}, 60.0)
    fault.inject(flight)
    wait_until(lambda: outcome(flight) is not None, f"an outcome after '{fault.name}'", 180.0)
    result = outcome(flight)
    assert result is not None
    assert flight.daemon.alive(), "the daemon died"
    if result == "handed back":
        wait_until(lambda: flight.gcs.plant_mode() == LOITER, "the plant in LOITER", 20.0)
    if result == "passive":  # the daemon may read the heartbeat before the GCS does
        wait_until(lambda: flight.gcs.plant_mode() == LOITER, "the GCS's LOITER", 10.0)
    if result in FLYING:
        assert flight.gcs.plant_mode() == GUIDED
    assert flight.gcs.of_type("GLOBAL_POSITION_INT", component=1)  # the check had data
    track = ground_track(flight)
    assert off_runway(track) == []
    # Whatever the outcome: the daemon's "landed and stopped" rests on the autopilot's
    # estimate, and so does the track above; the plant's heartbeats tell a crash.
    assert_not_crashed(flight.gcs)
    assert flight.daemon.stop() == 0
    overrun = max((n - RUNWAY_N[1] for n, _ in track), default=0.0)
    return result, overrun


@pytest.mark.slow
@pytest.mark.integration
@pytest.mark.timeout(3600 if FULL_RUN else 300)
def test_soak_consecutive_landings_with_random_faults_end_in_a_defined_state(
        tmp_path: Path, request: pytest.FixtureRequest, reliability: Reliability) -> None:
    assert _RUNWAY["heading_deg"] == 0.0, "off_runway assumes a runway along +X (north)"
    landings = FULL if FULL_RUN else SHORT
    category = "soak" if FULL_RUN else "soak (short)"
    reliability.replaces(category)  # faults not drawn this time must not linger in the table
    rng = random.Random(2026)
    results: Counter[str] = Counter()
    faults: Counter[str] = Counter()
    overruns: list[float] = []
    started = time.monotonic()
    for k in range(landings):
        fault = fault_menu(rng)
        (tmp_path / f"landing-{k}").mkdir()
        rig = Rig(tmp_path / f"landing-{k}", request.node)  # this landing's logs on failure
        try:
            result, overrun = fly_one(rig, request, 100 + k, fault)
        finally:
            rig.close()
        assert result in fault.expected, f"landing {k}: '{fault.name}' ended '{result}'"
        results[result] += 1
        faults[fault.name] += 1
        # The short CI run has its own rows: it must not replace the full run's counts.
        reliability.record(category, fault.name, result)
        if overrun > 0.0:
            overruns.append(overrun)
            reliability.record(category, "stop past the runway end (landing tuning)",
                               "landed, overran the end")
    assert sum(results.values()) == landings
    if FULL_RUN:
        minutes = (time.monotonic() - started) / 60.0
        summary = ", ".join(f"{n} {r}" for r, n in sorted(results.items()))
        reliability.note("Soak (full run)", (
            f"`{COMMAND}` (marked slow; CI runs {SHORT} landings without CROSSWIND_FULL). "
            f"Last full run {dt.datetime.now(dt.UTC):%Y-%m-%d %H:%M} UTC: {landings} "
            f"consecutive landings at {FAST:g}x in {minutes:.1f} min, faults drawn with seed "
            f"2026 ({len(faults)} kinds), every one ended in its defined state: {summary}; "
            "the daemon never died and always exited 0, the aircraft never touched down off "
            f"the runway nor left its side; {len(overruns)} stop(s) past its far end "
            f"(at most {max(overruns, default=0.0):.1f} m)."))


# -- the table's renderer ---------------------------------------------------------------------

def test_reliability_table_merges_counts_keeps_unrecorded_rows_and_flags_xfails(
        tmp_path: Path) -> None:
    from reliability_table import Collector, read_previous, write_table

    path = tmp_path / "reliability.md"
    old = Collector()
    old.record("t0", "fuzz", "random bytes", "no crash", 500)
    old.record("t1", "link", "blackout", "handed back")
    old.finish("t0", "passed", "2026-01-01")
    old.finish("t1", "passed", "2026-01-01")
    assert write_table(path, old, {"passed": 2}, dt.date(2026, 1, 1))

    new = Collector()
    new.record("t2", "link", "blackout", "handed back", 2)
    new.record("t3", "link", "blackout", "handed back")
    new.record("t4", "link", "10 % loss", "landed")
    new.record("t5", "link", "100 ms", "landed")
    new.finish("t5", "xpassed", "2026-02-02")
    new.finish("t2", "passed", "2026-02-02")
    new.finish("t3", "passed", "2026-02-02")
    new.finish("t4", "xfailed", "2026-02-02")
    assert write_table(path, new, {"passed": 2, "xfailed": 1}, dt.date(2026, 2, 2))
    text = path.read_text()
    assert "Last run: 2026-02-02 (2 passed, 1 xfailed)." in text
    assert "| fuzz | random bytes | 500 | no crash | 2026-01-01 |" in text  # kept
    assert "| link | blackout | 3 | handed back | 2026-02-02 |" in text  # replaced, summed
    assert "| link | 10 % loss | 1 | landed (xfail: known problem) | 2026-02-02 |" in text
    assert "| link | 100 ms | 1 | landed (xpass: the known problem did not show) |" in text
    rows, _ = read_previous(path)
    assert len(rows) == 4
    only = Collector()  # a partial run: one fault of a category, the others stay
    only.record("t6", "link", "10 % loss", "went around")
    only.finish("t6", "passed", "2026-03-03")
    assert write_table(path, only, {"passed": 1}, dt.date(2026, 3, 3))
    text = path.read_text()
    assert "| link | 10 % loss | 1 | went around | 2026-03-03 |" in text
    assert "| link | blackout | 3 | handed back | 2026-02-02 |" in text
    whole = Collector()  # a run that records all of "link": the unrecorded faults go
    whole.replaces("link")
    whole.record("t7", "link", "blackout", "handed back")
    whole.finish("t7", "passed", "2026-04-04")
    assert write_table(path, whole, {"passed": 1}, dt.date(2026, 4, 4))
    text = path.read_text()
    assert "| link | blackout | 1 | handed back | 2026-04-04 |" in text
    assert "10 % loss" not in text and "| fuzz | random bytes | 500 |" in text
    assert not write_table(path, Collector(), {"passed": 1})  # nothing recorded: untouched
    assert path.read_text() == text


def test_reliability_record_names_the_bad_field() -> None:
    from reliability_table import Collector, ReliabilityError

    with pytest.raises(ReliabilityError, match=r"count 0: must be an int >= 1"):
        Collector().record("t", "link", "loss", "landed", 0)
    with pytest.raises(ReliabilityError, match=r"fault 'a\|b': no '\|' or newline"):
        Collector().record("t", "link", "a|b", "landed")
    with pytest.raises(ReliabilityError, match=r"outcome '': must be text"):
        Collector().record("t", "link", "loss", "")

