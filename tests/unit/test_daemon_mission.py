"""The daemon with ``landing.source: mission`` against the fake ArduPlane (test_daemon_fakes).

The fake serves its ``mission`` list over the mission protocol (tests/unit/mavlink). The mission
is the YAML pattern made by mission_from_spec for the fake's home (552 m AMSL, relative
altitudes), with B's DO_CHANGE_SPEED (item 4) changed, so the first CHANGE_SPEED the daemon
sends tells which pattern it planned with: the first leg A-B flies its end waypoint's airspeed
(guidance/landing/pattern.py), and 13 m/s would be the YAML's B.
"""

from __future__ import annotations

import asyncio
import dataclasses
from pathlib import Path

from test_daemon_fakes import (
    FBWA,
    GUIDED,
    HOME_AMSL_M,
    ORIGIN,
    Airframe,
    Flight,
)

from crosswind.guidance.landing.spec import LandingSpec
from crosswind.mavlink.codec import dialect
from crosswind.mavlink.mission import MissionItem
from crosswind.mavlink.params import ParamStore
from crosswind.service.config import LandingSource
from crosswind.service.daemon import Daemon
from crosswind.service.engagement import Engagement
from crosswind.service.landing_mission import mission_from_spec
from crosswind.service.sdnotify import SdNotifier

CHANGE_SPEED = 43000
NAV_LOITER_TIME = 19


def mission(base_spec: LandingSpec, b_airspeed: float) -> list[MissionItem]:
    items = mission_from_spec(base_spec, ORIGIN, HOME_AMSL_M)
    items[4] = dataclasses.replace(items[4], param2=b_airspeed)  # DO_CHANGE_SPEED before B
    return items


def mission_flight(tmp_path: Path) -> Flight:
    f = Flight(tmp_path, air=Airframe(height=30.0, airspeed=13.0))
    f.plane.frozen = True  # the setpoints are what is checked, not the flight
    config = dataclasses.replace(f.daemon.config, landing_source=LandingSource.MISSION)
    f.daemon = Daemon(config, transport=f.transport, notifier=SdNotifier(""), now=f.clock)
    assert f.daemon.mission is not None
    f.plane.mission = mission(f.daemon.landing.spec, 12.5)
    return f


def phase(f: Flight) -> Engagement:
    return f.daemon.engagement.phase


def speeds(f: Flight) -> list[float]:
    return [m.param2 for m in f.plane.setpoints() if m.command == CHANGE_SPEED]


def list_requests(f: Flight) -> int:
    return len(f.plane.of_type("MISSION_REQUEST_LIST"))


async def enter_guided(f: Flight) -> None:
    """The pilot selects GUIDED; fly (telemetry drives the setpoints) until the daemon
    commands or declines. The download takes a few steps of the fake's replies."""
    sent = len(f.plane.setpoints())
    f.plane.set_mode(GUIDED)
    await f.fly(0.125)
    assert await f.fly(10.0, until=lambda: len(f.plane.setpoints()) > sent
                       or phase(f) is not Engagement.ACTIVE)


def test_mission_source_checks_at_discovery_and_plans_from_the_downloaded_pattern(
        tmp_path: Path) -> None:
    async def scenario() -> None:
        f = mission_flight(tmp_path)
        await f.start()
        await f.fly(1.0)
        await f.wait_for(lambda: f.daemon.mission is not None and f.daemon.mission.downloads == 1,
                         "the mission checked after discovery")
        assert phase(f) is Engagement.PASSIVE and not f.plane.setpoints()
        await enter_guided(f)
        assert list_requests(f) == 2  # discovery, then again at the engagement
        received = [m.get_type() for m in f.plane.received]
        last_item_request = max(i for i, k in enumerate(received) if k == "MISSION_REQUEST_INT")
        first_setpoint = received.index("COMMAND_INT", last_item_request)
        assert last_item_request < first_setpoint  # planned only after the whole download
        assert speeds(f)[0] == 12.5  # B's airspeed from the mission, not the YAML's 13
        assert f.daemon.landing.spec.name == "paper-table6 (mission)"
        assert f.daemon.landing.spec.wp("G").airspeed_mps == 11.0
        assert await f.stop() == 0

    asyncio.run(scenario())


def test_changed_mission_is_downloaded_again_at_the_next_engagement(tmp_path: Path) -> None:
    async def scenario() -> None:
        f = mission_flight(tmp_path)
        await f.start()
        await f.fly(1.0)
        await enter_guided(f)
        assert speeds(f)[-1] == 12.5
        f.plane.set_mode(FBWA)  # the pilot takes over and uploads another mission
        await f.fly(0.25)
        assert phase(f) is Engagement.PASSIVE
        f.plane.mission = mission(f.daemon.landing.spec, 12.0)
        before = len(speeds(f))
        await enter_guided(f)
        assert list_requests(f) == 3
        assert speeds(f)[before] == 12.0
        assert phase(f) is Engagement.ACTIVE
        assert await f.stop() == 0

    asyncio.run(scenario())


