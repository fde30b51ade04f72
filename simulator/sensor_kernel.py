"""The per-exchange arithmetic of the fleet's raw sensors in one compiled call (numba).

Models and meaning: ``simulator/sensors.py`` (module doc); this module only computes, for every
vehicle, in the float operation order of the numpy formulation written there (no fastmath, no
fused multiply-add), so every output is bit for bit the same:

  * the specific force in FRD, F R_wb^T ((v_k - v_{k-1}) / T - g_w), from the quaternion
    through the rotation matrix of ``contracts.rotation.quat_to_rotmat``;
  * accelerometer and gyro: true + bias + white noise, then the Gauss-Markov bias step;
  * (when due) the magnetometer: F R_wb^T F m_ned, measured the same way;
  * (when due) GPS: the drift step, the noisy NED position and velocity, and the fix as
    integers (lat, lon [degE7], alt [mm AMSL], vn ve vd [cm/s]) by ``contracts.geodesy.geodetic``.

The normal draws come in from numpy's generator (the caller draws them, in the documented count
and order); the barometer stays in numpy (its ISA power law is ``**``, whose libm / SIMD result
the compiled code is not guaranteed to reproduce). The same source runs uncompiled
(NUMBA_DISABLE_JIT=1).

Parameter vector ``params`` (float64), by the P_* indices below.
State ``state`` (N, 15) float64: accel bias, gyro bias, mag bias (FRD), the last velocity (W),
the GPS drift (NED), by the S_* column offsets.
"""
from __future__ import annotations

import numba
import numpy as np

# params
P_PERIOD_S = 0
P_G_W = 1                      # 3: gravity in W [m/s^2]
P_ACCEL = 4                    # 3 each: phi, q, white of the Gauss-Markov triads
P_GYRO = 7
P_MAG = 10
P_FIELD_W = 13                 # 3: the earth field in W [G]
P_GPS_PHI = 16
P_GPS_DRIFT_Q = 17             # 3 [m]
P_GPS_WHITE = 20               # 3 [m]
P_GPS_VEL_STD = 23             # [m/s]
P_LAT0_DEG = 24
P_LON0_DEG = 25
P_ALT0_M = 26
P_EARTH_RADIUS_M = 27
P_EAST_RADIUS_M = 28           # R cos(lat0)
P_RAD_TO_DEG = 29              # 180 / pi (what math.degrees multiplies by)
N_PARAMS = 30
# state columns
S_ACCEL_BIAS, S_GYRO_BIAS, S_MAG_BIAS, S_PREV_VEL_W, S_GPS_DRIFT_NED = 0, 3, 6, 9, 12
N_STATE = 15
# out columns: the true specific force, accelerometer, gyro, magnetometer (all FRD)
O_FORCE, O_ACCEL, O_GYRO, O_MAG = 0, 3, 6, 9
N_OUT = 12
# GPS integer columns: lat, lon [degE7], alt [mm], vn ve vd [cm/s]
N_GPS_INTS = 6


@numba.njit(cache=True)
def _flip(x0, x1, x2, k):
    """Component k of (x0, x1, x2) @ F, F = diag(1, -1, -1), as the matrix product sums it
    (exact: each sum is one term plus signed zeros, whose sign does not depend on the order)."""
    if k == 0:
        return (x0 * 1.0 + x1 * 0.0) + x2 * 0.0
    if k == 1:
        return (x0 * 0.0 + x1 * -1.0) + x2 * 0.0
    return (x0 * 0.0 + x1 * 0.0) + x2 * -1.0


@numba.njit(cache=True)
def _rotmat(q, r):
    """``contracts.rotation.quat_to_rotmat`` of one quaternion (w, x, y, z) into r (3, 3)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    r[0, 0] = 1 - 2 * (y * y + z * z)
    r[0, 1] = 2 * (x * y - w * z)
    r[0, 2] = 2 * (x * z + w * y)
    r[1, 0] = 2 * (x * y + w * z)
    r[1, 1] = 1 - 2 * (x * x + z * z)
    r[1, 2] = 2 * (y * z - w * x)
    r[2, 0] = 2 * (x * z - w * y)
    r[2, 1] = 2 * (y * z + w * x)
    r[2, 2] = 1 - 2 * (x * x + y * y)


@numba.njit(cache=True)
def _rotate_to_body(r, b0, b1, b2, out):
    """out = R^T b summed as numpy's einsum("nji,nj->ni") sums it (from 0, j = 0, 1, 2)."""
    for i in range(3):
        out[i] = ((0.0 + r[0, i] * b0) + r[1, i] * b1) + r[2, i] * b2


@numba.njit(cache=True)
def _measure(true, params, p, state, i, s, white_n, bias_n, out, i_out, o):
    """out[i_out, o:o+3] = true + bias + white n_w; bias <- phi bias + q n_b (sensors._GaussMarkov)."""
    phi, q, white = params[p], params[p + 1], params[p + 2]
    for k in range(3):
        b = state[i, s + k]
        out[i_out, o + k] = (true[k] + b) + white * white_n[k]
        state[i, s + k] = phi * b + q * bias_n[k]


