"""Landing pattern from a mission: a QGC WPL 110 file or the autopilot's own mission.

The pattern (paper Fig. 4/5, Table 6: waypoints A..J) is read from the items after
DO_LAND_START (ArduPilot's landing sequence) or, for a WPL file without one, from the whole file
after its home item 0. Those items must be exactly ten position items, NAV_WAYPOINT for A..I and
NAV_LAND for J, in a global frame (lat/lon; AMSL altitude, or relative to home: the autopilot's
home altitude, or the file's item 0), with optional DO_CHANGE_SPEED items. A DO_CHANGE_SPEED sets
the airspeed of the waypoint that follows it; a waypoint without one keeps the landing YAML
file's airspeed for its letter. Speed -1 ("no change") leaves the speed set before it; -2
("return to default vehicle speed", common.xml) gives the next waypoint the YAML's airspeed
(the pattern's default), even after another DO_CHANGE_SPEED. The YAML file stays required: it
carries the runway, the window, the flare, the attempts and the origin of the local frame the
lat/lon are converted into. Errors name the item, its command and the rule.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from crosswind.guidance.geometry import GuidanceError
from crosswind.guidance.landing.spec import WAYPOINT_NAMES, LandingSpec, Waypoint
from crosswind.mavlink.codec import dialect
from crosswind.mavlink.mission import (
    MissionClient,
    MissionItem,
    WplError,
    items_after_land_start,
    parse_wpl,
)
from crosswind.mavlink.session import LinkState, MavlinkSession
from crosswind.mavlink.transport import MavlinkError
from crosswind.service.config import DaemonConfig, LandingSource
from crosswind.service.engagement import Engagement
from crosswind.service.geodesy import GeodesyError, LocalFrame
from crosswind.service.landing_config import LandingConfigError
from crosswind.service.landing_source import LoadedLanding, load_landing
from crosswind.service.statustext import SEVERITY_WARNING

if TYPE_CHECKING:
    from crosswind.service.daemon import Daemon

log = logging.getLogger("crosswind.landing_mission")

NAV_WAYPOINT = dialect.MAV_CMD_NAV_WAYPOINT  # 16
NAV_LAND = dialect.MAV_CMD_NAV_LAND  # 21
DO_CHANGE_SPEED = dialect.MAV_CMD_DO_CHANGE_SPEED  # 178
DO_LAND_START = dialect.MAV_CMD_DO_LAND_START  # 189
SPEED_TYPE_AIRSPEED = 0  # DO_CHANGE_SPEED param1 (1 is ground speed: not a pattern airspeed)
NO_CHANGE = -1.0  # DO_CHANGE_SPEED param2 / param3: "no change" (MAVLink)
DEFAULT_SPEED = -2.0  # DO_CHANGE_SPEED param2: "return to default vehicle speed" (MAVLink)

AMSL_FRAMES = frozenset({dialect.MAV_FRAME_GLOBAL, dialect.MAV_FRAME_GLOBAL_INT})  # 0, 5
RELATIVE_FRAMES = frozenset({dialect.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                             dialect.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT})  # 3, 6
_ALLOWED = "only NAV_WAYPOINT / NAV_LAND / DO_CHANGE_SPEED may follow DO_LAND_START"


class MissionPatternError(LandingConfigError):
    """A mission that is not a usable A..J pattern: names the item, its command and the rule.
    A LandingConfigError, so the commands that report bad landing files report it too."""


def command_name(command: int) -> str:
    """MAV_CMD name without its prefix (NAV_LOITER_TIME), or the number if unknown."""
    entry = dialect.enums["MAV_CMD"].get(command)
    return entry.name.removeprefix("MAV_CMD_") if entry is not None else f"command {command}"


def _fail(source: str, item: MissionItem, rule: str) -> MissionPatternError:
    return MissionPatternError(f"{source} item {item.seq} ({command_name(item.command)}): {rule}")


def pattern_items(items: Sequence[MissionItem], *, source: str = "mission",
                  land_start_required: bool = True) -> list[MissionItem]:
    """The items that describe A..J: after DO_LAND_START, or (``land_start_required`` False,
    a WPL file) everything after the home item 0 when the file has no DO_LAND_START."""
    if any(i.command == DO_LAND_START for i in items):
        return items_after_land_start(items)
    if land_start_required:
        raise MissionPatternError(f"{source}: has no DO_LAND_START ({len(items)} items): the "
                                  "landing pattern is the sequence after it")
    return list(items[1:])


def _check_structure(chosen: Sequence[MissionItem], source: str) -> list[MissionItem]:
    """The ten position items, in order, after checking every item's command and order."""
    positions: list[MissionItem] = []
    for item in chosen:
        if item.command not in (NAV_WAYPOINT, NAV_LAND, DO_CHANGE_SPEED):
            raise _fail(source, item, _ALLOWED)
        if positions and positions[-1].command == NAV_LAND:
            raise _fail(source, item, "nothing may follow the NAV_LAND (J) of the pattern")
        if item.command == DO_CHANGE_SPEED:
            continue
        letter = WAYPOINT_NAMES[len(positions)] if len(positions) < len(WAYPOINT_NAMES) else "?"
        if item.command == NAV_LAND and letter != "J":
            raise _fail(source, item, f"NAV_LAND must be the tenth position item (J), it is "
                        f"number {len(positions) + 1} ({letter})")
        if item.command == NAV_WAYPOINT and letter == "J":
            raise _fail(source, item, "the tenth position item (J) must be a NAV_LAND")
        positions.append(item)
    if len(positions) != len(WAYPOINT_NAMES) or positions[-1].command != NAV_LAND:
        raise MissionPatternError(
            f"{source}: the landing sequence must be exactly ten position items A..J (nine "
            f"NAV_WAYPOINT, then NAV_LAND), got {len(positions)} ending with "
            f"{command_name(positions[-1].command) if positions else 'nothing'}")
    return positions


