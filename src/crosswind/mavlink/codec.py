"""MAVLink 2 codec: bytes <-> pymavlink ardupilotmega message objects.

The framer is ours (pymavlink's parser raises on garbage unless put in "robust" mode, and even
then swallows a whole false frame after a stray 0xFD). Rules, all without raising:
- bytes before a start marker are garbage (counted in rx_garbage_bytes);
- a candidate frame with a bad CRC is rejected and the search restarts one byte after its start
  marker, so a real frame hidden behind a false marker is still found;
- a frame with an id the dialect does not know cannot have its CRC checked (the CRC_EXTRA seed
  is unknown); it is taken as a real frame (rx_unknown) only if it ends at the buffer's end or
  right before another start marker, otherwise it is treated like a false marker.
Only MAVLink 2 is framed (ArduPilot ports with SERIALn_PROTOCOL = 2 speak nothing else), as
treating 0xFE as a start marker too would double the false starts in noise; MAVLink 1 bytes
count as garbage. A false 0xFD announcing a long frame delays the frames behind it until
enough bytes have arrived to reject it: latency, never loss.
Decoding of verified frames is left to pymavlink's generated code.

Signing (MAVLink 2 message signing): `setup_signing(key, link_id, timestamp, accept_unsigned)`.
Incoming signatures are checked here, before the per-stream timestamp is updated (a forged frame
must not move the replay window), and frames that fail are dropped and counted.
"""

from __future__ import annotations

import hashlib
import hmac
import struct
import time
from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import Any, TypeAlias

from pymavlink.dialects.v20 import ardupilotmega as dialect

__all__ = ["NEW_STREAM_WINDOW", "CodecCounters", "MavCodec", "MavMessage", "dialect",
           "signed_frame_timestamp", "signing_timestamp_now"]

#: pymavlink's message base class. pymavlink ships no type information, so for mypy this is Any.
MavMessage: TypeAlias = Any

_STX_V2 = 0xFD
_HDR_V2 = 10
_SIG_LEN = 13
_IFLAG_SIGNED = 0x01
#: 1 Jan 2015 00:00 UTC, the epoch of the signing timestamp (units of 10 microseconds).
_SIGNING_EPOCH = 1_420_070_400
#: A new stream may start at most one minute behind our own timestamp (signing spec).
#: a new signing stream may lag our timestamp by at most this (10 us units: one minute)
NEW_STREAM_WINDOW = 60 * 100_000


def signed_frame_timestamp(frame: bytes | bytearray) -> int:
    """The 48-bit signing timestamp of one signed MAVLink 2 frame (before the 6-byte
    signature, after the link id)."""
    low, high = struct.unpack_from("<IH", frame, len(frame) - 12)
    return int(low | (high << 32))


def signing_timestamp_now(wall_time: float | None = None) -> int:
    """The signing timestamp for a wall-clock time: 10 us units since 2015-01-01 UTC."""
    now = time.time() if wall_time is None else wall_time
    return max(0, int((now - _SIGNING_EPOCH) * 100_000))


@dataclass
class CodecCounters:
    """Receive/transmit statistics; every rejected byte or frame lands in one counter."""

    rx_ok: int = 0
    rx_bad_crc: int = 0
    rx_unknown: int = 0
    rx_garbage_bytes: int = 0
    rx_bad_frame: int = 0
    rx_bad_signature: int = 0
    rx_unsigned_rejected: int = 0
    tx: int = 0

    def as_dict(self) -> dict[str, int]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


@dataclass
class _Signing:
    key: bytes
    link_id: int
    accept_unsigned: Callable[[int], bool] | None
    streams: dict[tuple[int, int, int], int]
    wall_clock: Callable[[], float] | None


