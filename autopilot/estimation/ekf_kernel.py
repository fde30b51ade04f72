"""The error-state EKF as plain functions over flat float64/int64 arrays, compiled by numba.

One call of ``ekf_step`` per lockstep exchange: push the new IMU sample, advance the delayed
fusion horizon through the buffered IMU samples whose time has come, fuse the buffered GPS,
barometer and magnetometer measurements whose time of validity the horizon has reached, and
bring the output state (what the attitude loop flies on) to the newest IMU sample. The maths is
derived in docs/estimator.md.

Every function here is plain Python decorated with ``_jit``; ``python_kernel()`` returns
``ekf_step`` with every helper's uncompiled source, so that the compiled and the interpreted
filter can be run on the same inputs (tests/estimation/test_compiled_equals_python.py holds
them to the same bits). No fastmath (no reassociation, no FMA contraction); the transcendental
functions are ``math`` ones (sqrt, sin, cos, atan2, floor), which numba maps to the same libm
as CPython.

Only ``math`` and numba are imported, so numba's file cache (``cache=True``) depends on this
file alone. The array layouts below are shared with autopilot/estimation/error_state_ekf.py,
which builds the arrays, flattens the parameters into ``prm`` and reads the results.

Arrays (all C-contiguous, allocated once by the caller):
  sf   float64[SF_SIZE]          nominal states (horizon, output), times, test ratios, accumulators
  si   int64[SI_SIZE]            ring indices, counters, flags
  P    float64[15, 15]           error-state covariance at the fusion horizon
  work float64[WORK_ROWS, 15]    scratch (F P, Jacobian blocks, H, P Hᵀ, K)
  imu  float64[IMU_CAP, IMU_W]   ring of IMU samples not yet consumed by the horizon
  gps  float64[GPS_CAP, GPS_W]   ring of GPS samples waiting for the horizon
  baro float64[BARO_CAP, 2]      ring of averaged baro heights waiting for the horizon
  mag  float64[MAG_CAP, 5]       ring of averaged magnetometer vectors waiting for the horizon
  prm  float64[PR_SIZE]          parameters
  inp  float64[IN_SIZE]          this exchange's inputs
"""
from __future__ import annotations

import math

import numba

_jit = numba.njit(cache=True, fastmath=False, error_model="python", boundscheck=False)

# ---------------------------------------------------------------------------------------------
# Nominal state block (16): position NED [m], velocity NED [m/s], quaternion FRD->NED (w,x,y,z),
# gyro bias FRD [rad/s], accelerometer bias FRD [m/s^2]
# Error state (15): dp (0..2), dv (3..5), dtheta body FRD (6..8), dbg (9..11), dba (12..14)
# ---------------------------------------------------------------------------------------------
X_P = 0
X_V = 3
X_Q = 6
X_BG = 10
X_BA = 13
X_SIZE = 16
E_P = 0
E_V = 3
E_TH = 6
E_BG = 9
E_BA = 12
N_ERR = 15

# sf layout
S_H = 0                  # 16: nominal state at the fusion horizon
S_O = S_H + X_SIZE       # 16: output state at the newest IMU sample
S_T_NOW = S_O + X_SIZE   # time of the newest IMU sample [s]
S_T_HORIZON = S_T_NOW + 1  # time of the horizon state [s]
S_T_POS_FUSED = S_T_HORIZON + 1   # horizon time of the last fused GPS horizontal position
S_T_VEL_FUSED = S_T_POS_FUSED + 1
S_T_HGT_FUSED = S_T_VEL_FUSED + 1
S_T_MAG_FUSED = S_T_HGT_FUSED + 1
S_T_POS_PASS = S_T_MAG_FUSED + 1  # horizon time a GPS position last passed its gate (or was reset)
S_T_VEL_PASS = S_T_POS_PASS + 1
S_T_MAG_PASS = S_T_VEL_PASS + 1
S_TR_VEL_H = S_T_MAG_PASS + 1     # test ratios, innovation^2 / (gate^2 * innovation variance)
S_TR_VEL_V = S_TR_VEL_H + 1
S_TR_POS_H = S_TR_VEL_V + 1
S_TR_HGT = S_TR_POS_H + 1
S_TR_MAG = S_TR_HGT + 1
S_INNOV_VEL = S_TR_MAG + 1        # 3: GPS velocity innovations NED [m/s]
S_INNOV_POS = S_INNOV_VEL + 3     # 2: GPS horizontal position innovations N, E [m]
S_INNOV_HGT = S_INNOV_POS + 2     # baro height innovation [m]
S_INNOV_HDG = S_INNOV_HGT + 1     # heading of the magnetometer against the estimate [rad]
S_INNOV_MAG = S_INNOV_HDG + 1     # 3: magnetometer innovations FRD [gauss]
S_IVAR_VEL = S_INNOV_MAG + 3      # 3: innovation variances
S_IVAR_POS = S_IVAR_VEL + 3       # 2
S_IVAR_HGT = S_IVAR_POS + 2
S_IVAR_MAG = S_IVAR_HGT + 1       # 3
S_BARO_SUM = S_IVAR_MAG + 3       # baro averaging: sum of heights [m], sum of times [s]
S_BARO_TSUM = S_BARO_SUM + 1
S_BARO_T0 = S_BARO_TSUM + 1       # time of the first sample of the running average
S_MAG_SUM = S_BARO_T0 + 1         # 3: magnetometer averaging [gauss]
S_MAG_TSUM = S_MAG_SUM + 3
S_MAG_T0 = S_MAG_TSUM + 1
SF_SIZE = S_MAG_T0 + 1