@numba.njit(cache=True)
def sample_sensors(quat_wb, vel_w_mps, omega_flu_rps, pos_w_m, has_prev, params, state, d_imu, mag_due, d_mag,
                   mag_held, gps_due, d_gps, flags, out, fields_updated, gps_ints):
    """One exchange of the fleet's accelerometers, gyros and (when due) magnetometers and GPS.

    quat_wb (N, 4), vel_w_mps, omega_flu_rps, pos_w_m (N, 3): the true state at t_k; has_prev:
    False at the first sample (acceleration 0); d_imu (N, 12), d_mag (N, 6), d_gps (N, 9): the
    normal draws (columns as ``simulator/sensors.py`` slices them); mag_held (N, 3): the last
    magnetometer sample, copied to O_MAG when none is due; out (N, N_OUT) and fields_updated (N,)
    (= flags): written; gps_ints (N, 6): written when ``gps_due``. ``state`` advances in place."""
    r = np.empty((3, 3))
    v = np.empty(3)
    m = np.empty(3)
    period = params[P_PERIOD_S]
    g0, g1, g2 = params[P_G_W], params[P_G_W + 1], params[P_G_W + 2]
    for i in range(quat_wb.shape[0]):
        _rotmat(quat_wb[i], r)
        if has_prev:
            a0 = (vel_w_mps[i, 0] - state[i, S_PREV_VEL_W]) / period
            a1 = (vel_w_mps[i, 1] - state[i, S_PREV_VEL_W + 1]) / period
            a2 = (vel_w_mps[i, 2] - state[i, S_PREV_VEL_W + 2]) / period
        else:
            a0 = a1 = a2 = 0.0
        for k in range(3):
            state[i, S_PREV_VEL_W + k] = vel_w_mps[i, k]
        _rotate_to_body(r, a0 - g0, a1 - g1, a2 - g2, v)        # f_flu
        for k in range(3):
            out[i, O_FORCE + k] = _flip(v[0], v[1], v[2], k)
        _measure(out[i, O_FORCE:O_FORCE + 3], params, P_ACCEL, state, i, S_ACCEL_BIAS, d_imu[i, 0:3], d_imu[i, 6:9],
                 out, i, O_ACCEL)
        w0, w1, w2 = omega_flu_rps[i, 0], omega_flu_rps[i, 1], omega_flu_rps[i, 2]
        for k in range(3):
            v[k] = _flip(w0, w1, w2, k)
        _measure(v, params, P_GYRO, state, i, S_GYRO_BIAS, d_imu[i, 3:6], d_imu[i, 9:12], out, i, O_GYRO)
        if mag_due:
            _rotate_to_body(r, params[P_FIELD_W], params[P_FIELD_W + 1], params[P_FIELD_W + 2], m)   # m_flu
            for k in range(3):
                v[k] = _flip(m[0], m[1], m[2], k)
            _measure(v, params, P_MAG, state, i, S_MAG_BIAS, d_mag[i, 0:3], d_mag[i, 3:6], out, i, O_MAG)
        else:
            for k in range(3):
                out[i, O_MAG + k] = mag_held[i, k]
        fields_updated[i] = flags
        if gps_due:
            _gps_fix(i, pos_w_m, vel_w_mps, params, state, d_gps[i], gps_ints)


@numba.njit(cache=True)
def _gps_fix(i, pos_w_m, vel_w_mps, params, state, d, gps_ints):
    """Vehicle i's GPS fix (drift step, noisy NED position and velocity, geodetic integers)."""
    phi = params[P_GPS_PHI]
    p0, p1, p2 = pos_w_m[i, 0], pos_w_m[i, 1], pos_w_m[i, 2]
    u0, u1, u2 = vel_w_mps[i, 0], vel_w_mps[i, 1], vel_w_mps[i, 2]
    pos_ned = np.empty(3)
    for k in range(3):
        drift = phi * state[i, S_GPS_DRIFT_NED + k] + params[P_GPS_DRIFT_Q + k] * d[6 + k]
        state[i, S_GPS_DRIFT_NED + k] = drift
        err = params[P_GPS_WHITE + k] * d[k] + drift
        pos_ned[k] = _flip(p0, p1, p2, k) + err
        vel_ned = _flip(u0, u1, u2, k) + params[P_GPS_VEL_STD] * d[3 + k]
        gps_ints[i, 3 + k] = np.int64(np.rint(100.0 * vel_ned))
    lat, lon, alt = geodetic_ints(params, pos_ned[0], -pos_ned[1], -pos_ned[2])
    gps_ints[i, 0] = lat
    gps_ints[i, 1] = lon
    gps_ints[i, 2] = alt


@numba.njit(cache=True)
def geodetic_ints(params, x_m, y_m, z_m):
    """``contracts.geodesy.geodetic`` of the W position (x, y, z) [m]: (lat, lon [degE7], alt [mm])."""
    lat = params[P_LAT0_DEG] + (x_m / params[P_EARTH_RADIUS_M]) * params[P_RAD_TO_DEG]
    lon = params[P_LON0_DEG] + (-y_m / params[P_EAST_RADIUS_M]) * params[P_RAD_TO_DEG]
    return (np.int64(np.rint(lat * 1e7)), np.int64(np.rint(lon * 1e7)),
            np.int64(np.rint((params[P_ALT0_M] + z_m) * 1000)))
