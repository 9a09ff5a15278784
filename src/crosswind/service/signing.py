"""MAVLink 2 message signing for the daemon: key provisioning, what must be signed, timestamps.

Key (docs/security.md): ``mavlink.signing_key_file`` holds 32 raw bytes (``head -c32
/dev/urandom``) or 64 hexadecimal characters, and must not be accessible by group or others
(the OpenSSH rule for private keys); or ``mavlink.signing_passphrase`` is hashed exactly as
MAVProxy's ``signing setup`` does (SHA-256 of the ASCII passphrase), so the autopilot can be
provisioned from MAVProxy with the same phrase. Every problem is a
``ConfigError`` raised before the link is opened, in the config loader's
``file: field: value: why`` form.

What needs a signature once a key is configured (``accept_unsigned``): messages that change
crosswind's state or command the aircraft (WRITE_MESSAGES: PARAM_SET, COMMAND_LONG / _INT,
SET_MODE, MISSION_* uploads, ...) are refused unsigned. Reads (PARAM_REQUEST_LIST / _READ) and
the autopilot's telemetry are accepted unsigned unless ``mavlink.require_signed`` is true, which
makes every message need a signature except RADIO_STATUS / RADIO, which SiK radios inject and
cannot sign (ArduPilot and MAVProxy accept those two unsigned too). Refused frames are counted
by the codec and logged here with the sender's system and component ids.

Timestamps: the signing timestamp must never repeat across restarts, even on a companion board
without a real-time clock. TimestampStore keeps it in the state directory; it is saved one
minute ahead (ArduPilot's own rule when it loads its key) at least every 30 s of timestamp
progress, and on exit, and a restart starts from the later of the wall clock and the stored value.

Rotation: ``<signing_key_file>.next`` is watched while running; the first incoming frame signed
with that key switches crosswind to it both ways (docs/security.md, section 5).
"""

from __future__ import annotations

import asyncio
import contextlib
import hashlib
import hmac
import logging
import stat
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from crosswind.atomicfile import atomic_write_text
from crosswind.mavlink.codec import (
    NEW_STREAM_WINDOW,
    MavCodec,
    dialect,
    signed_frame_timestamp,
    signing_timestamp_now,
)
from crosswind.service.config import ConfigError, DaemonConfig

__all__ = [
    "ALWAYS_UNSIGNED",
    "KEY_LEN",
    "WRITE_MESSAGES",
    "LinkSigning",
    "Refusal",
    "SigningCodec",
    "SigningError",
    "TimestampStore",
    "accept_unsigned",
    "key_from_passphrase",
    "load_key",
    "read_key_file",
    "timestamp_of",
    "wall_clock",
]

log = logging.getLogger("crosswind.signing")

KEY_LEN = 32
#: One second of signing time: 10 us units.
_UNITS_PER_S = 100_000
#: Saved timestamps run this far ahead, so frames sent after a save never reach the stored value
#: before the next save (ArduPilot loads its stored timestamp plus one minute for the same reason).
RESERVE_S = 60.0
#: Link id of our signed stream; one stream per (link id, system, component), and component 191
#: is ours alone, so 0 is enough.
LINK_ID = 0
#: How often the daemon's signing task looks at the timestamp and the next key file.
CHECK_INTERVAL_S = 1.0
#: A refusal is logged the first time per (sender, message, reason), then every this many.
LOG_EVERY = 100

#: Messages that change crosswind's state or command the aircraft: never accepted unsigned.
#: MISSION_COUNT / MISSION_ITEM(_INT) are also the autopilot's answers in a mission download, so
#: with a key configured crosswind downloads missions only from an autopilot that signs.
WRITE_MESSAGES = frozenset(
    getattr(dialect, f"MAVLINK_MSG_ID_{name}")
    for name in (
        "PARAM_SET", "PARAM_EXT_SET", "PARAM_MAP_RC", "COMMAND_LONG", "COMMAND_INT",
        "SET_MODE", "MISSION_COUNT", "MISSION_ITEM", "MISSION_ITEM_INT",
        "MISSION_CLEAR_ALL", "MISSION_SET_CURRENT", "MISSION_WRITE_PARTIAL_LIST",
        "SET_POSITION_TARGET_LOCAL_NED", "SET_POSITION_TARGET_GLOBAL_INT",
        "SET_ATTITUDE_TARGET", "MANUAL_CONTROL", "RC_CHANNELS_OVERRIDE", "SET_HOME_POSITION",
        "SET_GPS_GLOBAL_ORIGIN", "SETUP_SIGNING", "FILE_TRANSFER_PROTOCOL", "LOG_ERASE",
        "SERIAL_CONTROL",
    )
)
#: Accepted unsigned even with require_signed: radio modems inject them and cannot sign.
ALWAYS_UNSIGNED = frozenset({dialect.MAVLINK_MSG_ID_RADIO_STATUS, dialect.MAVLINK_MSG_ID_RADIO})