def _speed(item: MissionItem, source: str) -> float | None:
    """The airspeed a DO_CHANGE_SPEED sets, or None for 'no change' or 'default'."""
    if item.param2 in (NO_CHANGE, DEFAULT_SPEED):
        return None
    if int(item.param1) != SPEED_TYPE_AIRSPEED:
        raise _fail(source, item, f"param1 (speed type) must be 0 (airspeed), got "
                    f"{item.param1:g}")
    if not (math.isfinite(item.param2) and item.param2 > 0.0):
        raise _fail(source, item, "param2 (speed) must be > 0 m/s, -1 (no change) or -2 "
                    f"(default), got {item.param2:g}")
    return item.param2


def _amsl(item: MissionItem, home_amsl_m: float | None, source: str, home_what: str) -> float:
    if item.frame in AMSL_FRAMES:
        return item.z
    if item.frame in RELATIVE_FRAMES:
        if home_amsl_m is None:
            raise _fail(source, item, f"a relative altitude needs {home_what}, which is unknown")
        return item.z + home_amsl_m
    raise _fail(source, item, f"frame {item.frame} is not a global frame with an AMSL or "
                "home-relative altitude (0, 3, 5, 6); terrain and local frames are not used")


def check_structure(items: Sequence[MissionItem], *, source: str = "mission") -> None:
    """The checks of spec_from_mission that need no home altitude (commands, order, speeds)."""
    chosen = pattern_items(items, source=source)
    _check_structure(chosen, source)
    for item in chosen:
        if item.command == DO_CHANGE_SPEED:
            _speed(item, source)


def spec_from_mission(items: Sequence[MissionItem], base: LoadedLanding, *,
                      home_amsl_m: float | None, source: str = "mission",
                      land_start_required: bool = True,
                      home_what: str = "the autopilot's home altitude") -> LandingSpec:
    """Map a mission onto the A..J pattern of ``base`` (runway, window, flare from its YAML).

    Lat/lon become north/east about ``base.frame`` (the YAML file's origin); altitudes become
    heights above the runway datum. The result is validated like a YAML pattern; a geometry
    error is reported with the item that carries the offending waypoint.
    """
    chosen = pattern_items(items, source=source, land_start_required=land_start_required)
    positions = _check_structure(chosen, source)
    speeds: dict[int, float] = {}  # seq of a position item -> airspeed of its DO_CHANGE_SPEED
    pending: float | None = None
    for item in chosen:
        if item.command == DO_CHANGE_SPEED:
            speed = _speed(item, source)
            pending = None if item.param2 == DEFAULT_SPEED else speed or pending
        else:
            if pending is not None:
                speeds[item.seq] = pending
            pending = None
    runway_alt = base.spec.runway_alt_amsl_m
    waypoints = []
    for name, item, yaml_wp in zip(WAYPOINT_NAMES, positions, base.spec.waypoints, strict=True):
        if item.x == 0.0 and item.y == 0.0:
            # ArduPilot reads lat/lon 0 as "here": not a fixed pattern point.
            raise _fail(source, item, f"waypoint {name} has latitude and longitude 0 (the "
                        "autopilot's 'current position'): a pattern needs fixed points")
        alt = _amsl(item, home_amsl_m, source, home_what)
        try:
            north, east, _ = base.frame.to_ned(item.x, item.y, base.frame.alt_m)
        except GeodesyError as exc:
            raise _fail(source, item, f"waypoint {name}: {exc}") from None
        waypoints.append(Waypoint(name, (north, east, -(alt - runway_alt)),
                                  speeds.get(item.seq, yaml_wp.airspeed_mps)))
    try:
        return dataclasses.replace(base.spec, name=f"{base.spec.name} ({source})",
                                   waypoints=tuple(waypoints))
    except GuidanceError as exc:
        raise MissionPatternError(_locate(str(exc), positions, source)) from None