# si layout
I_IMU_HEAD = 0
I_IMU_COUNT = 1
I_GPS_HEAD = 2
I_GPS_COUNT = 3
I_BARO_HEAD = 4
I_BARO_COUNT = 5
I_MAG_HEAD = 6
I_MAG_COUNT = 7
I_BARO_N = 8             # samples in the running baro average
I_MAG_N = 9
I_N_POS_FUSED = 10
I_N_POS_REJECTED = 11
I_N_VEL_FUSED = 12
I_N_VEL_REJECTED = 13
I_N_HGT_FUSED = 14
I_N_HGT_REJECTED = 15
I_N_MAG_FUSED = 16
I_N_MAG_REJECTED = 17
I_N_POS_RESETS = 18
I_N_VEL_RESETS = 19
I_N_YAW_RESETS = 20
I_N_REPLAYS = 21         # output predictor rebuilt from the horizon (after a correction)
I_N_DROPPED = 22         # samples dropped by a full ring
I_INNOV_FAIL = 23        # PX4 innovation_fault_status bits of the latest checks
I_FAULT = 24             # PX4 fault_status bits (numerical errors), sticky
I_SOLUTION = 25          # MAVLink ESTIMATOR_STATUS_FLAGS
I_N_HORIZON = 26         # IMU samples consumed by the horizon
I_N_STALE = 27           # measurements valid before the horizon's previous sample: dropped
SI_SIZE = 28

# innovation_fault_status bits (PX4 ecl common.h)
REJECT_HOR_VEL = 1 << 0
REJECT_VER_VEL = 1 << 1
REJECT_HOR_POS = 1 << 2
REJECT_VER_POS = 1 << 3
REJECT_MAG = (1 << 4) | (1 << 5) | (1 << 6)   # reject_mag_x, _y, _z
REJECT_YAW = 1 << 7
# fault_status bits (PX4 ecl common.h)
BAD_MAG_X = 1 << 0      # bad_mag_x; << 1, << 2: y, z
BAD_VEL_N = 1 << 9
BAD_POS_N = 1 << 12
BAD_POS_D = 1 << 14
# MAVLink ESTIMATOR_STATUS_FLAGS
EST_ATTITUDE = 1
EST_VELOCITY_HORIZ = 2
EST_VELOCITY_VERT = 4
EST_POS_HORIZ_REL = 8
EST_POS_HORIZ_ABS = 16
EST_POS_VERT_ABS = 32
EST_PRED_POS_HORIZ_REL = 256
EST_PRED_POS_HORIZ_ABS = 512
EST_GPS_GLITCH = 1024

# rings
IMU_CAP = 256
IMU_W = 8                # t [s] (end of the sample interval), dt [s], gyro FRD (3) [rad/s], accel FRD (3) [m/s^2]
GPS_CAP = 16
GPS_W = 10               # t_valid [s], pos NED (3) [m], vel NED (3) [m/s], eph [m], epv [m], sacc [m/s]
BARO_CAP = 32
BARO_W = 3               # t_valid [s], height above origin [m], samples averaged
MAG_CAP = 32
MAG_W = 5                # t_valid [s], field FRD (3) [gauss], samples averaged

# work rows
W_M = 0                  # 15 rows: F P
W_A = 15                 # A = -R [f]x dt in [0:9]
W_B = 16                 # B = -R dt in [0:9]
W_C = 17                 # C = Exp(w dt)^T in [0:9]
W_H = 18                 # measurement row
W_PH = 19                # P H^T
W_K = 20                 # Kalman gain
WORK_ROWS = 21

# prm layout
PR_GRAVITY = 0               # [m/s^2]
PR_GYRO_NOISE = 1            # gyro noise density [rad/s/sqrt(Hz)]
PR_ACC_NOISE = 2             # accel noise density [m/s^2/sqrt(Hz)]
PR_GYRO_BIAS_RW = 3          # gyro bias random walk [rad/s^2/sqrt(Hz)]
PR_ACC_BIAS_RW = 4           # accel bias random walk [m/s^3/sqrt(Hz)]
PR_GPS_DELAY = 5             # [s]
PR_BARO_DELAY = 6
PR_MAG_DELAY = 7
PR_HORIZON_DELAY = 8         # max of the three [s]
PR_GPS_POS_NOISE_MIN = 9     # floor on the reported eph [m]
PR_GPS_VEL_NOISE_MIN = 10    # floor on the reported sacc [m/s]
PR_BARO_NOISE = 11           # per-sample baro height noise [m]
PR_MAG_NOISE = 12            # per-sample magnetometer noise per axis [gauss]
PR_MAG_DECL = 13             # magnetic declination [rad], east of true north positive
PR_GPS_P_GATE = 14           # [SD]
PR_GPS_V_GATE = 15
PR_BARO_GATE = 16
PR_MAG_GATE = 17             # [SD]
PR_RESET_TIMEOUT = 18        # GPS rejected this long -> reset position / velocity to GPS [s]
PR_YAW_RESET_TIMEOUT = 19    # magnetometer rejected this long -> reset yaw to its heading [s]
PR_AIDING_TIMEOUT = 20       # a source counts as aiding if fused within this time [s]
PR_MIN_OBS_DT = 21           # baro and magnetometer are averaged over this interval [s]
PR_ATT_GOOD_VAR = 22         # attitude error variance below which ATTITUDE is reported [rad^2]
PR_VAR_MIN = 23              # floor on every error-state variance
PR_MAG_NOISE_MIN = 24        # floor on the averaged magnetometer noise per axis [gauss]
PR_EARTH_FIELD = 25          # 3: earth field at home NED [gauss]
PR_SIZE = 28