class MavCodec:
    """Encoder/decoder for one MAVLink endpoint (our system id and component id)."""

    def __init__(self, system_id: int, component_id: int) -> None:
        for name, value in (("system_id", system_id), ("component_id", component_id)):
            if not 0 <= value <= 255:
                raise ValueError(f"MavCodec: {name} {value} is outside [0, 255]")
        self._tx = dialect.MAVLink(None, system_id, component_id)
        # Decoding uses a separate MAVLink object with no key: we check signatures ourselves.
        self._rx = dialect.MAVLink(None, 0, 0)
        self._buf = bytearray()
        self._signing: _Signing | None = None
        self.counters = CodecCounters()

    @property
    def system_id(self) -> int:
        return int(self._tx.srcSystem)

    @system_id.setter
    def system_id(self, value: int) -> None:
        if not 0 <= value <= 255:
            raise ValueError(f"MavCodec: system_id {value} is outside [0, 255]")
        self._tx.srcSystem = value

    @property
    def component_id(self) -> int:
        return int(self._tx.srcComponent)

    @property
    def signing_enabled(self) -> bool:
        return self._signing is not None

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
        """Enable signing with a 32-byte secret key.

        timestamp: 10 us units since 2015-01-01 (default: from the wall clock).
        accept_unsigned(msg_id) -> bool decides on unsigned frames; None rejects them all. A
        later policy (e.g. accept only RADIO_STATUS unsigned) plugs in here.
        wall_clock: our outgoing timestamp never falls behind it (pymavlink only adds 1 per
        frame, and a peer rejects a new stream more than a minute behind its own clock);
        None keeps the timestamp purely counter-driven (tests).
        """
        if len(key) != 32:
            raise ValueError(f"setup_signing: key has {len(key)} bytes, the rule is exactly 32")
        if not 0 <= link_id <= 255:
            raise ValueError(f"setup_signing: link_id {link_id} is outside [0, 255]")
        ts = signing_timestamp_now() if timestamp is None else timestamp
        if not 0 <= ts < 1 << 48:
            raise ValueError(f"setup_signing: timestamp {ts} is outside [0, 2^48)")
        signing = self._tx.signing
        signing.secret_key = bytes(key)
        signing.link_id = link_id
        signing.timestamp = ts
        signing.sign_outgoing = sign_outgoing
        self._signing = _Signing(bytes(key), link_id, accept_unsigned, {}, wall_clock)

    def disable_signing(self) -> None:
        self._tx.signing.secret_key = None
        self._tx.signing.sign_outgoing = False
        self._signing = None

    # -- transmit ---------------------------------------------------------------------------

    def encode(self, msg: MavMessage) -> bytes:
        """Pack one message as MAVLink 2 with our ids and the next sequence number."""
        signing = self._signing
        if signing is not None and signing.wall_clock is not None:
            stamp = signing_timestamp_now(signing.wall_clock())
            if stamp > self._tx.signing.timestamp:
                self._tx.signing.timestamp = stamp
        data: bytes = msg.pack(self._tx)
        self._tx.seq = (self._tx.seq + 1) % 256
        self.counters.tx += 1
        return data

    # -- receive ----------------------------------------------------------------------------

    def feed(self, data: bytes) -> list[MavMessage]:
        """Add received bytes (any chunking) and return the messages completed by them."""
        buf = self._buf
        buf.extend(data)
        out: list[MavMessage] = []
        i = 0
        n = len(buf)
        while i < n:
            start = buf.find(_STX_V2, i)
            if start < 0:
                self.counters.rx_garbage_bytes += n - i
                i = n
                break
            self.counters.rx_garbage_bytes += start - i
            i = start
            length = _frame_length(buf, i, n)
            if length is None:
                break  # header incomplete
            if length < 0:
                self.counters.rx_bad_frame += 1
                i += 1
                continue
            if n - i < length:
                break  # frame incomplete
            advance, msg = self._take(buf, i, length, n)
            if msg is not None:
                out.append(msg)
            i += advance
        del buf[:i]
        return out

    def _take(self, buf: bytearray, i: int, length: int, n: int) -> tuple[int, MavMessage | None]:
        """Check one complete candidate frame at buf[i:i+length]; return (bytes to skip, msg)."""
        msg_id = buf[i + 7] | (buf[i + 8] << 8) | (buf[i + 9] << 16)
        plen, signed = buf[i + 1], bool(buf[i + 2] & _IFLAG_SIGNED)
        msg_type = dialect.mavlink_map.get(msg_id)
        if msg_type is None:
            end = i + length
            if end == n or buf[end] == _STX_V2:
                self.counters.rx_unknown += 1
                return length, None
            self.counters.rx_bad_frame += 1
            return 1, None
        crc_end = i + _HDR_V2 + plen
        crc = dialect.x25crc(bytes(buf[i + 1 : crc_end]))
        crc.accumulate(bytes([msg_type.crc_extra]))
        if crc.crc != buf[crc_end] | (buf[crc_end + 1] << 8):
            self.counters.rx_bad_crc += 1
            return 1, None
        frame = buf[i : i + length]
        if self._signing is not None and not self._signature_ok(frame, msg_id, signed):
            return length, None
        try:
            msg = self._rx.decode(frame)
        except dialect.MAVError:
            self.counters.rx_bad_frame += 1
            return length, None
        self.counters.rx_ok += 1
        return length, msg

    def _signature_ok(self, frame: bytearray, msg_id: int, signed: bool) -> bool:
        signing = self._signing
        assert signing is not None
        if not signed:
            if signing.accept_unsigned is not None and signing.accept_unsigned(msg_id):
                return True
            self.counters.rx_unsigned_rejected += 1
            return False
        digest = hashlib.sha256(signing.key + bytes(frame[:-6])).digest()[:6]
        if not hmac.compare_digest(digest, bytes(frame[-6:])):
            self.counters.rx_bad_signature += 1
            return False
        link_id = frame[-13]
        stamp = signed_frame_timestamp(frame)
        stream = (link_id, frame[5], frame[6])
        ours = self._tx.signing.timestamp
        last = signing.streams.get(stream)
        if (last is not None and stamp <= last) or (
            last is None and stamp + NEW_STREAM_WINDOW < ours
        ):
            self.counters.rx_bad_signature += 1  # replayed or stale
            return False
        signing.streams[stream] = stamp
        self._tx.signing.timestamp = max(ours, stamp)
        return True


def _frame_length(buf: bytearray, i: int, n: int) -> int | None:
    """Total frame length at buf[i], None if the header is incomplete, -1 if impossible."""
    if n - i < 3:
        return None
    flags = buf[i + 2]
    if flags & ~_IFLAG_SIGNED:
        return -1  # unknown incompatibility flag: we cannot frame it (MAVLink 2 rule)
    length = _HDR_V2 + buf[i + 1] + 2
    return length + _SIG_LEN if flags & _IFLAG_SIGNED else length
