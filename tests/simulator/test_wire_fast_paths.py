"""The per-tick fast paths of the lockstep wire produce exactly the bytes of the plain paths.

* ``actuator_frame`` packs a tuple of 6 floats with ``struct``; the reference is the numpy path
  (an array argument), and pymavlink's decoder reads the frame back.
* ``mavlink_frame.frame_crc`` continues the CRC over CRC_EXTRA; the reference is ``x25_crc``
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

from contracts import lockstep_codec as codec
from contracts.mavlink_frame import CRC_EXTRA, frame_crc, x25_crc
from simulator import bundle_encoder as bundles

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
        assert frame_crc(data, m) == expect
        assert frame_crc(bytearray(data), m) == expect


def test_struct_float32_rounding_matches_numpy_on_ties():
    # halfway cases between float32 neighbours round to even in both
    for x in (1.0 + 2.0 ** -24, 1.0 + 3 * 2.0 ** -24, -(1.0 + 2.0 ** -24)):
        assert struct.pack("<f", x) == np.float32(x).tobytes()


def _bundles(n: int, relay: bool, seed: int = 3):
    from contracts.fleet_state import FleetState
    from contracts.rotation import euler_to_quat
    rng = np.random.default_rng(seed)
    e = rng.uniform(-1.2, 1.2, (n, 3))
    st = FleetState(time_us=int(rng.integers(0, 2 ** 40)), pos_w_m=rng.normal(0, 30, (n, 3)),
                    vel_w_mps=rng.normal(0, 3, (n, 3)), euler_rad=e, quat_wb=euler_to_quat(e),
                    omega_b_rps=rng.normal(0, 2, (n, 3)) * (rng.random((n, 3)) < 0.5),
                    euler_rate_rps=rng.normal(0, 2, (n, 3)), on_ground=rng.random(n) < 0.5)
    st.omega_b_rps[0] = (0.5, -0.0, -0.0)  # a truncated ATTITUDE payload
    out, lens = bundles.BundleEncoder(n).encode(st, codec.ned_wire_values(st), list(range(n)) if relay else None)
    return st, [out[i, :lens[i]].tobytes() for i in range(n)]


@pytest.mark.parametrize("relay", [False, True])
def test_vehicle_bundle_fast_path_equals_the_per_frame_decoders(relay):
    from contracts.mavlink_frame import FrameParser
    st, bundles = _bundles(6, relay)
    for i, data in enumerate(bundles):
        fast = codec.decode_vehicle_bundle(data)
        assert fast is not None
        ess, att, dv, *rest = FrameParser().feed(data)
        odo = rest[-1]
        t, o = codec.decode_odometry(odo)
        assert fast[0] == t == st.time_us and fast[1] == o
        assert fast[2] == codec.decode_attitude(att) and fast[3] == codec.decode_landed(ess) == bool(st.on_ground[i])
        assert [f.payload for f in fast[4]] == [f.payload for f in rest[:-1]]
        if relay:
            assert codec.decode_bus_seqs(fast[4][0], 6) == (st.time_us, tuple(range(6)))


def test_vehicle_bundle_fast_path_declines_everything_but_one_clean_bundle():
    _, (a, b) = _bundles(2, relay=True)
    hb = codec.heartbeat_frame(0, 1, 25, 0, 8)
    bad_crc = bytearray(a)
    bad_crc[20] ^= 0x01
    signed = bytearray(a)
    signed[2] = 0x01
    for data in (a[:-1], a + b, hb + a, a + hb, bytes(bad_crc), bytes(signed), a[:30], b"", b"\x00" * len(a)):
        assert codec.decode_vehicle_bundle(data) is None


class _ChunkSock:
    """recv() hands out the given byte chunks one per call (what TCP may deliver)."""

    def __init__(self, chunks):
        self.chunks = list(chunks)

    def recv(self, n):
        return self.chunks.pop(0)


def test_recv_vehicle_takes_coalesced_split_and_padded_streams_through_the_generic_parser():
    from autopilot.lockstep_client import LockstepClient, LockstepClientError
    st, (a, b, c) = _bundles(3, relay=False)
    hb = codec.heartbeat_frame(0, 1, 25, 0, 8)
    client = LockstepClient(0)
    client._sock = _ChunkSock([a, b + hb + c[:17], c[17:], a])
    ticks = [client.recv_vehicle() for _ in range(4)]
    reference = [codec.decode_vehicle_bundle(x) for x in (a, b, c, a)]
    for tick, ref in zip(ticks, reference):
        assert tick.time_us == ref[0] and tick.pos_w_m == (ref[1][0], -ref[1][1], -ref[1][2])
        assert tick.euler_rad == (ref[2][0], -ref[2][1], -ref[2][2]) and tick.on_ground == ref[3]
    bad = bytearray(a)
    bad[20] ^= 0x01
    client._sock = _ChunkSock([bytes(bad)])
    with pytest.raises(LockstepClientError, match="CRC mismatch"):
        client.recv_vehicle()


def test_answer_fast_path_equals_the_per_frame_decoders_and_declines_the_rest():
    from contracts.mavlink_frame import FrameParser
    rng = np.random.default_rng(2)
    for _ in range(200):
        ctl = tuple(float(v) for v in rng.normal(0, 1, 6) * (rng.random(6) < 0.7))
        t, seq, sysid, bus = int(rng.integers(0, 2 ** 40)), int(rng.integers(0, 256)), int(rng.integers(1, 255)), \
            int(rng.integers(0, 2 ** 24))
        armed = bool(rng.random() < 0.5)
        ans = codec.actuator_frame(t, ctl, (seq + 1) & 0xFF, sysid, armed=armed)
        with_bus = codec.bus_seq_frame(bus, seq, sysid) + ans
        for data, expect_bus, last in ((ans, None, (seq + 1) & 0xFF), (with_bus, bus, (seq + 1) & 0xFF)):
            got = codec.decode_answer(data)
            ref = codec.decode_actuators(FrameParser().feed(data)[-1])
            assert got == (sysid, last, expect_bus, ref)
    ans = codec.actuator_frame(5, (0.1,) * 6, 1, 2)
    bus = codec.bus_seq_frame(3, 0, 2)
    hb = codec.heartbeat_frame(1, 2, 1, 13, 0)
    other = codec.named_value_int_frame(0, 2, 1, "FOO", 3)
    bad = bytearray(ans)
    bad[15] ^= 0x10
    for data in (ans + ans, hb + ans, ans + hb, other + ans, codec.bus_seq_frame(3, 0, 9) + ans,
                 codec.bus_seq_frame(3, 5, 2) + ans, bus + bus + ans, bytes(bad), ans[:-1], bus, b""):
        assert codec.decode_answer(data) is None


def _decode_answer_by_frames(data):
    """decode_answer written over clean_frames' Frame list (the reference of the in-place reading)."""
    from contracts.mavlink_frame import clean_frames
    frames = clean_frames(data)
    if frames is None or not 1 <= len(frames) <= 2 or frames[-1].msg_id != codec.MSG_HIL_ACTUATOR_CONTROLS:
        return None
    act, bus_seq = frames[-1], None
    if len(frames) == 2:
        nvi = frames[0]
        if nvi.msg_id != codec.MSG_NAMED_VALUE_INT or nvi.sysid != act.sysid or act.seq != (nvi.seq + 1) & 0xFF:
            return None
        _, bus_seq, name = codec._NVI.unpack(nvi.padded(codec._NVI.size))
        if name != codec.BUS_SEQ_NAME_RAW:
            return None
    return act.sysid, act.seq, bus_seq, codec.decode_actuators(act)


def test_answer_fast_path_equals_the_frame_list_reading_on_mangled_bytes():
    rng = np.random.default_rng(5)
    hb = codec.heartbeat_frame(1, 2, 1, 13, 0)
    for k in range(3000):
        ctl = tuple(float(v) for v in rng.normal(0, 1, 6) * (rng.random(6) < 0.7))
        ans = codec.actuator_frame(int(rng.integers(0, 2 ** 40)), ctl, k & 0xFF, 3, armed=bool(k & 1))
        data = bytearray((codec.bus_seq_frame(k, (k - 1) & 0xFF, 3) if k % 3 else b"") + ans + (hb if k % 11 == 0 else b""))
        for _ in range(int(rng.integers(0, 3))):  # flip bytes, cut or extend
            op = rng.integers(0, 3)
            if op == 0 and data:
                data[int(rng.integers(0, len(data)))] ^= int(rng.integers(1, 256))
            elif op == 1 and data:
                del data[int(rng.integers(0, len(data))):]
            else:
                data += bytes(rng.integers(0, 256, int(rng.integers(1, 4)), dtype=np.uint8))
        assert codec.decode_answer(bytes(data)) == _decode_answer_by_frames(bytes(data))
