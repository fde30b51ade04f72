"""The fleet-bus payload: one ``NeighbourState`` as a fixed-size little-endian byte string (pure).

Wire layout, version 1 (72 bytes, ``struct`` format ``<4sHHQQ6d``, no padding):

  offset  size  field       type     meaning
       0     4  magic       bytes    b"HXNS" (hexafleet neighbour state)
       4     2  version     uint16   1
       6     2  sysid       uint16   sender's MAVLink system id, 1..255
       8     8  seq         uint64   sender's publication counter, >= 1 (0 = "nothing yet",
                                     never sent)
      16     8  time_us     uint64   sender's sim time at publication [us]
      24    24  error_rad   3 x f64  e_m = y_m - y_{m,0} per channel (roll, pitch, yaw) [rad]
      48    24  angle_rad   3 x f64  y_m, the sender's attitude angles [rad]

float64 so the receiver gets the sender's values bit for bit (docs/controller.md §5.1: the
consensus error uses e_m and y_m directly). The size is fixed: any other length, another magic
or version, an out-of-range id or counter, or a non-finite value is rejected with
``NeighbourMessageError``; the encoder refuses the same values, so nothing invalid is sent.
"""
from __future__ import annotations

import math
import struct

from autopilot.control.vehicle_controller import NeighbourState

MAGIC = b"HXNS"
VERSION = 1
_FORMAT = struct.Struct("<4sHHQQ6d")
SIZE_BYTES = _FORMAT.size  # 72
SYSID_MIN, SYSID_MAX = 1, 255
_U64_MAX = 2**64 - 1


class NeighbourMessageError(ValueError):
    """A payload (or a state to encode) that is not a valid version-1 neighbour message."""


def _check(sysid: int, seq: int, time_us: int, values: tuple[float, ...]) -> None:
    if not SYSID_MIN <= sysid <= SYSID_MAX:
        raise NeighbourMessageError(f"sysid {sysid} outside {SYSID_MIN}..{SYSID_MAX}")
    if not 1 <= seq <= _U64_MAX:
        raise NeighbourMessageError(f"sysid {sysid}: seq {seq} outside 1..2^64-1 (0 means nothing published)")
    if not 0 <= time_us <= _U64_MAX:
        raise NeighbourMessageError(f"sysid {sysid} seq {seq}: time_us {time_us} outside 0..2^64-1")
    for name, v in zip(("error_rad[0]", "error_rad[1]", "error_rad[2]",
                        "angle_rad[0]", "angle_rad[1]", "angle_rad[2]"), values):
        if not math.isfinite(v):
            raise NeighbourMessageError(f"sysid {sysid} seq {seq}: {name} is not finite ({v!r})")


def encode(state: NeighbourState) -> bytes:
    """``state`` as the 72-byte version-1 payload; raises NeighbourMessageError if invalid."""
    if len(state.error_rad) != 3 or len(state.angle_rad) != 3:
        raise NeighbourMessageError(f"sysid {state.sysid}: error_rad and angle_rad need 3 values each")
    values = tuple(float(v) for v in (*state.error_rad, *state.angle_rad))
    sysid, seq, time_us = int(state.sysid), int(state.seq), int(state.time_us)
    _check(sysid, seq, time_us, values)
    return _FORMAT.pack(MAGIC, VERSION, sysid, seq, time_us, *values)


def decode(payload: bytes | bytearray | memoryview) -> NeighbourState:
    """The ``NeighbourState`` in ``payload``; raises NeighbourMessageError naming the defect."""
    if len(payload) != SIZE_BYTES:
        raise NeighbourMessageError(f"payload is {len(payload)} bytes, expected {SIZE_BYTES}")
    magic, version, sysid, seq, time_us, *values = _FORMAT.unpack(payload)
    if magic != MAGIC:
        raise NeighbourMessageError(f"bad magic {magic!r}, expected {MAGIC!r}")
    if version != VERSION:
        raise NeighbourMessageError(f"unsupported version {version}, expected {VERSION}")
    _check(sysid, seq, time_us, tuple(values))
    return NeighbourState(sysid, seq, time_us, (values[0], values[1], values[2]),
                          (values[3], values[4], values[5]))
