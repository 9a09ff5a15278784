"""MAVLink 2 signing in the daemon (issue 6): key provisioning, which messages need a signature,
refusals counted and logged with the sender's ids, replay, timestamps across restarts.

The daemon runs against the scripted ArduPlane of test_daemon_fakes.py (real codec both ways);
the ground station is a second MavCodec (system 255, component 190) on the same link. Outgoing
signatures are checked with pymavlink's own MAVLink.decode / check_signature.
"""

from __future__ import annotations

import asyncio
import dataclasses
import hashlib
import logging
import os
from collections.abc import Awaitable, Callable
from pathlib import Path
from typing import Any

import pytest
from pymavlink.dialects.v20 import ardupilotmega as pymav
from test_daemon_fakes import FBWA, GUIDED, Flight, settle

from crosswind.mavlink.codec import MavCodec, dialect, signing_timestamp_now
from crosswind.service import signing
from crosswind.service.config import ConfigError, DaemonConfig
from crosswind.service.engagement import Engagement
from crosswind.service.signing import (
    Refusal,
    SigningCodec,
    accept_unsigned,
    key_from_passphrase,
    load_key,
    read_key_file,
    timestamp_of,
)

KEY = bytes(range(1, 33))
OTHER_KEY = bytes(range(101, 133))
GCS = (255, 190)
T0 = 1_765_000_000.0  # a wall-clock instant in December 2025


def run(scenario: Callable[[], Awaitable[None]]) -> None:
    asyncio.run(scenario())  # type: ignore[arg-type]


def write_key(path: Path, data: bytes, mode: int = 0o600) -> Path:
    path.write_bytes(data)
    path.chmod(mode)
    os.utime(path, (T0 - 3600.0, T0 - 3600.0))  # written an hour before the tests' "now"
    return path


def config_with(cfg: DaemonConfig, **mavlink: Any) -> DaemonConfig:
    return dataclasses.replace(cfg, mavlink=dataclasses.replace(cfg.mavlink, **mavlink))


def signed_flight(tmp_path: Path, key: bytes = KEY, **mavlink: Any) -> Flight:
    """A Flight whose daemon signs with ``key`` (a 0600 key file); the plane does not sign."""
    f = Flight(tmp_path / "state", mode=FBWA)
    key_file = write_key(tmp_path / "signing.key", key)
    f.daemon.config = config_with(f.daemon.config, signing_key_file=key_file, **mavlink)
    return f


def gcs_signs(f: Flight, key: bytes, timestamp: int | None = None) -> None:
    f.gcs.setup_signing(key, 1, timestamp or signing_timestamp_now(T0), wall_clock=None)


def phase(f: Flight) -> Engagement:
    """The engagement phase now (a call, so mypy does not narrow it across awaits)."""
    return f.daemon.engagement.phase


def codec_of(f: Flight) -> SigningCodec:
    assert f.daemon.session is not None
    codec = f.daemon.session.codec
    assert isinstance(codec, SigningCodec)
    return codec


def param_set(f: Flight, name: str, value: float) -> bytes:
    """The bytes of a ground-station PARAM_SET to component 191 (signed if the GCS signs)."""
    return f.gcs.encode(dialect.MAVLink_param_set_message(
        f.plane.system_id, 191, name.encode(), value, dialect.MAV_PARAM_TYPE_REAL32))


@pytest.fixture(autouse=True)
def fixed_wall_clock(monkeypatch: pytest.MonkeyPatch) -> None:
    """Signing timestamps follow a wall clock the test owns, not the host's."""
    monkeypatch.setattr(signing, "wall_clock", lambda: T0)


# -- key provisioning ---------------------------------------------------------------------------


def test_passphrase_key_is_the_sha256_of_the_ascii_passphrase_as_mavproxy_derives_it() -> None:
    # MAVProxy mavproxy_signing.passphrase_to_key: sha256(passphrase.encode('ascii')).digest().
    # FIPS 180-2 test vector for "abc":
    assert key_from_passphrase("abc").hex() == (
        "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad")
    assert key_from_passphrase("crosswind ground 1") == hashlib.sha256(
        b"crosswind ground 1").digest()