def _locate(message: str, positions: Sequence[MissionItem], source: str) -> str:
    """Prefix a 'waypoints.G...' geometry error with the mission item that holds G."""
    for name, item in zip(WAYPOINT_NAMES, positions, strict=True):
        if message.startswith(f"waypoints.{name}"):
            return f"{source} item {item.seq} ({command_name(item.command)}, {name}): {message}"
    return f"{source}: {message}"


# -- WPL files ----------------------------------------------------------------------------------


def load_wpl_landing(path: Path, base: LoadedLanding) -> LoadedLanding:
    """The pattern of a QGC WPL 110 file (relative altitudes above its home item 0)."""
    try:
        items = parse_wpl(path.read_text(), str(path))
    except OSError as exc:
        raise MissionPatternError(f"{path}: cannot read: {exc.strerror or exc}") from None
    except WplError as exc:
        raise MissionPatternError(str(exc)) from None
    if not items:
        raise MissionPatternError(f"{path}: has no items (item 0 must be the home position)")
    home = items[0]
    home_amsl = home.z if home.frame in AMSL_FRAMES else None
    spec = spec_from_mission(items, base, home_amsl_m=home_amsl, source=str(path),
                             land_start_required=False,
                             home_what="the file's home altitude (item 0 in frame 0)")
    return dataclasses.replace(base, spec=spec)


def mission_from_spec(spec: LandingSpec, frame: LocalFrame, home_amsl_m: float, *,
                      relative: bool = True) -> list[MissionItem]:
    """A mission flying ``spec``: home (item 0), DO_LAND_START at A, then per waypoint a
    DO_CHANGE_SPEED (A..I; J's 0.5 m/s taxi speed is no autopilot airspeed, the YAML keeps
    it) and its NAV_WAYPOINT / NAV_LAND. Inverse of spec_from_mission."""
    lat0, lon0, _ = frame.to_geodetic(0.0, 0.0, 0.0)
    items = [MissionItem(0, dialect.MAV_FRAME_GLOBAL, NAV_WAYPOINT, x=lat0, y=lon0,
                         z=home_amsl_m, current=True)]

    def add(frame_id: int, command: int, *, param1: float = 0.0, param2: float = 0.0,
            param3: float = 0.0, x: float = 0.0, y: float = 0.0, z: float = 0.0) -> None:
        items.append(MissionItem(len(items), frame_id, command, param1, param2, param3,
                                 x=x, y=y, z=z))

    a_lat, a_lon, _ = frame.to_geodetic(*spec.wp("A").ne, 0.0)
    add(dialect.MAV_FRAME_GLOBAL, DO_LAND_START, x=a_lat, y=a_lon)
    for w in spec.waypoints:
        lat, lon, _ = frame.to_geodetic(w.ne[0], w.ne[1], 0.0)
        amsl = spec.runway_alt_amsl_m + w.altitude_m
        if w.name != "J":
            add(dialect.MAV_FRAME_MISSION, DO_CHANGE_SPEED, param1=SPEED_TYPE_AIRSPEED,
                param2=w.airspeed_mps, param3=NO_CHANGE)
        add(dialect.MAV_FRAME_GLOBAL_RELATIVE_ALT if relative else dialect.MAV_FRAME_GLOBAL,
            NAV_LAND if w.name == "J" else NAV_WAYPOINT, x=lat, y=lon,
            z=amsl - home_amsl_m if relative else amsl)
    return items


def landing_for(config: DaemonConfig) -> tuple[LoadedLanding, MissionLanding | None]:
    """The daemon's pattern per ``landing.source``: the YAML file's, the WPL file's, or the
    YAML file's until the first download (then a MissionLanding fetches it per engagement)."""
    base = load_landing(config.landing_file, config.aircraft_file)
    if config.landing_source is LandingSource.WPL:
        assert config.waypoints_file is not None  # load_config requires it with wpl
        return load_wpl_landing(config.waypoints_file, base), None
    if config.landing_source is LandingSource.MISSION:
        return base, MissionLanding(base)
    return base, None


