"""Daemon safety paths: telemetry loss, refused setpoints, start-up in GUIDED, shutdown.

Every way out of ACTIVE must end with the configured hand-back (LOITER here, the shipped
default) and no further setpoint, whatever the link does afterwards. Same harness as
test_daemon.py: the real Daemon against the scripted ArduPlane on a fake clock at 8 Hz.
"""

from __future__ import annotations

import asyncio
import json
import math
from collections.abc import Awaitable, Callable
from pathlib import Path
from typing import Any

import pytest
from test_daemon import at_a, engage, phase
from test_daemon_fakes import (
    ACCEPTED,
    AUTO,
    CHANGE_HEADING,
    DENIED,
    FAILED,
    GUIDED,
    LOITER,
    RTL,
    Airframe,
    Flight,
)

from crosswind.guidance.controller import LandingController, make_config
from crosswind.guidance.state import AircraftState
from crosswind.service.config import HandBack, StartupPolicy
from crosswind.service.engagement import Engagement


def run(scenario: Callable[[], Awaitable[None]]) -> None:
    asyncio.run(scenario())  # type: ignore[arg-type]


def decisions(state_dir: Path) -> list[dict[str, Any]]:
    (path,) = (state_dir / "logs").glob("decisions-*.jsonl")
    return [json.loads(line) for line in path.read_text().splitlines()]


@pytest.mark.parametrize("hand_back_result", [ACCEPTED, FAILED])
def test_telemetry_silence_beyond_the_timeout_hands_back_and_it_stays_passive_after(
        tmp_path: Path, hand_back_result: int) -> None:
    # FAILED: the autopilot refuses LOITER and stays in GUIDED; crosswind must still not
    # resume when positions come back (only a new GUIDED entry re-engages).
    async def scenario() -> None:
        f = Flight(tmp_path, air=at_a())
        f.plane.mode_result = hand_back_result
        await engage(f)
        await f.fly(3.0)
        count = len(f.plane.setpoints())
        f.plane.telemetry_on = False  # positions stop, heartbeats go on: the link is up
        await f.fly(1.5)  # CW_TLM_TIMEOUT 2 s not yet exceeded
        await asyncio.sleep(0.25)  # let the supervisor (every 0.1 s of loop time) look
        assert f.plane.mode_requests == [] and phase(f) is Engagement.ACTIVE
        await f.fly(1.0)  # 2.5 s of silence
        await f.wait_for(lambda: f.plane.mode_requests == [LOITER], "hand-back to LOITER")
        assert phase(f) is Engagement.HANDED_BACK
        assert any("hand-back (loiter): telemetry lost" in t for t in f.plane.statustexts())
        f.plane.telemetry_on = True
        await f.fly(5.0)
        assert len(f.plane.setpoints()) == count
        assert f.plane.mode_requests == [LOITER]
        await f.stop()

    run(scenario)


def test_whole_link_silence_hands_back_and_the_returning_link_brings_no_setpoint(
        tmp_path: Path) -> None:
    # Heartbeats stop too (radio out of range). The hand-back is refused (FAILED: the
    # autopilot stays in GUIDED); when the link returns, the session suspects a reboot and
    # asks for its rates again, and crosswind still sends nothing.
    async def scenario() -> None:
        f = Flight(tmp_path, air=at_a())
        f.plane.mode_result = FAILED
        await engage(f)
        await f.fly(2.0)
        count, requests = len(f.plane.setpoints()), f.plane.interval_requests
        f.plane.telemetry_on = f.plane.heartbeat_on = False
        await f.fly(4.0)  # beyond CW_TLM_TIMEOUT 2 s and the 3 s heartbeat timeout
        await f.wait_for(lambda: f.plane.mode_requests == [LOITER], "the hand-back attempt")
        f.plane.telemetry_on = f.plane.heartbeat_on = True
        await f.fly(5.0)
        await f.wait_for(lambda: f.plane.interval_requests >= 2 * requests, "rates again")
        assert f.plane.mode == GUIDED and phase(f) is Engagement.HANDED_BACK
        assert len(f.plane.setpoints()) == count
        await f.stop()

    run(scenario)