def test_passphrase_in_the_config_gives_the_mavproxy_key_and_needs_a_private_config(
        tmp_path: Path) -> None:
    f = Flight(tmp_path)
    cfg = config_with(f.daemon.config, signing_passphrase="crosswind ground 1")
    cfg = dataclasses.replace(cfg, source=tmp_path / "crosswind.yaml")
    cfg.source.write_text("# holds the passphrase\n")
    cfg.source.chmod(0o644)
    with pytest.raises(ConfigError, match=r"mode 0644, accessible by group or others"):
        load_key(cfg)
    cfg.source.chmod(0o600)
    assert load_key(cfg) == hashlib.sha256(b"crosswind ground 1").digest()
    with pytest.raises(ConfigError, match="must be ASCII"):
        load_key(config_with(cfg, signing_passphrase="Fl\u00fcgel"))


def test_key_file_raw_32_bytes_and_64_hex_characters_give_the_same_key(tmp_path: Path) -> None:
    raw = write_key(tmp_path / "raw.key", KEY)
    hexed = write_key(tmp_path / "hex.key", KEY.hex().encode() + b"\n")
    assert read_key_file(raw, tmp_path / "c.yaml") == KEY
    assert read_key_file(hexed, tmp_path / "c.yaml") == KEY


@pytest.mark.parametrize(("data", "mode", "why"), [
    (KEY, 0o644, r"has mode 0644, accessible by group or others; the rule is 0600"),
    (KEY, 0o640, r"has mode 0640"),
    (KEY[:31], 0o600, r"holds 31 bytes; the rule is exactly 32 raw bytes"),
    (KEY.hex()[:-2].encode(), 0o600, r"holds 62 bytes"),
    (b"z" * 64, 0o600, r"holds 64 bytes; the rule is exactly 32 raw bytes"),
    (bytes(32), 0o600, r"all zero bytes"),
])
def test_bad_key_files_are_refused_naming_file_field_and_rule(
        tmp_path: Path, data: bytes, mode: int, why: str, reliability: Any) -> None:
    key = write_key(tmp_path / "signing.key", data, mode)
    with pytest.raises(ConfigError, match=why) as err:
        read_key_file(key, tmp_path / "crosswind.yaml")
    (problem,) = err.value.problems
    assert problem.startswith(f"{tmp_path / 'crosswind.yaml'}: mavlink.signing_key_file: ")
    assert str(key) in problem
    reliability.record("signing", "bad key file", "refused")


def test_key_file_and_passphrase_together_are_refused(tmp_path: Path) -> None:
    f = signed_flight(tmp_path)
    cfg = config_with(f.daemon.config, signing_passphrase="also")
    with pytest.raises(ConfigError, match="set only one of signing_key_file and"):
        load_key(cfg)


# -- which messages need a signature ----------------------------------------------------------


@pytest.mark.parametrize("name", ["PARAM_SET", "COMMAND_LONG", "COMMAND_INT", "SET_MODE",
                                  "MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_CLEAR_ALL",
                                  "SETUP_SIGNING", "SET_POSITION_TARGET_GLOBAL_INT"])
def test_writes_are_never_accepted_unsigned(name: str) -> None:
    msg_id = getattr(dialect, f"MAVLINK_MSG_ID_{name}")
    assert not accept_unsigned(False)(msg_id)
    assert not accept_unsigned(True)(msg_id)


@pytest.mark.parametrize("name", ["PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "HEARTBEAT",
                                  "GLOBAL_POSITION_INT", "ATTITUDE", "VFR_HUD", "COMMAND_ACK"])
def test_reads_and_telemetry_are_accepted_unsigned_unless_require_signed(name: str) -> None:
    msg_id = getattr(dialect, f"MAVLINK_MSG_ID_{name}")
    assert accept_unsigned(False)(msg_id)
    assert not accept_unsigned(True)(msg_id)


def test_radio_status_from_a_sik_radio_is_accepted_unsigned_even_with_require_signed() -> None:
    assert accept_unsigned(True)(dialect.MAVLINK_MSG_ID_RADIO_STATUS)


# -- the running daemon ---------------------------------------------------------------------------


