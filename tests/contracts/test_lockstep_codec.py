"""Lockstep codec: lean MAVLink 2 framing against pymavlink, frames against hand-computed
NED/FRD values, quantisation against float32 rounding (independent of the code under test)."""
from __future__ import annotations

import os

os.environ.setdefault("MAVLINK20", "1")

import math  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from pymavlink.dialects.v20 import common as mav  # noqa: E402
from pymavlink.generator.mavcrc import x25crc_slow  # noqa: E402

from contracts import lockstep_codec as codec  # noqa: E402
from contracts.fleet_state import FleetState  # noqa: E402
from contracts.mavlink_frame import Frame, FrameError, FrameParser, x25_crc  # noqa: E402
from contracts.rotation import euler_to_quat, quat_to_rotmat  # noqa: E402
from simulator import bundle_encoder as bundles  # noqa: E402


def random_state(rng: np.random.Generator, n: int = 3, t_us: int = 1_234_567) -> FleetState:
    euler = rng.uniform(-1.2, 1.2, size=(n, 3))
    return FleetState(time_us=t_us, pos_w_m=rng.normal(0, 30, (n, 3)), vel_w_mps=rng.normal(0, 3, (n, 3)),
                      euler_rad=euler, quat_wb=euler_to_quat(euler), omega_b_rps=rng.normal(0, 2, (n, 3)),
                      euler_rate_rps=rng.normal(0, 2, (n, 3)), on_ground=rng.random(n) < 0.5)


