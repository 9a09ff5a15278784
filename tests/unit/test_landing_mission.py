"""The landing pattern A..J from a mission (QGC WPL 110 file or the autopilot's mission).

The reference mission is mission_from_spec of config/landing/paper_table6.yaml: item 0 home,
1 DO_LAND_START, then per waypoint A..I a DO_CHANGE_SPEED (even seq 2..18) and its NAV_WAYPOINT
(odd seq 3..19: A 3, B 5, ..., G 15, H 17, I 19), and J's NAV_LAND at 20.
"""

from __future__ import annotations

import asyncio
import dataclasses
import math
from pathlib import Path
from types import SimpleNamespace

import pytest
from mavlink import FakeAutopilot, FakeClock, FakeTransport

from crosswind.mavlink.mission import MissionItem, format_wpl
from crosswind.mavlink.session import MavlinkSession
from crosswind.service.config import ConfigError, LandingSource, load_config
from crosswind.service.landing_mission import (
    DO_CHANGE_SPEED,
    DO_LAND_START,
    NAV_LAND,
    NAV_WAYPOINT,
    MissionLanding,
    MissionPatternError,
    check_structure,
    landing_for,
    load_wpl_landing,
    mission_from_spec,
    spec_from_mission,
)
from crosswind.service.landing_source import LoadedLanding, load_landing

REPO = Path(__file__).resolve().parents[2]
LANDING = REPO / "config" / "landing" / "paper_table6.yaml"
AIRCRAFT = REPO / "config" / "aircraft.yaml"
WPL = REPO / "config" / "landing" / "paper_table6.waypoints"
NAV_LOITER_TIME = 19
SEQ = {"A": 3, "B": 5, "C": 7, "D": 9, "E": 11, "F": 13, "G": 15, "H": 17, "I": 19, "J": 20}


@pytest.fixture(scope="module")
def base() -> LoadedLanding:
    return load_landing(LANDING, AIRCRAFT)


def _mission(base: LoadedLanding, home: float = 552.0, relative: bool = True) -> list[MissionItem]:
    return mission_from_spec(base.spec, base.frame, home, relative=relative)


def _with(items: list[MissionItem], seq: int, **changes: object) -> list[MissionItem]:
    out = list(items)
    out[seq] = dataclasses.replace(out[seq], **changes)  # type: ignore[arg-type]
    return out


def _renumber(items: list[MissionItem]) -> list[MissionItem]:
    return [dataclasses.replace(i, seq=n) for n, i in enumerate(items)]


def _same_pattern(got: LoadedLanding | object, base: LoadedLanding, tol: float) -> None:
    spec = got.spec if isinstance(got, LoadedLanding) else got
    for w, ref in zip(spec.waypoints, base.spec.waypoints, strict=True):  # type: ignore[attr-defined]
        assert w.name == ref.name
        assert math.dist(w.position_ned, ref.position_ned) < tol, w.name
        assert w.airspeed_mps == ref.airspeed_mps, w.name


# -- the shipped file and the reference mission ------------------------------------------------


def test_committed_wpl_file_is_the_yaml_pattern_generated_with_home_at_the_runway(
        base: LoadedLanding) -> None:
    assert WPL.read_text() == format_wpl(_mission(base, home=550.0))


def test_wpl_file_loads_as_the_yaml_pattern_with_js_airspeed_from_the_yaml(
        base: LoadedLanding) -> None:
    loaded = load_wpl_landing(WPL, base)
    _same_pattern(loaded, base, 1e-5)
    assert loaded.spec.wp("J").airspeed_mps == 0.5  # no DO_CHANGE_SPEED before J in the file
    assert loaded.spec.runway == base.spec.runway and loaded.spec.window == base.spec.window


def test_generated_mission_has_relative_heights_above_the_home_it_was_made_for(
        base: LoadedLanding) -> None:
    items = _mission(base, home=552.0)
    assert [items[SEQ[n]].z for n in ("A", "B", "G", "J")] == [28.0, 48.0, 13.0, -2.0]
    assert items[1].command == DO_LAND_START and items[20].command == NAV_LAND
    assert items[14].command == DO_CHANGE_SPEED and items[14].param2 == 11.0  # G's airspeed
    assert {items[SEQ[n]].command for n in "ABCDEFGHI"} == {NAV_WAYPOINT}


