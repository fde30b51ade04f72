"""Lean MAVLink 2 framing (sans-I/O): encode one frame, parse a byte stream into frames.

Why not pymavlink's generic ``pack``/``parse_buffer``: on this machine they cost ~4 us and
~10 us per ODOMETRY frame, several times the whole per-vehicle budget of a 1 kHz lockstep
tick (see contracts/LOCKSTEP.md). This module does only framing; message payloads are packed
by ``contracts.lockstep_codec`` with ``struct``.

Wire format (MAVLink 2, https://mavlink.io/en/guide/serialization.html)::

    0xFD | len | incompat | compat | seq | sysid | compid | msgid (3 bytes LE) | payload | crc (2 LE) [| signature 13]

* CRC: CRC-16/MCRF4XX ("X.25") over the bytes after the magic up to the end of the payload,
  then the message's CRC_EXTRA byte (taken from pymavlink's common dialect, never typed in).
  Computed with ``binascii.crc_hqx`` (CRC-CCITT, MSB first) on bit-reversed bytes: the
  reflected CRC of a message equals the bit-reversed non-reflected CRC of the bit-reversed
  message, which runs at C speed from the standard library.
* Trailing zero bytes of the payload are truncated on send (at least one byte is kept) and
  restored on receive, as the MAVLink 2 spec requires.
* Signed frames (incompat flag 0x01) are parsed and their 13-byte signature is skipped (not
  verified): the lockstep link is loopback TCP between processes of one fleet.
"""
from __future__ import annotations

import binascii
import struct
from dataclasses import dataclass
from typing import NamedTuple

from pymavlink.dialects.v20 import common as _mavlink

MAGIC_V2 = 0xFD
HEADER_LEN = 10  # magic .. msgid
CRC_LEN = 2
SIGNATURE_LEN = 13
INCOMPAT_SIGNED = 0x01

# CRC_EXTRA by message id, from pymavlink's dialect (the XML-derived seed of each message).
CRC_EXTRA: dict[int, int] = {msg_id: cls.crc_extra for msg_id, cls in _mavlink.mavlink_map.items()}

_REV8 = bytes(int(f"{i:08b}"[::-1], 2) for i in range(256))
# CRC_EXTRA as one bit-reversed byte, ready to continue a crc_hqx (per-frame speed)
_EXTRA_REV: dict[int, bytes] = {m: bytes((_REV8[e],)) for m, e in CRC_EXTRA.items()}
_crc_hqx = binascii.crc_hqx
_HEADER = struct.Struct("<BBBBBBBHB")  # magic, len, incompat, compat, seq, sysid, compid, msgid lo16, msgid hi8


def _rev16(v: int) -> int:
    return (_REV8[v & 0xFF] << 8) | _REV8[v >> 8]


def x25_crc(data: bytes, crc: int = 0xFFFF) -> int:
    """CRC-16/MCRF4XX of ``data`` continuing from ``crc`` (MAVLink's checksum)."""
    return _rev16(binascii.crc_hqx(data.translate(_REV8), _rev16(crc)))


def frame_crc(covered: bytes | bytearray, msg_id: int) -> int:
    """x25_crc(covered + CRC_EXTRA[msg_id]) without building the concatenation
    (rev16(0xFFFF) = 0xFFFF: the initial value needs no reversal)."""
    return _rev16(_crc_hqx(_EXTRA_REV[msg_id], _crc_hqx(covered.translate(_REV8), 0xFFFF)))


def encode_frame(msg_id: int, payload: bytes, seq: int, sysid: int, compid: int) -> bytes:
    """One unsigned MAVLink 2 frame of an already packed (full-length) payload."""
    body = payload.rstrip(b"\x00") or payload[:1]
    head = _HEADER.pack(MAGIC_V2, len(body), 0, 0, seq & 0xFF, sysid, compid,
                        msg_id & 0xFFFF, msg_id >> 16)
    frame = head + body
    return frame + frame_crc(frame[1:], msg_id).to_bytes(2, "little")