def test_telemetry_timeout_follows_the_cw_tlm_timeout_parameter(tmp_path: Path) -> None:
    async def scenario() -> None:
        f = Flight(tmp_path, air=at_a())
        await engage(f)
        f.param_set("CW_TLM_TIMEOUT", 5.0)
        await f.fly(1.0)
        f.plane.telemetry_on = False
        await f.fly(4.0)  # 4 s > the default 2 s, < the new 5 s
        await asyncio.sleep(0.25)
        assert f.plane.mode_requests == []
        await f.fly(1.5)
        await f.wait_for(lambda: f.plane.mode_requests == [LOITER], "hand-back after 5 s")
        await f.stop()

    run(scenario)


@pytest.mark.parametrize(("max_refusals", "denied_at_hand_back"), [(5, 6), (7, 9)])
def test_denied_setpoints_hand_back_after_cw_max_refuse(
        tmp_path: Path, max_refusals: int, denied_at_hand_back: int) -> None:
    # A steady setpoint is sent as 3 commands per keep-alive (1 s); their ACKs arrive after
    # the update that sent them, so the count seen at an update is a multiple of 3: the
    # first update that sees >= N refusals hands back (N = 5 -> 6, N = 7 -> 9).
    async def scenario() -> None:
        f = Flight(tmp_path, air=at_a(), max_refusals=max_refusals)
        f.plane.frozen, f.plane.setpoint_result = True, DENIED
        await engage(f)
        await f.fly(4.0)
        assert f.plane.mode_requests == [LOITER]
        assert f.plane.acks_at_mode_request == [denied_at_hand_back]
        assert len(f.plane.setpoints()) == denied_at_hand_back  # nothing after the hand-back
        assert phase(f) is Engagement.HANDED_BACK
        await f.stop()

    run(scenario)


def test_refusals_caused_by_a_mode_change_not_yet_in_a_heartbeat_make_it_passive(
        tmp_path: Path) -> None:
    # The pilot selects AUTO; ArduPlane answers FAILED to every GUIDED_CHANGE from then on,
    # and its heartbeat says AUTO only 0.9 s later. Reaching CW_MAX_REFUSE in that gap must
    # not send LOITER over the pilot's AUTO: the next heartbeat decides.
    async def scenario() -> None:
        f = Flight(tmp_path, air=at_a(), wind_ned=(0.0, 3.0), max_refusals=2)
        await engage(f)
        await f.fly(3.0)
        f.plane.set_mode(AUTO, heartbeat_in_s=0.9)
        await f.fly(0.75)
        failed = [r for _, r in f.plane.setpoint_acks if r == FAILED]
        assert len(failed) >= 2 and phase(f) is Engagement.ACTIVE  # limit hit, undecided
        sent = len(f.plane.setpoints())
        await f.fly(0.25)  # the heartbeat with AUTO
        assert phase(f) is Engagement.PASSIVE
        await f.fly(3.0)
        assert f.plane.mode_requests == [] and f.plane.mode == AUTO
        assert len(f.plane.setpoints()) == sent  # paused from the limit on

    run(scenario)


def test_already_in_guided_at_start_hands_back_under_the_default_policy(
        tmp_path: Path) -> None:
    async def scenario() -> None:
        f = Flight(tmp_path, mode=GUIDED, air=at_a())
        await f.start()
        await f.fly(5.0)
        assert f.plane.mode_requests == [LOITER]
        assert f.plane.setpoints() == []
        assert any("already in GUIDED at start: handing back" in t
                   for t in f.plane.statustexts())
        await f.stop()
        assert f.plane.mode_requests == [LOITER]  # shutdown while handed back: nothing more

    run(scenario)


def test_already_in_guided_at_start_replans_from_the_current_pose_under_replan(
        tmp_path: Path) -> None:
    # The aircraft is where an earlier process may have left it: on the C-D leg flying
    # south at 50 m. The new process plans a fresh entry to A from here.
    async def scenario() -> None:
        air = Airframe(north=150.0, east=250.0, height=50.0, heading=3.14159265, airspeed=13.0)
        f = Flight(tmp_path, mode=GUIDED, air=air,
                   on_startup_in_guided=StartupPolicy.REPLAN)
        f.plane.frozen = True
        await f.start()
        await f.fly(1.0)
        assert f.plane.mode_requests == []
        first = decisions(tmp_path)[0]
        assert first["phase"] == "entry" and first["leg"].startswith("entry")
        # The logged pose is the airframe's (frozen in place), so the oracle below is fed it.
        assert (first["n"], first["e"], first["h"]) == pytest.approx((150.0, 250.0, 50.0),
                                                                     abs=1.0)
        # The oracle: a brand-new controller fed the same state gives the same course.
        loaded = f.daemon.landing
        fresh = LandingController(make_config(loaded.spec, loaded.limits))
        state = AircraftState(first["t"], (first["n"], first["e"], -first["h"]),
                              (-13.0, 0.0, 0.0), 13.0, heading_rad=air.heading)
        expected = fresh.update(state).setpoints
        assert first["cmd_course"] == pytest.approx(expected.course_rad, abs=1e-6)
        heading = next(m for m in f.plane.setpoints() if m.command == CHANGE_HEADING)
        assert heading.param2 == pytest.approx(math.degrees(expected.course_rad) % 360.0,
                                               abs=1e-3)
        await f.stop()

    run(scenario)


