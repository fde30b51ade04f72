"""MAVLink framing for the ground station (pure): received bytes -> whole frames, no payload decoding.

``FrameReader`` (one per peer: a frame may span datagrams) splits a byte stream exactly as
pymavlink's robust parser (``MAVLink.parse_buffer`` with ``robust_parsing``) does, so the
frames it passes are the ones pymavlink would decode and the bytes it rejects the ones pymavlink
would report as BAD_DATA or UNKNOWN, one ``BadData`` each:
  * a run of bytes up to the next magic (0xFD MAVLink 2, 0xFE MAVLink 1) is one BadData;
  * at a magic, the frame length comes from the header (MAVLink 2: 10-byte header, + 13 signature
    bytes when incompat flag 0x01 is set; MAVLink 1: 6-byte header) + payload length + 2 CRC; an
    incomplete frame waits for the next ``feed``;
  * a whole frame is consumed; it is BadData when a MAVLink 2 incompat flag other than 0x01 is
    set, its message id is not in the common dialect, or its CRC (with the id's CRC_EXTRA,
    contracts/mavlink_frame.py) does not match. Signatures are not checked here.

A ``Frame`` carries its raw bytes and header fields and answers the header accessors of
pymavlink's ``MAVLink_message`` (``get_type``, ``get_srcSystem``, ``get_srcComponent``,
``get_msgId``, ``get_msgbuf``), ``time_boot_ms`` / ``time_usec`` (read from the payload at the
field's wire offset; None when the message has no such field) and ``chars(field)`` (a char
array, e.g. NAMED_VALUE_*'s name): enough for folds that read only the header and the sim time
of most messages, and to choose the frames worth decoding. ``Decoder`` gives the full pymavlink
message.
"""
from __future__ import annotations

import re
import struct
from collections.abc import Iterable
from typing import NamedTuple

from contracts.ground.dialect import Message, mavlink2
from contracts.mavlink_frame import CRC_EXTRA, frame_crc

MAGIC_V2, MAGIC_V1 = 0xFD, 0xFE
HEADER_V2, HEADER_V1 = 10, 6
SIGNATURE_LEN = 13
IFLAG_SIGNED = 0x01

#: message id -> message name (pymavlink's ``get_type()``)
NAMES: dict[int, str] = {mid: cls.msgname for mid, cls in mavlink2.mavlink_map.items()}
_IDS = {name: mid for mid, name in NAMES.items()}


def ids_of(names: Iterable[str]) -> frozenset[int]:
    """Message ids of message names (KeyError on a name not in the dialect)."""
    return frozenset(_IDS[n] for n in names)


def _field_offsets(cls) -> dict[str, tuple[int, int, str]]:
    """{field: (offset, size, struct code)} of a message class's scalar fields and char arrays
    in its wire payload (fields sorted by type size, as pymavlink packs them)."""
    out, pos = {}, 0
    for name, (count, code) in zip(cls.ordered_fieldnames, re.findall(r"(\d*)([a-zA-Z?])", cls.unpacker.format[1:])):
        size = struct.calcsize("<" + count + code)
        if not count or code == "s":
            out[name] = (pos, size, code)
        pos += size
    return out


#: message id -> {field: (payload offset, size, struct code)}
FIELDS: dict[int, dict[str, tuple[int, int, str]]] = {mid: _field_offsets(cls) for mid, cls in mavlink2.mavlink_map.items()}
_INT_CODES = "BbHhIiQq"


def _int_fields(field: str) -> dict[int, tuple[int, int, struct.Struct]]:
    return {mid: (off, size, struct.Struct("<" + code)) for mid, f in FIELDS.items() if field in f
            for off, size, code in (f[field],) if code in _INT_CODES}


#: message id -> (payload offset, size, its struct) of time_boot_ms / time_usec
TIME_BOOT_MS = _int_fields("time_boot_ms")
TIME_USEC = _int_fields("time_usec")