# -- the daemon's side: download at each engagement ------------------------------------------


class MissionLanding:
    """Downloads the autopilot's mission and maps it at each engagement (issue 4).

    ArduPilot broadcasts no MISSION_COUNT when its mission changes, so the mission is fetched
    again before every plan instead of being cached from discovery. One MissionClient per
    session (made again for a new one): its lock keeps the discovery check and an
    engagement's download from interleaving their requests on the one link.
    """

    def __init__(self, base: LoadedLanding) -> None:
        self.base = base
        self.downloads = 0
        #: MissionClient's per-request timeout and resends (mavlink/mission.py defaults).
        self.timeout_s = 1.5
        self.retries = 5
        self._generation = 0
        self._client: MissionClient | None = None
        self._client_session: MavlinkSession | None = None

    def attach(self, daemon: Daemon) -> None:
        """Check the mission once the autopilot is discovered (its session is connected)."""
        assert daemon.session is not None

        def on_link(old: LinkState, new: LinkState) -> None:
            if old is LinkState.DISCONNECTED and new is LinkState.CONNECTED:
                self.prefetch(daemon)
        daemon.session.on_link_state(on_link)

    async def download(self, daemon: Daemon) -> list[MissionItem]:
        session = daemon.session
        assert session is not None
        if self._client is None or self._client_session is not session:
            self._client, self._client_session = MissionClient(session), session
        self._client.timeout, self._client.retries = self.timeout_s, self.retries
        items = await self._client.download()
        self.downloads += 1
        return items

    async def fetch(self, daemon: Daemon) -> LoadedLanding:
        """Download and map the mission; MissionPatternError / MavlinkError on failure."""
        items = await self.download(daemon)
        spec = spec_from_mission(items, self.base, home_amsl_m=daemon.home_amsl_m)
        return dataclasses.replace(self.base, spec=spec)

    def prefetch(self, daemon: Daemon) -> None:
        """After discovery: check the mission early so the operator hears of a bad one (the
        engagement downloads it again anyway). HOME_POSITION may not have arrived yet (the
        session asks for it at 0.5 Hz): then only the item structure is checked, not the
        geometry, which needs the home altitude for relative frames."""
        async def check() -> None:
            try:
                items = await self.download(daemon)
                if daemon.home_amsl_m is None:
                    check_structure(items)
                else:
                    spec_from_mission(items, self.base, home_amsl_m=daemon.home_amsl_m)
            except (MissionPatternError, MavlinkError) as exc:
                log.warning("mission landing pattern: %s", exc)
                daemon._ap.statustext(f"crosswind: {exc}"[:150], SEVERITY_WARNING)
            else:
                log.info("mission landing pattern: usable (home %s)", daemon.home_amsl_m)
        daemon._spawn(check(), "mission check")

    def engage(self, daemon: Daemon, reason: str) -> None:
        """Instead of planning at once: download, then plan with the mission's pattern. While
        the download runs the daemon is ACTIVE without a controller, so it sends nothing."""
        self._generation += 1
        generation = self._generation

        async def download_then_plan() -> None:
            try:
                loaded = await self.fetch(daemon)
            except (MissionPatternError, MavlinkError) as exc:
                if generation == self._generation:
                    _decline(daemon, str(exc))
                return
            if generation != self._generation or daemon.engagement.phase is not Engagement.ACTIVE:
                return  # the pilot left GUIDED (or re-entered it) during the download
            daemon.landing = loaded
            daemon._plan_landing(reason)
        daemon._spawn(download_then_plan(), "mission download")


def _decline(daemon: Daemon, why: str) -> None:
    """Do not engage: nothing was commanded yet, so no hand-back either. ArduPlane in GUIDED
    without targets loiters where GUIDED was entered; the operator re-selects GUIDED (a mode
    change, which the engagement machine needs to engage again) after fixing the mission."""
    log.error("not engaging: %s", why)
    daemon._ap.statustext(f"crosswind: not engaging: {why}"[:150], SEVERITY_WARNING)
    if daemon.engagement.phase is Engagement.ACTIVE:
        daemon.engagement = dataclasses.replace(daemon.engagement, phase=Engagement.PASSIVE)


__all__ = [
    "MissionLanding",
    "MissionPatternError",
    "check_structure",
    "command_name",
    "landing_for",
    "load_wpl_landing",
    "mission_from_spec",
    "pattern_items",
    "spec_from_mission",
]
