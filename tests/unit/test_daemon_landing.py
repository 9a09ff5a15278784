"""A whole L-L landing through the daemon against the scripted ArduPlane: STATUSTEXT, the window
result at G, the stop on the runway, the decision JSONL and the .tlog read back by pymavlink.

The point-mass fake flies the GUIDED targets well (perfect estimates, no lateral lag beyond
its 1 s course loop), so in a 3 m/s crosswind from the west it meets the window at G; what
is tested is the daemon's bookkeeping of that flight, not the plant (integration tests fly the
SITL plant). One flight, shared by the tests of this module (about 140 s of fake time).
"""

from __future__ import annotations

import asyncio
import itertools
import json
import re
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
from test_daemon import at_a
from test_daemon_fakes import (
    ACCEPTED,
    AUTO,
    DENIED,
    GUIDED,
    FakeArduPlane,
    Flight,
    pattern_radius_m,
)

from crosswind.mavlink.codec import dialect
from crosswind.service.config import FinalPhasePolicy
from crosswind.service.engagement import Engagement

WIND_FROM_WEST = (0.0, 3.0)  # blowing toward the east: a pure crosswind on the runway
G_HEIGHT_M, G_AIRSPEED = 15.0, 11.0  # G: 565 m AMSL (runway 550), 11 m/s (Table 6)


def decisions(state_dir: Path) -> list[dict[str, Any]]:
    (path,) = (state_dir / "logs").glob("decisions-*.jsonl")
    return [json.loads(line) for line in path.read_text().splitlines()]


@dataclass
class Landing:
    plane: FakeArduPlane
    state_dir: Path
    final_phase: Engagement
    exit_code: int
    reports_while_active: int

    def decisions(self) -> list[dict[str, Any]]:
        return decisions(self.state_dir)

    def tlog(self) -> Path:
        (path,) = (self.state_dir / "logs").glob("crosswind-*.tlog")
        return path


@pytest.fixture(scope="module")
def landing(tmp_path_factory: pytest.TempPathFactory) -> Landing:
    state_dir = tmp_path_factory.mktemp("landing")

    async def fly() -> Landing:
        f = Flight(state_dir, air=at_a(), wind_ned=WIND_FROM_WEST)
        await f.start()
        await f.fly(1.0)
        f.plane.set_mode(GUIDED)
        before = f.plane.position_reports
        done = await f.fly(300.0, until=lambda: f.daemon.engagement.phase is not
                           Engagement.ACTIVE and f.plane.position_reports > before + 1)
        assert done, "the landing did not finish within 300 s of fake time"
        active = f.plane.position_reports - before
        final = f.daemon.engagement.phase
        await f.fly(2.0)
        code = await f.stop()
        return Landing(f.plane, state_dir, final, code, active)

    return asyncio.run(fly())


def test_landing_completes_and_shutdown_after_it_changes_no_mode(landing: Landing) -> None:
    assert landing.final_phase is Engagement.COMPLETE
    assert landing.exit_code == 0
    assert landing.plane.mode_requests == []  # landed and stopped: nothing to hand back


def test_statustext_reports_the_engagement_every_phase_change_and_the_window(
        landing: Landing) -> None:
    texts = landing.plane.statustexts()
    patterns = [
        rf"crosswind: landing engaged, CASE 2, R {pattern_radius_m():.0f} m",
        r"crosswind: entry -> pattern: entry path flown: at A",
        r"crosswind: pattern -> approach: past E: approach",
        r"window at G: lateral \d+\.\d m, height \d+\.\d m, airspeed \d+\.\d m/s: land",
        r"crosswind: land_no_return -> short_approach: committed: short approach",
        r"crosswind: short_approach -> flaring: flare height and speed reached",
        r"crosswind: flaring -> taxi: on the ground: idle throttle, taxi",
        r"crosswind: taxi -> stopped: ground speed 0\.\d\d m/s < 0\.5 m/s",
        r"crosswind: landed and stopped",
    ]
    assert len(texts) == len(patterns), texts
    for text, pattern in zip(texts, patterns, strict=True):
        assert re.fullmatch(pattern, text), (text, pattern)


def test_window_text_states_the_biases_of_the_state_logged_at_g(landing: Landing) -> None:
    (window,) = [t for t in landing.plane.statustexts() if t.startswith("window at G")]
    lateral, height, airspeed = (float(v) for v in re.findall(r"(\d+\.\d) m", window)[:2] +
                                 re.findall(r"(\d+\.\d) m/s", window))
    (at_g,) = [r for r in landing.decisions() if any("window met at G" in e
                                                     for e in r["events"])]
    # The approach line F-G runs north along east = 0: the lateral bias is the east offset.
    assert lateral == pytest.approx(abs(at_g["e"]), abs=0.051)
    assert height == pytest.approx(abs(at_g["h"] - G_HEIGHT_M), abs=0.051)
    assert airspeed == pytest.approx(abs(at_g["airspeed"] - G_AIRSPEED), abs=0.051)
    assert lateral <= 6.0 and height <= 4.0 and airspeed <= 3.0  # inside the window: land
    assert 170.0 <= at_g["n"] <= 190.0  # G is 180 m north of A
    # the structured window of that record: the same biases, signed
    w = at_g["window"]
    assert w["passed"] is True and abs(w["lateral_m"]) == pytest.approx(lateral, abs=0.051)
    assert w["height_m"] == pytest.approx(at_g["h"] - G_HEIGHT_M, abs=1e-9)
    assert [r for r in landing.decisions() if r["window"] is not None] == [at_g]