def verify_with_pymavlink(frames: list[bytes], key: bytes) -> list[Any]:
    """Decode every frame with pymavlink's own signature check (raises on a bad one)."""
    verifier = pymav.MAVLink(None)
    verifier.signing.secret_key = key
    return [verifier.decode(bytearray(frame)) for frame in frames]


def test_every_outgoing_frame_is_signed_and_verifies_with_pymavlink(tmp_path: Path) -> None:
    async def scenario() -> None:
        f = signed_flight(tmp_path)
        await f.start()
        await f.fly(2.0)
        f.plane.set_mode(GUIDED)  # the landing engages: setpoints and STATUSTEXT go out too
        await f.fly(2.0)
        assert phase(f) is Engagement.ACTIVE
        assert await f.stop() == 0
        sent = f.transport.sent
        assert all(frame[2] & 0x01 for frame in sent)  # MAVLINK_IFLAG_SIGNED
        kinds = {m.get_type() for m in verify_with_pymavlink(sent, KEY)}
        assert {"HEARTBEAT", "COMMAND_LONG", "COMMAND_INT", "STATUSTEXT"} <= kinds
        with pytest.raises(pymav.MAVError, match="Invalid signature"):
            verify_with_pymavlink(sent[:1], OTHER_KEY)  # the check is not vacuous
        # Signing time follows the wall clock (T0) and never goes back.
        stamps = [timestamp_of(frame) for frame in sent]
        assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps)
        assert stamps[0] >= signing_timestamp_now(T0)

    run(scenario)


def test_unsigned_param_set_and_command_long_to_191_are_refused_counted_and_logged(
        tmp_path: Path, caplog: pytest.LogCaptureFixture, reliability: Any) -> None:
    async def scenario() -> None:
        f = signed_flight(tmp_path)
        await f.start()
        await f.fly(1.0)
        before = f.daemon.values["CW_WIN_LAT"]
        with caplog.at_level(logging.WARNING, logger="crosswind.signing"):
            f.param_set("CW_WIN_LAT", before + 1.0)
            f.gcs_says(dialect.MAVLink_command_long_message(
                f.plane.system_id, 191, dialect.MAV_CMD_DO_SET_MODE, 0, 1, 15, 0, 0, 0, 0, 0))
            await settle()
        codec = codec_of(f)
        assert f.daemon.values["CW_WIN_LAT"] == before
        assert f.param_values("CW_WIN_LAT") == []  # not even echoed: the frame never arrived
        assert codec.counters.rx_unsigned_rejected == 2
        assert codec.refusals == {Refusal(*GCS, "PARAM_SET", "unsigned"): 1,
                                  Refusal(*GCS, "COMMAND_LONG", "unsigned"): 1}
        assert "refused PARAM_SET from system 255 component 190: unsigned" in caplog.text
        assert "refused COMMAND_LONG from system 255 component 190: unsigned" in caplog.text
        # The autopilot's unsigned telemetry is still accepted: the link stays up.
        assert phase(f) is Engagement.PASSIVE
        assert await f.stop() == 0

    run(scenario)
    reliability.record("signing", "unsigned PARAM_SET / COMMAND_LONG", "refused", 2)


def test_param_set_signed_with_the_wrong_key_is_refused(tmp_path: Path, reliability: Any) -> None:
    async def scenario() -> None:
        f = signed_flight(tmp_path)
        await f.start()
        await f.fly(1.0)
        before = f.daemon.values["CW_WIN_LAT"]
        gcs_signs(f, OTHER_KEY)
        f.transport.inject(param_set(f, "CW_WIN_LAT", before + 1.0))
        await settle()
        codec = codec_of(f)
        assert f.daemon.values["CW_WIN_LAT"] == before
        assert codec.counters.rx_bad_signature == 1
        assert codec.refusals == {Refusal(*GCS, "PARAM_SET", "bad signature"): 1}
        assert await f.stop() == 0

    run(scenario)
    reliability.record("signing", "PARAM_SET with a wrong signature", "refused")