# inp layout
IN_T = 0                 # time of the IMU sample [s]
IN_DT = 1                # its interval [s]
IN_GYRO = 2              # 3: FRD [rad/s]
IN_ACC = 5               # 3: specific force FRD [m/s^2]
IN_GPS_NEW = 8           # 1.0: a GPS sample arrived this exchange
IN_GPS_POS = 9           # 3: NED [m] relative to the origin
IN_GPS_VEL = 12          # 3: NED [m/s]
IN_GPS_EPH = 15          # [m]
IN_GPS_EPV = 16          # [m]
IN_GPS_SACC = 17         # [m/s]
IN_BARO_NEW = 18
IN_BARO_HGT = 19         # height above the origin [m] (up)
IN_MAG_NEW = 20
IN_MAG = 21              # 3: FRD [gauss]
IN_SIZE = 24

# ekf_step return bits
RET_HORIZON_ADVANCED = 1
RET_CORRECTED = 2        # a fusion or reset changed the horizon state: output replayed

_TWO_PI = 2.0 * math.pi


# ---------------------------------------------------------------------------------------------
# small maths
# ---------------------------------------------------------------------------------------------
@_jit
def wrap_pi(a):
    """a wrapped into [-pi, pi)."""
    return a - _TWO_PI * math.floor((a + math.pi) / _TWO_PI)


@_jit
def rot_of_quat(q0, q1, q2, q3):
    """Rotation matrix (row-major 9-tuple) of the unit quaternion (w, x, y, z), body -> world."""
    return (1.0 - 2.0 * (q2 * q2 + q3 * q3), 2.0 * (q1 * q2 - q0 * q3), 2.0 * (q1 * q3 + q0 * q2),
            2.0 * (q1 * q2 + q0 * q3), 1.0 - 2.0 * (q1 * q1 + q3 * q3), 2.0 * (q2 * q3 - q0 * q1),
            2.0 * (q1 * q3 - q0 * q2), 2.0 * (q2 * q3 + q0 * q1), 1.0 - 2.0 * (q1 * q1 + q2 * q2))


@_jit
def quat_exp(rx, ry, rz):
    """Unit quaternion of the rotation vector (rx, ry, rz) [rad]."""
    a = math.sqrt(rx * rx + ry * ry + rz * rz)
    if a < 1e-9:
        # second-order series: cos(a/2) ~ 1 - a^2/8, sin(a/2)/a ~ 1/2 - a^2/48
        return 1.0 - a * a / 8.0, rx * (0.5 - a * a / 48.0), ry * (0.5 - a * a / 48.0), rz * (0.5 - a * a / 48.0)
    s = math.sin(0.5 * a) / a
    return math.cos(0.5 * a), rx * s, ry * s, rz * s


@_jit
def quat_mul(a0, a1, a2, a3, b0, b1, b2, b3):
    """Hamilton product a (x) b."""
    return (a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3,
            a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2,
            a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1,
            a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0)


@_jit
def store_unit_quat(x, o, q0, q1, q2, q3):
    """Normalise (w >= 0) and store at x[o:o+4]."""
    n = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    if q0 < 0.0:
        n = -n
    x[o] = q0 / n
    x[o + 1] = q1 / n
    x[o + 2] = q2 / n
    x[o + 3] = q3 / n


# ---------------------------------------------------------------------------------------------
# prediction
# ---------------------------------------------------------------------------------------------
@_jit
def predict_nominal(x, o, dt, gx, gy, gz, ax, ay, az, g):
    """Nominal state x[o:o+16] over one IMU interval dt: p += v dt + a dt^2/2, v += a dt with
    a = R_mid (f - ba) + g e_down, q = q (x) Exp((w - bg) dt). The sample is the interval's mean
    rate and specific force; R_mid = R Exp((w - bg) dt / 2), the attitude at mid-interval, to
    first order: R (f + (w dt / 2) x f)."""
    wx = gx - x[o + X_BG]
    wy = gy - x[o + X_BG + 1]
    wz = gz - x[o + X_BG + 2]
    bx = ax - x[o + X_BA]
    by = ay - x[o + X_BA + 1]
    bz = az - x[o + X_BA + 2]
    hx = 0.5 * wx * dt
    hy = 0.5 * wy * dt
    hz = 0.5 * wz * dt
    fx = bx + (hy * bz - hz * by)
    fy = by + (hz * bx - hx * bz)
    fz = bz + (hx * by - hy * bx)
    q0 = x[o + X_Q]
    q1 = x[o + X_Q + 1]
    q2 = x[o + X_Q + 2]
    q3 = x[o + X_Q + 3]
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rot_of_quat(q0, q1, q2, q3)
    an = r00 * fx + r01 * fy + r02 * fz
    ae = r10 * fx + r11 * fy + r12 * fz
    ad = r20 * fx + r21 * fy + r22 * fz + g
    half_dt2 = 0.5 * dt * dt
    x[o + X_P] += x[o + X_V] * dt + an * half_dt2
    x[o + X_P + 1] += x[o + X_V + 1] * dt + ae * half_dt2
    x[o + X_P + 2] += x[o + X_V + 2] * dt + ad * half_dt2
    x[o + X_V] += an * dt
    x[o + X_V + 1] += ae * dt
    x[o + X_V + 2] += ad * dt
    d0, d1, d2, d3 = quat_exp(wx * dt, wy * dt, wz * dt)
    n0, n1, n2, n3 = quat_mul(q0, q1, q2, q3, d0, d1, d2, d3)
    store_unit_quat(x, o + X_Q, n0, n1, n2, n3)


@_jit
def _apply_f_rows(src, dst, work, dt):
    """dst = F src for the error-state transition F (docs/estimator.md), using its blocks
    A, B, C stored in work."""
    for j in range(N_ERR):
        for i in range(3):
            dst[E_P + i, j] = src[E_P + i, j] + dt * src[E_V + i, j]
            acc = src[E_V + i, j]
            for k in range(3):
                acc += work[W_A, 3 * i + k] * src[E_TH + k, j]
            for k in range(3):
                acc += work[W_B, 3 * i + k] * src[E_BA + k, j]
            dst[E_V + i, j] = acc
            acc = -dt * src[E_BG + i, j]
            for k in range(3):
                acc += work[W_C, 3 * i + k] * src[E_TH + k, j]
            dst[E_TH + i, j] = acc
            dst[E_BG + i, j] = src[E_BG + i, j]
            dst[E_BA + i, j] = src[E_BA + i, j]


