"""The stalls that left the aircraft on its last GUIDED targets (safety audit h9): while
commanding, a guidance exception, one input going silent, setpoints never acknowledged, an
engagement without telemetry; a landing's own hand-back; an owed hand-back when the link
returns after the pilot took over; SIGTERM while a hand-back is under way.

ArduPlane holds GUIDED targets for ever, so each must end in the configured hand-back (LOITER
here) or leave the pilot's choice alone. Same scripted ArduPlane and fake clock as
test_daemon.py; the supervisor runs on the event loop's 0.1 s, so the flights yield real time.
"""

from __future__ import annotations

import asyncio
from pathlib import Path
from typing import Any

import pytest
from test_daemon import at_a, engage, run
from test_daemon_fakes import (
    CHANGE_ALTITUDE,
    CHANGE_HEADING,
    FAILED,
    FBWA,
    GUIDED,
    GUIDED_CHANGES,
    LOITER,
    Flight,
)

from crosswind.mavlink.codec import dialect
from crosswind.service.engagement import Engagement

TIMEOUT_S = 2.0  # policies.telemetry_timeout_s, CW_TLM_TIMEOUT's default


async def fly_watched(f: Flight, seconds: float) -> None:
    """Fake time in 0.5 s steps, each followed by real time for the supervisor to look."""
    for _ in range(round(seconds / 0.5)):
        await f.fly(0.5)
        await asyncio.sleep(0.12)


def warnings(f: Flight) -> list[str]:
    return [t for t in f.plane.statustexts() if "hand-back" in t or "no " in t or "failed" in t]


@pytest.mark.parametrize(("stream", "name"), [("ATTITUDE", "attitude"), ("VFR_HUD", "airspeed")])
def test_one_input_going_silent_while_commanding_hands_back(
        tmp_path: Path, stream: str, name: str) -> None:
    async def scenario() -> None:
        f = Flight(tmp_path, air=at_a())
        await engage(f)
        await fly_watched(f, 2.0)
        assert f.plane.mode_requests == []
        say = f.plane.say
        f.plane.say = lambda m: None if m.get_type() == stream else say(m)  # type: ignore[method-assign]
        await fly_watched(f, TIMEOUT_S + 1.5)
        assert f.daemon.engagement.phase is Engagement.HANDED_BACK
        assert f.plane.mode_requests == [LOITER]
        assert any(f"no {name} for 2 s while commanding" in t for t in warnings(f))
        await f.stop()

    run(scenario)


def test_setpoints_never_acknowledged_hand_back(tmp_path: Path) -> None:
    # the uplink drops our COMMAND_INTs (or the autopilot stopped answering them) while the
    # telemetry still flows: 'sent' is not flown
    async def scenario() -> None:
        f = Flight(tmp_path, air=at_a())
        await engage(f)
        await fly_watched(f, 2.0)
        for command in GUIDED_CHANGES:
            f.plane.command_results[command] = [None] * 10_000
        await fly_watched(f, TIMEOUT_S + 2.0)
        assert f.daemon.engagement.phase is Engagement.HANDED_BACK
        assert f.plane.mode_requests == [LOITER]
        assert any("no uplink (setpoint ACKs)" in t for t in warnings(f))
        await f.stop()

    run(scenario)


def test_a_guidance_exception_hands_back_instead_of_going_silent(tmp_path: Path) -> None:
    async def scenario() -> None:
        f = Flight(tmp_path, air=at_a())
        await engage(f)
        await f.fly(1.0)
        assert f.daemon.controller is not None

        def broken(*_: Any) -> Any:
            raise ZeroDivisionError("float division by zero")

        f.daemon.controller.update = broken  # type: ignore[method-assign]
        await f.fly(0.5)
        assert f.daemon.engagement.phase is Engagement.HANDED_BACK
        assert f.plane.mode_requests == [LOITER]
        assert "crosswind: guidance failed (ZeroDivisionError): hand-back" in warnings(f)
        await f.stop()

    run(scenario)