def test_signed_param_set_is_accepted_and_its_replay_is_refused(tmp_path: Path,
                                                                 reliability: Any) -> None:
    async def scenario() -> None:
        f = signed_flight(tmp_path)
        await f.start()
        await f.fly(1.0)
        gcs_signs(f, KEY)
        first = param_set(f, "CW_WIN_LAT", 7.0)
        f.transport.inject(first)
        await settle()
        assert f.daemon.values["CW_WIN_LAT"] == 7.0
        assert f.param_values("CW_WIN_LAT") == [7.0]
        f.transport.inject(param_set(f, "CW_WIN_LAT", 9.0))
        await settle()
        assert f.daemon.values["CW_WIN_LAT"] == 9.0
        f.transport.inject(first)  # an attacker replays the recorded first frame
        await settle()
        codec = codec_of(f)
        assert f.daemon.values["CW_WIN_LAT"] == 9.0  # not reverted to 7
        assert codec.counters.rx_bad_signature == 1
        assert codec.refusals == {Refusal(*GCS, "PARAM_SET", "replayed or stale timestamp"): 1}
        assert f.param_values("CW_WIN_LAT") == [7.0, 9.0]
        assert await f.stop() == 0

    run(scenario)
    reliability.record("signing", "replayed signed PARAM_SET", "refused")


def test_a_new_stream_more_than_a_minute_behind_our_clock_is_refused(tmp_path: Path) -> None:
    async def scenario() -> None:
        f = signed_flight(tmp_path)
        await f.start()
        await f.fly(1.0)
        gcs_signs(f, KEY, signing_timestamp_now(T0 - 120.0))  # recorded two minutes ago
        f.transport.inject(param_set(f, "CW_WIN_LAT", 7.0))
        await settle()
        assert f.daemon.values["CW_WIN_LAT"] != 7.0
        assert codec_of(f).refusals == {
            Refusal(*GCS, "PARAM_SET", "replayed or stale timestamp"): 1}
        assert await f.stop() == 0

    run(scenario)


def test_unsigned_parameter_reads_are_answered(tmp_path: Path) -> None:
    async def scenario() -> None:
        f = signed_flight(tmp_path)
        await f.start()
        await f.fly(1.0)
        f.gcs_says(dialect.MAVLink_param_request_read_message(
            f.plane.system_id, 191, b"CW_WIN_LAT", -1))
        await settle()
        assert f.param_values("CW_WIN_LAT") == [f.daemon.values["CW_WIN_LAT"]]
        assert await f.stop() == 0

    run(scenario)


def test_require_signed_refuses_the_unsigned_autopilot_telemetry(tmp_path: Path,
                                                                 reliability: Any) -> None:
    async def scenario() -> None:
        f = signed_flight(tmp_path, require_signed=True)
        await f.start()
        await f.fly(1.0)
        codec = codec_of(f)
        assert f.daemon.session is not None and f.daemon.session.target is None
        assert phase(f) is Engagement.STARTING
        assert codec.refusals[Refusal(1, 1, "HEARTBEAT", "unsigned")] >= 1
        assert codec.refusals[Refusal(1, 1, "GLOBAL_POSITION_INT", "unsigned")] == 8
        # ... and a plane that signs is heard.
        f.plane.codec.setup_signing(KEY, 0, signing_timestamp_now(T0), wall_clock=None)
        await f.fly(1.0)
        assert phase(f) is Engagement.PASSIVE
        assert await f.stop() == 0

    run(scenario)
    reliability.record("signing", "unsigned telemetry with require_signed", "refused")


# -- timestamps across restarts ------------------------------------------------------------------