@_jit
def predict_covariance(P, work, x, o, dt, gx, gy, gz, ax, ay, az, prm):
    """P = F P F^T + Q over one IMU interval, linearised about the nominal state x[o:o+16]
    before its prediction."""
    wx = (gx - x[o + X_BG]) * dt
    wy = (gy - x[o + X_BG + 1]) * dt
    wz = (gz - x[o + X_BG + 2]) * dt
    fx = ax - x[o + X_BA]
    fy = ay - x[o + X_BA + 1]
    fz = az - x[o + X_BA + 2]
    r = rot_of_quat(x[o + X_Q], x[o + X_Q + 1], x[o + X_Q + 2], x[o + X_Q + 3])
    # A = -R [f]x dt: column k of R [f]x is R (e_k x ... ); [f]x = [[0,-fz,fy],[fz,0,-fx],[-fy,fx,0]]
    for i in range(3):
        ri0 = r[3 * i]
        ri1 = r[3 * i + 1]
        ri2 = r[3 * i + 2]
        work[W_A, 3 * i] = -dt * (ri1 * fz - ri2 * fy)
        work[W_A, 3 * i + 1] = -dt * (ri2 * fx - ri0 * fz)
        work[W_A, 3 * i + 2] = -dt * (ri0 * fy - ri1 * fx)
        work[W_B, 3 * i] = -dt * ri0
        work[W_B, 3 * i + 1] = -dt * ri1
        work[W_B, 3 * i + 2] = -dt * ri2
    d0, d1, d2, d3 = quat_exp(wx, wy, wz)
    c = rot_of_quat(d0, d1, d2, d3)
    for i in range(3):
        for k in range(3):
            work[W_C, 3 * i + k] = c[3 * k + i]  # transpose
    # M = F P ; M <- M^T ; P = F M  (= F P F^T since P is symmetric)
    _apply_f_rows(P, work, work, dt)
    for i in range(N_ERR):
        for j in range(i + 1, N_ERR):
            t = work[W_M + i, j]
            work[W_M + i, j] = work[W_M + j, i]
            work[W_M + j, i] = t
    _apply_f_rows(work, P, work, dt)
    # Q: white accelerometer / gyro noise integrated over dt, bias random walks
    qa = prm[PR_ACC_NOISE] * prm[PR_ACC_NOISE] * dt
    qg = prm[PR_GYRO_NOISE] * prm[PR_GYRO_NOISE] * dt
    qbg = prm[PR_GYRO_BIAS_RW] * prm[PR_GYRO_BIAS_RW] * dt
    qba = prm[PR_ACC_BIAS_RW] * prm[PR_ACC_BIAS_RW] * dt
    for i in range(3):
        P[E_V + i, E_V + i] += qa
        P[E_TH + i, E_TH + i] += qg
        P[E_BG + i, E_BG + i] += qbg
        P[E_BA + i, E_BA + i] += qba
    condition_covariance(P, prm)


@_jit
def condition_covariance(P, prm):
    """Exact symmetry (mean of the two triangles) and a floor on the variances."""
    vmin = prm[PR_VAR_MIN]
    for i in range(N_ERR):
        for j in range(i + 1, N_ERR):
            m = 0.5 * (P[i, j] + P[j, i])
            P[i, j] = m
            P[j, i] = m
        if P[i, i] < vmin:
            P[i, i] = vmin


# ---------------------------------------------------------------------------------------------
# update
# ---------------------------------------------------------------------------------------------
@_jit
def innovation_variance(P, work):
    """H P H^T for the measurement row work[W_H]; leaves P H^T in work[W_PH]."""
    s = 0.0
    for i in range(N_ERR):
        acc = 0.0
        for k in range(N_ERR):
            acc += P[i, k] * work[W_H, k]
        work[W_PH, i] = acc
        s += work[W_H, i] * acc
    return s


@_jit
def inject_error(x, o, work, innov):
    """Nominal state += K innov (the error-state mean), the attitude part as q (x) Exp(dtheta)."""
    for i in range(3):
        x[o + X_P + i] += work[W_K, E_P + i] * innov
        x[o + X_V + i] += work[W_K, E_V + i] * innov
        x[o + X_BG + i] += work[W_K, E_BG + i] * innov
        x[o + X_BA + i] += work[W_K, E_BA + i] * innov
    d0, d1, d2, d3 = quat_exp(work[W_K, E_TH] * innov, work[W_K, E_TH + 1] * innov, work[W_K, E_TH + 2] * innov)
    n0, n1, n2, n3 = quat_mul(x[o + X_Q], x[o + X_Q + 1], x[o + X_Q + 2], x[o + X_Q + 3], d0, d1, d2, d3)
    store_unit_quat(x, o + X_Q, n0, n1, n2, n3)


@_jit
def fuse_scalar(P, work, x, o, innov, r, prm):
    """One scalar measurement with row H = work[W_H], innovation ``innov`` and noise variance
    ``r``: Kalman gain, Joseph-form covariance update in its rank-one expansion
    P - K h^T - h K^T + s K K^T (h = P H^T, s = H P H^T + r), upper triangle mirrored, then the
    error injected into the nominal state. Returns s, or -1.0 (nothing changed) when H P H^T is
    not positive (a covariance that has lost definiteness: a numerical fault)."""
    a = innovation_variance(P, work)
    s = a + r
    if not (a > 0.0):
        return -1.0
    for i in range(N_ERR):
        work[W_K, i] = work[W_PH, i] / s
    for i in range(N_ERR):
        ki = work[W_K, i]
        hi = work[W_PH, i]
        for j in range(i, N_ERR):
            v = P[i, j] - ki * work[W_PH, j] - hi * work[W_K, j] + s * ki * work[W_K, j]
            P[i, j] = v
            P[j, i] = v
    vmin = prm[PR_VAR_MIN]
    for i in range(N_ERR):
        if P[i, i] < vmin:
            P[i, i] = vmin
    inject_error(x, o, work, innov)
    return s


