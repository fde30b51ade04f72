"""The raw feed's tick bundles of a whole fleet in one compiled call (numba; byte-level kernel).

Layouts and meaning: ``contracts/hil_state.py`` (HIL_STATE_QUATERNION), ``contracts/sensor_codec.py``
(HIL_SENSOR, HIL_GPS), ``contracts/raw_bundle.py`` (the frame order). This module lays bytes
out: per vehicle the payloads HIL_STATE_QUATERNION, [HIL_GPS], [DEBUG_FLOAT_ARRAY "BUS_SEQ"],
[BATTERY_STATUS], HIL_SENSOR, kept in ``payloads`` (slot by slot, length 0 = absent) for a
resend, then each framed as MAVLink 2 (zero-truncated payload, X.25 CRC with CRC_EXTRA; the
frames of ``simulator.bundle_kernel._put_frame``). The HIL_GPS, BUS_SEQ and BATTERY_STATUS payloads come in
packed (they are rare or shared by the fleet); HIL_STATE_QUATERNION and HIL_SENSOR are packed
here, with the roundings of the struct packers: float32 by round to nearest, integers by
round-half-even (``np.rint``, as Python's ``round``), clipped where the contract clips.
The same source runs uncompiled (NUMBA_DISABLE_JIT=1).
"""
from __future__ import annotations

import numba
import numpy as np

from simulator.bundle_kernel import FRAME_OVERHEAD, _put_frame, _put_int
from simulator.sensor_kernel import geodetic_ints

# payload slots of a bundle, in wire order
SLOT_STATE, SLOT_GPS, SLOT_RELAY, SLOT_BATTERY, SLOT_SENSOR = range(5)
N_SLOTS = 5
MAX_PAYLOAD = 255
HIL_STATE_LEN, HIL_SENSOR_LEN = 64, 65
_INT16_MIN, _INT16_MAX = -32768.0, 32767.0


@numba.njit(cache=True)
def _put_f32(buf, o, x, f32, f32_u8):
    """x rounded to float32, little-endian, at buf[o:o+4] (f32: a 1-float scratch, f32_u8 its bytes)."""
    f32[0] = x
    for k in range(4):
        buf[o + k] = f32_u8[k]


@numba.njit(cache=True)
def _put_i16_clipped(buf, o, x):
    v = np.rint(x)
    v = min(max(v, _INT16_MIN), _INT16_MAX)
    _put_int(buf, o, np.int64(v), 2)


@numba.njit(cache=True)
def frame_vehicle(payloads, plens, i, msg_ids, crc_extras, seqs, sysid, compid, out_row):
    """Vehicle i's stored payloads framed into out_row under its next sequence numbers (seqs[i]
    advanced); returns the bundle's length."""
    seq = seqs[i]
    o = 0
    for s in range(N_SLOTS):
        if plens[i, s] > 0:
            o = _put_frame(out_row, o, msg_ids[s], crc_extras[s], payloads[i, s], plens[i, s], seq, sysid, compid)
            seq += 1
    seqs[i] = seq & 0xFF
    return o