def test_engaging_without_telemetry_hands_back_after_the_timeout(tmp_path: Path) -> None:
    async def scenario() -> None:
        f = Flight(tmp_path, air=at_a())
        await f.start()
        await f.fly(1.0)
        f.plane.telemetry_on = False  # positions gone while passive; heartbeats go on
        await fly_watched(f, TIMEOUT_S + 1.0)
        f.plane.set_mode(GUIDED)
        await f.fly(0.5)
        assert f.daemon.engagement.phase is Engagement.ACTIVE  # engaged, nothing to steer on
        assert f.plane.setpoints() == []
        await fly_watched(f, TIMEOUT_S + 1.0)
        assert f.daemon.engagement.phase is Engagement.HANDED_BACK
        assert f.plane.mode_requests == [LOITER]
        await f.stop()

    run(scenario)


def test_a_landing_that_gives_up_leaves_its_climb_out_not_the_approach(tmp_path: Path) -> None:
    # One attempt and a window no approach meets: at G the landing asks for a hand-back; the
    # autopilot refuses LOITER, so what it keeps flying is what was sent last.
    async def scenario() -> None:
        f = Flight(tmp_path, air=at_a(), wind_ned=(0.0, 3.0))
        f.plane.mode_result = FAILED
        await f.start()
        await f.fly(1.0)
        for name, value in (("CW_MAX_ATTEMPT", 1), ("CW_WIN_HGT", 0.5), ("CW_WIN_LAT", 0.5),
                            ("CW_WIN_ASPD", 0.2)):
            f.param_set(name, value)
        await f.fly(0.5)
        f.plane.set_mode(GUIDED)
        await f.fly(400.0, until=lambda: f.daemon.engagement.phase is not Engagement.ACTIVE)
        await f.fly(0.5)  # the refused mode request answered, its STATUSTEXT sent
        assert f.plane.mode_requests == [LOITER]
        last = {m.command: m for m in f.plane.setpoints()}
        # A is 30 m above the runway, the autopilot's home 2 m above it: z 28 m relative
        assert last[CHANGE_ALTITUDE].z == pytest.approx(28.0, abs=0.05)
        assert last[CHANGE_HEADING].param2 == pytest.approx(0.0, abs=5.0)  # straight ahead
        assert any("hand-back to mode 12 failed" in t for t in warnings(f))
        assert any(t.startswith("window at G:") and t.endswith(": hand back")
                   for t in f.plane.statustexts())  # not "go around": it was the last attempt
        await f.stop()

    run(scenario)


def test_an_owed_hand_back_is_not_applied_over_the_pilot_when_the_link_returns(
        tmp_path: Path) -> None:
    async def scenario() -> None:
        f = Flight(tmp_path, air=at_a())
        await engage(f)
        await f.fly(3.0)
        send = f.transport.on_send
        f.transport.on_send = None  # uplink dark
        f.plane.telemetry_on = f.plane.heartbeat_on = False  # downlink dark
        await f.fly(4.0)
        await f.wait_for(lambda: f.daemon._hand_back_owed is not None, "the hand-back timed out")
        f.plane.mode = FBWA  # the pilot takes over on RC while nothing is heard
        f.transport.on_send = send
        f.plane.telemetry_on = f.plane.heartbeat_on = True
        await fly_watched(f, 3.0)
        assert f.plane.mode == FBWA and f.plane.mode_requests == []
        await f.stop()

    run(scenario)


def test_sigterm_lets_a_hand_back_under_way_finish(tmp_path: Path) -> None:
    async def scenario() -> None:
        f = Flight(tmp_path, air=at_a())
        await engage(f)
        await f.fly(3.0)
        f.plane.command_results[dialect.MAV_CMD_DO_SET_MODE] = [None]  # first attempt lost
        f.param_set("CW_ENABLE", 0.0)  # -> hand-back (LOITER), its retry 1 s later
        await f.fly(0.25)
        await asyncio.sleep(0.3)
        assert f.plane.mode_requests == []
        assert await f.stop() == 0  # SIGTERM before the retry
        assert f.plane.mode_requests == [LOITER] and f.plane.mode == LOITER

    run(scenario)