def test_restart_with_the_clock_set_back_still_signs_later_than_every_frame_before(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    async def one_run(wall: float) -> list[int]:
        monkeypatch.setattr(signing, "wall_clock", lambda: wall)
        f = signed_flight(tmp_path)
        await f.start()
        await f.fly(2.0)
        assert await f.stop() == 0
        return [timestamp_of(frame) for frame in f.transport.sent]

    async def scenario() -> None:
        first = await one_run(T0)
        # A companion board without a real-time clock boots an hour in the past.
        second = await one_run(T0 - 3600.0)
        assert min(second) > max(first)

    run(scenario)


def test_timestamp_on_disk_stays_ahead_of_every_frame_sent_so_a_kill_loses_nothing(
        tmp_path: Path) -> None:
    # SIGKILL skips the exit save: the file written while running must already cover the frames.
    async def scenario() -> None:
        f = signed_flight(tmp_path)
        await f.start()
        await f.fly(2.0)
        store = signing.TimestampStore(tmp_path / "state" / "signing-timestamp")
        stored = store.load()
        sent = [timestamp_of(frame) for frame in f.transport.sent]
        assert stored > max(sent)
        assert stored - max(sent) <= int(signing.RESERVE_S * 100_000)
        assert await f.stop() == 0

    run(scenario)


def test_a_corrupt_timestamp_file_falls_back_to_the_wall_clock(tmp_path: Path) -> None:
    path = tmp_path / "signing-timestamp"
    path.write_text("not a number\n")
    assert signing.TimestampStore(path).load() == 0
    link = signing.LinkSigning(KEY, False, signing.TimestampStore(path), clock=lambda: T0)
    assert link.start_timestamp() == signing_timestamp_now(T0)


def test_signing_codec_logs_a_flood_once_per_hundred(caplog: pytest.LogCaptureFixture) -> None:
    codec = SigningCodec(1, 191)
    codec.setup_signing(KEY, 0, signing_timestamp_now(T0), accept_unsigned=accept_unsigned(False),
                        wall_clock=None)
    sender = MavCodec(*GCS)
    frame = sender.encode(dialect.MAVLink_param_set_message(1, 191, b"CW_WIN_LAT", 1.0, 9))
    with caplog.at_level(logging.WARNING, logger="crosswind.signing"):
        for _ in range(250):
            assert codec.feed(frame) == []
    assert codec.counters.rx_unsigned_rejected == 250
    assert len(caplog.records) == 3  # the 1st, the 100th and the 200th


# -- key rotation ---------------------------------------------------------------------------------


def test_key_rotation_switches_at_the_autopilots_first_new_key_frame_without_losing_the_link(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, reliability: Any) -> None:
    # docs/security.md: install <key>.next, then MAVProxy `signing setup` gives the autopilot the
    # new key; crosswind follows at the first frame signed with it.
    monkeypatch.setattr(signing, "CHECK_INTERVAL_S", 0.01)

    async def scenario() -> None:
        f = signed_flight(tmp_path, require_signed=True)
        f.plane.codec.setup_signing(KEY, 0, signing_timestamp_now(T0), wall_clock=None)
        await f.start()
        await f.fly(1.0)
        codec = codec_of(f)
        assert phase(f) is Engagement.PASSIVE
        write_key(tmp_path / "signing.key.next", OTHER_KEY)
        await f.wait_for(lambda: codec.next_key == OTHER_KEY, "the next key picked up")
        assert codec.rotations == 0  # nothing signed with it yet: still the old key both ways
        f.plane.codec.setup_signing(OTHER_KEY, 0, signing_timestamp_now(T0) + 10**6,
                                    wall_clock=None)  # the autopilot got SETUP_SIGNING
        sent_before = len(f.transport.sent)
        await f.fly(2.0)
        session = f.daemon.session
        assert session is not None
        assert codec.rotations == 1 and codec.next_key is None
        assert session.link_state.value == "connected" and session.reboot_count == 0
        assert phase(f) is Engagement.PASSIVE
        assert not codec.refusals  # no telemetry frame was lost across the switch
        await f.wait_for(lambda: len(f.transport.sent) > sent_before + 1, "a heartbeat")
        after = f.transport.sent[sent_before + 1:]  # (one frame may have left before the switch)
        assert after and verify_with_pymavlink(after, OTHER_KEY)
        # The old key is now refused, the new one accepted.
        gcs_signs(f, KEY, signing_timestamp_now(T0) + 2 * 10**6)
        f.transport.inject(param_set(f, "CW_WIN_LAT", 7.0))
        f.gcs = MavCodec(*GCS)
        gcs_signs(f, OTHER_KEY, signing_timestamp_now(T0) + 2 * 10**6)
        f.transport.inject(param_set(f, "CW_WIN_LAT", 8.0))
        await settle()
        assert f.daemon.values["CW_WIN_LAT"] == 8.0
        assert codec.refusals == {Refusal(*GCS, "PARAM_SET", "bad signature"): 1}
        assert await f.stop() == 0

    run(scenario)
    reliability.record("signing", "key rotation (next key file, autopilot switched)", "no crash")


def test_a_bad_next_key_file_is_logged_and_ignored(tmp_path: Path,
                                                   caplog: pytest.LogCaptureFixture) -> None:
    link = signing.LinkSigning(KEY, False, signing.TimestampStore(tmp_path / "ts"),
                               next_key_path=write_key(tmp_path / "k.next", KEY, 0o644),
                               source=tmp_path / "crosswind.yaml")
    with caplog.at_level(logging.ERROR, logger="crosswind.signing"):
        codec = link.make_codec(1, 191)
    assert codec.next_key is None
    assert "signing_key_file (next key)" in caplog.text and "mode 0644" in caplog.text


# -- the signing audit (h10): downgrade, replayed rotation, exit margin, no real-time clock --------


def _codec(require_signed: bool = False) -> SigningCodec:
    codec = SigningCodec(1, 191)
    codec.setup_signing(KEY, 0, signing_timestamp_now(T0),
                        accept_unsigned=accept_unsigned(require_signed), wall_clock=None)
    return codec


def _heartbeat(sender: MavCodec) -> bytes:
    return sender.encode(dialect.MAVLink_heartbeat_message(
        dialect.MAV_TYPE_FIXED_WING, dialect.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 15, 4, 3))


def test_a_sender_seen_signing_cannot_be_impersonated_unsigned() -> None:
    # require_signed off: unsigned telemetry is accepted from a plane that does not sign; but
    # once 1/1 has signed, an unsigned HEARTBEAT claiming to be 1/1 is a spoof (or a downgrade)
    codec = _codec()
    plain = MavCodec(1, 1)
    assert len(codec.feed(_heartbeat(plain))) == 1
    signer = MavCodec(1, 1)
    signer.setup_signing(KEY, 0, signing_timestamp_now(T0), wall_clock=None)
    assert len(codec.feed(_heartbeat(signer))) == 1
    assert codec.feed(_heartbeat(plain)) == []
    assert codec.refusals == {Refusal(1, 1, "HEARTBEAT", "unsigned from a sender that signs"): 1}
    other = MavCodec(2, 1)  # another vehicle that never signed: policy as before
    assert len(codec.feed(_heartbeat(other))) == 1
    radio = plain.encode(dialect.MAVLink_radio_status_message(200, 190, 100, 90, 80, 0, 0))
    assert len(codec.feed(radio)) == 1  # radios cannot sign, whoever they claim to be


def test_a_replayed_frame_under_the_next_key_does_not_rotate() -> None:
    # the next key was already used on the air (a bench test): a recording of it must not move
    # crosswind off the key the autopilot still signs with
    codec = _codec(require_signed=True)
    codec.set_next_key(OTHER_KEY)
    old = MavCodec(1, 1)
    old.setup_signing(OTHER_KEY, 0, signing_timestamp_now(T0 - 30 * 86400), wall_clock=None)
    assert codec.feed(_heartbeat(old)) == []
    assert codec.rotations == 0 and codec.next_key == OTHER_KEY
    current = MavCodec(1, 1)
    current.setup_signing(OTHER_KEY, 0, signing_timestamp_now(T0), wall_clock=None)
    assert len(codec.feed(_heartbeat(current))) == 1
    assert codec.rotations == 1


def test_a_clean_exit_keeps_the_minute_reserved_ahead(tmp_path: Path) -> None:
    # after a restart, a recording made up to a minute before the exit must still be refused
    async def scenario() -> None:
        f = signed_flight(tmp_path)
        await f.start()
        await f.fly(1.0)
        last = codec_of(f).signing_timestamp
        assert await f.stop() == 0
        stored = signing.TimestampStore(tmp_path / "state" / "signing-timestamp").load()
        assert stored >= last + int(signing.RESERVE_S * 100_000)

    run(scenario)


def test_without_a_clock_or_a_store_the_start_is_no_earlier_than_the_key_file(
        tmp_path: Path) -> None:
    key_file = write_key(tmp_path / "signing.key", KEY)  # written at T0 - 1 h
    link = signing.LinkSigning(KEY, False, signing.TimestampStore(tmp_path / "none"),
                               clock=lambda: 0.0, key_path=key_file)  # a board at 1970
    assert link.start_timestamp() == signing_timestamp_now(T0 - 3600.0)