def test_stop_while_commanding_hands_back_before_the_link_is_closed(tmp_path: Path) -> None:
    async def scenario() -> None:
        f = Flight(tmp_path, air=at_a())
        await engage(f)
        await f.fly(2.0)
        assert await f.stop() == 0
        assert f.plane.mode_requests == [LOITER]
        assert f.plane.closes_at_mode_request == [0]  # sent while the transport was open
        assert f.transport.close_calls == 1
        assert any("hand-back (loiter): shutdown while commanding" in t
                   for t in f.plane.statustexts())
        # The operator must act: a WARNING (4), where progress reports are INFO (6).
        severities = {m.severity for m in f.plane.of_type("STATUSTEXT")
                      if "hand-back" in m.text}
        assert severities == {4}
        assert {m.severity for m in f.plane.of_type("STATUSTEXT")
                if "landing engaged" in m.text} == {6}

    run(scenario)


@pytest.mark.parametrize(("policy", "cw_handback", "requests"), [
    (HandBack.RTL, None, [RTL]),  # the configured hand-back
    (HandBack.LEAVE, None, []),  # stop commanding, leave the mode as it is
    (HandBack.LOITER, 2.0, [RTL]),  # CW_HANDBACK is LIVE: 2 (RTL) set mid-landing wins
])
def test_hand_back_mode_follows_the_policy_and_the_cw_handback_parameter(
        tmp_path: Path, policy: HandBack, cw_handback: float | None,
        requests: list[int]) -> None:
    async def scenario() -> None:
        f = Flight(tmp_path, air=at_a(), hand_back=policy)
        await engage(f)
        if cw_handback is not None:
            f.param_set("CW_HANDBACK", cw_handback)
        await f.fly(1.0)
        count = len(f.plane.setpoints())
        f.param_set("CW_ENABLE", 0.0)
        await f.fly(1.0)
        assert f.plane.mode_requests == requests
        assert len(f.plane.setpoints()) == count  # commanding stopped in every case
        assert phase(f) is Engagement.HANDED_BACK
        await f.stop()
        assert f.plane.mode_requests == requests  # nothing more at shutdown

    run(scenario)


def test_stop_while_passive_sends_no_mode_change(tmp_path: Path) -> None:
    async def scenario() -> None:
        f = Flight(tmp_path, air=at_a())
        await f.start()
        await f.fly(2.0)
        assert await f.stop() == 0
        assert f.plane.mode_requests == []
        assert f.transport.close_calls == 1

    run(scenario)


def test_an_autopilot_reboot_while_commanding_hands_back_instead_of_steering_on_its_new_clock(
        tmp_path: Path) -> None:
    # A quick reboot (a watchdog reset: heartbeats hardly pause, and the mode switch puts it
    # back in GUIDED) restarts time_boot_ms and loses the GUIDED targets. The plan's times (air
    # mass epochs, filters) are on the old clock: no setpoint may come from it on the new one.
    async def scenario() -> None:
        f = Flight(tmp_path, air=at_a())
        await engage(f)
        await f.fly(4.0)
        times: list[float] = []
        assert f.daemon.controller is not None
        update = f.daemon.controller.update

        def spy(state: AircraftState, *args: Any) -> Any:
            times.append(state.time_s)
            return update(state, *args)

        f.daemon.controller.update = spy  # type: ignore[method-assign]
        f.plane.boot_s = 0.0  # rebooted; still in GUIDED
        await f.fly(1.0)
        await f.wait_for(lambda: f.plane.mode_requests == [LOITER], "hand-back to LOITER")
        assert phase(f) is Engagement.HANDED_BACK
        assert all(t > 4.0 for t in times), times  # nothing steered on the new clock
        assert any("autopilot rebooted" in t for t in f.plane.statustexts())
        await f.stop()

    run(scenario)