@_jit
def _set_unit_row(work, idx, sign):
    for i in range(N_ERR):
        work[W_H, i] = 0.0
    work[W_H, idx] = sign


@_jit
def _reset_block(P, first, n, var):
    """Forget the correlations of error states first..first+n-1 and give them variance var."""
    for i in range(first, first + n):
        for j in range(N_ERR):
            P[i, j] = 0.0
            P[j, i] = 0.0
        P[i, i] = var


@_jit
def fuse_gps(sf, si, P, work, g, prm):
    """GPS velocity (N, E, D) and horizontal position (N, E) at the horizon, row g of the GPS
    ring: gate per group on the prior (horizontal velocity, vertical velocity, horizontal
    position: the largest axis test ratio), then sequential scalar updates with innovations
    recomputed from the updated state. Returns True if the horizon state changed."""
    o = S_H
    t = sf[S_T_HORIZON]
    changed = False
    sacc = g[9]
    if sacc < prm[PR_GPS_VEL_NOISE_MIN]:
        sacc = prm[PR_GPS_VEL_NOISE_MIN]
    r_vel = sacc * sacc
    eph = g[7]
    if eph < prm[PR_GPS_POS_NOISE_MIN]:
        eph = prm[PR_GPS_POS_NOISE_MIN]
    r_pos = eph * eph
    gate_v2 = prm[PR_GPS_V_GATE] * prm[PR_GPS_V_GATE]
    gate_p2 = prm[PR_GPS_P_GATE] * prm[PR_GPS_P_GATE]
    # ---- velocity
    tr_h = 0.0
    for i in range(3):
        innov = g[4 + i] - sf[o + X_V + i]
        var = P[E_V + i, E_V + i] + r_vel
        sf[S_INNOV_VEL + i] = innov
        sf[S_IVAR_VEL + i] = var
        ratio = innov * innov / (gate_v2 * var)
        if i < 2:
            if ratio > tr_h:
                tr_h = ratio
        else:
            sf[S_TR_VEL_V] = ratio
    sf[S_TR_VEL_H] = tr_h
    fail = si[I_INNOV_FAIL] & ~(REJECT_HOR_VEL | REJECT_VER_VEL | REJECT_HOR_POS)
    vel_pass_h = tr_h <= 1.0
    vel_pass_v = sf[S_TR_VEL_V] <= 1.0
    if not vel_pass_h:
        fail |= REJECT_HOR_VEL
    if not vel_pass_v:
        fail |= REJECT_VER_VEL
    if vel_pass_h and vel_pass_v:
        sf[S_T_VEL_PASS] = t
    if vel_pass_h or vel_pass_v:
        for i in range(3):
            if (i < 2 and vel_pass_h) or (i == 2 and vel_pass_v):
                _set_unit_row(work, E_V + i, 1.0)
                s = fuse_scalar(P, work, sf, o, g[4 + i] - sf[o + X_V + i], r_vel, prm)
                if s < 0.0:
                    si[I_FAULT] |= BAD_VEL_N << i
                else:
                    changed = True
        si[I_N_VEL_FUSED] += 1
        sf[S_T_VEL_FUSED] = t
    if not (vel_pass_h and vel_pass_v):
        si[I_N_VEL_REJECTED] += 1
        if t - sf[S_T_VEL_PASS] > prm[PR_RESET_TIMEOUT]:
            for i in range(3):
                sf[o + X_V + i] = g[4 + i]
            _reset_block(P, E_V, 3, r_vel)
            sf[S_T_VEL_PASS] = t
            si[I_N_VEL_RESETS] += 1
            changed = True
    # ---- horizontal position
    tr_p = 0.0
    for i in range(2):
        innov = g[1 + i] - sf[o + X_P + i]
        var = P[E_P + i, E_P + i] + r_pos
        sf[S_INNOV_POS + i] = innov
        sf[S_IVAR_POS + i] = var
        ratio = innov * innov / (gate_p2 * var)
        if ratio > tr_p:
            tr_p = ratio
    sf[S_TR_POS_H] = tr_p
    if tr_p <= 1.0:
        sf[S_T_POS_PASS] = t
        for i in range(2):
            _set_unit_row(work, E_P + i, 1.0)
            s = fuse_scalar(P, work, sf, o, g[1 + i] - sf[o + X_P + i], r_pos, prm)
            if s < 0.0:
                si[I_FAULT] |= BAD_POS_N << i
            else:
                changed = True
        si[I_N_POS_FUSED] += 1
        sf[S_T_POS_FUSED] = t
    else:
        fail |= REJECT_HOR_POS
        si[I_N_POS_REJECTED] += 1
        if t - sf[S_T_POS_PASS] > prm[PR_RESET_TIMEOUT]:
            for i in range(2):
                sf[o + X_P + i] = g[1 + i]
            _reset_block(P, E_P, 2, r_pos)
            sf[S_T_POS_PASS] = t
            si[I_N_POS_RESETS] += 1
            changed = True
    si[I_INNOV_FAIL] = fail
    return changed