def test_aircraft_touches_down_on_the_runway_and_stops(landing: Landing) -> None:
    # Where it stops is the fake's braking (2 m/s^2 from the touchdown speed, which the
    # AIRSPEED_MIN clamp of the flare speed sets), so the runway check is at the touchdown.
    assert landing.plane.touchdown is not None
    north, east, _ = landing.plane.touchdown
    assert 100.0 <= north <= 400.0  # threshold 100 m, runway end 400 m (J)
    assert abs(east) <= 25.0  # 50 m wide
    air = landing.plane.air
    assert air.on_ground and air.airspeed < 0.5
    assert abs(air.east) <= 25.0


def test_decision_log_has_one_record_per_commanded_update(landing: Landing) -> None:
    records = landing.decisions()
    # Every position while ACTIVE is logged, the last too: the update that reaches STOPPED
    # ends the engagement and sends nothing, but its record says how the landing ended.
    assert len(records) == landing.reports_while_active
    assert sum(r["sent"] for r in records) == len(landing.plane.setpoints())
    last = records[-1]
    assert last["phase"] == "stopped" and last["sent"] == 0
    assert any(e.startswith("ground speed") for e in last["events"]), last["events"]
    assert all(r["phase"] != "stopped" for r in records[:-1])
    phases = [p for i, p in enumerate(r["phase"] for r in records)
              if i == 0 or p != records[i - 1]["phase"]]
    assert phases == ["pattern", "approach", "land_no_return", "short_approach", "flaring",
                      "taxi", "stopped"]
    assert all(b["t"] > a["t"] for a, b in itertools.pairwise(records))
    keys = {"t", "phase", "leg", "n", "e", "h", "h_range", "airspeed", "course", "cmd_course",
            "cmd_alt", "cmd_airspeed", "xtrack", "alt_err", "aspd_err", "sent", "roll",
            "events", "window"}
    assert all(set(r) == keys for r in records)


def test_tlog_reads_back_with_pymavlink_and_holds_both_directions(landing: Landing) -> None:
    from pymavlink import mavutil

    log = mavutil.mavlink_connection(str(landing.tlog()))
    seen: Counter[tuple[str, int]] = Counter()
    while (msg := log.recv_match()) is not None:
        if msg.get_type() != "BAD_DATA":
            seen[(msg.get_type(), msg.get_srcComponent())] += 1
    plane = landing.plane
    assert seen[("GLOBAL_POSITION_INT", 1)] == plane.position_reports
    assert seen[("COMMAND_INT", 191)] == len(plane.of_type("COMMAND_INT"))
    assert seen[("COMMAND_INT", 191)] == len(plane.setpoints())
    assert seen[("STATUSTEXT", 191)] == len(plane.of_type("STATUSTEXT"))
    assert seen[("HEARTBEAT", 191)] == len(plane.of_type("HEARTBEAT"))
    assert seen[("COMMAND_ACK", 1)] == len(plane.setpoint_acks) + len(plane.intervals_us)


async def fly_landing(state_dir: Path, land_start_result: int = ACCEPTED,
                      **policies: Any) -> Flight:
    """Engage at A in the crosswind and fly until the engagement ends (or 300 s)."""
    f = Flight(state_dir, air=at_a(), wind_ned=WIND_FROM_WEST, **policies)
    f.plane.land_start_result = land_start_result
    await f.start()
    await f.fly(1.0)
    f.plane.set_mode(GUIDED)
    await f.fly(300.0, until=lambda: f.daemon.engagement.phase is not Engagement.ACTIVE)
    await f.fly(2.0)
    return f


def land_starts(f: Flight) -> list[Any]:
    return [m for m in f.plane.of_type("COMMAND_LONG")
            if m.command == dialect.MAV_CMD_DO_LAND_START]


def test_autopilot_final_phase_hands_the_flare_to_do_land_start_and_goes_passive(
        tmp_path: Path) -> None:
    async def scenario() -> None:
        f = await fly_landing(tmp_path, final_phase=FinalPhasePolicy.AUTOPILOT)
        assert len(land_starts(f)) == 1
        assert f.plane.mode == AUTO and f.daemon.engagement.phase is Engagement.PASSIVE
        assert f.plane.mode_requests == []  # AUTO came from DO_LAND_START, not a hand-back
        records = decisions(tmp_path)
        assert records[-1]["phase"] in ("land_no_return", "short_approach")
        await f.stop()
        assert f.plane.mode_requests == []

    asyncio.run(scenario())


def test_refused_do_land_start_keeps_landing_by_setpoints(tmp_path: Path) -> None:
    async def scenario() -> None:
        f = await fly_landing(tmp_path, final_phase=FinalPhasePolicy.AUTOPILOT,
                              land_start_result=DENIED)
        assert len(land_starts(f)) == 1
        assert "crosswind: DO_LAND_START refused: continuing by setpoints" in \
            f.plane.statustexts()
        assert f.daemon.engagement.phase is Engagement.COMPLETE
        assert f.plane.air.on_ground and f.plane.mode == GUIDED
        await f.stop()

    asyncio.run(scenario())


def test_crosswind_log_tells_the_landing_from_the_daemons_own_log(
        landing: Landing, capsys: pytest.CaptureFixture[str]) -> None:
    from crosswind.service import cli

    assert cli.main(["log", str(landing.state_dir / "logs"), "--json"]) == 0
    (summary,) = json.loads(capsys.readouterr().out)
    records = landing.decisions()
    (at_g,) = [r for r in records if r["window"] is not None]
    first_taxi = next(r for r in records if r["phase"] == "taxi")
    assert summary["outcome"] == "landed and stopped" and summary["attempts"] == 1
    assert summary["windows"] == [{"t": at_g["t"], **at_g["window"]}]
    assert summary["touchdown"]["t"] == first_taxi["t"]
    assert summary["commands_sent"] == len(landing.plane.setpoints())
    assert summary["balks"] == []