def accept_unsigned(require_signed: bool) -> Callable[[int], bool]:
    """The codec's accept_unsigned(msg_id) policy (module docstring)."""

    def policy(msg_id: int) -> bool:
        if msg_id in ALWAYS_UNSIGNED:
            return True
        return not require_signed and msg_id not in WRITE_MESSAGES

    return policy


# -- key provisioning ------------------------------------------------------------------------


class SigningError(ConfigError):
    """A signing key that cannot be used; one ``file: field: value: why`` problem."""

    def __init__(self, source: Path, field: str, value: object, why: str) -> None:
        super().__init__([f"{source}: mavlink.{field}: {value!r}: {why}"])


def key_from_passphrase(passphrase: str) -> bytes:
    """SHA-256 of the ASCII passphrase: MAVProxy's passphrase_to_key (signing setup / key)."""
    return hashlib.sha256(passphrase.encode("ascii")).digest()


def _private(path: Path, source: Path, field: str, value: object, subject: str = "") -> None:
    """Refuse ``path`` unless only its owner may access it; ``subject`` prefixes the rule."""
    try:
        st = path.stat()
    except OSError as exc:
        raise SigningError(source, field, value, f"cannot read: {exc.strerror}") from exc
    mode = stat.S_IMODE(st.st_mode)
    if mode & 0o077:
        raise SigningError(
            source, field, value,
            f"{subject}has mode {mode:04o}, accessible by group or others; the rule is 0600 or "
            f"0400 (chmod 600 {path})",
        )


def read_key_file(path: Path, source: Path, field: str = "signing_key_file") -> bytes:
    """The 32-byte key in ``path``: raw bytes, or 64 hex characters (whitespace around ignored)."""
    _private(path, source, field, str(path))
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise SigningError(source, field, str(path), f"cannot read: {exc.strerror}") from exc
    if len(data) == KEY_LEN:
        key = data
    else:
        text = data.strip()
        try:
            key = bytes.fromhex(text.decode("ascii")) if len(text) == 2 * KEY_LEN else b""
        except (UnicodeDecodeError, ValueError):
            key = b""
        if len(key) != KEY_LEN:
            raise SigningError(
                source, field, str(path),
                f"holds {len(data)} bytes; the rule is exactly {KEY_LEN} raw bytes "
                f"(head -c{KEY_LEN} /dev/urandom) or {2 * KEY_LEN} hexadecimal characters",
            )
    if not any(key):
        raise SigningError(source, field, str(path),
                           "is all zero bytes, MAVLink's 'signing disabled' key")
    return key


def load_key(cfg: DaemonConfig) -> bytes | None:
    """The configured signing key (None: signing off); SigningError names the problem."""
    m = cfg.mavlink
    if m.signing_key_file is not None and m.signing_passphrase is not None:
        raise SigningError(cfg.source, "signing_passphrase", "***",
                           "set only one of signing_key_file and signing_passphrase")
    if m.signing_key_file is not None:
        return read_key_file(Path(m.signing_key_file), cfg.source)
    if m.signing_passphrase is None:
        return None
    try:
        key = key_from_passphrase(m.signing_passphrase)
    except UnicodeEncodeError:
        raise SigningError(cfg.source, "signing_passphrase", "***",
                           "must be ASCII (MAVProxy hashes the ASCII bytes)") from None
    # The passphrase is the key: the file holding it must be as private as a key file.
    _private(cfg.source, cfg.source, "signing_passphrase", "***", "the file holding it ")
    return key


# -- timestamps ------------------------------------------------------------------------------