@_jit
def fuse_baro(sf, si, P, work, b, prm):
    """Averaged baro height above the origin (row b of the baro ring): h = -p_D."""
    o = S_H
    r = prm[PR_BARO_NOISE] * prm[PR_BARO_NOISE] / b[2]
    innov = b[1] + sf[o + X_P + 2]
    var = P[E_P + 2, E_P + 2] + r
    sf[S_INNOV_HGT] = innov
    sf[S_IVAR_HGT] = var
    ratio = innov * innov / (prm[PR_BARO_GATE] * prm[PR_BARO_GATE] * var)
    sf[S_TR_HGT] = ratio
    if ratio > 1.0:
        si[I_INNOV_FAIL] |= REJECT_VER_POS
        si[I_N_HGT_REJECTED] += 1
        return False
    si[I_INNOV_FAIL] &= ~REJECT_VER_POS
    _set_unit_row(work, E_P + 2, -1.0)
    s = fuse_scalar(P, work, sf, o, b[1] + sf[o + X_P + 2], r, prm)
    if s < 0.0:
        si[I_FAULT] |= BAD_POS_D
        return False
    si[I_N_HGT_FUSED] += 1
    sf[S_T_HGT_FUSED] = sf[S_T_HORIZON]
    return True


@_jit
def heading_model(sf, mx, my, mz, work, decl):
    """Heading of a body magnetometer vector m: the horizontal direction of R m (m mapped to
    NED with the horizon attitude) must be the declination. Returns the innovation
    wrap(decl - atan2((Rm)_E, (Rm)_N)) [rad] and |(Rm)_NE|^2 [gauss^2]; its row H on the body
    attitude error into work[W_H] (R Exp(dth) m ~ R m - R [m]x dth). H has tilt components:
    through the field's vertical part, a roll or pitch error turns the measured horizontal
    direction by up to tan(inclination) (~2 at Zurich) times the error."""
    o = S_H
    r = rot_of_quat(sf[o + X_Q], sf[o + X_Q + 1], sf[o + X_Q + 2], sf[o + X_Q + 3])
    un = r[0] * mx + r[1] * my + r[2] * mz
    ue = r[3] * mx + r[4] * my + r[5] * mz
    h2 = un * un + ue * ue
    for i in range(N_ERR):
        work[W_H, i] = 0.0
    if not (h2 > 0.0):
        return 0.0, h2
    # rows N and E of -R [m]x, column k; [m]x = [[0,-mz,my],[mz,0,-mx],[-my,mx,0]]
    for k in range(3):
        if k == 0:
            c0, c1, c2 = 0.0, mz, -my
        elif k == 1:
            c0, c1, c2 = -mz, 0.0, mx
        else:
            c0, c1, c2 = my, -mx, 0.0
        dn = -(r[0] * c0 + r[1] * c1 + r[2] * c2)
        de = -(r[3] * c0 + r[4] * c1 + r[5] * c2)
        work[W_H, E_TH + k] = (un * de - ue * dn) / h2
    innov = wrap_pi(decl - math.atan2(ue, un))
    return innov, h2


@_jit
def fuse_mag(sf, si, P, work, m, prm):
    """Magnetometer fusion of an averaged body vector (row m of the mag ring) against the known
    earth field B (NED): predicted u = R^T B; the true R_true = R Exp(dth) gives
    m = Exp(dth)^T u ~ u + u x dth, so axis i has the row ([u]x)_i on the attitude error.
    Gate on the prior: the largest axis test ratio (PX4's magnetometer test ratio). The three
    axes are then fused one after the other with innovations recomputed from the updated state.
    A magnetometer rejected for PR_YAW_RESET_TIMEOUT resets the yaw to its heading."""
    o = S_H
    t = sf[S_T_HORIZON]
    bn = prm[PR_EARTH_FIELD]
    be = prm[PR_EARTH_FIELD + 1]
    bd = prm[PR_EARTH_FIELD + 2]
    r = prm[PR_MAG_NOISE] * prm[PR_MAG_NOISE] / m[4]
    if r < prm[PR_MAG_NOISE_MIN] * prm[PR_MAG_NOISE_MIN]:
        r = prm[PR_MAG_NOISE_MIN] * prm[PR_MAG_NOISE_MIN]
    gate2 = prm[PR_MAG_GATE] * prm[PR_MAG_GATE]
    # heading innovation (reported, and the yaw reset's angle)
    hdg_innov, h2 = heading_model(sf, m[1], m[2], m[3], work, prm[PR_MAG_DECL])
    sf[S_INNOV_HDG] = hdg_innov
    ratio_max = 0.0
    for rep in range(2):
        # rep 0: gate on the prior; rep 1: sequential fusion
        if rep == 1 and ratio_max > 1.0:
            break
        for i in range(3):
            rr = rot_of_quat(sf[o + X_Q], sf[o + X_Q + 1], sf[o + X_Q + 2], sf[o + X_Q + 3])
            ux = rr[0] * bn + rr[3] * be + rr[6] * bd
            uy = rr[1] * bn + rr[4] * be + rr[7] * bd
            uz = rr[2] * bn + rr[5] * be + rr[8] * bd
            for k in range(N_ERR):
                work[W_H, k] = 0.0
            # [u]x = [[0,-uz,uy],[uz,0,-ux],[-uy,ux,0]]
            if i == 0:
                work[W_H, E_TH + 1] = -uz
                work[W_H, E_TH + 2] = uy
                innov = m[1] - ux
            elif i == 1:
                work[W_H, E_TH] = uz
                work[W_H, E_TH + 2] = -ux
                innov = m[2] - uy
            else:
                work[W_H, E_TH] = -uy
                work[W_H, E_TH + 1] = ux
                innov = m[3] - uz
            if rep == 0:
                var = innovation_variance(P, work) + r
                sf[S_INNOV_MAG + i] = innov
                sf[S_IVAR_MAG + i] = var
                ratio = innov * innov / (gate2 * var)
                if ratio > ratio_max:
                    ratio_max = ratio
            else:
                if fuse_scalar(P, work, sf, o, innov, r, prm) < 0.0:
                    si[I_FAULT] |= BAD_MAG_X << i
    sf[S_TR_MAG] = ratio_max
    if ratio_max > 1.0:
        si[I_INNOV_FAIL] |= REJECT_MAG
        si[I_N_MAG_REJECTED] += 1
        if t - sf[S_T_MAG_PASS] > prm[PR_YAW_RESET_TIMEOUT] and h2 > 0.0:
            # yaw reset: rotate about the NED down axis by the heading innovation, tilt kept
            c = math.cos(0.5 * hdg_innov)
            s = math.sin(0.5 * hdg_innov)
            n0, n1, n2, n3 = quat_mul(c, 0.0, 0.0, s, sf[o + X_Q], sf[o + X_Q + 1], sf[o + X_Q + 2], sf[o + X_Q + 3])
            store_unit_quat(sf, o + X_Q, n0, n1, n2, n3)
            tilt_x = P[E_TH, E_TH]
            tilt_y = P[E_TH + 1, E_TH + 1]
            _reset_block(P, E_TH, 3, r / h2)
            P[E_TH, E_TH] = tilt_x
            P[E_TH + 1, E_TH + 1] = tilt_y
            sf[S_T_MAG_PASS] = t
            # velocity and position were integrated with the wrong heading: the next GPS sample
            # that fails its gate resets them at once
            sf[S_T_POS_PASS] = t - 1e9
            sf[S_T_VEL_PASS] = t - 1e9
            si[I_N_YAW_RESETS] += 1
            return True
        return False
    si[I_INNOV_FAIL] &= ~REJECT_MAG
    sf[S_T_MAG_PASS] = t
    si[I_N_MAG_FUSED] += 1
    sf[S_T_MAG_FUSED] = t
    return True


