"""The whole of ``vehicle_step`` (autopilot/control/vehicle_controller.py) as one numba kernel on
flat float64/int64 arrays: outer BLF loop (position_blf.py) and eq. (25) (thrust_attitude.py),
the generalised attitude consensus per channel with its RBF bound (attitude_consensus.py,
rbf.py), the SMD/DSC differentiators (smd.py, dsc.py), the triggers (trigger.py), the mixer
(mixer.py) and the auxiliary system's commit (saturation.py).

The reference modules stay the readable implementation and the test oracle; this file is a
transcription that keeps their operation order expression by expression, so that the compiled
kernel, its uncompiled source (``python_kernel()``) and the reference give the same bits:
no fastmath (numba's default: no reassociation, no FMA contraction), ``math`` functions that
call the same libm as CPython (exp, tanh, sqrt, sin, cos, asin, atan), and hand-written
stand-ins where CPython does not call libm:

* ``math.hypot``: CPython 3.11 computes it itself (``vector_norm`` in Modules/mathmodule.c,
  Veltkamp-Dekker splitting, compensated sum, differential correction), glibc's hypot differs
  in ~0.2 % of random pairs by 1 ulp; ``_hypot2`` is that algorithm for two coordinates.
* ``%`` on floats (the yaw error's wrap): numba implements CPython's float_rem (fmod, then
  the sign fix-up), so the reference's expression is kept as it is.
* ``min``/``max``: written as the comparisons CPython's builtins make (NaN behaviour included).
* ``tan(tilt max)`` is a constant: computed in Python when the configuration is flattened.

Only ``math`` and numba are imported, so numba's file cache (cache=True) depends on this file
alone; the array layouts below are shared with autopilot/control/compiled_controller.py, which
flattens a VehicleControllerConfig into them and packs/unpacks the per-call arrays.
"""
from __future__ import annotations

import math

import numba

# helpers too: compiled (and cached) on their own, then inlined by LLVM into the kernel
# (numba's IR inlining, inline="always", compiles slower: ~2x here)
_jit = numba.njit(cache=True, fastmath=False, error_model="python", boundscheck=False)

# ---------------------------------------------------------------------------------------------
# Layouts. cf: float constants, ci: int constants, rb: one row per RBF basis, sf/si: float/int
# state, inp: per-call inputs, out: per-call outputs.
# ---------------------------------------------------------------------------------------------
# cf: global block
CF_DT_OUTER = 0
CF_DT_INNER = 1
CF_LEADER_GAIN = 2
CF_GAIN_SUM = 3
CF_MASS = 4
CF_GRAVITY = 5
CF_J = 6            # 3: J diagonal
CF_OFFSET = 9       # 3: delta_i
CF_FLOOR_FRAC = 12
CF_TILT = 13
CF_TAN_TILT = 14
CF_THR_MIN = 15
CF_THR_MAX = 16
CF_POS = 17         # 3 axis blocks of PA
PA = 18
PA_C1, PA_C2, PA_R1, PA_S1, PA_R2, PA_S2, PA_RB, PA_SB, PA_W1, PA_W2, PA_PHI = range(11)
PA_E0, PA_E1, PA_TAU, PA_DEN_MIN, PA_K_FLOOR, PA_STIFF_MAX, PA_SPRING_MAX = range(11, 18)
CF_ATT = CF_POS + 3 * PA          # 3 channel blocks of AA
AA = 17
AA_C1, AA_C2, AA_R1, AA_S1, AA_R2, AA_S2, AA_RB, AA_SB, AA_W1, AA_W2, AA_LAM, AA_MUBAR = range(12)
AA_E0, AA_E1, AA_UN, AA_FF_E0, AA_FF_E1 = range(12, 17)
CF_TRIG = CF_ATT + 3 * AA         # 3 channel blocks of TA
TA = 5
TA_LAM, TA_MU, TA_MFIX, TA_D, TA_MSW = range(5)
CF_MIX_INV = CF_TRIG + 3 * TA     # 24: inverse, 6 rows x 4
CF_MIX = CF_MIX_INV + 24          # 24: Mix, 4 rows x 6
CF_W_MIN = CF_MIX + 24            # 6
CF_W_MAX = CF_W_MIN + 6           # 6
CF_OM_MIN = CF_W_MAX + 6          # 6
CF_OM_MAX = CF_OM_MIN + 6         # 6
CF_MIX_THR_MIN = CF_OM_MAX + 6
CF_MIX_THR_MAX = CF_MIX_THR_MIN + 1
CF_WEIGHTS = CF_MIX_THR_MAX + 1   # a_im per in-neighbour (variable length)