@numba.njit(cache=True)
def encode_raw_bundles(time_us, quat_wb, omega_flu_rps, vel_w_mps, pos_w_m, force_frd_mps2, geo_params,
                       int_scales, accel, gyro, mag, pressure_hpa, pressure_alt_m, temperature_degc,
                       fields_updated, gps_u8, has_gps, relay_u8, battery_u8, msg_ids, crc_extras, seqs,
                       first_sysid, compid, payloads, plens, out, lens):
    """Every vehicle's raw bundle of one exchange into out[i, :lens[i]].

    quat_wb (N, 4), omega_flu_rps, vel_w_mps, pos_w_m, force_frd_mps2 (N, 3): the truth and its
    specific force (HIL_STATE_QUATERNION); geo_params: ``sensor_kernel``'s parameter vector (its
    geodetic entries); int_scales (6,): vx vy vz and xacc yacc zacc scales; accel .. fields_updated:
    the ImuSample's arrays (HIL_SENSOR); gps_u8 (N, 39) with has_gps (N,) 0/1; relay_u8: the
    BUS_SEQ payload or empty; battery_u8 (N, 54) or (0, 54); seqs advanced in place."""
    f32 = np.zeros(1, dtype=np.float32)
    f32_u8 = f32.view(np.uint8)
    has_relay = relay_u8.shape[0] > 0
    has_battery = battery_u8.shape[0] > 0
    for i in range(quat_wb.shape[0]):
        # HIL_STATE_QUATERNION: time_usec, q (w, x, -y, -z), F omega, lat lon alt, F vel [cm/s], 0 0, force [mG]
        p = payloads[i, SLOT_STATE]
        _put_int(p, 0, time_us, 8)
        _put_f32(p, 8, quat_wb[i, 0] * 1.0, f32, f32_u8)
        _put_f32(p, 12, quat_wb[i, 1] * 1.0, f32, f32_u8)
        _put_f32(p, 16, quat_wb[i, 2] * -1.0, f32, f32_u8)
        _put_f32(p, 20, quat_wb[i, 3] * -1.0, f32, f32_u8)
        _put_f32(p, 24, omega_flu_rps[i, 0] * 1.0, f32, f32_u8)
        _put_f32(p, 28, omega_flu_rps[i, 1] * -1.0, f32, f32_u8)
        _put_f32(p, 32, omega_flu_rps[i, 2] * -1.0, f32, f32_u8)
        lat, lon, alt = geodetic_ints(geo_params, pos_w_m[i, 0], pos_w_m[i, 1], pos_w_m[i, 2])
        _put_int(p, 36, lat, 4)
        _put_int(p, 40, lon, 4)
        _put_int(p, 44, alt, 4)
        for k in range(3):
            _put_i16_clipped(p, 48 + 2 * k, vel_w_mps[i, k] * int_scales[k])
        _put_int(p, 54, 0, 4)
        for k in range(3):
            _put_i16_clipped(p, 58 + 2 * k, force_frd_mps2[i, k] * int_scales[3 + k])
        plens[i, SLOT_STATE] = HIL_STATE_LEN
        # [HIL_GPS], [BUS_SEQ], [BATTERY_STATUS]: packed by the caller
        plens[i, SLOT_GPS] = 0
        if has_gps[i]:
            for k in range(gps_u8.shape[1]):
                payloads[i, SLOT_GPS, k] = gps_u8[i, k]
            plens[i, SLOT_GPS] = gps_u8.shape[1]
        plens[i, SLOT_RELAY] = 0
        if has_relay:
            for k in range(relay_u8.shape[0]):
                payloads[i, SLOT_RELAY, k] = relay_u8[k]
            plens[i, SLOT_RELAY] = relay_u8.shape[0]
        plens[i, SLOT_BATTERY] = 0
        if has_battery:
            for k in range(battery_u8.shape[1]):
                payloads[i, SLOT_BATTERY, k] = battery_u8[i, k]
            plens[i, SLOT_BATTERY] = battery_u8.shape[1]
        # HIL_SENSOR: time_usec, accel gyro mag, abs_pressure, diff_pressure 0, pressure_alt, temperature,
        # fields_updated, id 0
        p = payloads[i, SLOT_SENSOR]
        _put_int(p, 0, time_us, 8)
        for k in range(3):
            _put_f32(p, 8 + 4 * k, accel[i, k], f32, f32_u8)
            _put_f32(p, 20 + 4 * k, gyro[i, k], f32, f32_u8)
            _put_f32(p, 32 + 4 * k, mag[i, k], f32, f32_u8)
        _put_f32(p, 44, pressure_hpa[i], f32, f32_u8)
        _put_f32(p, 48, 0.0, f32, f32_u8)
        _put_f32(p, 52, pressure_alt_m[i], f32, f32_u8)
        _put_f32(p, 56, temperature_degc[i], f32, f32_u8)
        _put_int(p, 60, np.int64(fields_updated[i]), 4)
        p[64] = 0
        plens[i, SLOT_SENSOR] = HIL_SENSOR_LEN
        lens[i] = frame_vehicle(payloads, plens, i, msg_ids, crc_extras, seqs, first_sysid + i, compid, out[i])