# ---------------------------------------------------------------------------------------------
# buffers
# ---------------------------------------------------------------------------------------------
@_jit
def ring_push_row(ring, si, head_i, count_i, cap):
    """Index of the row to write the newest entry into (the oldest is dropped when full)."""
    if si[count_i] == cap:
        si[head_i] = (si[head_i] + 1) % cap
        si[count_i] -= 1
        si[I_N_DROPPED] += 1
    idx = (si[head_i] + si[count_i]) % cap
    si[count_i] += 1
    return idx


@_jit
def ring_pop(si, head_i, count_i, cap):
    idx = si[head_i]
    si[head_i] = (idx + 1) % cap
    si[count_i] -= 1
    return idx


@_jit
def accumulate_inputs(sf, si, gps, baro, mag, prm, inp):
    """New GPS samples go to the GPS ring with their time of validity; baro and magnetometer
    samples are averaged over PR_MIN_OBS_DT before they enter their rings."""
    t = inp[IN_T]
    if inp[IN_GPS_NEW] != 0.0:
        k = ring_push_row(gps, si, I_GPS_HEAD, I_GPS_COUNT, GPS_CAP)
        gps[k, 0] = t - prm[PR_GPS_DELAY]
        for i in range(9):
            gps[k, 1 + i] = inp[IN_GPS_POS + i]
    if inp[IN_BARO_NEW] != 0.0:
        if si[I_BARO_N] == 0:
            sf[S_BARO_T0] = t
            sf[S_BARO_SUM] = 0.0
            sf[S_BARO_TSUM] = 0.0
        sf[S_BARO_SUM] += inp[IN_BARO_HGT]
        sf[S_BARO_TSUM] += t
        si[I_BARO_N] += 1
        if t - sf[S_BARO_T0] + inp[IN_DT] >= prm[PR_MIN_OBS_DT] - 1e-9:
            n = si[I_BARO_N]
            k = ring_push_row(baro, si, I_BARO_HEAD, I_BARO_COUNT, BARO_CAP)
            baro[k, 0] = sf[S_BARO_TSUM] / n - prm[PR_BARO_DELAY]
            baro[k, 1] = sf[S_BARO_SUM] / n
            baro[k, 2] = n
            si[I_BARO_N] = 0
    if inp[IN_MAG_NEW] != 0.0:
        if si[I_MAG_N] == 0:
            sf[S_MAG_T0] = t
            sf[S_MAG_SUM] = 0.0
            sf[S_MAG_SUM + 1] = 0.0
            sf[S_MAG_SUM + 2] = 0.0
            sf[S_MAG_TSUM] = 0.0
        for i in range(3):
            sf[S_MAG_SUM + i] += inp[IN_MAG + i]
        sf[S_MAG_TSUM] += t
        si[I_MAG_N] += 1
        if t - sf[S_MAG_T0] + inp[IN_DT] >= prm[PR_MIN_OBS_DT] - 1e-9:
            n = si[I_MAG_N]
            k = ring_push_row(mag, si, I_MAG_HEAD, I_MAG_COUNT, MAG_CAP)
            mag[k, 0] = sf[S_MAG_TSUM] / n - prm[PR_MAG_DELAY]
            for i in range(3):
                mag[k, 1 + i] = sf[S_MAG_SUM + i] / n
            mag[k, 4] = n
            si[I_MAG_N] = 0


@_jit
def fuse_due(sf, si, P, work, gps, baro, mag, prm, t_h, half_dt):
    """Fuse every buffered measurement whose time of validity the horizon (t_h) has reached
    (within half a sample). One valid before the horizon's previous sample (possible only
    before the horizon has caught up after a reset) is dropped and counted."""
    changed = False
    t_old = t_h - 3.0 * half_dt
    while si[I_GPS_COUNT] > 0 and gps[si[I_GPS_HEAD], 0] <= t_h + half_dt:
        k = ring_pop(si, I_GPS_HEAD, I_GPS_COUNT, GPS_CAP)
        if gps[k, 0] < t_old:
            si[I_N_STALE] += 1
        elif fuse_gps(sf, si, P, work, gps[k], prm):
            changed = True
    while si[I_BARO_COUNT] > 0 and baro[si[I_BARO_HEAD], 0] <= t_h + half_dt:
        k = ring_pop(si, I_BARO_HEAD, I_BARO_COUNT, BARO_CAP)
        if baro[k, 0] < t_old:
            si[I_N_STALE] += 1
        elif fuse_baro(sf, si, P, work, baro[k], prm):
            changed = True
    while si[I_MAG_COUNT] > 0 and mag[si[I_MAG_HEAD], 0] <= t_h + half_dt:
        k = ring_pop(si, I_MAG_HEAD, I_MAG_COUNT, MAG_CAP)
        if mag[k, 0] < t_old:
            si[I_N_STALE] += 1
        elif fuse_mag(sf, si, P, work, mag[k], prm):
            changed = True
    return changed


