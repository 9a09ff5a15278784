"""The daemon and its stored parameters across a restart: a stored CW_ENABLE 0 keeps it
passive, store problems reach the ground station, an unreadable store stops it before any
MAVLink traffic. Same scripted ArduPlane and fake clock as test_daemon.py."""

from __future__ import annotations

import asyncio
from pathlib import Path

from test_daemon import at_a, run
from test_daemon_fakes import ACCEPTED, CHANGE_SPEED, GUIDED, Flight

from crosswind.mavlink.params import ParamStore
from crosswind.service.engagement import Engagement


def test_a_cw_enable_0_stored_before_a_restart_keeps_the_daemon_passive(tmp_path: Path) -> None:
    ParamStore(tmp_path / "params.json").save({"CW_ENABLE": 0.0})

    async def scenario() -> None:
        f = Flight(tmp_path, air=at_a())
        await f.start()
        await f.fly(1.0)
        f.plane.set_mode(GUIDED)
        await f.fly(2.0)
        assert f.daemon.engagement.phase is not Engagement.ACTIVE
        assert f.plane.setpoints() == []  # the pilot's GUIDED is left alone
        assert any("CW_ENABLE is 0" in t for t in f.plane.statustexts())
        f.param_set("CW_ENABLE", 1.0)  # re-enabled: the next GUIDED entry engages
        f.plane.set_mode(12)
        await f.fly(0.5)
        f.plane.set_mode(GUIDED)
        await f.fly(1.0)
        assert f.daemon.engagement.phase is Engagement.ACTIVE
        assert f.plane.setpoints() != []
        await f.stop()

    run(scenario)


def test_a_corrupt_store_is_reported_to_the_ground_station_once(tmp_path: Path) -> None:
    (tmp_path / "params.json").write_text("{not json")

    async def scenario() -> None:
        f = Flight(tmp_path, air=at_a())
        await f.start()
        await f.fly(3.0)
        warned = [t for t in f.plane.statustexts() if "unreadable" in t]
        assert len(warned) == 1 and "using defaults" in warned[0]
        assert (tmp_path / "params.json.corrupt-0").exists()
        await f.stop()

    run(scenario)


def test_a_store_that_cannot_be_read_stops_the_daemon_before_it_says_anything(
        tmp_path: Path) -> None:
    (tmp_path / "params.json").mkdir()

    async def scenario() -> None:
        f = Flight(tmp_path, air=at_a())
        await f.start()
        assert f.task is not None
        assert await asyncio.wait_for(f.task, 5.0) == 2
        assert f.transport.sent == []

    run(scenario)


def test_airspeeds_are_kept_within_the_autopilots_own_limits(tmp_path: Path) -> None:
    # ArduPlane DENIES a CHANGE_SPEED outside AIRSPEED_MIN..MAX and keeps its old target: an
    # aircraft file allowing 9 m/s against an autopilot at 10 would lose the slow-down of the
    # final and pile up refusals towards a hand-back mid-approach
    async def scenario() -> None:
        f = Flight(tmp_path, air=at_a(), wind_ned=(0.0, 3.0))
        f.plane.params.update({"AIRSPEED_MIN": 10.0, "AIRSPEED_MAX": 18.0})
        await f.start()
        await f.fly(1.0)
        await asyncio.sleep(0.05)  # the two PARAM_REQUEST_READs answered
        assert ("crosswind: aircraft file airspeeds 9-18 m/s outside the autopilot's "
                "AIRSPEED_MIN..MAX 10-18: kept within them") in f.plane.statustexts()
        f.plane.set_mode(GUIDED)
        await f.fly(300.0, until=lambda: f.daemon.engagement.phase is not Engagement.ACTIVE)
        speeds = [m.param2 for m in f.plane.setpoints() if m.command == CHANGE_SPEED]
        assert min(speeds) == 10.0  # the flare's slower targets, clamped
        assert not [r for c, r in f.plane.setpoint_acks if c == CHANGE_SPEED and r != ACCEPTED]
        assert f.daemon.engagement.phase is Engagement.COMPLETE
        await f.stop()

    run(scenario)