class Frame:
    """One whole, CRC-correct frame of a known message id (see the module docstring)."""

    __slots__ = ("raw", "msgid", "sysid", "compid", "header_len", "payload_len")

    def __init__(self, raw: bytes, msgid: int, sysid: int, compid: int, header_len: int, payload_len: int) -> None:
        self.raw, self.msgid, self.sysid, self.compid = raw, msgid, sysid, compid
        self.header_len, self.payload_len = header_len, payload_len

    def get_type(self) -> str:
        return NAMES[self.msgid]

    def get_msgId(self) -> int:
        return self.msgid

    def get_srcSystem(self) -> int:
        return self.sysid

    def get_srcComponent(self) -> int:
        return self.compid

    def get_msgbuf(self) -> bytes:
        return self.raw

    @property
    def signed(self) -> bool:
        return self.raw[0] == MAGIC_V2 and bool(self.raw[2] & IFLAG_SIGNED)

    def _int_field(self, where: tuple[int, int, struct.Struct] | None) -> int | None:
        if where is None:
            return None
        off, size, fmt = where
        start = self.header_len + off
        if off + size <= self.payload_len:
            return fmt.unpack_from(self.raw, start)[0]
        # MAVLink 2 drops trailing zero bytes of the payload: what is missing reads 0
        return fmt.unpack(self.raw[start:self.header_len + self.payload_len].ljust(size, b"\0"))[0]

    def chars(self, field: str) -> bytes:
        """A char-array field's bytes up to its first NUL (KeyError if the message has no such field)."""
        off, size, code = FIELDS[self.msgid][field]
        if code != "s":
            raise KeyError(f"{NAMES[self.msgid]}.{field} is not a char array")
        start = self.header_len + off
        return self.raw[start:min(start + size, self.header_len + self.payload_len)].split(b"\0", 1)[0]

    @property
    def time_boot_ms(self) -> int | None:
        return self._int_field(TIME_BOOT_MS.get(self.msgid))

    @property
    def time_usec(self) -> int | None:
        return self._int_field(TIME_USEC.get(self.msgid))

    def __repr__(self) -> str:
        return f"Frame({NAMES[self.msgid]} from {self.sysid}/{self.compid}, {len(self.raw)} bytes)"


class BadData(NamedTuple):
    """Bytes that are not a frame pymavlink would decode; ``reason`` is one phrase."""

    raw: bytes
    reason: str


def _next_magic(buf: bytes, start: int) -> int:
    a, b = buf.find(b"\xfd", start), buf.find(b"\xfe", start)
    if a < 0:
        return len(buf) if b < 0 else b
    return a if b < 0 else min(a, b)


class FrameReader:
    """Incremental splitter of one peer's byte stream (``feed`` per datagram)."""

    def __init__(self) -> None:
        self._tail = b""

    @property
    def buffered(self) -> int:
        """Bytes of an incomplete frame held for the next ``feed``."""
        return len(self._tail)

    def feed(self, data: bytes) -> list[Frame | BadData]:
        buf = self._tail + bytes(data) if self._tail else bytes(data)
        out: list[Frame | BadData] = []
        pos, n = 0, len(buf)
        while pos < n:
            magic = buf[pos]
            if magic != MAGIC_V2 and magic != MAGIC_V1:
                end = _next_magic(buf, pos + 1)
                out.append(BadData(buf[pos:end], "bad prefix"))
                pos = end
                continue
            if n - pos < 3:
                break
            plen = buf[pos + 1]
            if magic == MAGIC_V2:
                hlen, flags = HEADER_V2, buf[pos + 2]
                end = pos + hlen + plen + 2 + (SIGNATURE_LEN if flags & IFLAG_SIGNED else 0)
            else:
                hlen, flags = HEADER_V1, 0
                end = pos + hlen + plen + 2
            if end > n:
                break
            raw = buf[pos:end]
            pos = end
            if flags & ~IFLAG_SIGNED:
                out.append(BadData(raw, f"incompat flags 0x{flags:02X}"))
                continue
            if hlen == HEADER_V2:
                msgid, sysid, compid = raw[7] | raw[8] << 8 | raw[9] << 16, raw[5], raw[6]
            else:
                msgid, sysid, compid = raw[5], raw[3], raw[4]
            if msgid not in CRC_EXTRA:
                out.append(BadData(raw, f"unknown message id {msgid}"))
                continue
            crc_at = hlen + plen
            if frame_crc(raw[1:crc_at], msgid) != raw[crc_at] | raw[crc_at + 1] << 8:
                out.append(BadData(raw, f"CRC mismatch on message id {msgid}"))
                continue
            out.append(Frame(raw, msgid, sysid, compid, hlen, plen))
        self._tail = buf[pos:]
        return out


class Decoder:
    """Full pymavlink decoding of frames the reader passed (no signature check: the caller's)."""

    def __init__(self) -> None:
        self._mav: mavlink2.MAVLink | None = None      # made on the first decode

    def decode(self, frame: Frame) -> Message:
        if self._mav is None:
            self._mav = mavlink2.MAVLink(None)
        return self._mav.decode(bytearray(frame.raw))