# ci
CI_MODE = 0          # 0 decoupled, 1 cascade
CI_INNER_DIV = 1
CI_OUTER_DIV = 2
CI_EXCHANGE = 3
CI_TILT_MODE = 4     # 0 box, 1 cone, -1 neither
CI_POS = 5           # 3 axes x (use_dsc, dsc_classic_s2, accel_ff)
CI_ATT_FF = 14       # 3 channels: ref_rate_feedforward
CI_STRATEGY = 17     # 3 channels: 0 fixed, 1 switching, 2 relative
CI_N_WEIGHTS = 20
CI_SIZE = 21
STRATEGY_CODES = {"fixed": 0, "switching": 1, "relative": 2}

# rb: rows 0-2 position axes x, y, z; rows 3-5 attitude channels roll, pitch, yaw
RB_KA, RB_KB, RB_KG, RB_DEN, RB_FAST, RB_NODES, RB_EXP_SAFE, RB_B_SAFE, RB_N_CACHED = range(9)
RB_GPOW = 9          # 3 per cached n: (g^n, g^4n, g^9n)
# the centres follow the g-powers: column RB_GPOW + 3 * n_cached + k

# sf
SF_OUT_U = 0         # 3: the outer hold: u_w_n
SF_OUT_THRUST = 3
SF_OUT_ATT_REF = 4   # 3
SF_OUT_S1 = 7        # 3
SF_OUT_MARGIN = 10   # 3
SF_OUT_BARRIER = 13  # 3 (0.0 / 1.0)
SF_POS = 16          # 3 axes x (theta1, theta2, d_hat, diff0, diff1)
SP = 5
SF_ATT = SF_POS + 3 * SP   # 3 channels x (theta1, theta2, dhat, hbar, zeta0, zeta1, rz0, rz1)
SA = 8
SF_HELD = SF_ATT + 3 * SA  # 3
SF_ACT = SF_HELD + 3       # 6
SF_STATE_SIZE = SF_ACT + 6
# scratch (no state: rewritten by every call that reads it), so that the kernel allocates nothing
SF_W1 = SF_STATE_SIZE      # 6: the mixer's thrust allocation
SF_W23 = SF_W1 + 6         # 6: roll/pitch allocation
SF_W4 = SF_W23 + 6         # 6: yaw allocation
SF_BASE = SF_W4 + 6        # 6
SF_NEW_HELD = SF_BASE + 6  # 3: this tick's held commands
SF_APPLIED = SF_NEW_HELD + 3   # 3: the auxiliary system's input
SF_SAT_J = SF_APPLIED + 3  # 3: J sat(held)
SF_WRENCH = SF_SAT_J + 3   # 4: the mixer's applied wrench
SF_SIZE = SF_WRENCH + 4

# si
SI_TICK = 0
SI_OUTER_VALID = 1
SI_DIFF_KIND = 2     # 3 axes: 0 none yet, 1 SmdState, 2 DscState
SI_STARTED = 5       # 3 channels
SI_EVENTS = 8        # 3 channels
SI_FIRED = 11        # 3 channels
SI_SIZE = 14

# inp
IN_POS, IN_VEL, IN_EULER, IN_OMEGA = 0, 3, 6, 9
IN_REF_POS, IN_REF_VEL, IN_REF_ACC, IN_REF_YAW, IN_MARGINS = 12, 15, 18, 21, 22  # margins: 3 x 4
IN_NEIGHBOURS = 34   # per slot: heard flag, e_m (3), y_m (3)
NB = 7

# out
OUT_ACT = 0
OUT_ATT_REF = 6
OUT_ERR = 9
OUT_HELD = 12
OUT_THRUST = 15
OUT_S1 = 16
OUT_MARGIN = 19
OUT_FIRED = 22       # bit mask, roll = 1
OUT_BARRIER = 23     # bit mask, x = 1
OUT_SIZE = 24

# return codes
OK = 0
ERR_SMD_STATE_ON_DSC = 1   # reference: AttributeError ('SmdState' object has no attribute 'filtered')
ERR_DSC_STATE_ON_SMD = 2   # reference: ValueError (not enough values to unpack)

_PI = math.pi
_TWO_PI = 2.0 * math.pi
_HALF_PI = 0.5 * math.pi
_T27 = 134217729.0  # 2**27 + 1, Veltkamp's splitter


