"""Allocation of the wrench to the rotors that still work (docs/rotor_failure.md §2).

When rotors fail, their columns leave the effectiveness matrix and the allocation is re-solved
on the rest, as PX4's control allocator does with ``CA_FAILURE_MODE`` 1. The priorities are
those of ``mixer.mix`` (docs/controller.md §10.2) with yaw given up first:

1. thrust is kept unless even pure thrust is out of the remaining rotors' range (then clamped);
2. roll and pitch: the thrust, roll and pitch columns solve the remaining rotors' three rows
   (the thrust column is the hover allocation farthest inside the rotor limits, a linear
   programme at build time; roll and pitch the minimum-norm inverse); if that leaves the
   limits, roll and pitch are scaled together;
3. yaw: the allocations that keep thrust, roll and pitch differ by the null space of those
   three rows (2-D with five rotors, 1-D with four); within it the point whose yaw torque is
   nearest the request inside the rotor limits is taken, exactly (a 2-D linear programme
   solved by its vertices), and among equally near ones the least change. When the layout
   allows (e.g. most single failures of a PPNNPN hexa) that is the requested yaw, all four
   axes are kept; when it does not (a PNPNPN hexa with any rotor lost, Du et al.) the yaw
   torque left is the least any allocation within the limits has, and it turns the vehicle.

With every rotor healthy the allocation *is* the mixer's: its inverse and limits are copied and
``allocate_with_failures`` performs ``mixer.mix``'s operations in the same order, so the output
is bit-identical (tests/autopilot/test_failed_rotor_allocation.py).

Per tick (``allocate_with_failures``) everything is scalar loops over plain float64 arrays, no
Python objects; its two helpers are compiled (``numba.njit``) and the function itself compiles
unchanged (the shell ``allocate`` calls that compiled copy; tested equal to the plain
function), ready to join a compiled kernel. Building the allocation (``build_failed_rotor_allocation``) uses numpy and scipy and
runs once per change of the failure set.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np
from scipy.optimize import linprog

from autopilot.control.control_authority import available_control_authority
from autopilot.control.mixer import Mixer

_FULL_AUTHORITY_EPS = 1e-9  # ACAI above this (N, N·m) counts as a neighbourhood of hover


class FailedRotorAllocation(NamedTuple):
    """Plain arrays for ``allocate_with_failures``.

    healthy:       (6,) bool, False for a failed rotor
    inverse:       (6, 4) all healthy: the mixer's inverse; else columns w per N of thrust, per
                   N·m of roll, of pitch, and 0 [(rad/s)² per unit]; failed rows are 0
    null_basis:    (6, 2) orthonormal basis of the null space of the remaining rotors' thrust,
                   roll and pitch rows (unused columns 0) [(rad/s)² per unit of z]
    null_dim:      its dimension (0..2); −1 with every rotor healthy (the mixer's path)
    mix:           (4, 6) the mixer's matrix (failed rotors contribute w = 0)
    w_min, w_max:  (6,) [(rad/s)²]; 0 and 0 for a failed rotor
    omega_min_rps, omega_max_rps: (6,) the mixer's speed limits [rad/s]
    thrust_min_n, thrust_max_n: U1 range whose pure-thrust allocation is within limits [N]
    keeps_yaw:     True when the failure set keeps a neighbourhood of hover in all 4 axes
                   (docs/rotor_failure.md §3; information, the per-tick rule is the same)
    hover_margin_rad2ps2: smallest distance of the hover thrust allocation to a rotor limit
                   [(rad/s)²]; negative: the remaining rotors cannot hold the hover thrust
    """

    healthy: np.ndarray
    inverse: np.ndarray
    null_basis: np.ndarray
    null_dim: int
    mix: np.ndarray
    w_min: np.ndarray
    w_max: np.ndarray
    omega_min_rps: np.ndarray
    omega_max_rps: np.ndarray
    thrust_min_n: float
    thrust_max_n: float
    keeps_yaw: bool
    hover_margin_rad2ps2: float


def _centred_thrust_column(a_rows: np.ndarray, healthy: np.ndarray, w_min: np.ndarray,
                           w_max: np.ndarray, hover_thrust_n: float) -> tuple[np.ndarray, float]:
    """Unit-thrust column t (A t = e1 for the given rows, t = 0 on failed rotors) whose hover
    allocation T_h t is farthest from both rotor limits (max m: w_min + m ≤ T_h t ≤ w_max − m)."""
    n = a_rows.shape[1]
    idx = [r for r in range(n) if healthy[r]]
    k = len(idx)
    # variables (w_healthy (k), m) in units of w_max (a well-scaled programme): maximise m
    wscale = float(w_max.max())
    cost = np.zeros(k + 1)
    cost[-1] = -1.0
    a_ub = np.zeros((2 * k, k + 1))
    b_ub = np.zeros(2 * k)
    for j, r in enumerate(idx):
        a_ub[2 * j, j] = -1.0          # −w + m ≤ −w_min
        a_ub[2 * j, -1] = 1.0
        b_ub[2 * j] = -w_min[r] / wscale
        a_ub[2 * j + 1, j] = 1.0       # w + m ≤ w_max
        a_ub[2 * j + 1, -1] = 1.0
        b_ub[2 * j + 1] = w_max[r] / wscale
    rows = a_rows[:, idx]
    target = np.zeros(rows.shape[0])
    target[0] = hover_thrust_n
    scale = 1.0 / np.abs(rows).max(axis=1)
    a_eq = np.hstack([rows * scale[:, None] * wscale, np.zeros((rows.shape[0], 1))])
    res = linprog(cost, A_ub=a_ub, b_ub=b_ub, A_eq=a_eq, b_eq=target * scale,
                  bounds=[(None, None)] * (k + 1), method="highs")
    if res.status != 0:
        raise ValueError("failed-rotor allocation: the remaining rotors cannot produce pure thrust "
                         "without roll and pitch torque")
    t = np.zeros(n)
    t[idx] = res.x[:k] * wscale / hover_thrust_n
    return t, float(res.x[-1] * wscale)


def build_failed_rotor_allocation(mixer: Mixer, healthy, hover_thrust_n: float) -> FailedRotorAllocation:
    """The allocation for the rotors marked ``healthy`` (6 bools) of ``mixer``'s airframe;
    ``hover_thrust_n`` is the weight m g [N] (where the hover allocation is centred)."""
    h = np.array([bool(x) for x in healthy])
    if h.shape != (6,):
        raise ValueError(f"failed-rotor allocation: healthy needs 6 entries, got {h.shape[0]}")
    mix = np.array(mixer.mix, float)
    om_lo = np.array(mixer.omega_min_rps, float)
    om_hi = np.array(mixer.omega_max_rps, float)
    if h.all():
        inv = np.array(mixer.inverse, float)
        margin = float(min(min(hover_thrust_n * c - lo, hi - hover_thrust_n * c)
                           for c, lo, hi in zip(inv[:, 0], mixer.w_min, mixer.w_max)))
        return FailedRotorAllocation(h, inv, np.zeros((6, 2)), -1, mix, np.array(mixer.w_min, float),
                                     np.array(mixer.w_max, float), om_lo, om_hi, mixer.thrust_min_n,
                                     mixer.thrust_max_n, True, margin)
    if h.sum() < 3:
        raise ValueError("failed-rotor allocation: fewer than 3 rotors left")
    w_min = np.where(h, np.array(mixer.w_min, float), 0.0)
    w_max = np.where(h, np.array(mixer.w_max, float), 0.0)
    a = mix * h[None, :]                               # failed columns removed
    idx = np.flatnonzero(h)
    g = np.array([hover_thrust_n, 0.0, 0.0, 0.0])
    keeps_yaw = bool(np.linalg.matrix_rank(a[:, idx]) == 4
                     and available_control_authority(a, w_min, w_max, g) > _FULL_AUTHORITY_EPS)
    a3 = a[:3]
    t, margin = _centred_thrust_column(a3, h, w_min, w_max, hover_thrust_n)
    inv = np.zeros((6, 4))
    inv[:, 0] = t
    inv[idx, 1:3] = np.linalg.pinv(a3[:, idx])[:, 1:3]
    # the null space of the three rows on the remaining rotors (rows scaled: a basis, not a size)
    rows = a3[:, idx] / np.abs(a3[:, idx]).max(axis=1, keepdims=True)
    _, sv, vt = np.linalg.svd(rows)
    rank = int((sv > 1e-12 * sv[0]).sum())
    null = vt[rank:]                                   # (k − rank, k) orthonormal rows
    nd = min(null.shape[0], 2)
    basis = np.zeros((6, 2))
    basis[idx, :nd] = null[:nd].T * float(np.array(mixer.w_max).max())   # z in units of w_max
    thr = [w_min[r] / t[r] for r in idx if t[r] > 0.0]
    thr_max = [w_max[r] / t[r] for r in idx if t[r] > 0.0]
    return FailedRotorAllocation(h, inv, basis, nd, mix, w_min, w_max, om_lo, om_hi,
                                 float(max(thr)) if thr else 0.0, float(min(thr_max)) if thr_max else 0.0,
                                 keeps_yaw, margin)


@numba.njit(cache=True)
def _max_scale(base, d, lo, hi):
    """Largest k ∈ [0, 1] with lo ≤ base + k·d ≤ hi for every rotor; −1 if none (mixer._max_scale)."""
    k_lo = 0.0
    k_hi = 1.0
    for r in range(base.shape[0]):
        dr = d[r]
        if dr > 0.0:
            a = (lo[r] - base[r]) / dr
            c = (hi[r] - base[r]) / dr
        elif dr < 0.0:
            a = (hi[r] - base[r]) / dr
            c = (lo[r] - base[r]) / dr
        else:
            if base[r] < lo[r] or base[r] > hi[r]:
                return -1.0
            continue
        if a > k_lo:
            k_lo = a
        if c < k_hi:
            k_hi = c
    return k_hi if k_hi >= k_lo else -1.0


@numba.njit(cache=True)
def _nearest_yaw(base, null_basis, null_dim, yaw_row, lo, hi, target, z_out):
    """z (null_dim ≤ 2 entries into z_out) with lo ≤ base + N z ≤ hi whose yaw change
    yaw_row·N z is nearest ``target`` [N·m]; among those (a chord of the polygon, or an edge
    or vertex when the target is out of reach) the nearest to the least-norm z that makes that
    change. Returns the yaw change reached."""
    n = base.shape[0]
    z_out[0] = 0.0
    z_out[1] = 0.0
    if null_dim == 0:
        return 0.0
    g0 = 0.0
    g1 = 0.0
    for r in range(n):
        g0 += yaw_row[r] * null_basis[r, 0]
        g1 += yaw_row[r] * null_basis[r, 1]
    gg = g0 * g0 + g1 * g1
    if gg <= 0.0:
        return 0.0
    if null_dim == 1:
        s_lo = -1e300
        s_hi = 1e300
        for r in range(n):
            d = null_basis[r, 0]
            if d > 0.0:
                s_lo = max(s_lo, (lo[r] - base[r]) / d)
                s_hi = min(s_hi, (hi[r] - base[r]) / d)
            elif d < 0.0:
                s_lo = max(s_lo, (hi[r] - base[r]) / d)
                s_hi = min(s_hi, (lo[r] - base[r]) / d)
        s = target / g0
        s = s_lo if s < s_lo else (s_hi if s > s_hi else s)
        z_out[0] = s
        return g0 * s
    # 2-D: the polygon lo - base ≤ N z ≤ hi - base; its vertices give the reachable yaw range
    tol = 1e-12
    y_min = 1e300
    y_max = -1e300
    v_min0 = v_min1 = v_max0 = v_max1 = 0.0
    for i in range(2 * n):
        ri = i // 2
        a0 = null_basis[ri, 0]
        a1 = null_basis[ri, 1]
        if a0 == 0.0 and a1 == 0.0:
            continue
        bi = hi[ri] - base[ri] if i % 2 == 0 else lo[ri] - base[ri]
        for j in range(i + 1, 2 * n):
            rj = j // 2
            if rj == ri:
                continue
            c0 = null_basis[rj, 0]
            c1 = null_basis[rj, 1]
            det = a0 * c1 - a1 * c0
            if abs(det) <= 1e-12 * (abs(a0 * c1) + abs(a1 * c0)) or det == 0.0:
                continue
            bj = hi[rj] - base[rj] if j % 2 == 0 else lo[rj] - base[rj]
            z0 = (bi * c1 - a1 * bj) / det
            z1 = (a0 * bj - bi * c0) / det
            ok = True
            for r in range(n):
                wr = base[r] + null_basis[r, 0] * z0 + null_basis[r, 1] * z1
                slack = tol * (hi[r] + 1.0)
                if wr < lo[r] - slack or wr > hi[r] + slack:
                    ok = False
                    break
            if not ok:
                continue
            y = g0 * z0 + g1 * z1
            if y < y_min:
                y_min, v_min0, v_min1 = y, z0, z1
            if y > y_max:
                y_max, v_max0, v_max1 = y, z0, z1
    if y_min > y_max:            # no vertex found (a degenerate polygon): stay at the base
        return 0.0
    fallback0, fallback1 = 0.0, 0.0
    # out of reach: the nearest yaw change. Its minimisers are an edge or a vertex; the level is
    # moved inside by 1e-9 of the range so that rounding cannot shrink an edge to one end of it
    inset = 1e-9 * (y_max - y_min)
    if target <= y_min + inset:
        target = y_min + inset
        fallback0, fallback1 = v_min0, v_min1
    elif target >= y_max - inset:
        target = y_max - inset
        fallback0, fallback1 = v_max0, v_max1
    else:                        # on the segment between the two extreme vertices (convex)
        lam = (target - y_min) / (y_max - y_min)
        fallback0 = v_min0 + lam * (v_max0 - v_min0)
        fallback1 = v_min1 + lam * (v_max1 - v_min1)
    # the chord of yaw change = target: from the least-norm point along it, clipped to the polygon
    p0 = target * g0 / gg
    p1 = target * g1 / gg
    e0 = -g1
    e1 = g0
    t_lo = 1.0
    t_hi = -1.0
    for attempt in range(2):     # an extreme chord is an edge: the second pass keeps it despite rounding
        rel = 0.0 if attempt == 0 else 1e-6
        t_lo = -1e300
        t_hi = 1e300
        for r in range(n):
            a0 = null_basis[r, 0]
            a1 = null_basis[r, 1]
            ae = a0 * e0 + a1 * e1
            ap = a0 * p0 + a1 * p1
            slack = rel * (hi[r] + 1.0)
            up = hi[r] - base[r] - ap + slack
            dn = lo[r] - base[r] - ap - slack
            if ae > 0.0:
                t_hi = min(t_hi, up / ae)
                t_lo = max(t_lo, dn / ae)
            elif ae < 0.0:
                t_hi = min(t_hi, dn / ae)
                t_lo = max(t_lo, up / ae)
        if t_lo <= t_hi:
            break
    if t_lo > t_hi:              # still empty: the point found from the extreme vertices
        z_out[0] = fallback0
        z_out[1] = fallback1
        return target
    t = 0.0
    if t < t_lo:
        t = t_lo
    elif t > t_hi:
        t = t_hi
    z_out[0] = p0 + t * e0
    z_out[1] = p1 + t * e1
    return target


def allocate_with_failures(inverse, null_basis, null_dim, mix, w_min, w_max, omega_min_rps, omega_max_rps,
                           thrust_min_n, thrust_max_n, u1_n, u2_nm, u3_nm, u4_nm,
                           w_out, command_out, applied_out):
    """Allocate (U1 [N], U2, U3, U4 [N·m]) with the arrays of a ``FailedRotorAllocation``.

    Writes the squared speeds w_out (6,) [(rad/s)²], the normalised commands command_out (6,)
    ∈ [0, 1] and the applied wrench applied_out (4,) = Mix·w; returns (thrust_scale,
    tilt_scale, yaw_scale) as ``mixer.mix`` (with a failure, the yaw scale is the share of the
    needed yaw change, U4 minus the yaw torque of the thrust/roll/pitch allocation, reached)."""
    n = w_out.shape[0]
    u1 = u1_n
    if u1 < thrust_min_n:
        u1 = thrust_min_n
    elif u1 > thrust_max_n:
        u1 = thrust_max_n
    w1 = np.empty(n)
    w23 = np.empty(n)
    w4 = np.empty(n)
    base = np.empty(n)
    for r in range(n):
        a = inverse[r, 0] * u1
        b = inverse[r, 1] * u2_nm + inverse[r, 2] * u3_nm
        w1[r] = a
        w23[r] = b
        w4[r] = inverse[r, 3] * u4_nm
        base[r] = a + b
    k23 = 1.0
    if null_dim < 0:             # every rotor healthy: mixer.mix's steps
        k4 = _max_scale(base, w4, w_min, w_max)
        if k4 < 0.0:
            k23 = _max_scale(w1, w23, w_min, w_max)
            if k23 < 0.0:
                k23 = 0.0
            for r in range(n):
                base[r] = w1[r] + k23 * w23[r]
            k4 = _max_scale(base, w4, w_min, w_max)
            if k4 < 0.0:
                k4 = 0.0
        for r in range(n):
            w4[r] = k4 * w4[r]
    else:
        k23 = _max_scale(w1, w23, w_min, w_max)   # roll and pitch scaled only if the limits bind
        if k23 < 1.0:
            if k23 < 0.0:
                k23 = 0.0
            for r in range(n):
                base[r] = w1[r] + k23 * w23[r]
        yaw_base = 0.0
        for r in range(n):
            yaw_base += mix[3, r] * base[r]
        need = u4_nm - yaw_base
        z = np.empty(2)
        got = _nearest_yaw(base, null_basis, null_dim, mix[3], w_min, w_max, need, z)
        for r in range(n):
            w4[r] = null_basis[r, 0] * z[0] + null_basis[r, 1] * z[1]
        k4 = 1.0 if need == 0.0 else got / need
    f = 0.0
    t_roll = 0.0
    t_pitch = 0.0
    t_yaw = 0.0
    for r in range(n):
        wr = base[r] + w4[r]
        if wr < w_min[r]:
            wr = w_min[r]
        elif wr > w_max[r]:
            wr = w_max[r]
        w_out[r] = wr
        f += mix[0, r] * wr
        t_roll += mix[1, r] * wr
        t_pitch += mix[2, r] * wr
        t_yaw += mix[3, r] * wr
        om_lo = omega_min_rps[r]
        c = (math.sqrt(wr) - om_lo) / (omega_max_rps[r] - om_lo)
        command_out[r] = 0.0 if c < 0.0 else (1.0 if c > 1.0 else c)
    applied_out[0] = f
    applied_out[1] = t_roll
    applied_out[2] = t_pitch
    applied_out[3] = t_yaw
    return (u1 / u1_n if u1_n != 0.0 else 1.0), k23, k4


#: the shell's compiled copy of the per-tick function (the same function; numba's cache on disk)
_allocate_nb = numba.njit(cache=True)(allocate_with_failures)


def allocate(alloc: FailedRotorAllocation, u1_n: float, u2_nm: float, u3_nm: float, u4_nm: float,
             compiled: bool = True):
    """Shell: (w, command, applied, thrust_scale, tilt_scale, yaw_scale) as arrays, through the
    compiled core (``compiled=False``: the plain Python function)."""
    w = np.empty(6)
    cmd = np.empty(6)
    applied = np.empty(4)
    f = _allocate_nb if compiled else allocate_with_failures
    scales = f(alloc.inverse, alloc.null_basis, alloc.null_dim, alloc.mix, alloc.w_min, alloc.w_max,
               alloc.omega_min_rps, alloc.omega_max_rps, alloc.thrust_min_n, alloc.thrust_max_n,
               float(u1_n), float(u2_nm), float(u3_nm), float(u4_nm), w, cmd, applied)
    return (w, cmd, applied, *scales)
