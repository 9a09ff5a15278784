"""Fuzzed and malformed MAVLink into the running daemon during an engaged landing (issue 6).

The daemon flies the shipped pattern against the scripted ArduPlane of test_daemon_fakes.py
(real codec both ways, fake clock). Into the same FakeTransport go random bytes (hypothesis),
truncated frames, bad CRCs, unknown ids, wrongly addressed writes and NaN / infinite / out of
range fields. Outcomes: no exception escapes (nothing logged at ERROR, the daemon task still
runs), the codec and telemetry counters show every rejection, the landing stays engaged, every
setpoint sent carries finite values, and a rejected fix produces no command. GLOBAL_POSITION_INT
and HEARTBEAT have only integer fields, so NaN cannot reach the wire there: their extremes
(int32 limits, 327 m/s, mode 0xFFFFFFFF) stand in for it.
"""

from __future__ import annotations

import asyncio
import logging
import math
import random
import struct
from collections.abc import Callable, Coroutine, Iterator
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_daemon_fakes import FBWA, GUIDED, ORIGIN, Airframe, Flight, settle

from crosswind.mavlink.codec import MavCodec, dialect
from crosswind.service.engagement import Engagement

GCS = (255, 190)


class ErrorLog(logging.Handler):
    """Every record at ERROR or above from crosswind's loggers: a swallowed exception shows here."""

    def __init__(self) -> None:
        super().__init__(logging.ERROR)
        self.records: list[logging.LogRecord] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.records.append(record)


class EngagedLanding:
    """A Flight engaged in GUIDED at A, on its own event loop so hypothesis examples can share it
    (one daemon for all examples: the faults pile up, as they would on a real link)."""

    def __init__(self, state_dir: Path) -> None:
        self.loop = asyncio.new_event_loop()
        self.errors = ErrorLog()
        logging.getLogger("crosswind").addHandler(self.errors)
        self.f = Flight(state_dir, mode=FBWA,
                        air=Airframe(north=0.0, east=0.0, height=30.0, heading=0.0, airspeed=13.0))
        self.run(self._engage())

    async def _engage(self) -> None:
        await self.f.start()
        await self.f.fly(1.0)
        self.f.plane.set_mode(GUIDED)
        await self.f.fly(1.0)
        assert self.phase() is Engagement.ACTIVE
        assert self.f.plane.setpoints(), "the landing commands"

    def run(self, coro: Coroutine[Any, Any, Any]) -> Any:
        return self.loop.run_until_complete(coro)

    def phase(self) -> Engagement:
        return self.f.daemon.engagement.phase

    def inject(self, data: bytes) -> None:
        """Deliver bytes inside the loop, as the transport's datagram callback would."""
        self.call(self.f.transport.inject, data)

    def call(self, fn: Callable[..., Any], *args: Any) -> None:
        async def in_loop() -> None:
            fn(*args)

        self.run(in_loop())

    def fly(self, seconds: float) -> None:
        self.run(self.f.fly(seconds))

    def settle(self) -> None:
        self.run(settle())

    @property
    def codec(self) -> MavCodec:
        assert self.f.daemon.session is not None
        return self.f.daemon.session.codec

    def close(self) -> int:
        try:
            code: int = self.run(self.f.stop())
        finally:
            logging.getLogger("crosswind").removeHandler(self.errors)
            self.loop.close()
        return code

    def assert_healthy(self) -> None:
        """No exception escaped, still commanding, every setpoint finite."""
        assert self.errors.records == [], [r.getMessage() for r in self.errors.records]
        assert self.f.task is not None and not self.f.task.done()
        assert self.phase() is Engagement.ACTIVE
        for m in self.f.plane.setpoints():
            values = (m.param1, m.param2, m.param3, m.param4, m.x, m.y, m.z)
            assert all(math.isfinite(v) for v in values), m


@pytest.fixture
def landing(tmp_path: Path) -> Iterator[EngagedLanding]:
    engaged = EngagedLanding(tmp_path)
    yield engaged
    assert engaged.close() == 0


