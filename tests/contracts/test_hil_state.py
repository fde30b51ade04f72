"""HIL_STATE_QUATERNION of the raw feed: pymavlink (an independent implementation of common.xml)
reads the fields as hand-computed here from the true state (frames, units, rounding), and the
autopilot's decoder reads back what pymavlink reads."""
from __future__ import annotations

import numpy as np
from pymavlink.dialects.v20 import common as mav

from contracts.fleet_state import FleetState
from contracts.geodesy import GeoHome, geo_to_w
from contracts.hil_state import (HIL_STATE_QUATERNION_LEN, MSG_HIL_STATE_QUATERNION, decode_hil_state,
                                 hil_state_payloads)
from contracts.mavlink_frame import FrameParser, encode_frame
from contracts.rotation import euler_to_quat, quat_to_rotmat

HOME = GeoHome()


def _state() -> FleetState:
    rng = np.random.default_rng(3)
    euler = rng.uniform(-1.0, 1.0, (2, 3))
    return FleetState(time_us=7_654_000, pos_w_m=np.array([[12.3456, -7.891, 3.25], [-150.0, 220.5, 40.0]]),
                      vel_w_mps=np.array([[1.234, -0.567, 0.891], [-3.0, 2.5, -400.0]]), euler_rad=euler,
                      quat_wb=euler_to_quat(euler), omega_b_rps=rng.normal(0, 1, (2, 3)),
                      euler_rate_rps=np.zeros((2, 3)), on_ground=np.zeros(2, dtype=bool))


def test_the_layout_is_common_xml():
    assert mav.MAVLink_hil_state_quaternion_message.id == MSG_HIL_STATE_QUATERNION
    assert HIL_STATE_QUATERNION_LEN == 64      # 8 + 4*4 + 3*4 + 3*4 + 3*2 + 2*2 + 3*2


def test_hil_state_quaternion_reads_in_pymavlink_as_the_true_state():
    st = _state()
    force_frd = np.array([[0.5, -1.0, -9.80665], [400.0, 0.0, -2.0]])
    payloads = hil_state_payloads(st, force_frd, HOME)
    f32 = lambda v: float(np.float32(v))  # noqa: E731
    for i, p in enumerate(payloads):
        m = mav.MAVLink(None).parse_buffer(encode_frame(MSG_HIL_STATE_QUATERNION, p, 5, i + 1, 25))[0]
        assert m.get_type() == "HIL_STATE_QUATERNION" and m.time_usec == 7_654_000
        # W x North y West z Up -> NED (x, -y, -z); FLU -> FRD likewise; q -> (w, x, -y, -z)
        q = st.quat_wb[i]
        assert list(m.attitude_quaternion) == [f32(q[0]), f32(q[1]), f32(-q[2]), f32(-q[3])]
        w = st.omega_b_rps[i]
        assert (m.rollspeed, m.pitchspeed, m.yawspeed) == (f32(w[0]), f32(-w[1]), f32(-w[2]))
        v = st.vel_w_mps[i]
        want_v = [max(-32768, min(32767, round(100 * c))) for c in (v[0], -v[1], -v[2])]
        assert [m.vx, m.vy, m.vz] == want_v
        assert (m.ind_airspeed, m.true_airspeed) == (0, 0)
        want_a = [max(-32768, min(32767, round(1000 * c / 9.80665))) for c in force_frd[i]]
        assert [m.xacc, m.yacc, m.zacc] == want_a
        # latitude / longitude back to W through the repo's one flat-earth rule, to the degE7 rounding
        x, y = geo_to_w(HOME, m.lat * 1e-7, m.lon * 1e-7)
        assert abs(x - st.pos_w_m[i, 0]) < 0.012 and abs(y - st.pos_w_m[i, 1]) < 0.012
        assert m.alt == round((HOME.alt_m + st.pos_w_m[i, 2]) * 1000)
        # the physics of the quaternion: a body vector b (FLU) seen in W and flipped to NED equals
        # b flipped to FRD and rotated by the wire's FRD -> NED quaternion
        F = np.diag([1.0, -1.0, -1.0])
        b = np.array([0.3, -1.2, 2.0])
        qn = np.array(m.attitude_quaternion, dtype=float)
        np.testing.assert_allclose(quat_to_rotmat(qn / np.linalg.norm(qn)) @ (F @ b), F @ quat_to_rotmat(q) @ b,
                                   atol=1e-6)
        (frame,) = FrameParser().feed(encode_frame(MSG_HIL_STATE_QUATERNION, p, 0, 1, 25))
        back = decode_hil_state(frame.payload)
        assert back.quat_ned_frd == tuple(m.attitude_quaternion)
        assert back.omega_frd_rps == (m.rollspeed, m.pitchspeed, m.yawspeed)
        assert (back.lat_e7, back.lon_e7, back.alt_mm) == (m.lat, m.lon, m.alt)
        assert back.vel_ned_cmps == (m.vx, m.vy, m.vz) and back.specific_force_frd_mg == (m.xacc, m.yacc, m.zacc)
    assert want_v == [-300, -250, 32767] and want_a[0] == 32767   # the second vehicle: clipped to int16