def test_unusable_mission_does_not_engage_and_says_why(tmp_path: Path) -> None:
    async def scenario() -> None:
        f = mission_flight(tmp_path)
        f.plane.mission[14] = dataclasses.replace(f.plane.mission[14], command=NAV_LOITER_TIME)
        await f.start()
        await f.fly(1.0)
        modes_before = list(f.plane.mode_requests)
        await enter_guided(f)
        await f.fly(1.0)
        assert phase(f) is Engagement.PASSIVE
        assert not f.plane.setpoints() and f.plane.mode_requests == modes_before  # no hand-back
        texts = f.plane.statustexts()
        assert ("crosswind: not engaging: mission item 14 (NAV_LOITER_TIME): "
                "only NAV_WAYPOINT / NAV_LAND / DO_CHANGE_SPEED may follow DO_LAND_START"
                in texts)
        # Found at discovery already: the operator was told before selecting GUIDED.
        assert ("crosswind: mission item 14 (NAV_LOITER_TIME): only NAV_WAYPOINT / NAV_LAND / "
                "DO_CHANGE_SPEED may follow DO_LAND_START" in texts)
        assert await f.stop() == 0

    asyncio.run(scenario())


def test_failed_download_does_not_engage(tmp_path: Path) -> None:
    async def scenario() -> None:
        f = mission_flight(tmp_path)
        assert f.daemon.mission is not None
        f.daemon.mission.timeout_s, f.daemon.mission.retries = 0.05, 0
        await f.start()
        await f.fly(1.0)
        mission = f.daemon.mission
        await f.wait_for(lambda: mission.downloads == 1, "the discovery check downloaded")
        f.plane.drop_once.add(("MISSION_REQUEST_LIST", -1))  # the engagement's request is lost
        f.plane.set_mode(GUIDED)
        await f.fly(0.125)
        assert phase(f) is Engagement.ACTIVE  # engaged, downloading
        # The client's timeout is loop (wall) time, which the fake clock does not move: wait
        # on the loop for the decline (wait_for only guards against a hang).
        await f.wait_for(lambda: phase(f) is Engagement.PASSIVE, "the engagement declined")
        await f.fly(1.0)
        assert phase(f) is Engagement.PASSIVE and not f.plane.setpoints()
        assert any("crosswind: not engaging: mission download MISSION_REQUEST_LIST: "
                   "no answer after 1 tries" in t for t in f.plane.statustexts())
        assert await f.stop() == 0

    asyncio.run(scenario())


def test_discovery_check_before_home_position_checks_the_items_only(tmp_path: Path) -> None:
    async def scenario() -> None:
        f = mission_flight(tmp_path)
        f.plane.send_home = False  # HOME_POSITION not there yet when the mission is checked
        await f.start()
        await f.fly(1.0)
        mission = f.daemon.mission
        assert mission is not None
        await f.wait_for(lambda: mission.downloads == 1, "the discovery check downloaded")
        assert f.daemon.home_amsl_m is None
        assert not any(t.startswith("crosswind: mission") for t in f.plane.statustexts())
        f.plane.send_home = True
        await f.fly(0.25)
        await enter_guided(f)
        assert speeds(f)[0] == 12.5  # planned with the relative heights above home 552 m
        assert f.daemon.landing.spec.wp("A").altitude_m == 30.0
        assert await f.stop() == 0

    asyncio.run(scenario())


def test_discovery_check_before_home_still_reports_a_bad_item(tmp_path: Path) -> None:
    async def scenario() -> None:
        f = mission_flight(tmp_path)
        f.plane.send_home = False
        f.plane.mission[4] = dataclasses.replace(f.plane.mission[4], param1=1.0)  # ground speed
        await f.start()
        await f.fly(1.0)
        mission = f.daemon.mission
        assert mission is not None
        await f.wait_for(lambda: mission.downloads == 1, "the discovery check downloaded")
        await f.fly(0.125)
        assert ("crosswind: mission item 4 (DO_CHANGE_SPEED): param1 (speed type) must be 0 "
                "(airspeed), got 1" in f.plane.statustexts())
        assert await f.stop() == 0

    asyncio.run(scenario())


def test_cw_final_pol_1_is_refused_with_the_mission_source(tmp_path: Path) -> None:
    async def scenario() -> None:
        f = mission_flight(tmp_path)
        await f.start()
        await f.fly(1.0)
        f.param_set("CW_FINAL_POL", 1.0)
        await f.fly(0.25)
        assert f.param_values("CW_FINAL_POL") == [0.0]  # refused: the old value echoed
        assert "CW_FINAL_POL refused: not with a mission source" in f.plane.statustexts()
        assert await f.stop() == 0

    asyncio.run(scenario())


def test_a_stored_cw_final_pol_1_with_the_mission_source_never_sends_do_land_start(
        tmp_path: Path) -> None:
    # set before the source was switched to mission: at G the landing stays with the
    # companion instead of jumping to the pattern's own DO_LAND_START (back to A)
    ParamStore(tmp_path / "params.json").save({"CW_FINAL_POL": 1.0})

    async def scenario() -> None:
        f = mission_flight(tmp_path)
        f.plane.frozen = False  # flown to the runway this time
        await f.start()
        await f.fly(1.0)
        await enter_guided(f)
        await f.fly(400.0, until=lambda: phase(f) is not Engagement.ACTIVE)
        await f.fly(1.0)
        assert [m for m in f.plane.of_type("COMMAND_LONG")
                if m.command == dialect.MAV_CMD_DO_LAND_START] == []
        assert ("crosswind: no DO_LAND_START with a mission source: flaring by setpoints"
                in f.plane.statustexts())
        assert phase(f) is Engagement.COMPLETE  # landed by setpoints
        assert await f.stop() == 0

    asyncio.run(scenario())