@pytest.fixture(scope="module")
def shared_landing(tmp_path_factory: pytest.TempPathFactory) -> Iterator[EngagedLanding]:
    engaged = EngagedLanding(tmp_path_factory.mktemp("fuzz"))
    yield engaged
    assert engaged.close() == 0


def frame_of(msg: Any, source: tuple[int, int] = (1, 1)) -> bytes:
    return MavCodec(*source).encode(msg)


def autopilot_frame(f: Flight, msg: Any) -> bytes:
    """Framed by the plane's own codec (its sequence numbers), not yet delivered."""
    return f.plane.codec.encode(msg)


def position(f: Flight, north: float, east: float, height: float, **over: int) -> Any:
    lat, lon, alt = ORIGIN.to_geodetic(north, east, -height)
    fields = {"time_boot_ms": int(f.plane.boot_s * 1000) + 10, "lat": round(lat * 1e7),
              "lon": round(lon * 1e7), "alt": round(alt * 1000), "relative_alt": 0,
              "vx": 1300, "vy": 0, "vz": 0, "hdg": 0}
    fields.update(over)
    return dialect.MAVLink_global_position_int_message(**fields)


# -- random bytes ---------------------------------------------------------------------------------


@settings(max_examples=120, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(noise=st.binary(min_size=1, max_size=300))
def test_random_bytes_between_telemetry_never_break_the_engaged_landing(
        shared_landing: EngagedLanding, noise: bytes) -> None:
    land = shared_landing
    land.inject(noise)
    land.fly(0.125)  # the plane's real telemetry right behind the noise
    land.assert_healthy()


def test_after_the_noise_telemetry_still_steers(shared_landing: EngagedLanding,
                                                 reliability: Any) -> None:
    # After the hypothesis noise above when the module runs in order; its own seeded burst
    # first either way, so that it also tests something run alone (a fresh shared_landing).
    land = shared_landing
    rng = random.Random(6)
    garbage = land.codec.counters.rx_garbage_bytes
    for _ in range(20):
        land.inject(rng.randbytes(rng.randint(1, 300)))
        land.fly(0.125)
    assert land.codec.counters.rx_garbage_bytes > garbage
    land.assert_healthy()
    sent = len(land.f.plane.setpoints())
    land.fly(5.0)
    land.assert_healthy()
    assert len(land.f.plane.setpoints()) > sent  # keep-alive at least: still commanding
    reliability.record("fuzz", "random bytes (hypothesis, 120 x 1-300 B, engaged)", "no crash",
                       120)


def test_noise_without_a_start_marker_is_counted_byte_for_byte(landing: EngagedLanding) -> None:
    # 1000 bytes, none of them 0xFD (the MAVLink 2 start marker): all garbage, nothing framed.
    noise = bytes(b % 0xFD for b in range(1000))
    c = landing.codec.counters
    garbage, ok = c.rx_garbage_bytes, c.rx_ok
    landing.inject(noise)
    assert (c.rx_garbage_bytes - garbage, c.rx_ok - ok) == (1000, 0)
    landing.fly(0.25)
    landing.assert_healthy()


@settings(max_examples=60, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(airspeed=st.floats(width=32), roll=st.floats(width=32))  # any float32, NaN and inf too
def test_any_float_in_vfr_hud_and_attitude_yields_finite_setpoints_only(
        shared_landing: EngagedLanding, airspeed: float, roll: float) -> None:
    land, f = shared_landing, shared_landing.f
    a = f.daemon.assembler
    before_airspeed, before_roll = a.airspeed_mps, a.roll_rad
    land.inject(autopilot_frame(f, dialect.MAVLink_vfr_hud_message(airspeed, 13.0, 0, 40,
                                                                   580.0, 0.0)))
    land.inject(autopilot_frame(f, dialect.MAVLink_attitude_message(0, roll, 0.0, roll, 0, 0,
                                                                    0)))
    land.settle()  # delivered, before the plane's own VFR_HUD and ATTITUDE replace them
    # Taken only within the telemetry's gates (airspeed finite and in [0, 80) m/s, attitude
    # finite); otherwise the last good value stays. float32 draws cross the wire exactly.
    plausible = math.isfinite(airspeed) and 0.0 <= airspeed < 80.0
    assert a.airspeed_mps == (airspeed if plausible else before_airspeed)
    assert a.roll_rad == (roll if math.isfinite(roll) else before_roll)
    land.fly(0.125)
    land.assert_healthy()
    assert a.airspeed_mps is not None and 0.0 <= a.airspeed_mps < 80.0
    assert math.isfinite(a.roll_rad) and math.isfinite(a.heading_rad)


# -- malformed frames ---------------------------------------------------------------------------


def test_truncated_frame_is_dropped_and_the_frames_behind_it_still_arrive(
        landing: EngagedLanding, reliability: Any) -> None:
    f = landing.f
    c = landing.codec.counters
    whole = autopilot_frame(f, position(f, 5.0, 0.0, 30.0))
    states = f.daemon.assembler.last
    ok, bad = c.rx_ok, c.rx_bad_crc
    landing.inject(whole[: len(whole) // 2])  # cut mid-payload, e.g. a serial buffer overrun
    landing.fly(0.5)
    assert c.rx_bad_crc > bad  # the cut frame swallowed the next bytes and failed its CRC
    assert c.rx_ok - ok >= 4 * 4 - 4  # at most the one frame it overlapped was lost
    assert f.daemon.assembler.last is not states
    landing.assert_healthy()
    reliability.record("fuzz", "truncated frame", "refused")


def test_bad_crc_frame_is_refused_and_counted(landing: EngagedLanding, reliability: Any) -> None:
    f = landing.f
    frame = bytearray(autopilot_frame(f, position(f, 500.0, 500.0, 5.0)))
    frame[-1] ^= 0xFF
    before = landing.codec.counters.rx_bad_crc
    sent = len(f.plane.setpoints())
    landing.inject(bytes(frame))
    landing.settle()
    assert landing.codec.counters.rx_bad_crc == before + 1
    assert len(f.plane.setpoints()) == sent  # no command from the refused fix
    landing.assert_healthy()
    reliability.record("fuzz", "bad CRC", "refused")


def test_unknown_message_id_is_counted_and_skipped(landing: EngagedLanding,
                                                   reliability: Any) -> None:
    payload = bytes(range(20))
    header = struct.pack("<BBBBBBBHB", 0xFD, len(payload), 0, 0, 7, 1, 1, 0xBEEF, 0x0F)
    frame = header + payload + b"\x12\x34"  # id 0x0FBEEF: no dialect knows it
    before = landing.codec.counters.rx_unknown
    landing.inject(frame + frame_of(dialect.MAVLink_statustext_message(6, b"after")))
    landing.settle()
    assert landing.codec.counters.rx_unknown == before + 1
    landing.fly(0.25)
    landing.assert_healthy()
    reliability.record("fuzz", "unknown message id", "refused")


def test_writes_addressed_to_another_system_or_component_are_ignored(
        landing: EngagedLanding, reliability: Any) -> None:
    f = landing.f
    old = f.daemon.values["CW_WIN_LAT"]
    gcs = MavCodec(*GCS)
    for target in ((f.plane.system_id, 1), (42, 191)):  # the autopilot's component; system 42
        landing.inject(gcs.encode(dialect.MAVLink_param_set_message(
            *target, b"CW_WIN_LAT", old + 1.0, dialect.MAV_PARAM_TYPE_REAL32)))
    landing.settle()
    assert f.daemon.values["CW_WIN_LAT"] == old
    assert f.param_values("CW_WIN_LAT") == []  # not answered: it was not ours
    landing.fly(0.25)
    landing.assert_healthy()
    reliability.record("fuzz", "PARAM_SET to another component / system", "rejected")


# -- bad values in well-formed frames ----------------------------------------------------------


@pytest.mark.parametrize(("what", "over"), [
    ("latitude 214 deg (int32 max)", {"lat": 2**31 - 1}),
    ("longitude -214 deg (int32 min)", {"lon": -(2**31)}),
    ("ground speed 327 m/s", {"vx": 32767}),
    ("vertical speed -327 m/s", {"vz": -32768}),
    ("no fix (0, 0)", {"lat": 0, "lon": 0}),
    ("position 2 km away", {}),
])
def test_implausible_fix_is_rejected_counted_and_commands_nothing(
        landing: EngagedLanding, what: str, over: dict[str, int], reliability: Any) -> None:
    f = landing.f
    north = 2000.0 if not over else f.plane.air.north
    bad = position(f, north, 0.0, f.plane.air.height, **over)
    rejected = sum(f.daemon.assembler.rejected.values())
    sent = len(f.plane.setpoints())
    last = f.daemon.assembler.last
    for _ in range(3):  # repeated: a sustained bad source, not one glitch
        landing.inject(autopilot_frame(f, bad))
        landing.settle()
    assert sum(f.daemon.assembler.rejected.values()) == rejected + 3, what
    assert f.daemon.assembler.last is last
    assert len(f.plane.setpoints()) == sent
    landing.fly(0.25)
    landing.assert_healthy()
    reliability.record("fuzz", f"GLOBAL_POSITION_INT {what}", "refused")


def test_nan_airspeed_and_attitude_are_rejected_and_the_last_good_values_kept(
        landing: EngagedLanding, reliability: Any) -> None:
    f = landing.f
    a = f.daemon.assembler
    good_airspeed, good_heading = a.airspeed_mps, a.heading_rad
    for value in (math.nan, math.inf, -math.inf):
        landing.inject(autopilot_frame(f, dialect.MAVLink_vfr_hud_message(
            value, 13.0, 0, 40, 580.0, 0.0)))
        landing.inject(autopilot_frame(f, dialect.MAVLink_attitude_message(
            0, value, 0.0, value, 0.0, 0.0, 0.0)))
    landing.settle()
    assert a.rejected["airspeed implausible"] == 3
    assert a.rejected["attitude non-finite"] == 3
    assert (a.airspeed_mps, a.heading_rad) == (good_airspeed, good_heading)
    landing.fly(0.25)
    landing.assert_healthy()
    reliability.record("fuzz", "NaN / inf in VFR_HUD and ATTITUDE", "refused", 6)


def test_heartbeat_with_out_of_range_fields_makes_crosswind_passive_not_crash(
        landing: EngagedLanding, reliability: Any) -> None:
    # custom_mode 0xFFFFFFFF is "not GUIDED": the mode changed, so crosswind stops commanding at
    # once (engagement rule), whatever the other fields say. The autopilot's next real heartbeat
    # (GUIDED) is a new entry into GUIDED: a fresh plan from the current state, never a resume.
    f = landing.f
    landing.inject(autopilot_frame(f, dialect.MAVLink_heartbeat_message(
        255, 255, 255, 0xFFFFFFFF, 255, 3)))
    landing.settle()
    assert landing.phase() is Engagement.PASSIVE
    assert f.daemon.controller is None
    assert landing.errors.records == []
    landing.fly(1.0)
    assert landing.phase() is Engagement.ACTIVE
    landing.assert_healthy()
    reliability.record("fuzz", "HEARTBEAT with out-of-range fields (mode 0xFFFFFFFF)", "passive")


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_param_set_nan_or_inf_is_refused_with_the_old_value_echoed(
        landing: EngagedLanding, value: float, reliability: Any) -> None:
    f = landing.f
    old = f.daemon.values["CW_WIN_LAT"]
    landing.call(f.param_set, "CW_WIN_LAT", value)
    landing.settle()
    assert f.daemon.values["CW_WIN_LAT"] == old
    assert f.param_values("CW_WIN_LAT") == [old]
    assert any("not finite" in t for t in f.plane.statustexts())
    landing.fly(0.25)
    landing.assert_healthy()
    reliability.record("fuzz", f"PARAM_SET {value}", "refused")


def test_fix_from_another_system_is_not_steered_on(landing: EngagedLanding) -> None:
    # A second vehicle (system 2) on the same radio link reports a plausible position 10 m east.
    f = landing.f
    last = f.daemon.assembler.last
    assert last is not None
    intruder = position(f, f.plane.air.north, 10.0, f.plane.air.height)
    landing.inject(frame_of(intruder, source=(2, 1)))
    landing.settle()
    assert f.daemon.assembler.last is last


