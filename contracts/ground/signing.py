"""MAVLink 2 message signing, sans-I/O (the MAVLink signing spec; PX4 and ArduPilot semantics).

A signed MAVLink 2 frame sets bit 0 of ``incompat_flags`` and ends in 13 bytes:
    link_id (1) | timestamp (6, little-endian, 10 µs units since 2015-01-01T00:00:00Z) | signature (6)
    signature = SHA-256(secret_key (32) + the frame from its first byte through the timestamp)[:6]

Keys: ``key_from_passphrase`` is MAVProxy's ``signing`` module rule (the key is SHA-256 of the
ASCII passphrase), so MAVProxy and hexafleet share a key by sharing the passphrase.

Acceptance (``SigningVerifier.check``), in this order:
  1. an unsigned frame is refused unless its message is one the spec lets through unsigned
     (RADIO_STATUS, as PX4's and ArduPilot's ``accept_unsigned`` callbacks);
  2. the signature must verify with the current key (checked *before* the timestamp, so a frame
     with a forged signature can never move a stream's timestamp: pymavlink's own check records
     the timestamp first);
  3. its timestamp must be newer than the last accepted one of its (system, component, link id)
     stream; a stream not seen before must be at most ``NEW_STREAM_WINDOW`` (one minute) behind
     the local timestamp;
  4. accepted: the stream and the local timestamp move up to the frame's.
The local timestamp is max(the clock now, the newest accepted, last sent + 1): it never goes back.
Time is an argument (``unix_s``: the caller's wall clock [s since 1970]), never read here.
"""
from __future__ import annotations

import enum
import hashlib
import hmac
import struct
from dataclasses import dataclass, field
from pathlib import Path

from contracts.config_error import ConfigError
from contracts.ground.dialect import mavlink2

#: 2015-01-01T00:00:00Z as a Unix time [s] (the signing epoch)
SIGNING_EPOCH_UNIX_S = 1420070400
#: timestamp units per second (10 µs)
UNITS_PER_S = 100_000
#: a new stream may lag the local timestamp by one minute at most [10 µs]
NEW_STREAM_WINDOW = 60 * UNITS_PER_S
#: bytes a signature adds to a frame
SIGNATURE_BYTES = 13
#: the only message accepted unsigned by a keyed vehicle
UNSIGNED_ALLOWED = frozenset({mavlink2.MAVLINK_MSG_ID_RADIO_STATUS})
MAVLINK_IFLAG_SIGNED = 0x01


def key_from_passphrase(passphrase: str) -> bytes:
    """The 32-byte secret key of a passphrase (MAVProxy: SHA-256 of its ASCII bytes)."""
    try:
        raw = passphrase.encode("ascii")
    except UnicodeEncodeError:
        raise ConfigError("signing passphrase: must be ASCII (MAVProxy hashes its ASCII bytes)") from None
    if not raw:
        raise ConfigError("signing passphrase: empty")
    return hashlib.sha256(raw).digest()


