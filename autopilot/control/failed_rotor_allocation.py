"""Allocation of the wrench to the rotors that still work (docs/rotor_failure.md §2).

When rotors fail, their columns leave the effectiveness matrix and the allocation is re-solved
on the rest, as PX4's control allocator does with ``CA_FAILURE_MODE`` 1. Two cases, decided once
per failure set by the control authority at hover (autopilot/control/control_authority.py):

* **yaw kept** (the hover wrench is inside the remaining rotors' attainable set, e.g. most single
  failures of a PPNNPN hexa): thrust, roll, pitch and yaw are allocated as ``mixer.mix`` does
  (§10.2 priorities: thrust, then roll/pitch, yaw scaled first), with a right inverse of the
  reduced matrix;
* **yaw given up** (a PNPNPN hexa with any rotor lost, Du et al.): thrust, roll and pitch are
  allocated on the rotors' 3-axis matrix, and yaw is corrected only along the direction of the
  null space of those three rows that changes yaw most, as far as the rotor limits allow: the
  yaw error is the smallest along that direction; what is left turns the vehicle.

In both the thrust column is the hover allocation that sits farthest inside the rotor limits
(a linear programme at build time); roll and pitch (and yaw) use the minimum-norm inverse.

With every rotor healthy the allocation *is* the mixer's: its inverse and limits are copied and
``allocate_with_failures`` performs ``mixer.mix``'s operations in the same order, so the output
is bit-identical (tests/autopilot/test_failed_rotor_allocation.py).

Per tick (``allocate_with_failures``) everything is scalar loops over plain float64 arrays, no
Python objects: the function compiles under ``numba.njit`` unchanged (tested), ready to join a
compiled kernel. Building the allocation (``build_failed_rotor_allocation``) uses numpy and
scipy and runs once per change of the failure set.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from scipy.optimize import linprog

from autopilot.control.control_authority import available_control_authority
from autopilot.control.mixer import Mixer

_FULL_AUTHORITY_EPS = 1e-9  # ACAI above this (N, N·m) counts as a neighbourhood of hover


class FailedRotorAllocation(NamedTuple):
    """Plain arrays for ``allocate_with_failures``.

    healthy:       (6,) bool, False for a failed rotor
    inverse:       (6, 4) columns: w per N of thrust, per N·m of roll, of pitch, and the yaw
                   direction per N·m of yaw error [(rad/s)² per unit]; failed rows are 0
    yaw_coupling:  (3,) yaw torque [N·m] per unit of the thrust, roll and pitch columns (0 when
                   yaw is kept)
    mix:           (4, 6) the mixer's matrix (failed rotors contribute w = 0)
    w_min, w_max:  (6,) [(rad/s)²]; 0 and 0 for a failed rotor
    omega_min_rps, omega_max_rps: (6,) the mixer's speed limits [rad/s]
    thrust_min_n, thrust_max_n: U1 range whose pure-thrust allocation is within limits [N]
    keeps_yaw:     True when the failure set keeps a neighbourhood of hover in all 4 axes
    hover_margin_rad2ps2: smallest distance of the hover thrust allocation to a rotor limit
                   [(rad/s)²]; negative: the remaining rotors cannot hold the hover thrust
    """

    healthy: np.ndarray
    inverse: np.ndarray
    yaw_coupling: np.ndarray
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
    # variables (w_healthy (k), m): maximise m
    cost = np.zeros(k + 1)
    cost[-1] = -1.0
    a_ub = np.zeros((2 * k, k + 1))
    b_ub = np.zeros(2 * k)
    for j, r in enumerate(idx):
        a_ub[2 * j, j] = -1.0          # −w + m ≤ −w_min
        a_ub[2 * j, -1] = 1.0
        b_ub[2 * j] = -w_min[r]
        a_ub[2 * j + 1, j] = 1.0       # w + m ≤ w_max
        a_ub[2 * j + 1, -1] = 1.0
        b_ub[2 * j + 1] = w_max[r]
    rows = a_rows[:, idx]
    target = np.zeros(rows.shape[0])
    target[0] = hover_thrust_n
    scale = 1.0 / np.abs(rows).max(axis=1)
    wscale = float(w_max.max())       # variables in units of w_max: a well-scaled programme
    res = linprog(cost, A_ub=a_ub, b_ub=b_ub / wscale, A_eq=np.hstack([rows * scale[:, None] * wscale,
                                                                        np.zeros((rows.shape[0], 1))]),
                  b_eq=target * scale, bounds=[(None, None)] * (k + 1), method="highs")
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
        return FailedRotorAllocation(h, np.array(mixer.inverse, float), np.zeros(3), mix,
                                     np.array(mixer.w_min, float), np.array(mixer.w_max, float), om_lo, om_hi,
                                     mixer.thrust_min_n, mixer.thrust_max_n, True,
                                     float(min(min(hover_thrust_n * c - lo, hi - hover_thrust_n * c)
                                               for c, lo, hi in zip(np.array(mixer.inverse)[:, 0],
                                                                    mixer.w_min, mixer.w_max))))
    w_min = np.where(h, np.array(mixer.w_min, float), 0.0)
    w_max = np.where(h, np.array(mixer.w_max, float), 0.0)
    a = mix * h[None, :]                               # failed columns removed
    idx = np.flatnonzero(h)
    g = np.array([hover_thrust_n, 0.0, 0.0, 0.0])
    keeps_yaw = (np.linalg.matrix_rank(a[:, idx]) == 4
                 and available_control_authority(a, w_min, w_max, g) > _FULL_AUTHORITY_EPS)
    inv = np.zeros((6, 4))
    coupling = np.zeros(3)
    if keeps_yaw:
        t, margin = _centred_thrust_column(a, h, w_min, w_max, hover_thrust_n)
        pinv = np.linalg.pinv(a[:, idx])               # (k, 4) minimum-norm right inverse
        inv[idx, 1:4] = pinv[:, 1:4]
        inv[:, 0] = t
    else:
        a3 = a[:3]
        t, margin = _centred_thrust_column(a3, h, w_min, w_max, hover_thrust_n)
        pinv3 = np.linalg.pinv(a3[:, idx])             # (k, 3)
        inv[idx, 1:3] = pinv3[:, 1:3]
        inv[:, 0] = t
        # yaw: the direction in the null space of the three rows that changes yaw most
        _, s, vt = np.linalg.svd(a3[:, idx] / np.abs(a3[:, idx]).max(axis=1, keepdims=True))
        rank = int((s > 1e-12 * s[0]).sum())
        null = vt[rank:]                               # (k − rank, k) orthonormal rows
        a4 = a[3, idx]
        d = null.T @ (null @ a4)
        gain = float(a4 @ d)
        if gain > 1e-12 * float(a4 @ a4):
            inv[idx, 3] = d / gain                     # unit yaw torque along d
        coupling = a[3] @ inv[:, :3]
    t = inv[:, 0]
    thr_min = max(w_min[r] / t[r] for r in idx if t[r] > 0.0) if (t[idx] > 0.0).any() else 0.0
    thr_max = min((w_max[r] / t[r] for r in idx if t[r] > 0.0), default=0.0)
    return FailedRotorAllocation(h, inv, coupling, mix, w_min, w_max, om_lo, om_hi,
                                 float(thr_min), float(thr_max), bool(keeps_yaw), margin)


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


def allocate_with_failures(inverse, yaw_coupling, mix, w_min, w_max, omega_min_rps, omega_max_rps,
                           thrust_min_n, thrust_max_n, u1_n, u2_nm, u3_nm, u4_nm,
                           w_out, command_out, applied_out):
    """Allocate (U1 [N], U2, U3, U4 [N·m]) with the arrays of a ``FailedRotorAllocation``.

    Writes the squared speeds w_out (6,) [(rad/s)²], the normalised commands command_out (6,)
    ∈ [0, 1] and the applied wrench applied_out (4,) = Mix·w; returns (thrust_scale,
    tilt_scale, yaw_scale) as ``mixer.mix``. The yaw scale is the share of the yaw error (U4 minus
    the yaw torque the thrust/roll/pitch allocation already makes) that was corrected."""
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
    u4 = u4_nm - (yaw_coupling[0] * u1 + (yaw_coupling[1] * u2_nm + yaw_coupling[2] * u3_nm))
    for r in range(n):
        a = inverse[r, 0] * u1
        b = inverse[r, 1] * u2_nm + inverse[r, 2] * u3_nm
        w1[r] = a
        w23[r] = b
        w4[r] = inverse[r, 3] * u4
        base[r] = a + b
    k23 = 1.0
    k4 = _max_scale(base, w4, w_min, w_max)
    if k4 < 0.0:
        k23 = _max_scale(w1, w23, w_min, w_max)
        if k23 < 0.0:
            k23 = 0.0
        for r in range(n):
            base[r] = w1[r] + k23 * w23[r]
        # the yaw the reduced roll/pitch leaves (the same U4 when yaw_coupling is 0)
        u4 = u4_nm - (yaw_coupling[0] * u1 + k23 * (yaw_coupling[1] * u2_nm + yaw_coupling[2] * u3_nm))
        for r in range(n):
            w4[r] = inverse[r, 3] * u4
        k4 = _max_scale(base, w4, w_min, w_max)
        if k4 < 0.0:
            k4 = 0.0
    f = 0.0
    t_roll = 0.0
    t_pitch = 0.0
    t_yaw = 0.0
    for r in range(n):
        wr = base[r] + k4 * w4[r]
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


def allocate(alloc: FailedRotorAllocation, u1_n: float, u2_nm: float, u3_nm: float, u4_nm: float):
    """Convenience shell: (w, command, applied, thrust_scale, tilt_scale, yaw_scale) as arrays."""
    w = np.empty(6)
    cmd = np.empty(6)
    applied = np.empty(4)
    scales = allocate_with_failures(alloc.inverse, alloc.yaw_coupling, alloc.mix, alloc.w_min, alloc.w_max,
                                    alloc.omega_min_rps, alloc.omega_max_rps, alloc.thrust_min_n,
                                    alloc.thrust_max_n, u1_n, u2_nm, u3_nm, u4_nm, w, cmd, applied)
    return (w, cmd, applied, *scales)
