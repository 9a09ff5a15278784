"""Autopilot and operator events around ``crosswind run``, flown against the SITL plant.

The daemon reaches the plant through a FaultProxy (here mostly a tap: it records what crossed
the link) and a ground station sits on the plant's TCP endpoint. Covered: an autopilot reboot
mid-flight (the plant process replaced behind the same address), a GCS changing the mode in
every landing phase the plant reaches, a second GCS on the link, the autopilot refusing
commands (AIRSPEED_MIN raised by a GCS: speeds DENIED) and implausible telemetry (a 500 m jump,
an impossible velocity, no fix, NaN attitude and airspeed) that must never be steered on.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from crosswind.mavlink.session import message_id

from .conftest import Rig, wait_until
from .faultproxy import Direction
from .faults import (
    FAST,
    FBWA,
    GUIDED,
    LOITER,
    Flight,
    Heartbeats,
    Injector,
    first_position_after,
    fly,
)

if TYPE_CHECKING:
    from conftest import Reliability

pytestmark = pytest.mark.integration

RTL, MANUAL = 11, 0
#: The streams the daemon asks for (daemon.py _open); a rebooted autopilot forgets them all.
RATE_MESSAGES = {message_id(n) for n in ("GLOBAL_POSITION_INT", "ATTITUDE", "VFR_HUD",
                                         "EXTENDED_SYS_STATE", "WIND", "HOME_POSITION",
                                         "SYSTEM_TIME", "DISTANCE_SENSOR")}
AFTER_G = {"go_around", "land_no_return", "short_approach", "flaring", "hand_back"}


def rate_requests_since(flight: Flight, t: float) -> set[int]:
    return {int(m.param1) for m in flight.proxy.tap.commands(
        mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, t)}


def test_autopilot_reboot_mid_flight_re_requests_every_rate_and_re_syncs(
        sitl_rig: Rig, request: pytest.FixtureRequest, reliability: Reliability) -> None:
    flight = fly(sitl_rig, request, seed=20)
    assert rate_requests_since(flight, 0.0) == RATE_MESSAGES
    flight.wait_phase({"pattern"})
    flight.plant.stop()
    t_reboot = time.time()
    # An ArduPilot reboot takes seconds: down past the daemon's heartbeat timeout (3 s).
    wait_until(lambda: "connected -> lost" in flight.daemon_log(), "the heartbeat timeout",
               15.0)
    new_plant = sitl_rig.plant(speedup=flight.plant_speedup)
    flight.proxy.retarget(new_plant.udp_port)  # same address for the daemon: a reboot
    gcs = sitl_rig.gcs(new_plant)
    wait_until(lambda: rate_requests_since(flight, t_reboot) == RATE_MESSAGES,
               "SET_MESSAGE_INTERVAL for every stream after the reboot", 30.0)
    assert "autopilot reboot suspected" in flight.daemon_log()
    # The telemetry gap handed back: the LOITER request, lost with the old autopilot or
    # applied again on the link's return, lands on the new one. The old landing is never
    # flown into the new autopilot: nothing is steered until the operator re-engages.
    assert "telemetry lost" in flight.daemon_log()
    wait_until(lambda: "hand-back loiter: mode 12 -> ACCEPTED" in flight.daemon_log(),
               "the hand-back accepted by the new autopilot", 20.0)
    wait_until(lambda: gcs.plant_mode() == LOITER, "the new plant in LOITER", 10.0)
    assert flight.setpoints_since(t_reboot + 0.5) == []
    # Re-synced: the operator re-engages and the new autopilot's fixes, whose clock restarted
    # near 0, are accepted (the telemetry track was reset) and steered on.
    t_synced = time.time()
    gcs.set_mode(GUIDED)
    wait_until(lambda: flight.setpoints_since(t_synced) != [], "setpoints after re-engaging",
               20.0)
    # The record first: a fix the daemon steered on has passed the proxy's tap already, while
    # a fix tapped after the snapshot could be steered on before the record is read.
    steered_t = flight.records()[-1]["t"]
    new_fixes = {m.time_boot_ms / 1000.0 for m in flight.proxy.tap.of_type(
        Direction.DOWN, "GLOBAL_POSITION_INT", t_synced)}
    assert steered_t in new_fixes  # steered on the new autopilot's fixes
    flight.gcs = gcs
    assert flight.engaged_count() == 1  # this autopilot's GCS saw the one re-engagement
    reliability.record("autopilot", "reboot mid-pattern (plant process restarted)",
                       "handed back")


#: (phase to reach, mode the GCS selects): every phase the plant reaches before touchdown.
#: The entry is short (A is 150 m ahead of the start): flown slower, so a GCS can catch it.
#: AUTO is not here: with no mission loaded the plant refuses it, as ArduPlane does.
PHASES = [({"entry"}, LOITER, 3.0), ({"pattern"}, FBWA, FAST), ({"approach"}, RTL, FAST),
          (AFTER_G, MANUAL, FAST)]


@pytest.mark.parametrize(("phases", "gcs_mode", "speedup"), PHASES,
                         ids=["entry-loiter", "pattern-fbwa", "approach-rtl", "after_g-manual"])
def test_gcs_mode_change_in_each_phase_makes_the_daemon_passive_at_once_for_good(
        sitl_rig: Rig, request: pytest.FixtureRequest, reliability: Reliability,
        phases: set[str], gcs_mode: int, speedup: float) -> None:
    flight = fly(sitl_rig, request, seed=21, speedup=speedup)
    flight.wait_phase(phases, 120.0)
    phase = flight.phase()
    t_change = time.time()
    flight.gcs.set_mode(gcs_mode)
    wait_until(lambda: flight.gcs.plant_mode() == gcs_mode, f"mode {gcs_mode}", 10.0)
    flight.wait_heartbeats(16)  # 16 s of the aircraft's time in the pilot's hands
    assert flight.gcs.plant_mode() == gcs_mode  # never re-taken
    first = first_position_after(
        flight.proxy, lambda m: m.get_type() == "HEARTBEAT" and m.custom_mode == gcs_mode,
        t_change)
    assert first is not None
    steered_after = [r for r in flight.records() if r["t"] * 1000.0 >= first]
    assert steered_after == []  # not one fix after the heartbeat that showed the change
    assert [int(m.param2) for m in flight.mode_requests_since(t_change)] == []
    assert f"mode changed to {gcs_mode} by someone else: passive" in flight.daemon_log()
    reliability.record("operator", f"GCS selects mode {gcs_mode} in phase {phase}", "passive")


def test_a_second_gcs_neither_confuses_discovery_nor_routing(
        sitl_rig: Rig, request: pytest.FixtureRequest, reliability: Reliability) -> None:
    plant = sitl_rig.plant(speedup=12.0)
    second = sitl_rig.gcs(plant)
    second.mav.srcSystem = 254  # another ground station, as MAVProxy beside Mission Planner
    beats = Heartbeats(second)
    request.addfinalizer(beats.close)
    wait_until(lambda: len(second.of_type("HEARTBEAT", component=1)) >= 2, "plant beats", 10.0)
    flight = fly(sitl_rig, request, seed=22, plant=plant)
    flight.wait_phase({"pattern"})
    log = flight.daemon_log()
    assert "autopilot discovered: system 1 component 1" in log
    # The daemon does hear the second GCS (routed by the autopilot) and ignores it.
    wait_until(lambda: any(m.get_srcSystem() == 254 for m in flight.proxy.tap.of_type(
        Direction.DOWN, "HEARTBEAT")), "the second GCS's heartbeat at the daemon", 10.0)
    # Routing: both ground stations see the daemon's text and a parameter read is answered.
    assert flight.gcs.has_text("landing engaged") and second.has_text("landing engaged")
    second.send(mavlink2.MAVLink_param_request_read_message(1, 191, b"CW_TLM_TIMEOUT", -1))
    wait_until(lambda: any(m.param_id == "CW_TLM_TIMEOUT"
                           for m in second.of_type("PARAM_VALUE", component=191)),
               "CW_TLM_TIMEOUT from component 191 at the second GCS", 10.0)
    (value, *_) = [m.param_value for m in second.of_type("PARAM_VALUE", component=191)]
    assert value == pytest.approx(2.0)
    assert flight.gcs.plant_mode() == GUIDED  # still flying the landing
    log = flight.daemon_log()
    assert "system 254" not in log and "system 255" not in log  # never taken for the target
    reliability.record("link", "a second GCS (system 254) heartbeating on the link",
                       "no crash")


def set_plant_param(flight: Flight, name: str, value: float) -> None:
    flight.gcs.send(mavlink2.MAVLink_param_set_message(
        1, 1, name.encode(), value, mavlink2.MAV_PARAM_TYPE_REAL32))
    wait_until(lambda: any(m.param_id == name and m.param_value == pytest.approx(value)
                           for m in flight.gcs.of_type("PARAM_VALUE", component=1)),
               f"{name} = {value} at the plant", 10.0)


def test_autopilot_denying_speeds_is_counted_and_ends_in_a_hand_back(
        sitl_rig: Rig, request: pytest.FixtureRequest, reliability: Reliability) -> None:
    flight = fly(sitl_rig, request, seed=23)
    flight.wait_phase({"entry", "pattern"})
    t_set = time.time()
    set_plant_param(flight, "AIRSPEED_MIN", 17.0)  # above every landing speed (11-13 m/s)
    wait_until(lambda: flight.gcs.plant_mode() == LOITER, "the hand-back to LOITER", 60.0)
    denied = [m for m in flight.proxy.tap.of_type(Direction.DOWN, "COMMAND_ACK", t_set)
              if m.command == mavlink2.MAV_CMD_GUIDED_CHANGE_SPEED
              and m.result == mavlink2.MAV_RESULT_DENIED]
    assert len(denied) >= 5  # CW_MAX_REFUSE (default 5) refusals before the hand-back
    assert "autopilot refused too many commands" in flight.daemon_log()
    t_back = time.time()
    flight.wait_heartbeats(8)
    assert flight.setpoints_since(t_back) == []
    assert flight.gcs.plant_mode() == LOITER
    reliability.record("autopilot", "GUIDED_CHANGE_SPEED DENIED (AIRSPEED_MIN raised by a GCS)",
                       "handed back")


def jump_500_m_north(msg: Any) -> None:
    msg.lat += 44_966  # 500 m / 111.2 km per degree, in 1e-7 degrees


def impossible_velocity(msg: Any) -> None:
    msg.vx = 6000  # 60 m/s ground speed: beyond the airframe (PlausibilityLimits: 45)


def no_fix(msg: Any) -> None:
    msg.lat, msg.lon = 0, 0


def nan_yaw(msg: Any) -> None:
    msg.yaw = math.nan


def nan_airspeed(msg: Any) -> None:
    msg.airspeed = math.nan


BAD_TELEMETRY: list[tuple[str, str, Callable[[Any], None], str]] = [
    ("GLOBAL_POSITION_INT", "500 m position jump", jump_500_m_north, "position"),
    ("GLOBAL_POSITION_INT", "60 m/s ground velocity", impossible_velocity, "position"),
    ("GLOBAL_POSITION_INT", "GPS loss (lat = lon = 0)", no_fix, "position"),
    ("ATTITUDE", "NaN yaw", nan_yaw, "attitude"),
    ("VFR_HUD", "NaN airspeed", nan_airspeed, "airspeed"),
]


@pytest.mark.parametrize(("kind", "fault", "damage", "what"), BAD_TELEMETRY,
                         ids=[b[1] for b in BAD_TELEMETRY])
def test_implausible_telemetry_is_rejected_and_never_steered_on(
        sitl_rig: Rig, request: pytest.FixtureRequest, reliability: Reliability, kind: str,
        fault: str, damage: Callable[[Any], None], what: str) -> None:
    # 12 damaged messages: at 20 Hz 0.6 s of the aircraft's time, inside the 2 s track gap
    # after which a new fix would start a new track.
    injector = Injector(kind, damage, 12)
    flight = fly(sitl_rig, request, seed=24)
    flight.proxy.set_rewrite(Direction.DOWN, injector)
    flight.wait_phase({"pattern"})
    injector.arm()
    wait_until(injector.done, f"{fault} injected 12 times", 20.0)
    steered = len(flight.records())
    wait_until(lambda: len(flight.records()) >= steered + 40, "40 more decisions", 20.0)
    records = flight.records()
    if what == "position":
        hit = {t / 1000.0 for t in injector.hit_times_ms}
        assert [r for r in records if r["t"] in hit] == []  # not one damaged fix used
        # The steered track has no step a 45 m/s aircraft could not fly (the jump is 500 m).
        for a, b in itertools.pairwise(records):
            assert abs(b["n"] - a["n"]) <= 45.0 * (b["t"] - a["t"]) + 1.0, (a, b)
    else:
        assert all(math.isfinite(r["course"]) and math.isfinite(r["airspeed"])
                   and math.isfinite(r["cmd_course"]) for r in records)
    assert flight.gcs.plant_mode() == GUIDED  # rejected, kept flying: no false hand-back
    assert flight.daemon.alive()
    reliability.record("telemetry", f"{fault} ({kind}) x12", "rejected")