def test_relative_mission_with_the_autopilot_home_maps_to_the_yaml_pattern(
        base: LoadedLanding) -> None:
    spec = spec_from_mission(_mission(base, 552.0), base, home_amsl_m=552.0)
    _same_pattern(spec, base, 1e-5)
    # A download carries lat/lon as int32 1e-7 deg (1.1 cm of latitude, 0.85 cm of longitude
    # at 40 deg N): each point within half of that of the YAML's, the altitude (float) exact.
    wire = [MissionItem.from_mission_item_int(i.to_mission_item_int(1, 1))
            for i in _mission(base, 552.0)]
    downloaded = spec_from_mission(wire, base, home_amsl_m=552.0)
    _same_pattern(downloaded, base, 0.01)
    assert [w.altitude_m for w in downloaded.waypoints] == [
        w.altitude_m for w in base.spec.waypoints]


def test_amsl_mission_needs_no_home(base: LoadedLanding) -> None:
    spec = spec_from_mission(_mission(base, relative=False), base, home_amsl_m=None)
    _same_pattern(spec, base, 1e-5)


def test_speed_item_sets_the_airspeed_of_the_next_waypoint_only(base: LoadedLanding) -> None:
    items = _with(_mission(base), 14, param2=10.5)  # the DO_CHANGE_SPEED before G
    spec = spec_from_mission(items, base, home_amsl_m=552.0)
    assert spec.wp("G").airspeed_mps == 10.5
    assert spec.wp("H").airspeed_mps == 9.5  # its own DO_CHANGE_SPEED


def test_without_speed_items_or_with_no_change_the_yaml_airspeeds_stay(
        base: LoadedLanding) -> None:
    items = _with(_mission(base), 14, param2=-1.0)
    items = [i for i in items if not (i.command == DO_CHANGE_SPEED and i.seq != 14)]
    items = _renumber([_with(items, 0, z=0.0)[0], *items[1:]])
    _same_pattern(spec_from_mission(items, base, home_amsl_m=552.0), base, 1e-5)
    with_fast = _with(_mission(base), 4, param2=20.0)  # before B: 20 m/s instead of 13
    assert spec_from_mission(with_fast, base, home_amsl_m=552.0).wp("B").airspeed_mps == 20.0


def test_return_to_default_speed_keeps_the_yaml_airspeed_of_the_next_waypoint(
        base: LoadedLanding) -> None:
    # DO_CHANGE_SPEED param2 -2: "return to default vehicle speed" (common.xml): for the
    # pattern, the waypoint's airspeed is the landing YAML's, whatever came before it.
    items = _mission(base)
    fast = dataclasses.replace(items[14], param2=20.0)
    default = dataclasses.replace(items[14], param2=-2.0, param1=1.0)  # speed type unused
    items = _renumber([*items[:14], fast, default, *items[15:]])
    check_structure(items)
    spec = spec_from_mission(items, base, home_amsl_m=552.0)
    assert spec.wp("G").airspeed_mps == base.spec.wp("G").airspeed_mps
    _same_pattern(spec, base, 1e-5)


def test_wpl_without_land_start_uses_every_item_after_home(base: LoadedLanding,
                                                           tmp_path: Path) -> None:
    items = _renumber([i for i in _mission(base, 550.0) if i.command != DO_LAND_START])
    path = tmp_path / "p.waypoints"
    path.write_text(format_wpl(items))
    _same_pattern(load_wpl_landing(path, base), base, 1e-5)


# -- the rules, one error each ------------------------------------------------------------------


def _error(items: list[MissionItem], base: LoadedLanding, home: float | None = 552.0) -> str:
    with pytest.raises(MissionPatternError) as err:
        spec_from_mission(items, base, home_amsl_m=home)
    return str(err.value)


def test_other_command_after_land_start_names_item_command_and_rule(base: LoadedLanding) -> None:
    items = _with(_mission(base), 14, command=NAV_LOITER_TIME)
    assert _error(items, base) == ("mission item 14 (NAV_LOITER_TIME): only NAV_WAYPOINT / "
                                   "NAV_LAND / DO_CHANGE_SPEED may follow DO_LAND_START")