# ---------------------------------------------------------------------------------------------
# helpers (inlined by LLVM; plain Python in python_kernel())
# ---------------------------------------------------------------------------------------------
@_jit
def _psi(rb, row, n, s1, s2):
    """rbf.psi_from_sums (with rbf.psi_direct as its fallback) for basis row ``row``."""
    a = rb[row, RB_KA] * s2
    b = rb[row, RB_KB] * s1
    b_safe = rb[row, RB_B_SAFE]
    n_cached = int(rb[row, RB_N_CACHED])
    if a > rb[row, RB_EXP_SAFE] or b > b_safe or b < -b_safe or rb[row, RB_FAST] == 0.0:
        k2 = -2.0 / rb[row, RB_DEN]
        acc = 0.0
        c0 = RB_GPOW + 3 * n_cached
        for k in range(int(rb[row, RB_NODES])):
            c = rb[row, c0 + k]
            d2 = s2 - 2.0 * c * s1 + n * c * c
            acc += math.exp(k2 * (d2 if d2 > 0.0 else 0.0))
        return math.sqrt(acc) + 1.0
    if n < n_cached:
        g1 = rb[row, RB_GPOW + 3 * n]
        g4 = rb[row, RB_GPOW + 3 * n + 1]
        g9 = rb[row, RB_GPOW + 3 * n + 2]
    else:  # rbf._g_powers
        g1 = math.exp(rb[row, RB_KG] * n)
        g4 = g1 * g1
        g4 *= g4
        g9 = g4 * g4 * g1
    r = math.exp(b)
    ri = 1.0 / r
    r2 = r * r
    ri2 = ri * ri
    poly = 1.0 + g1 * (r + ri) + g4 * (r2 + ri2) + g9 * (r2 * r + ri2 * ri)
    return math.sqrt(math.exp(-a) * poly) + 1.0


@_jit
def _hypot2(x, y):
    """math.hypot(x, y) as CPython 3.11 computes it (module docstring)."""
    ax = abs(x)
    ay = abs(y)
    mx = 0.0
    if ax > mx:
        mx = ax
    if ay > mx:
        mx = ay
    if math.isinf(mx):
        return mx
    if ax != ax or ay != ay:
        return math.nan
    if mx == 0.0:
        return mx
    max_e = math.frexp(mx)[1]
    csum = 1.0
    frac1 = 0.0
    frac2 = 0.0
    frac3 = 0.0
    if max_e >= -1023:
        scale = math.ldexp(1.0, -max_e)
        for i in range(2):
            v = ax if i == 0 else ay
            v *= scale
            t = v * _T27
            hi = t - (t - v)
            lo = v - hi
            v = hi * hi
            old = csum
            csum += v
            frac1 += (old - csum) + v
            v = 2.0 * hi * lo
            old = csum
            csum += v
            frac2 += (old - csum) + v
            frac3 += lo * lo
        h = math.sqrt(csum - 1.0 + (frac1 + frac2 + frac3))
        v = h
        t = v * _T27
        hi = t - (t - v)
        lo = v - hi
        v = -hi * hi
        old = csum
        csum += v
        frac1 += (old - csum) + v
        v = -2.0 * hi * lo
        old = csum
        csum += v
        frac2 += (old - csum) + v
        v = -lo * lo
        old = csum
        csum += v
        frac3 += (old - csum) + v
        v = csum - 1.0 + (frac1 + frac2 + frac3)
        return (h + v / (2.0 * h)) / scale
    for i in range(2):  # max_e < -1023: divide by the maximum instead of scaling
        v = ax if i == 0 else ay
        v /= mx
        v = v * v
        old = csum
        csum += v
        frac1 += (old - csum) + v
    return mx * math.sqrt(csum - 1.0 + frac1)


@_jit
def _wrap_pi(a):
    """vehicle_controller._wrap_pi: the angle wrapped to [-pi, pi). numba's float ``%`` is
    CPython's float_rem (LLVM frem = C fmod, then the sign fix-up), checked by the tests."""
    return (a + _PI) % _TWO_PI - _PI


