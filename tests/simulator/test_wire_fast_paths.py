"""The per-tick fast paths of the lockstep wire produce exactly the bytes of the plain paths.

* ``actuator_frame`` packs a tuple of 6 floats with ``struct``; the reference is the numpy path
  (an array argument), and pymavlink's decoder reads the frame back.
* ``mavlink_frame._frame_crc`` continues the CRC over CRC_EXTRA; the reference is ``x25_crc``
  of the concatenation and pymavlink's own x25crc.
"""
from __future__ import annotations

import math
import struct
import warnings

import numpy as np
import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink

from simulator import lockstep_codec as codec
from simulator.mavlink_frame import CRC_EXTRA, _frame_crc, x25_crc

SPECIAL = [0.0, -0.0, 1e-46, -1e-46, 3.4028235e38, 3.4028236e38, 1e39, -1e39, math.inf, -math.inf, math.nan,
           1.0000000596046448, 1.0 / 3.0]


def test_actuator_tuple_path_is_byte_identical_to_the_array_path():
    rng = np.random.default_rng(7)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # numpy warns on float32 overflow to inf
        for _ in range(3000):
            vals = tuple(float(SPECIAL[rng.integers(len(SPECIAL))]) if rng.random() < 0.3
                         else float(rng.uniform(-1e3, 1e3) * 10.0 ** rng.integers(-40, 39)) for _ in range(6))
            for armed in (True, False):
                assert codec.actuator_frame(123456, vals, 9, 2, armed) == \
                    codec.actuator_frame(123456, np.array(vals), 9, 2, armed)


@pytest.mark.filterwarnings("ignore:overflow encountered in cast:RuntimeWarning")
def test_actuator_overflow_becomes_inf_on_the_wire_and_pymavlink_reads_the_frame():
    frame = codec.actuator_frame(5000, (1e39, -1e39, 0.5, 0.0, -2.0, 3.0), 3, 1)
    msg = mavlink.MAVLink(None).parse_char(frame)
    assert msg.get_type() == "HIL_ACTUATOR_CONTROLS" and msg.time_usec == 5000
    assert msg.controls[:6] == [math.inf, -math.inf, 0.5, 0.0, -2.0, 3.0]
    assert msg.flags & 1 and msg.mode & 128


def test_actuator_wrong_length_still_refused():
    with pytest.raises(ValueError, match="6 actuator values"):
        codec.actuator_frame(0, (0.0,) * 5, 0, 1)
    with pytest.raises(ValueError, match="6 actuator values"):
        codec.actuator_frame(0, np.zeros((6, 1)), 0, 1)


def test_frame_crc_equals_x25_of_the_concatenation_and_pymavlink():
    rng = np.random.default_rng(3)
    ids = sorted(CRC_EXTRA)
    for _ in range(500):
        m = ids[int(rng.integers(len(ids)))]
        data = rng.integers(0, 256, size=int(rng.integers(1, 260))).astype(np.uint8).tobytes()
        full = data + bytes((CRC_EXTRA[m],))
        expect = mavutil.x25crc(full).crc
        assert x25_crc(full) == expect
        assert _frame_crc(data, m) == expect
        assert _frame_crc(bytearray(data), m) == expect


def test_struct_float32_rounding_matches_numpy_on_ties():
    # halfway cases between float32 neighbours round to even in both
    for x in (1.0 + 2.0 ** -24, 1.0 + 3 * 2.0 ** -24, -(1.0 + 2.0 ** -24)):
        assert struct.pack("<f", x) == np.float32(x).tobytes()