def test_mission_without_land_start_is_refused(base: LoadedLanding) -> None:
    items = _renumber([i for i in _mission(base) if i.command != DO_LAND_START])
    assert "has no DO_LAND_START (20 items)" in _error(items, base)


def test_nine_position_items_ending_in_nav_land_name_the_early_land(base: LoadedLanding) -> None:
    items = _renumber([i for i in _mission(base) if i.seq != SEQ["C"]])  # J moves to seq 19
    assert _error(items, base) == ("mission item 19 (NAV_LAND): NAV_LAND must be the tenth "
                                   "position item (J), it is number 9 (I)")


def test_sequence_without_nav_land_is_refused_with_the_count(base: LoadedLanding) -> None:
    items = _mission(base)[:20]  # up to I's NAV_WAYPOINT
    assert _error(items, base) == (
        "mission: the landing sequence must be exactly ten position items A..J (nine "
        "NAV_WAYPOINT, then NAV_LAND), got 9 ending with NAV_WAYPOINT")


def test_nav_land_before_j_is_refused(base: LoadedLanding) -> None:
    items = _with(_mission(base), SEQ["H"], command=NAV_LAND)
    assert _error(items, base) == ("mission item 17 (NAV_LAND): NAV_LAND must be the tenth "
                                   "position item (J), it is number 8 (H)")


def test_j_as_a_waypoint_is_refused(base: LoadedLanding) -> None:
    items = _with(_mission(base), 20, command=NAV_WAYPOINT)
    assert _error(items, base) == ("mission item 20 (NAV_WAYPOINT): the tenth position item (J) "
                                   "must be a NAV_LAND")


def test_items_after_nav_land_are_refused(base: LoadedLanding) -> None:
    items = _mission(base)
    items.append(dataclasses.replace(items[2], seq=21))
    assert _error(items, base) == ("mission item 21 (DO_CHANGE_SPEED): nothing may follow the "
                                   "NAV_LAND (J) of the pattern")


def test_terrain_frame_is_refused(base: LoadedLanding) -> None:
    items = _with(_mission(base), SEQ["B"], frame=10)
    assert _error(items, base).startswith("mission item 5 (NAV_WAYPOINT): frame 10 is not a "
                                          "global frame")


def test_relative_altitude_without_home_is_refused(base: LoadedLanding) -> None:
    assert _error(_mission(base), base, home=None) == (
        "mission item 3 (NAV_WAYPOINT): a relative altitude needs the autopilot's home "
        "altitude, which is unknown")


@pytest.mark.parametrize(("param1", "param2", "rule"), [
    (1.0, 11.0, "param1 (speed type) must be 0 (airspeed), got 1"),
    (0.0, 0.0, "param2 (speed) must be > 0 m/s, -1 (no change) or -2 (default), got 0"),
])
def test_bad_speed_items_are_refused(base: LoadedLanding, param1: float, param2: float,
                                     rule: str) -> None:
    items = _with(_mission(base), 14, param1=param1, param2=param2)
    assert _error(items, base) == f"mission item 14 (DO_CHANGE_SPEED): {rule}"


def test_zero_lat_lon_is_refused(base: LoadedLanding) -> None:
    items = _with(_mission(base), SEQ["E"], x=0.0, y=0.0)
    assert "mission item 11 (NAV_WAYPOINT): waypoint E has latitude and longitude 0" in _error(
        items, base)


def test_geometry_error_names_the_item_holding_the_waypoint(base: LoadedLanding) -> None:
    lat, lon, _ = base.frame.to_geodetic(180.0, 20.0, 0.0)  # G 20 m east of the centreline
    items = _with(_mission(base, relative=False), SEQ["G"], x=lat, y=lon)
    message = _error(items, base)
    assert message.startswith("mission item 15 (NAV_WAYPOINT, G): waypoints.G: must lie on the "
                              "runway centreline")
    assert "20.0 m off it" in message


def test_wpl_relative_altitudes_need_a_home_in_an_amsl_frame(base: LoadedLanding,
                                                             tmp_path: Path) -> None:
    items = _with(_mission(base, 550.0), 0, frame=3)
    path = tmp_path / "p.waypoints"
    path.write_text(format_wpl(items))
    with pytest.raises(MissionPatternError, match=r"item 3 \(NAV_WAYPOINT\): a relative "
                       r"altitude needs the file's home altitude \(item 0 in frame 0\)"):
        load_wpl_landing(path, base)