@pytest.mark.parametrize("n", [0, 1, 7, 81, 255])
def test_crc_matches_pymavlink_reference(n):
    data = np.random.default_rng(n).integers(0, 256, n, dtype=np.uint8).tobytes()
    assert x25_crc(data) == x25crc_slow(data).crc
    assert x25_crc(data[n // 2:], x25_crc(data[:n // 2])) == x25crc_slow(data).crc


def test_tick_bundle_parses_with_pymavlink_with_ned_frd_values():
    rng = np.random.default_rng(1)
    st = random_state(rng)
    wire = codec.ned_wire_values(st)
    data, nxt = bundles.tick_bundle(st, wire, 2, 250)
    assert nxt == (250 + 4) & 0xFF
    m = mav.MAVLink(None)
    msgs = m.parse_buffer(data)
    assert [x.get_type() for x in msgs] == ["EXTENDED_SYS_STATE", "ATTITUDE", "DEBUG_VECT", "ODOMETRY"]
    assert all(x.get_srcSystem() == 3 for x in msgs)
    assert [x.get_seq() for x in msgs] == [250, 251, 252, 253]
    ess, att, dv, odo = msgs
    f32 = lambda v: float(np.float32(v))  # noqa: E731
    p, v, e, er, w = st.pos_w_m[2], st.vel_w_mps[2], st.euler_rad[2], st.euler_rate_rps[2], st.omega_b_rps[2]
    assert ess.landed_state == (1 if st.on_ground[2] else 2)
    # W is x North, y West, z Up: NED = (x, -y, -z); FLU -> FRD likewise (hand-written here).
    assert (odo.x, odo.y, odo.z) == (f32(p[0]), f32(-p[1]), f32(-p[2]))
    assert (odo.vx, odo.vy, odo.vz) == (f32(v[0]), f32(-v[1]), f32(-v[2]))
    assert (odo.rollspeed, odo.pitchspeed, odo.yawspeed) == (f32(w[0]), f32(-w[1]), f32(-w[2]))
    assert odo.time_usec == st.time_us and odo.frame_id == 1 and odo.child_frame_id == 1
    assert math.isnan(odo.pose_covariance[0]) and math.isnan(odo.velocity_covariance[0])
    assert (att.roll, att.pitch, att.yaw) == (f32(e[0]), f32(-e[1]), f32(-e[2]))
    assert att.time_boot_ms == st.time_us // 1000
    assert dv.name == "EUL_RATE" and dv.time_usec == st.time_us
    assert (dv.x, dv.y, dv.z) == (f32(er[0]), f32(-er[1]), f32(-er[2]))
    # Physics truth for the quaternion: a body vector b (FLU) seen in W, flipped to NED, equals
    # the same vector flipped to FRD and rotated by the wire's FRD->NED quaternion.
    F = np.diag([1.0, -1.0, -1.0])
    b = np.array([0.3, -1.2, 2.0])
    v_ned = F @ quat_to_rotmat(st.quat_wb[2]) @ b
    q = np.array(odo.q, dtype=float)
    np.testing.assert_allclose(quat_to_rotmat(q / np.linalg.norm(q)) @ (F @ b), v_ned, atol=1e-6)


def test_announcement_and_actuators_parse_with_pymavlink():
    m = mav.MAVLink(None)
    ann = m.parse_buffer(codec.announcement_frames(4, "channel", 1000, 2000, 6))
    assert ann[0].get_type() == "HEARTBEAT"
    assert [(x.name, x.value) for x in ann[1:]] == [("LS_VER", 4), ("ACT_MODE", 1), ("PHYS_DT_US", 1000),
                                                     ("XCHG_DT_US", 2000), ("N_VEH", 6), ("BAT_PER_US", 0),
                                                     ("SENS_FEED", 0)]
    assert [x.get_seq() for x in ann] == list(range(codec.ANNOUNCEMENT_FRAMES))
    with_battery = m.parse_buffer(codec.announcement_frames(4, "rotor", 1000, 2000, 6, battery=True))
    assert (with_battery[-2].name, with_battery[-2].value) == ("BAT_PER_US", 100_000)
    raw = m.parse_buffer(codec.announcement_frames(4, "rotor", 1000, 2000, 6, sensor_feed="raw"))
    assert [x.get_seq() for x in raw] == list(range(codec.ANNOUNCEMENT_FRAMES))
    assert (raw[-1].name, raw[-1].value) == ("SENS_FEED", 1)
    with pytest.raises(ValueError, match="whole multiple"):
        codec.announcement_frames(4, "channel", 1000, 1500, 6)
    ctl = (0.1, 0.25, -3.5, 1e-9, 0.0, 7.0)
    a = m.parse_buffer(codec.actuator_frame(42_000, ctl, 9, 2))[0]
    assert a.get_type() == "HIL_ACTUATOR_CONTROLS" and a.time_usec == 42_000 and a.flags == 1
    assert a.mode == 128 and a.get_srcSystem() == 2 and a.get_seq() == 9
    assert list(a.controls) == [float(np.float32(c)) for c in ctl] + [0.0] * 10


def test_pymavlink_frames_parse_and_decode_with_lean_parser():
    pm = mav.MAVLink(None, srcSystem=3, srcComponent=1)
    ctl = [0.5, 0.125, 0.75, 1.0, 0.0, 0.3] + [0.0] * 10
    raw = mav.MAVLink_hil_actuator_controls_message(77_000, ctl, 128, 1).pack(pm)
    raw += mav.MAVLink_heartbeat_message(13, 0, 128, 0, 4, 3).pack(pm)
    frames = FrameParser().feed(raw)
    assert [f.msg_id for f in frames] == [93, 0] and frames[0].sysid == 3 and frames[1].compid == 1
    ans = codec.decode_actuators(frames[0])
    assert ans.time_us == 77_000 and ans.lockstep and ans.armed
    assert ans.controls == tuple(float(np.float32(c)) for c in ctl[:6])


def test_parser_byte_by_byte_garbage_and_corruption():
    good = codec.actuator_frame(5, (0.0,) * 6, 0, 1, armed=False)  # zero tail: truncated on the wire
    assert len(good) < 10 + 81 + 2
    p = FrameParser()
    out = []
    for b in b"\x01\x02" + good:
        out += p.feed(bytes([b]))
    assert isinstance(out[0], FrameError) and "not MAVLink 2" in out[0].reason
    assert isinstance(out[-1], Frame) and codec.decode_actuators(out[-1]).time_us == 5
    bad = bytearray(good)
    bad[12] ^= 0xFF
    res = FrameParser().feed(bytes(bad) + good)
    assert isinstance(res[0], FrameError) and "CRC mismatch" in res[0].reason
    assert isinstance(res[1], Frame) and len(res) == 2


def test_quantise_state_is_float32_rounding_of_every_field():
    st = random_state(np.random.default_rng(7), n=5)
    q = codec.quantise_state(st)
    for name in ("pos_w_m", "vel_w_mps", "euler_rad", "quat_wb", "omega_b_rps", "euler_rate_rps"):
        a = getattr(st, name)
        expect = np.array([[float(np.float32(x)) for x in row] for row in a])
        assert np.array_equal(getattr(q, name), expect), name
        assert np.max(np.abs(getattr(q, name) - a)) <= np.max(np.abs(a)) * 2.0 ** -24
    assert np.array_equal(q.on_ground, st.on_ground) and q.time_us == st.time_us


def test_decoded_bundle_equals_quantise_state_bit_for_bit():
    st = random_state(np.random.default_rng(3), n=4)
    wire = codec.ned_wire_values(st)
    q = codec.quantise_state(st)
    for i in range(4):
        frames = FrameParser().feed(bundles.tick_bundle(st, wire, i, 0)[0])
        ess, att, dv, odo = frames
        t, odom = codec.decode_odometry(odo)
        row = codec.vehicle_state_from_wire(t, odom, codec.decode_attitude(att), codec.decode_debug_vect(dv)[2],
                                            codec.decode_landed(ess))
        for name in ("pos_w_m", "vel_w_mps", "euler_rad", "quat_wb", "omega_b_rps", "euler_rate_rps"):
            assert getattr(row, name)[0].tobytes() == getattr(q, name)[i].tobytes(), (i, name)
        assert row.on_ground[0] == st.on_ground[i]


def test_quantise_actuators_matches_wire():
    a = np.random.default_rng(0).uniform(-10, 10, (3, 6))
    frames = [FrameParser().feed(codec.actuator_frame(0, a[i], 0, 1))[0] for i in range(3)]
    wire = np.array([codec.decode_actuators(f).controls for f in frames])
    assert wire.tobytes() == codec.quantise_actuators(a).tobytes()
    assert not np.array_equal(wire, a)  # the rounding is real


def test_fleet_bundles_with_relay_parse_with_pymavlink_in_order_with_running_seqs():
    """BundleEncoder: every vehicle's bundle in one call; pymavlink (independent) parses each,
    the bus relay frame sits right before ODOMETRY with data[m] = vehicle m's number, sequence
    numbers run on per vehicle across ticks (wrapping at 256), zero fields are truncated away."""
    rng = np.random.default_rng(11)
    st = random_state(rng, n=5)
    st.omega_b_rps[3] = (0.25, -0.0, -0.0)  # FRD pitch/yaw rates +0.0: ATTITUDE's payload is truncated
    wire = codec.ned_wire_values(st)
    enc = bundles.BundleEncoder(5)
    enc.seqs[:] = [0, 100, 254, 255, 7]
    relay = [3, 0, 16_777_215, 42, 9]
    for tick in range(2):
        out, lens = enc.encode(st, wire, relay)
        for i in range(5):
            msgs = mav.MAVLink(None).parse_buffer(out[i, :lens[i]].tobytes())
            names = [x.get_type() for x in msgs]
            assert names == ["EXTENDED_SYS_STATE", "ATTITUDE", "DEBUG_VECT", "DEBUG_FLOAT_ARRAY", "ODOMETRY"]
            start = [0, 100, 254, 255, 7][i] + 5 * tick
            assert [x.get_seq() for x in msgs] == [(start + k) & 0xFF for k in range(5)]
            assert {x.get_srcSystem() for x in msgs} == {i + 1} and {x.get_srcComponent() for x in msgs} == {25}
            dfa, odo, att = msgs[3], msgs[4], msgs[1]
            assert dfa.name == "BUS_SEQ" and dfa.time_usec == st.time_us
            assert [int(v) for v in dfa.data[:5]] == relay and not any(dfa.data[5:])
            assert odo.x == float(np.float32(st.pos_w_m[i, 0])) and odo.time_usec == st.time_us
            assert att.yawspeed == float(np.float32(-st.omega_b_rps[i, 2]))
        assert list(enc.seqs) == [(s + 5 * (tick + 1)) & 0xFF for s in (0, 100, 254, 255, 7)]
    # the truncated ATTITUDE of vehicle 4 is shorter than the others' on the wire
    assert lens[3] < lens[2]
    with pytest.raises(ValueError, match="at most 58"):
        bundles.BundleEncoder(59).encode(random_state(rng, n=59), codec.ned_wire_values(random_state(rng, n=59)),
                                       list(range(59)))


@pytest.mark.parametrize("seqs", [[5, 0, 0, 0], [0, 0, 0, 0], [1, 2, 3, 4], list(range(58)), [7] + [0] * 57])
def test_bus_relay_decodes_like_pymavlink_with_truncated_payloads(seqs):
    """DEBUG_FLOAT_ARRAY "BUS_SEQ" packed by pymavlink (MAVLink 2 drops trailing zero bytes) and
    read back by decode_bus_seqs for every fleet size up to the relay's 58: pymavlink's values."""
    from contracts.mavlink_frame import FrameParser
    m = mav.MAVLink(None, srcSystem=1, srcComponent=25)
    data = [float(s) for s in seqs] + [0.0] * (58 - len(seqs))
    raw = m.debug_float_array_encode(123_000, b"BUS_SEQ", 0, data).pack(m)
    frames = FrameParser().feed(raw)
    assert len(frames) == 1 and len(frames[0].payload) <= 252
    for n in range(1, len(seqs) + 1):
        assert codec.decode_bus_seqs(frames[0], n) == (123_000, tuple(seqs[:n]))


def test_small_frames_are_byte_for_byte_pymavlinks_and_decode_back():
    """HEARTBEAT, NAMED_VALUE_INT and the BUS_SEQ relay as pymavlink packs them (same seq, ids)."""
    def packed(msg, seq, sysid, compid):
        tx = mav.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        tx.seq = seq
        return bytes(msg.pack(tx))
    assert codec.heartbeat_frame(17, 2, 25, 13, 0, 128) == packed(
        mav.MAVLink_heartbeat_message(13, 0, 128, 0, mav.MAV_STATE_ACTIVE, 3), 17, 2, 25)
    assert codec.named_value_int_frame(250, 3, 1, "TICKS", -7) == packed(
        mav.MAVLink_named_value_int_message(0, b"TICKS", -7), 250, 3, 1)
    relay = codec.bus_seq_frame(2 ** 24 - 1, 4, 5)
    assert relay == packed(mav.MAVLink_named_value_int_message(0, b"BUS_SEQ", 2 ** 24 - 1), 4, 5, 1)
    (f,) = FrameParser().feed(codec.named_value_int_frame(0, 1, 1, "ABCDEFGHIJ", 123_456))
    assert codec.decode_named_value_int(f) == ("ABCDEFGHIJ", 123_456)
    with pytest.raises(ValueError, match="longer than 10"):
        codec.named_value_int_frame(0, 1, 1, "ABCDEFGHIJK", 1)      # common.xml: name char[10]
    for bad in (-1, 2 ** 24):
        with pytest.raises(ValueError, match="outside"):
            codec.bus_seq_frame(bad, 0, 1)