def read_key_file(path: str | Path) -> bytes:
    """The key of the passphrase in ``path`` (first line, surrounding whitespace stripped)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8", errors="strict")
    except FileNotFoundError:
        raise ConfigError(f"signing key file {p}: not found") from None
    except (OSError, UnicodeDecodeError) as err:
        raise ConfigError(f"signing key file {p}: cannot read ({err})") from None
    lines = text.strip().splitlines()
    if not lines or not lines[0].strip():
        raise ConfigError(f"signing key file {p}: empty (write the passphrase on its first line)")
    if not lines[0].strip().isascii():
        raise ConfigError(f"signing key file {p}: the passphrase must be ASCII (MAVProxy hashes its ASCII bytes)")
    return key_from_passphrase(lines[0].strip())


def timestamp_of(unix_s: float) -> int:
    """Signing timestamp [10 µs since 2015-01-01] of a Unix time [s]."""
    return max(0, int((unix_s - SIGNING_EPOCH_UNIX_S) * UNITS_PER_S))


def frame_signature(key: bytes, frame_through_timestamp: bytes) -> bytes:
    """The 6 signature bytes over a frame from its first byte through its timestamp."""
    return hashlib.sha256(key + frame_through_timestamp).digest()[:6]


class Verdict(enum.Enum):
    ACCEPTED = "accepted"                  # signed, verified, newer than its stream
    UNSIGNED_ALLOWED = "unsigned allowed"  # RADIO_STATUS
    UNSIGNED = "unsigned"
    BAD_SIGNATURE = "bad signature"
    REPLAYED = "timestamp not newer than its stream's"
    STALE_STREAM = "new stream more than a minute old"
    MALFORMED = "malformed"

    @property
    def passes(self) -> bool:
        return self in (Verdict.ACCEPTED, Verdict.UNSIGNED_ALLOWED)


_TS = struct.Struct("<Q")


def frame_fields(frame: bytes) -> tuple[bool, int, int, int, int]:
    """(signed, message id, system id, component id, link id) of one MAVLink 2 frame."""
    if len(frame) < 12 or frame[0] != 0xFD:
        raise ValueError("not a MAVLink 2 frame")
    signed = bool(frame[2] & MAVLINK_IFLAG_SIGNED)
    msg_id = frame[7] | (frame[8] << 8) | (frame[9] << 16)
    link_id = frame[-SIGNATURE_BYTES] if signed and len(frame) >= 12 + SIGNATURE_BYTES else 0
    return signed, msg_id, frame[5], frame[6], link_id


@dataclass
class SigningVerifier:
    """Incoming-frame acceptance under one secret key (module docstring)."""

    key: bytes
    streams: dict[tuple[int, int, int], int] = field(default_factory=dict)  # (sys, comp, link) -> ts
    newest_ts: int = 0

    def __post_init__(self) -> None:
        if len(self.key) != 32:
            raise ConfigError(f"signing key: must be 32 bytes, got {len(self.key)}")

    def check(self, frame: bytes, unix_s: float) -> Verdict:
        try:
            signed, msg_id, sysid, compid, link_id = frame_fields(frame)
        except ValueError:
            return Verdict.MALFORMED
        if not signed:
            return Verdict.UNSIGNED_ALLOWED if msg_id in UNSIGNED_ALLOWED else Verdict.UNSIGNED
        if len(frame) < 12 + SIGNATURE_BYTES:
            return Verdict.MALFORMED
        if not hmac.compare_digest(frame_signature(self.key, frame[:-6]), frame[-6:]):
            return Verdict.BAD_SIGNATURE
        ts = _TS.unpack(frame[-12:-6] + b"\0\0")[0]
        stream = (sysid, compid, link_id)
        last = self.streams.get(stream)
        if last is not None:
            if ts <= last:
                return Verdict.REPLAYED
        elif ts + NEW_STREAM_WINDOW < max(self.newest_ts, timestamp_of(unix_s)):
            return Verdict.STALE_STREAM
        self.streams[stream] = ts
        self.newest_ts = max(self.newest_ts, ts)
        return Verdict.ACCEPTED


class SigningClock:
    """Outgoing timestamps: max(the clock now, the newest accepted, last sent + 1)."""

    def __init__(self) -> None:
        self.last_sent = 0

    def next(self, unix_s: float, newest_accepted: int = 0) -> int:
        self.last_sent = max(self.last_sent + 1, timestamp_of(unix_s), newest_accepted)
        return self.last_sent


def sign_with(tx: "mavlink2.MAVLink", key: bytes | None, link_id: int) -> None:
    """Make the pymavlink encoder ``tx`` sign what it packs with ``key`` on ``link_id`` (None:
    unsigned). The caller sets ``tx.signing.timestamp`` before each pack (``SigningClock``)."""
    tx.signing.secret_key = key
    tx.signing.sign_outgoing = key is not None
    tx.signing.link_id = link_id & 0xFF


def pack_signed(msg: "mavlink2.MAVLink_message", tx: "mavlink2.MAVLink", clock: SigningClock, unix_s: float,
                newest_accepted: int = 0) -> bytes:
    """``msg`` packed by ``tx`` with the next timestamp of ``clock`` (pymavlink then adds 1 to
    its own counter, which ``clock`` overrides at the next pack)."""
    if tx.signing.sign_outgoing:
        tx.signing.timestamp = clock.next(unix_s, newest_accepted)
    return msg.pack(tx)