def test_unreadable_wpl_line_names_file_line_and_field(base: LoadedLanding,
                                                       tmp_path: Path) -> None:
    path = tmp_path / "p.waypoints"
    path.write_text(WPL.read_text().replace("\t189\t", "\tx\t"))
    with pytest.raises(MissionPatternError, match=r"p.waypoints:3: command 'x': not an integer"):
        load_wpl_landing(path, base)


# -- configuration ------------------------------------------------------------------------------


def _config(tmp_path: Path, landing: str) -> Path:
    path = tmp_path / "crosswind.yaml"
    path.write_text(f"landing: {{pattern: {LANDING}, aircraft: {AIRCRAFT}, {landing}}}\n"
                    f"state_dir: {tmp_path / 'state'}\n")
    return path


def test_config_wpl_source_loads_the_waypoints_file(base: LoadedLanding, tmp_path: Path) -> None:
    cfg = load_config(_config(tmp_path, f"source: wpl, waypoints: {WPL}"))
    assert (cfg.landing_source, cfg.waypoints_file) == (LandingSource.WPL, WPL)
    landing, mission = landing_for(cfg)
    assert mission is None
    _same_pattern(landing, base, 1e-5)


def test_config_mission_source_starts_from_the_yaml_and_downloads_later(tmp_path: Path) -> None:
    cfg = load_config(_config(tmp_path, "source: mission"))
    landing, mission = landing_for(cfg)
    assert cfg.landing_source is LandingSource.MISSION and mission is not None
    assert mission.downloads == 0 and landing.spec.name == "paper-table6"


@pytest.mark.parametrize(("landing", "problem"), [
    ("source: wpl", "landing.waypoints: None: needed with source wpl"),
    (f"waypoints: {WPL}", f"landing.waypoints: '{WPL}': used only with source wpl"),
    ("source: qgc", "landing.source: 'qgc': must be one of: file, wpl, mission"),
    ("source: wpl, waypoints: none.waypoints", "landing.waypoints: 'none.waypoints': file not "
     "found"),
])
def test_config_landing_source_problems_name_field_value_and_rule(tmp_path: Path, landing: str,
                                                                   problem: str) -> None:
    with pytest.raises(ConfigError) as err:
        load_config(_config(tmp_path, landing))
    assert any(problem in p for p in err.value.problems), err.value.problems


# -- MissionLanding: one download at a time per session -----------------------------------------


def _autopilot_session(base: LoadedLanding) -> tuple[MavlinkSession, FakeAutopilot]:
    transport = FakeTransport()
    autopilot = FakeAutopilot(transport, mission=_mission(base))
    session = MavlinkSession(transport, now=FakeClock())
    autopilot.heartbeat()
    return session, autopilot


def test_prefetch_and_engagement_downloads_do_not_interleave(base: LoadedLanding) -> None:
    async def scenario() -> None:
        session, autopilot = _autopilot_session(base)
        daemon = SimpleNamespace(session=session)
        landing = MissionLanding(base)
        got = await asyncio.gather(landing.download(daemon), landing.download(daemon))  # type: ignore[arg-type]
        wire = [MissionItem.from_mission_item_int(i.to_mission_item_int(1, 1))
                for i in autopilot.mission]
        assert got[0] == got[1] == wire
        kinds = [m.get_type() for m in autopilot.received if m.get_type().startswith("MISSION")]
        one = ["MISSION_REQUEST_LIST"] + ["MISSION_REQUEST_INT"] * 21 + ["MISSION_ACK"]
        assert kinds == one + one  # the second waited for the first
        # A new session (the daemon restarted its link): a client for it, not the old one's.
        session2, autopilot2 = _autopilot_session(base)
        daemon.session = session2
        assert await landing.download(daemon) == wire  # type: ignore[arg-type]
        assert len(autopilot2.of_type("MISSION_REQUEST_INT")) == 21
        assert landing.downloads == 3
        await session.close()
        await session2.close()

    asyncio.run(scenario())