class Frame(NamedTuple):
    """A received, CRC-checked MAVLink 2 frame. ``payload`` is as sent (possibly truncated).
    (An immutable NamedTuple rather than a frozen dataclass: built per received frame.)"""

    msg_id: int
    sysid: int
    compid: int
    seq: int
    payload: bytes

    def padded(self, full_len: int) -> bytes:
        """The payload restored to ``full_len`` bytes (MAVLink 2 zero-truncation undone)."""
        return self.payload + bytes(full_len - len(self.payload)) if len(self.payload) < full_len \
            else self.payload[:full_len]


@dataclass(frozen=True)
class FrameError:
    """Bytes that were not a valid frame; ``reason`` is one human-readable phrase."""

    reason: str
    n_bytes: int


def clean_frames(data: bytes) -> list[Frame] | None:
    """``data`` as whole, unsigned, CRC-correct MAVLink 2 frames of known ids and nothing else,
    or None (then the caller's ``FrameParser`` finds and reports what is wrong). The per-tick
    fast paths of the lockstep start here."""
    out = []
    pos = 0
    n = len(data)
    while pos < n:
        if n - pos < HEADER_LEN or data[pos] != MAGIC_V2 or data[pos + 2] != 0:
            return None
        end = pos + HEADER_LEN + data[pos + 1]
        if end + CRC_LEN > n:
            return None
        msg_id = data[pos + 7] | (data[pos + 8] << 8) | (data[pos + 9] << 16)
        if msg_id not in _EXTRA_REV or frame_crc(data[pos + 1:end], msg_id) != data[end] | (data[end + 1] << 8):
            return None
        out.append(Frame(msg_id, data[pos + 5], data[pos + 6], data[pos + 4], data[pos + HEADER_LEN:end]))
        pos = end + CRC_LEN
    return out


class FrameParser:
    """Incremental MAVLink 2 parser: ``feed(bytes)`` returns the frames and errors completed.

    Garbage before a magic byte, a CRC mismatch and an unknown message id are reported as
    ``FrameError`` (never silently skipped); after a CRC error the parser resynchronises on
    the next magic byte.
    """

    def __init__(self) -> None:
        self._buf = bytearray()

    @property
    def buffered(self) -> int:
        """Bytes held back (an incomplete frame) until the next ``feed``."""
        return len(self._buf)

    def feed(self, data: bytes) -> list[Frame | FrameError]:
        buf = self._buf
        buf += data
        out: list[Frame | FrameError] = []
        pos = 0
        n = len(buf)
        while pos < n:
            if buf[pos] != MAGIC_V2:
                nxt = buf.find(MAGIC_V2, pos)
                end = n if nxt < 0 else nxt
                out.append(FrameError(f"{end - pos} bytes that are not MAVLink 2 (first byte 0x{buf[pos]:02X})",
                                      end - pos))
                pos = end
                continue
            if n - pos < HEADER_LEN:
                break
            plen = buf[pos + 1]
            incompat = buf[pos + 2]
            flen = HEADER_LEN + plen + CRC_LEN + (SIGNATURE_LEN if incompat & INCOMPAT_SIGNED else 0)
            if n - pos < flen:
                break
            msg_id = buf[pos + 7] | (buf[pos + 8] << 8) | (buf[pos + 9] << 16)
            if msg_id not in CRC_EXTRA:
                out.append(FrameError(f"unknown message id {msg_id}", flen))
                pos += flen
                continue
            end_payload = pos + HEADER_LEN + plen
            if frame_crc(buf[pos + 1:end_payload], msg_id) != (buf[end_payload] | (buf[end_payload + 1] << 8)):
                # resynchronise on the next magic byte; the skipped bytes belong to this error
                nxt = buf.find(MAGIC_V2, pos + 1)
                end = n if nxt < 0 else nxt
                out.append(FrameError(f"CRC mismatch on message id {msg_id}", end - pos))
                pos = end
                continue
            out.append(Frame(msg_id, buf[pos + 5], buf[pos + 6], buf[pos + 4],
                             bytes(buf[pos + HEADER_LEN:end_payload])))
            pos += flen
        del buf[:pos]
        return out