@_jit
def _max_scale(sf, base, d, cf):
    """mixer._max_scale: largest k in [0, 1] with w_min <= base + k d <= w_max for every rotor,
    -1 if none; ``base`` and ``d`` are offsets of 6-vectors in sf."""
    k_lo = 0.0
    k_hi = 1.0
    for r in range(6):
        dr = sf[d + r]
        br = sf[base + r]
        lo = cf[CF_W_MIN + r]
        hi = cf[CF_W_MAX + r]
        if dr > 0.0:
            a = (lo - br) / dr
            c = (hi - br) / dr
        elif dr < 0.0:
            a = (hi - br) / dr
            c = (lo - br) / dr
        else:
            if br < lo or br > hi:
                return -1.0
            continue
        if a > k_lo:
            k_lo = a
        if c < k_hi:
            k_hi = c
    return k_hi if k_hi >= k_lo else -1.0


@_jit
def _mix(cf, sf, u1_n, u2_nm, u3_nm, u4_nm, out):
    """mixer.mix: rotor commands into out[OUT_ACT:OUT_ACT + 6], the applied wrench into
    sf[SF_WRENCH:SF_WRENCH + 4]."""
    u1 = u1_n
    thr_min = cf[CF_MIX_THR_MIN]
    thr_max = cf[CF_MIX_THR_MAX]
    if u1 < thr_min:
        u1 = thr_min
    elif u1 > thr_max:
        u1 = thr_max
    for r in range(6):
        i0 = cf[CF_MIX_INV + 4 * r]
        i1 = cf[CF_MIX_INV + 4 * r + 1]
        i2 = cf[CF_MIX_INV + 4 * r + 2]
        i3 = cf[CF_MIX_INV + 4 * r + 3]
        a = i0 * u1
        b = i1 * u2_nm + i2 * u3_nm
        sf[SF_W1 + r] = a
        sf[SF_W23 + r] = b
        sf[SF_W4 + r] = i3 * u4_nm
        sf[SF_BASE + r] = a + b
    k4 = _max_scale(sf, SF_BASE, SF_W4, cf)
    if k4 < 0.0:
        k23 = _max_scale(sf, SF_W1, SF_W23, cf)
        if k23 < 0.0:
            k23 = 0.0
        for r in range(6):
            sf[SF_BASE + r] = sf[SF_W1 + r] + k23 * sf[SF_W23 + r]
        k4 = _max_scale(sf, SF_BASE, SF_W4, cf)
        if k4 < 0.0:
            k4 = 0.0
    f = 0.0
    t_roll = 0.0
    t_pitch = 0.0
    t_yaw = 0.0
    for r in range(6):
        wr = sf[SF_BASE + r] + k4 * sf[SF_W4 + r]
        lo = cf[CF_W_MIN + r]
        hi = cf[CF_W_MAX + r]
        if wr < lo:
            wr = lo
        elif wr > hi:
            wr = hi
        f += cf[CF_MIX + r] * wr
        t_roll += cf[CF_MIX + 6 + r] * wr
        t_pitch += cf[CF_MIX + 12 + r] * wr
        t_yaw += cf[CF_MIX + 18 + r] * wr
        om_lo = cf[CF_OM_MIN + r]
        c = (math.sqrt(wr) - om_lo) / (cf[CF_OM_MAX + r] - om_lo)
        out[OUT_ACT + r] = 0.0 if c < 0.0 else (1.0 if c > 1.0 else c)
    sf[SF_WRENCH] = f
    sf[SF_WRENCH + 1] = t_roll
    sf[SF_WRENCH + 2] = t_pitch
    sf[SF_WRENCH + 3] = t_yaw