class TimestampStore:
    """The last reserved signing timestamp, one integer in a file, replaced atomically."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def load(self) -> int:
        """The stored timestamp, 0 if there is none or it cannot be read (logged)."""
        try:
            text = self.path.read_text(encoding="ascii")
        except FileNotFoundError:
            return 0
        except (OSError, UnicodeDecodeError) as exc:
            log.error("signing timestamp %s unreadable (%s): starting from the wall clock",
                      self.path, exc)
            return 0
        try:
            value = int(text.strip())
        except ValueError:
            log.error("signing timestamp %s holds %r, not an integer: starting from the wall "
                      "clock", self.path, text[:40])
            return 0
        return max(0, min(value, (1 << 48) - 1))

    def save(self, timestamp: int) -> None:
        """Temp file, fsync, rename over: a crash leaves the old or the new value."""
        atomic_write_text(self.path, f"{timestamp}\n", encoding="ascii")


# -- the codec that logs refusals -------------------------------------------------------------


@dataclass(frozen=True)
class Refusal:
    system_id: int
    component_id: int
    message: str
    reason: str


def _digest_ok(key: bytes, frame: bytearray) -> bool:
    """The 48-bit signature of a signed frame, as the MAVLink 2 signing spec defines it."""
    return hmac.compare_digest(hashlib.sha256(key + bytes(frame[:-6])).digest()[:6],
                               bytes(frame[-6:]))


class SigningCodec(MavCodec):
    """MavCodec whose signature refusals are also logged with the sender's ids and counted
    per (sender, message, reason) in ``refusals``; the drop itself is MavCodec's.

    Key rotation: with a next key set (``set_next_key``), the first incoming frame correctly
    signed with it switches the codec to it, both ways: whoever sent it (the autopilot after
    MAVProxy's ``signing setup``) has already changed keys, so the link carries on.
    """

    def __init__(self, system_id: int, component_id: int) -> None:
        super().__init__(system_id, component_id)
        self.refusals: Counter[Refusal] = Counter()
        self.rotations = 0
        self._key = b""
        self._next_key: bytes | None = None
        self._options: dict[str, Any] = {}
        #: senders seen signing: their unsigned frames are a downgrade, refused whatever the
        #: require_signed policy (a spoofed unsigned HEARTBEAT or position must not steer us)
        self._signing_peers: set[tuple[int, int]] = set()

    def setup_signing(
        self,
        key: bytes,
        link_id: int,
        timestamp: int | None = None,
        *,
        accept_unsigned: Callable[[int], bool] | None = None,
        sign_outgoing: bool = True,
        wall_clock: Callable[[], float] | None = time.time,
    ) -> None:
        super().setup_signing(key, link_id, timestamp, accept_unsigned=accept_unsigned,
                              sign_outgoing=sign_outgoing, wall_clock=wall_clock)
        self._key = bytes(key)
        self._options = {"link_id": link_id, "accept_unsigned": accept_unsigned,
                         "sign_outgoing": sign_outgoing, "wall_clock": wall_clock}

    @property
    def next_key(self) -> bytes | None:
        return self._next_key

    def set_next_key(self, key: bytes | None) -> None:
        """The key to switch to once a peer uses it (None: no rotation pending)."""
        if key is not None and len(key) != KEY_LEN:
            raise ValueError(f"set_next_key: key has {len(key)} bytes, the rule is {KEY_LEN}")
        self._next_key = None if key == self._key else key

    @property
    def signing_timestamp(self) -> int:
        """The timestamp of our last signed frame (pymavlink adds 1 per frame)."""
        return int(self._tx.signing.timestamp)

    def _signature_ok(self, frame: bytearray, msg_id: int, signed: bool) -> bool:
        nxt = self._next_key
        sender = (frame[5], frame[6])
        if (signed and nxt is not None and _digest_ok(nxt, frame)
                and signed_frame_timestamp(frame) + NEW_STREAM_WINDOW >= self.signing_timestamp):
            # a current frame under the next key: a replay of an old one must not rotate us
            # off the key the autopilot still uses
            self._rotate(nxt, *sender)
        downgrade = not signed and sender in self._signing_peers and msg_id not in ALWAYS_UNSIGNED
        if not downgrade and super()._signature_ok(frame, msg_id, signed):
            if signed:
                self._signing_peers.add(sender)
            return True
        if downgrade:
            reason = "unsigned from a sender that signs"
        elif not signed:
            reason = "unsigned"
        elif _digest_ok(self._key, frame):
            reason = "replayed or stale timestamp"
        else:
            reason = "bad signature"
        msg_type = dialect.mavlink_map.get(msg_id)
        name = msg_type.msgname if msg_type is not None else str(msg_id)
        refusal = Refusal(frame[5], frame[6], name, reason)
        self.refusals[refusal] += 1
        n = self.refusals[refusal]
        if n == 1 or n % LOG_EVERY == 0:
            log.warning("refused %s from system %d component %d: %s (%d so far)",
                        name, refusal.system_id, refusal.component_id, reason, n)
        return False

    def _rotate(self, key: bytes, system_id: int, component_id: int) -> None:
        """Switch to ``key``: new replay windows (old-key frames no longer verify anyway), our
        timestamp carried on so it never goes back."""
        options = self._options
        self.setup_signing(key, options["link_id"], self.signing_timestamp,
                           accept_unsigned=options["accept_unsigned"],
                           sign_outgoing=options["sign_outgoing"],
                           wall_clock=options["wall_clock"])
        self._next_key = None
        self.rotations += 1
        log.warning("signing key rotated: system %d component %d signs with the next key; "
                    "crosswind now signs and verifies with it only", system_id, component_id)


# -- the daemon's signing ----------------------------------------------------------------------


def wall_clock() -> float:
    """The wall clock signing timestamps follow (a module function so tests can replace it)."""
    return time.time()


@dataclass
class LinkSigning:
    """Everything the daemon needs: ``from_config`` before the link opens (errors first),
    ``make_codec`` for the session, ``run`` as a task for the daemon's lifetime (timestamps,
    and the next key of a rotation: ``<signing_key_file>.next``, picked up while running)."""

    key: bytes
    require_signed: bool
    store: TimestampStore
    clock: Callable[[], float] = time.time
    check_interval_s: float = 1.0
    next_key_path: Path | None = None
    source: Path = field(default_factory=Path)
    key_path: Path | None = None  # the key file (its mtime floors the start timestamp)
    _next_seen: tuple[int, int, int] | None = field(default=None, init=False, repr=False)

    @classmethod
    def from_config(cls, cfg: DaemonConfig) -> LinkSigning | None:
        key = load_key(cfg)
        if key is None:
            return None
        key_file = cfg.mavlink.signing_key_file
        return cls(key, cfg.mavlink.require_signed,
                   TimestampStore(cfg.state_dir / "signing-timestamp"), clock=wall_clock,
                   check_interval_s=CHECK_INTERVAL_S, source=cfg.source,
                   next_key_path=None if key_file is None else Path(f"{key_file}.next"),
                   key_path=key_file)

    def start_timestamp(self) -> int:
        """Later than every timestamp a previous process can have sent (module docstring),
        and never before the key file was written: a board without a real-time clock that
        lost its timestamp store would otherwise start near 0 and accept any old recording."""
        floor = 0
        with contextlib.suppress(OSError):
            if self.key_path is not None:
                floor = signing_timestamp_now(self.key_path.stat().st_mtime)
        return max(signing_timestamp_now(self.clock()), self.store.load() + 1, floor)

    def make_codec(self, system_id: int, component_id: int) -> SigningCodec:
        codec = SigningCodec(system_id, component_id)
        codec.setup_signing(self.key, LINK_ID, self.start_timestamp(),
                            accept_unsigned=accept_unsigned(self.require_signed),
                            wall_clock=self.clock)
        log.info("MAVLink signing on: %s", "every message must be signed" if
                 self.require_signed else "commands and parameter writes must be signed")
        self.poll_next_key(codec)
        return codec

    async def run(self, codec: SigningCodec) -> None:
        """Every check interval: look for the next key, and save the timestamp RESERVE_S ahead
        whenever half the reserve has been used (so at least every 30 s). On exit
        (cancellation): the final timestamp plus one second of margin."""
        reserve = int(RESERVE_S * _UNITS_PER_S)
        reserved = codec.signing_timestamp + reserve
        self._save(reserved)
        try:
            while True:
                await asyncio.sleep(self.check_interval_s)
                self.poll_next_key(codec)
                now = codec.signing_timestamp
                if now > reserved - reserve // 2:
                    reserved = now + reserve
                    self._save(reserved)
        finally:
            # never below what was reserved: a restart must not reuse (or let a recording
            # replay) a timestamp up to a minute old
            self._save(max(reserved, codec.signing_timestamp + reserve))

    def poll_next_key(self, codec: SigningCodec) -> None:
        """Load ``next_key_path`` when it appears or changes (same rules as the key file)."""
        path = self.next_key_path
        if path is None:
            return
        try:
            st = path.stat()
        except FileNotFoundError:
            if self._next_seen is not None:
                self._next_seen = None
                codec.set_next_key(None)
            return
        seen = (st.st_mtime_ns, st.st_size, st.st_ino)
        if seen == self._next_seen:
            return
        self._next_seen = seen
        try:
            key = read_key_file(path, self.source, "signing_key_file (next key)")
        except ConfigError as exc:
            log.error("%s; not used", exc)
            codec.set_next_key(None)
            return
        codec.set_next_key(key)
        if codec.next_key is not None:
            log.warning("next signing key loaded from %s: crosswind switches to it at the first "
                        "frame signed with it", path)

    def _save(self, timestamp: int) -> None:
        try:
            self.store.save(timestamp)
        except OSError as exc:
            log.error("saving the signing timestamp to %s failed: %s", self.store.path, exc)


#: the signing timestamp of one signed frame (tests, diagnostics)
timestamp_of = signed_frame_timestamp
