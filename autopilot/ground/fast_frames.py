"""MAVLink 2 frames of the ground link's messages without pymavlink message objects (pure).

pymavlink's ``msg.pack(mav)`` builds a header object, a bytearray and a CRC object per frame;
at the telemetry rates of two links that was most of the link thread's CPU. Here a message is
its constructor's arguments (``args``, in the order of the pymavlink class's ``fieldnames``,
arrays as sequences, char arrays as bytes), packed once into its full-length payload by the
class's own ``struct`` format (``Packer.payload``); a frame is that payload framed for one
link (``frame``, ``signed_frame``): the same bytes as ``cls(*args).pack(mav)`` for the same
sequence number, system and component id (and, signed, link id, timestamp and key), checked
byte for byte by tests/ground/test_fast_frames.py.

Framing is contracts/mavlink_frame.py's: trailing zero bytes of the payload truncated (at least
one kept), CRC-16/MCRF4XX with the message's CRC_EXTRA (``binascii``, C speed). Signing is
contracts/ground/signing.py's: incompat flag 0x01, then link id, 6-byte timestamp and the first
6 bytes of SHA-256(key + the frame through the timestamp).
"""
from __future__ import annotations

import hashlib
import inspect
import struct
from operator import itemgetter

from contracts.ground.dialect import mavlink2 as M
from contracts.mavlink_frame import MAGIC_V2, frame_crc

_HEADER = struct.Struct("<BBBBBBBHB")  # magic, len, incompat, compat, seq, sysid, compid, msgid lo16, hi8
_SIG_HEAD = struct.Struct("<BQ")       # link id, timestamp (its low 6 bytes go on the wire)
_sha256 = hashlib.sha256


class Packer:
    """The payload of one message class from its constructor's arguments."""

    __slots__ = ("msg_id", "cls", "_st", "_pick", "_arrays", "_attrs", "_defaults")

    def __init__(self, cls) -> None:
        self.msg_id = cls.id
        self.cls = cls
        self._st = struct.Struct(cls.unpacker.format)
        names = list(cls.fieldnames)
        fmt = bytes(cls.native_format)[1:].decode()   # one type character per wire field
        order = [names.index(n) for n in cls.ordered_fieldnames]
        # wire field -> (constructor index, array length to expand, 0 for a scalar or a char array)
        self._arrays = tuple((i, n if fmt[k] != "c" else 0) for k, (i, n) in
                             enumerate(zip(order, cls.array_lengths)))
        self._pick = itemgetter(*order) if not any(n for _, n in self._arrays) else None
        # attributes of a pymavlink object that its own pack() reads (char arrays: the raw bytes)
        self._attrs = tuple(f"_{n}_raw" if fmt[order.index(i)] == "c" else n for i, n in enumerate(names))
        # the constructor's defaults (extension fields), for arguments that stop before them
        params = list(inspect.signature(cls.__init__).parameters.values())[1:]
        self._defaults = tuple(q.default for q in params)

    def payload(self, args) -> bytes:
        """The full-length payload of ``cls(*args)``."""
        if len(args) < len(self._defaults):
            args = (*args, *self._defaults[len(args):])
        if self._pick is not None:
            picked = self._pick(args)
            return self._st.pack(*picked) if len(self._arrays) > 1 else self._st.pack(picked)
        vals = []
        for i, n in self._arrays:
            if n:
                vals.extend(args[i][:n])
            else:
                vals.append(args[i])
        return self._st.pack(*vals)

    def args_of(self, msg) -> tuple:
        """The constructor arguments a pymavlink message object stands for."""
        return tuple(getattr(msg, a) for a in self._attrs)


PACKERS: dict[int, Packer] = {}


def packer(msg_id: int) -> Packer:
    p = PACKERS.get(msg_id)
    if p is None:
        p = PACKERS[msg_id] = Packer(M.mavlink_map[msg_id])
    return p


def payload_of(msg) -> bytes:
    """The full-length payload of a pymavlink message object (as its pack() would build it)."""
    p = packer(msg.get_msgId())
    return p.payload(p.args_of(msg))


def frame(msg_id: int, payload: bytes, seq: int, sysid: int, compid: int) -> bytes:
    """The unsigned MAVLink 2 frame of a full-length payload."""
    body = payload.rstrip(b"\x00") or payload[:1]
    head = _HEADER.pack(MAGIC_V2, len(body), 0, 0, seq & 0xFF, sysid, compid, msg_id & 0xFFFF, msg_id >> 16)
    f = head + body
    return f + frame_crc(f[1:], msg_id).to_bytes(2, "little")


def signed_frame(msg_id: int, payload: bytes, seq: int, sysid: int, compid: int, key: bytes, link_id: int,
                 timestamp: int) -> bytes:
    """The signed MAVLink 2 frame of a full-length payload (timestamp in 10 µs since 2015)."""
    body = payload.rstrip(b"\x00") or payload[:1]
    head = _HEADER.pack(MAGIC_V2, len(body), 0x01, 0, seq & 0xFF, sysid, compid, msg_id & 0xFFFF, msg_id >> 16)
    f = head + body
    f = f + frame_crc(f[1:], msg_id).to_bytes(2, "little") + _SIG_HEAD.pack(link_id & 0xFF, timestamp)[:7]
    return f + _sha256(key + f).digest()[:6]