@_jit
def _outer(cf, ci, rb, sf, si, inp):
    """vehicle_controller._outer: three BLF axes (position_blf.blf_step) and eq. (25)
    (thrust_attitude.thrust_attitude), written into the outer hold and the axis states."""
    dt_s = cf[CF_DT_OUTER]
    mass_kg = cf[CF_MASS]
    for n in range(3):
        p = CF_POS + PA * n
        s = SF_POS + SP * n
        use_dsc = ci[CI_POS + 3 * n] != 0
        dsc_classic_s2 = ci[CI_POS + 3 * n + 1] != 0
        accel_ff = ci[CI_POS + 3 * n + 2] != 0
        ka = inp[IN_MARGINS + 4 * n]
        kb = inp[IN_MARGINS + 4 * n + 1]
        ka_dot = inp[IN_MARGINS + 4 * n + 2]
        kb_dot = inp[IN_MARGINS + 4 * n + 3]
        eta1_m = inp[IN_POS + n] - cf[CF_OFFSET + n]
        eta2_mps = inp[IN_VEL + n]
        yd_m = inp[IN_REF_POS + n]
        yd_dot_mps = inp[IN_REF_VEL + n]
        yd_ddot_mps2 = inp[IN_REF_ACC + n]
        s1 = eta1_m - yd_m
        k = kb if s1 > 0.0 else ka
        denom = k * k - s1 * s1
        violated = k <= 0.0 or abs(s1) >= k
        denom_min = cf[p + PA_DEN_MIN]
        if denom < denom_min:
            denom = denom_min
        xi = 1.0 / denom
        k_floor = cf[p + PA_K_FLOOR]
        ka_s = ka if ka > k_floor else k_floor
        kb_s = kb if kb > k_floor else k_floor
        mf_b = (kb - s1) / kb_s
        mf_a = (ka + s1) / ka_s
        margin_frac = mf_a if mf_a < mf_b else mf_b  # min(mf_b, mf_a)
        ra = ka_dot / ka_s
        rb_ = kb_dot / kb_s
        c1 = cf[p + PA_C1]
        c2 = cf[p + PA_C2]
        cbar = math.sqrt(rb_ * rb_ + ra * ra + cf[p + PA_PHI])
        stiffness_max = cf[p + PA_STIFF_MAX]
        if stiffness_max > 0.0:
            budget = stiffness_max - (c2 + 0.5) * (c1 + cbar)
            if xi > budget:
                xi = budget if budget > 0.0 else 0.0
        theta1 = sf[s]
        psi1 = _psi(rb, n, 1, eta1_m, eta1_m * eta1_m)
        xs1 = xi * s1
        t1 = math.tanh(xs1 * psi1 / cf[p + PA_W1])
        a1 = yd_dot_mps - (c1 + cbar) * s1 - theta1 * psi1 * t1
        value = a1 - yd_dot_mps if accel_ff else a1
        kind = si[SI_DIFF_KIND + n]
        a_f = 0.0
        if use_dsc:
            if kind == 0:
                a_f = value
            else:
                a_f = sf[s + 3]
            rate = (value - a_f) / cf[p + PA_TAU]
            sf[s + 3] = a_f + dt_s * rate
            sf[s + 4] = 0.0
            si[SI_DIFF_KIND + n] = 2
        else:
            if kind == 0:
                zeta0 = value
                zeta1 = 0.0
            else:
                zeta0 = sf[s + 3]
                zeta1 = sf[s + 4]
            e = zeta0 - value
            if e > 0.0:
                rate = zeta1 - cf[p + PA_E0] * math.sqrt(e)
                zeta1 -= dt_s * cf[p + PA_E1]
            elif e < 0.0:
                rate = zeta1 + cf[p + PA_E0] * math.sqrt(-e)
                zeta1 += dt_s * cf[p + PA_E1]
            else:
                rate = zeta1
            sf[s + 3] = zeta0 + dt_s * rate
            sf[s + 4] = zeta1
            si[SI_DIFF_KIND + n] = 1
        if accel_ff:
            rate += yd_ddot_mps2
        if dsc_classic_s2 and use_dsc:
            s2 = eta2_mps - (a_f + yd_dot_mps if accel_ff else a_f)
        else:
            s2 = eta2_mps - a1
        psi2 = _psi(rb, n, 2, eta1_m + eta2_mps, eta1_m * eta1_m + eta2_mps * eta2_mps)
        varpi2 = cf[p + PA_W2]
        t2 = math.tanh(s2 * psi2 / varpi2)
        td = math.tanh(s2 / varpi2)
        theta2 = sf[s + 1]
        d_hat = sf[s + 2]
        spring = xs1
        cap = cf[p + PA_SPRING_MAX]
        if cap > 0.0 and (spring > cap or spring < -cap):
            spring = cap if spring > 0.0 else -cap
        u = -mass_kg * (c2 * s2 + 0.5 * s2 - rate + d_hat * td + theta2 * psi2 * t2 + spring)
        sf[s] = theta1 + dt_s * (cf[p + PA_R1] * xi * s1 * psi1 * t1 - cf[p + PA_S1] * theta1)
        sf[s + 2] = d_hat + dt_s * (cf[p + PA_RB] * s2 * td - cf[p + PA_SB] * d_hat)
        sf[s + 1] = theta2 + dt_s * (cf[p + PA_R2] * s2 * psi2 * t2 - cf[p + PA_S2] * theta2)
        sf[SF_OUT_U + n] = u
        sf[SF_OUT_S1 + n] = s1
        sf[SF_OUT_MARGIN + n] = margin_frac
        sf[SF_OUT_BARRIER + n] = 1.0 if violated else 0.0
    # eq. (25)
    u1_n = sf[SF_OUT_U]
    u2_n = sf[SF_OUT_U + 1]
    u3_n = sf[SF_OUT_U + 2]
    yaw_d_rad = inp[IN_REF_YAW]
    mg = mass_kg * cf[CF_GRAVITY]
    fz = u3_n + mg
    floor_frac = cf[CF_FLOOR_FRAC]
    if floor_frac > 0.0 and fz < floor_frac * mg:
        fz = floor_frac * mg
    tilt = cf[CF_TILT]
    tilt_mode = ci[CI_TILT_MODE]
    if tilt > 0.0 and fz < 0.0:
        fz = 0.0
    if tilt > 0.0 and tilt_mode == 1:
        h = _hypot2(u1_n, u2_n)
        h_max = fz * cf[CF_TAN_TILT]
        if h > h_max:
            k = h_max / h
            u1_n *= k
            u2_n *= k
    s_psi = math.sin(yaw_d_rad)
    c_psi = math.cos(yaw_d_rad)
    fwd = u1_n * c_psi + u2_n * s_psi
    side = u1_n * s_psi - u2_n * c_psi
    thrust = math.sqrt(u1_n * u1_n + u2_n * u2_n + fz * fz)
    if thrust > 0.0:
        r = side / thrust
        roll = math.asin(1.0 if r > 1.0 else (-1.0 if r < -1.0 else r))
    else:
        roll = 0.0
    if fz != 0.0:  # thrust_attitude._arctan_ratio(fwd, fz)
        pitch = math.atan(fwd / fz)
    elif fwd == 0.0:
        pitch = 0.0
    else:
        pitch = math.copysign(_HALF_PI, fwd)
    if tilt > 0.0 and tilt_mode == 0 and (abs(roll) > tilt or abs(pitch) > tilt):
        m = roll if roll < tilt else tilt      # min(tilt, roll)
        roll = m if m > -tilt else -tilt       # max(-tilt, m)
        m = pitch if pitch < tilt else tilt
        pitch = m if m > -tilt else -tilt
        thrust = fz / (math.cos(roll) * math.cos(pitch))
    thr_max = cf[CF_THR_MAX]
    thr_min = cf[CF_THR_MIN]
    if thr_max > 0.0 and thrust > thr_max:
        thrust = thr_max
    if thr_min > 0.0 and thrust < thr_min:
        thrust = thr_min
    sf[SF_OUT_THRUST] = thrust
    sf[SF_OUT_ATT_REF] = roll
    sf[SF_OUT_ATT_REF + 1] = pitch
    sf[SF_OUT_ATT_REF + 2] = yaw_d_rad
    si[SI_OUTER_VALID] = 1