@_jit
def solution_flags(sf, si, P, prm):
    """MAVLink ESTIMATOR_STATUS_FLAGS from the horizon covariance and the recency of aiding."""
    t = sf[S_T_HORIZON]
    tmo = prm[PR_AIDING_TIMEOUT]
    flags = 0
    att_ok = (P[E_TH, E_TH] < prm[PR_ATT_GOOD_VAR] and P[E_TH + 1, E_TH + 1] < prm[PR_ATT_GOOD_VAR]
              and P[E_TH + 2, E_TH + 2] < prm[PR_ATT_GOOD_VAR])
    if att_ok and (si[I_FAULT] & (7 * BAD_MAG_X)) == 0:
        flags |= EST_ATTITUDE
    vel_recent = t - sf[S_T_VEL_FUSED] <= tmo
    pos_recent = t - sf[S_T_POS_FUSED] <= tmo
    hgt_recent = t - sf[S_T_HGT_FUSED] <= tmo
    if vel_recent or pos_recent:
        flags |= EST_VELOCITY_HORIZ
    if vel_recent or hgt_recent:
        flags |= EST_VELOCITY_VERT
    if pos_recent:
        flags |= EST_POS_HORIZ_REL | EST_POS_HORIZ_ABS | EST_PRED_POS_HORIZ_REL | EST_PRED_POS_HORIZ_ABS
    if hgt_recent:
        flags |= EST_POS_VERT_ABS
    if (si[I_INNOV_FAIL] & (REJECT_HOR_POS | REJECT_HOR_VEL)) != 0:
        flags |= EST_GPS_GLITCH
    si[I_SOLUTION] = flags


# ---------------------------------------------------------------------------------------------
# the step
# ---------------------------------------------------------------------------------------------
@_jit
def ekf_step(sf, si, P, work, imu, gps, baro, mag, prm, inp):
    """One lockstep exchange (module docstring). Returns RET_* bits."""
    g = prm[PR_GRAVITY]
    t = inp[IN_T]
    sf[S_T_NOW] = t
    k = ring_push_row(imu, si, I_IMU_HEAD, I_IMU_COUNT, IMU_CAP)
    imu[k, 0] = t
    for i in range(7):
        imu[k, 1 + i] = inp[IN_DT + i]
    accumulate_inputs(sf, si, gps, baro, mag, prm, inp)
    ret = 0
    changed = False
    t_due = t - prm[PR_HORIZON_DELAY]
    while si[I_IMU_COUNT] > 0:
        h = si[I_IMU_HEAD]
        half_dt = 0.5 * imu[h, 1]
        if imu[h, 0] > t_due + half_dt:
            break
        ring_pop(si, I_IMU_HEAD, I_IMU_COUNT, IMU_CAP)
        row = imu[h]
        predict_covariance(P, work, sf, S_H, row[1], row[2], row[3], row[4], row[5], row[6], row[7], prm)
        predict_nominal(sf, S_H, row[1], row[2], row[3], row[4], row[5], row[6], row[7], g)
        sf[S_T_HORIZON] = row[0]
        si[I_N_HORIZON] += 1
        ret |= RET_HORIZON_ADVANCED
        if fuse_due(sf, si, P, work, gps, baro, mag, prm, row[0], half_dt):
            changed = True
    if changed:
        # output predictor: the corrected horizon state brought forward through the IMU samples
        # still buffered (exactly the arithmetic the output state would have had)
        for i in range(X_SIZE):
            sf[S_O + i] = sf[S_H + i]
        n = si[I_IMU_COUNT]
        for j in range(n):
            r = imu[(si[I_IMU_HEAD] + j) % IMU_CAP]
            predict_nominal(sf, S_O, r[1], r[2], r[3], r[4], r[5], r[6], r[7], g)
        si[I_N_REPLAYS] += 1
        ret |= RET_CORRECTED
    else:
        predict_nominal(sf, S_O, inp[IN_DT], inp[IN_GYRO], inp[IN_GYRO + 1], inp[IN_GYRO + 2],
                        inp[IN_ACC], inp[IN_ACC + 1], inp[IN_ACC + 2], g)
    solution_flags(sf, si, P, prm)
    return ret


_JITTED = (wrap_pi, rot_of_quat, quat_exp, quat_mul, store_unit_quat, predict_nominal, _apply_f_rows,
           predict_covariance, condition_covariance, innovation_variance, inject_error, fuse_scalar,
           _set_unit_row, _reset_block, fuse_gps, fuse_baro, heading_model, fuse_mag, ring_push_row,
           ring_pop, accumulate_inputs, fuse_due, solution_flags, ekf_step)


def python_kernel():
    """``ekf_step`` as plain Python: its source run by the interpreter with every helper's
    uncompiled source too (``ekf_step.py_func`` alone would still call the compiled helpers).
    Same arguments, same results."""
    import types
    g = dict(globals())
    for d in _JITTED:
        g[d.py_func.__name__] = types.FunctionType(d.py_func.__code__, g, d.py_func.__name__,
                                                   d.py_func.__defaults__, d.py_func.__closure__)
    return g["ekf_step"]