@_jit
def _write_hold(sf, out):
    out[OUT_THRUST] = sf[SF_OUT_THRUST]
    barrier = 0
    for n in range(3):
        out[OUT_ATT_REF + n] = sf[SF_OUT_ATT_REF + n]
        out[OUT_S1 + n] = sf[SF_OUT_S1 + n]
        out[OUT_MARGIN + n] = sf[SF_OUT_MARGIN + n]
        if sf[SF_OUT_BARRIER + n] != 0.0:
            barrier += 1 << n
    out[OUT_BARRIER] = barrier


# ---------------------------------------------------------------------------------------------
# the kernel
# ---------------------------------------------------------------------------------------------
@_jit
def step_kernel(cf, ci, rb, sf, si, inp, out, n_heard):
    """One ``vehicle_step``: reads the state (sf, si) and inputs (inp, ``n_heard`` neighbour
    slots), updates the state in place and writes the output (out). Returns OK, or an ERR_*
    code (state untouched) where the reference raises."""
    k = si[SI_TICK]
    exchange = ci[CI_EXCHANGE]
    if si[SI_OUTER_VALID] == 0 or k % ci[CI_OUTER_DIV] == 0:
        for n in range(3):  # the reference raises before anything changes
            kind = si[SI_DIFF_KIND + n]
            if ci[CI_POS + 3 * n] != 0:
                if kind == 1:
                    return ERR_SMD_STATE_ON_DSC
            elif kind == 2:
                return ERR_DSC_STATE_ON_SMD
        _outer(cf, ci, rb, sf, si, inp)
    # own attitude tracking error
    e0 = inp[IN_EULER] - sf[SF_OUT_ATT_REF]
    e1 = inp[IN_EULER + 1] - sf[SF_OUT_ATT_REF + 1]
    e2 = _wrap_pi(inp[IN_EULER + 2] - sf[SF_OUT_ATT_REF + 2])
    out[OUT_ERR] = e0
    out[OUT_ERR + 1] = e1
    out[OUT_ERR + 2] = e2
    _write_hold(sf, out)
    if k % ci[CI_INNER_DIV] != 0:
        for j in range(6):
            out[OUT_ACT + j] = sf[SF_ACT + j]
        for q in range(3):
            out[OUT_HELD + q] = sf[SF_HELD + q]
            si[SI_FIRED + q] = 0
        out[OUT_FIRED] = 0.0
        si[SI_TICK] = k + exchange
        return OK
    dt_in = cf[CF_DT_INNER]
    b_i = cf[CF_LEADER_GAIN]
    gain_sum = cf[CF_GAIN_SUM]
    with_ref = b_i > 0.0
    n_psi = 1 + n_heard + (1 if with_ref else 0)
    fired_mask = 0
    for q in range(3):
        e_i = out[OUT_ERR + q]
        y_i = inp[IN_EULER + q]
        z1 = b_i * e_i
        s1 = y_i
        s2 = y_i * y_i
        for j in range(n_heard):
            nb = IN_NEIGHBOURS + NB * j
            if inp[nb] == 0.0:
                s1 += y_i
                s2 += y_i * y_i
            else:
                z1 += cf[CF_WEIGHTS + j] * (e_i - inp[nb + 1 + q])
                y_m = inp[nb + 4 + q]
                s1 += y_m
                s2 += y_m * y_m
        y_ref_rad = sf[SF_OUT_ATT_REF + q]
        if with_ref:
            s1 += y_ref_rad
            s2 += y_ref_rad * y_ref_rad
        psi1 = _psi(rb, 3 + q, n_psi, s1, s2)
        # attitude_consensus.attitude_channel_step
        p = CF_ATT + AA * q
        s = SF_ATT + SA * q
        x2_rps = inp[IN_OMEGA + q]
        theta1 = sf[s]
        theta2 = sf[s + 1]
        dhat = sf[s + 2]
        hbar = sf[s + 3]
        zeta0 = sf[s + 4]
        zeta1 = sf[s + 5]
        rz0 = sf[s + 6]
        rz1 = sf[s + 7]
        started = si[SI_STARTED + q] != 0
        zp1 = z1 * psi1
        t1 = math.tanh(zp1 / cf[p + AA_W1])
        alpha1 = -(cf[p + AA_C1] * z1 + theta1 * psi1 * t1) / gain_sum - hbar
        if ci[CI_ATT_FF + q] != 0:
            if not started:
                rz0 = y_ref_rad
                rz1 = 0.0
            er = rz0 - y_ref_rad
            if er > 0.0:
                ref_rate = rz1 - cf[p + AA_FF_E0] * math.sqrt(er)
                rz1 -= dt_in * cf[p + AA_FF_E1]
            elif er < 0.0:
                ref_rate = rz1 + cf[p + AA_FF_E0] * math.sqrt(-er)
                rz1 += dt_in * cf[p + AA_FF_E1]
            else:
                ref_rate = rz1
            rz0 += dt_in * ref_rate
            alpha1 += ref_rate
        if not started:
            zeta0 = alpha1
            zeta1 = 0.0
        ea = zeta0 - alpha1
        if ea > 0.0:
            eta = zeta1 - cf[p + AA_E0] * math.sqrt(ea)
            zeta1 -= dt_in * cf[p + AA_E1]
        elif ea < 0.0:
            eta = zeta1 + cf[p + AA_E0] * math.sqrt(-ea)
            zeta1 += dt_in * cf[p + AA_E1]
        else:
            eta = zeta1
        z2 = x2_rps - alpha1 - hbar
        psi2 = _psi(rb, 3 + q, 2, y_i + x2_rps, y_i * y_i + x2_rps * x2_rps)
        varpi2 = cf[p + AA_W2]
        zp2 = z2 * psi2
        t2 = math.tanh(zp2 / varpi2)
        tz = math.tanh(z2 / varpi2)
        alpha2 = ((cf[p + AA_C2] + 1.0) * z2 + gain_sum * z1 + hbar - eta
                  + theta2 * psi2 * t2 + dhat * tz)
        mu_bar = cf[p + AA_MUBAR]
        omega = -(1.0 + cf[p + AA_LAM]) * (alpha2 * math.tanh(z2 * alpha2 / varpi2)
                                           + mu_bar * math.tanh(z2 * mu_bar / varpi2))
        # pending state (hbar is committed below, with the applied input)
        sf[s] = theta1 + dt_in * (cf[p + AA_R1] * zp1 * t1 - cf[p + AA_S1] * theta1)
        sf[s + 1] = theta2 + dt_in * (cf[p + AA_R2] * zp2 * t2 - cf[p + AA_S2] * theta2)
        sf[s + 2] = dhat + dt_in * (cf[p + AA_RB] * z2 * tz - cf[p + AA_SB] * dhat)
        sf[s + 4] = zeta0 + dt_in * eta
        sf[s + 5] = zeta1
        sf[s + 6] = rz0
        sf[s + 7] = rz1
        si[SI_STARTED + q] = 1
        # trigger.trigger_tick
        tp = CF_TRIG + TA * q
        h_old = sf[SF_HELD + q]
        fired = False
        if si[SI_EVENTS + q] == 0:
            fired = True
        else:
            e = omega - h_old
            if e < 0.0:
                e = -e
            strategy = ci[CI_STRATEGY + q]
            if strategy == 2:
                thr = cf[tp + TA_LAM] * (h_old if h_old >= 0.0 else -h_old) + cf[tp + TA_MU]
            elif strategy == 0:
                thr = cf[tp + TA_MFIX]
            else:
                a = h_old if h_old >= 0.0 else -h_old
                thr = cf[tp + TA_LAM] * a + cf[tp + TA_MU] if a < cf[tp + TA_D] else cf[tp + TA_MSW]
            if e >= thr:
                fired = True
        if fired:
            sf[SF_NEW_HELD + q] = omega
            sf[SF_HELD + q] = omega
            si[SI_EVENTS + q] += 1
            si[SI_FIRED + q] = 1
            fired_mask += 1 << q
        else:
            sf[SF_NEW_HELD + q] = h_old
            si[SI_FIRED + q] = 0
        sf[SF_APPLIED + q] = sf[SF_NEW_HELD + q]
    if ci[CI_MODE] == 0:
        for n in range(3):
            out[OUT_ACT + n] = sf[SF_OUT_U + n]
            out[OUT_ACT + 3 + n] = sf[SF_NEW_HELD + n]
    else:
        for q in range(3):
            u_n = cf[CF_ATT + AA * q + AA_UN]
            h = sf[SF_NEW_HELD + q]
            sv = u_n if h > u_n else (-u_n if h < -u_n else h)  # saturation.sat
            sf[SF_SAT_J + q] = cf[CF_J + q] * sv
        _mix(cf, sf, sf[SF_OUT_THRUST], sf[SF_SAT_J], sf[SF_SAT_J + 1], sf[SF_SAT_J + 2], out)
        for q in range(3):  # docs/controller.md §10.2: the applied channel input when rotor limits bind
            h = sf[SF_NEW_HELD + q]
            w = sf[SF_WRENCH + q + 1]
            if not abs(w - sf[SF_SAT_J + q]) <= 1e-12 * (1.0 + abs(h)):
                sf[SF_APPLIED + q] = w / cf[CF_J + q]
    for q in range(3):  # attitude_consensus.attitude_channel_commit
        u_n = cf[CF_ATT + AA * q + AA_UN]
        vartheta = sf[SF_APPLIED + q]
        s = SF_ATT + SA * q
        hbar = sf[s + 3]
        hbar += dt_in * (-hbar + u_n * math.tanh(vartheta / u_n) - vartheta)
        sf[s + 3] = hbar
        out[OUT_HELD + q] = sf[SF_NEW_HELD + q]
    for j in range(6):
        sf[SF_ACT + j] = out[OUT_ACT + j]
    out[OUT_FIRED] = fired_mask
    si[SI_TICK] = k + exchange
    return OK


_JITTED = (_psi, _hypot2, _wrap_pi, _max_scale, _mix, _outer, _write_hold, step_kernel)


def python_kernel():
    """``step_kernel`` as plain Python: its source run by the interpreter with every helper's
    uncompiled source too (``step_kernel.py_func`` alone would still call the compiled
    helpers). Same arguments, same results (the tests hold it to the compiled kernel's bits)."""
    import types
    g = dict(globals())
    for d in _JITTED:
        g[d.py_func.__name__] = types.FunctionType(d.py_func.__code__, g, d.py_func.__name__,
                                                   d.py_func.__defaults__, d.py_func.__closure__)
    return g["step_kernel"]
