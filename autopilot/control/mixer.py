"""Rotor mixing and its inverse with desaturation (docs/controller.md §10.1–§10.2).

Frames: body B is FLU (x forward, y left, z up). Rotor r sits at azimuth β_r from +x
(counter-clockwise positive seen from above), arm length L_r, so x_r = L_r cos β_r,
y_r = L_r sin β_r. Its thrust is b_r Ω_r² along +z and its reaction torque about +z is
yaw_sign_r · υ_r · Ω_r² (yaw_sign +1: the rotor spins clockwise seen from above; the paper's
odd rotors). Rows of ``Mix`` (U = Mix·w, w = (Ω_1², …, Ω_6²)):

    U1 = Σ b_r w_r,   U2 = Σ b_r y_r w_r,   U3 = −Σ b_r x_r w_r,   U4 = Σ yaw_sign_r υ_r w_r

For the paper's hexa (β_r = 30° − 60°(r − 1), odd rotors +1) this is the matrix of §10.1.
The minimum-norm right inverse is Mixᵀ(Mix Mixᵀ)⁻¹, computed once at build time; for a
symmetric airframe the rows are orthogonal and it is the closed form of §10.2,
Mixᵀ·diag(1/‖row_k‖²).

Per tick (``mix``) everything is scalar math on 6 rotors. Desaturation (§10.2):
  0. keep U1 unless the pure-thrust allocation leaves [Ω_min², Ω_max²]; then clamp U1;
  1. scale U4 by k4 ∈ [0, 1], the largest value that keeps every w_r in range;
  2. if no k4 works, set k4 = 0 and scale (U2, U3) together by the largest k23 ∈ [0, 1];
     then re-admit as much U4 as still fits (k4 ≥ 0 with the reduced roll/pitch);
  3. clip every w_r to [Ω_min², Ω_max²] (only rounding is left to clip), and
  4. recompute the applied wrench Mix·w_clipped (feed it to the auxiliary system, §4).
Commands follow the simulator's rotor model Ω_cmd = Ω_min + c(Ω_max − Ω_min), c ∈ [0, 1].
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple, Sequence

import numpy as np

N_ROTORS = 6


def _per_rotor(name: str, v: float | Sequence[float]) -> tuple[float, ...]:
    if isinstance(v, (int, float)):
        return (float(v),) * N_ROTORS
    t = tuple(float(x) for x in v)
    if len(t) != N_ROTORS:
        raise ValueError(f"mixer: {name} needs {N_ROTORS} values, got {len(t)}")
    return t


@dataclass(frozen=True, slots=True)
class Mixer:
    """Mixing matrix, its minimum-norm inverse and rotor limits (built by ``build_mixer``).

    mix:        4 rows × 6 of Mix [N/(rad/s)², N·m/(rad/s)²]
    inverse:    6 rows × 4 of the minimum-norm right inverse
    w_min, w_max: per-rotor Ω_min², Ω_max² [(rad/s)²]
    omega_min_rps, omega_max_rps: per-rotor speed limits [rad/s]
    yaw_sign:   +1 clockwise (seen from above), −1 counter-clockwise
    thrust_min_n, thrust_max_n: range of U1 whose pure-thrust allocation is feasible [N]
    """

    mix: tuple[tuple[float, ...], ...]
    inverse: tuple[tuple[float, float, float, float], ...]
    w_min: tuple[float, ...]
    w_max: tuple[float, ...]
    omega_min_rps: tuple[float, ...]
    omega_max_rps: tuple[float, ...]
    yaw_sign: tuple[float, ...]
    thrust_min_n: float
    thrust_max_n: float


def build_mixer(azimuth_rad: Sequence[float], arm_m: float | Sequence[float],
                yaw_sign: Sequence[float], lift_coeff: float | Sequence[float],
                drag_coeff: float | Sequence[float], omega_min_rps: float | Sequence[float],
                omega_max_rps: float | Sequence[float]) -> Mixer:
    """Mix and its inverse from the airframe's rotor table (plain numbers; §10.1).

    azimuth_rad: β_r from +x, CCW seen from above [rad];  arm_m: L_r [m]
    yaw_sign:    +1 (CW, reaction torque +z) or −1;  lift_coeff: b [N/(rad/s)²]
    drag_coeff:  υ [N·m/(rad/s)²];  omega_min_rps, omega_max_rps: speed limits [rad/s]
    """
    beta = _per_rotor("azimuth_rad", azimuth_rad)
    arm = _per_rotor("arm_m", arm_m)
    sgn = _per_rotor("yaw_sign", yaw_sign)
    b = _per_rotor("lift_coeff", lift_coeff)
    ups = _per_rotor("drag_coeff", drag_coeff)
    om_lo = _per_rotor("omega_min_rps", omega_min_rps)
    om_hi = _per_rotor("omega_max_rps", omega_max_rps)
    if any(s not in (1.0, -1.0) for s in sgn):
        raise ValueError(f"mixer: yaw_sign must be +1 or -1, got {sgn}")
    if any(not (0.0 <= lo < hi) for lo, hi in zip(om_lo, om_hi)):
        raise ValueError("mixer: need 0 <= omega_min < omega_max for every rotor")
    if any(v <= 0.0 for v in b + ups + arm):
        raise ValueError("mixer: lift_coeff, drag_coeff and arm_m must be > 0")
    m = np.array([
        b,
        [b[r] * arm[r] * math.sin(beta[r]) for r in range(N_ROTORS)],
        [-b[r] * arm[r] * math.cos(beta[r]) for r in range(N_ROTORS)],
        [sgn[r] * ups[r] for r in range(N_ROTORS)],
    ])
    inv = m.T @ np.linalg.inv(m @ m.T)
    w_min = tuple(v * v for v in om_lo)
    w_max = tuple(v * v for v in om_hi)
    col0 = inv[:, 0]
    if np.any(col0 <= 0.0):
        raise ValueError("mixer: pure-thrust allocation must load every rotor (check the table)")
    return Mixer(mix=tuple(tuple(float(x) for x in row) for row in m),
                 inverse=tuple(tuple(float(x) for x in row) for row in inv),  # type: ignore[misc]
                 w_min=w_min, w_max=w_max, omega_min_rps=om_lo, omega_max_rps=om_hi, yaw_sign=sgn,
                 thrust_min_n=float(max(w_min[r] / col0[r] for r in range(N_ROTORS))),
                 thrust_max_n=float(min(w_max[r] / col0[r] for r in range(N_ROTORS))))


def paper_hexa_mixer(arm_m: float, lift_coeff: float, drag_coeff: float,
                     omega_min_rps: float, omega_max_rps: float) -> Mixer:
    """The paper's hexa (§10.1): β_r = 30° − 60°(r − 1), odd rotors clockwise."""
    return build_mixer([math.radians(30.0 - 60.0 * r) for r in range(N_ROTORS)], arm_m,
                       [1.0, -1.0] * 3, lift_coeff, drag_coeff, omega_min_rps, omega_max_rps)


class MixOutput(NamedTuple):
    """Result of ``mix``.

    w_rad2ps2: clipped squared rotor speeds Ω_r² [(rad/s)²]
    command:   normalised rotor commands c_r ∈ [0, 1]
    applied:   applied wrench (U1 [N], U2, U3, U4 [N·m]) = Mix·w_clipped
    thrust_scale, tilt_scale, yaw_scale: factors applied to U1 (clamp), (U2, U3) and U4 [-]
    """

    w_rad2ps2: tuple[float, ...]
    command: tuple[float, ...]
    applied: tuple[float, float, float, float]
    thrust_scale: float
    tilt_scale: float
    yaw_scale: float


def _max_scale(base: list[float], d: list[float], lo: tuple[float, ...], hi: tuple[float, ...]) -> float:
    """Largest k ∈ [0, 1] with lo ≤ base + k·d ≤ hi for every rotor; −1 if none exists."""
    k_lo = 0.0
    k_hi = 1.0
    for r in range(N_ROTORS):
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


def mix(mixer: Mixer, u1_n: float, u2_nm: float, u3_nm: float, u4_nm: float) -> MixOutput:
    """Allocate the wrench (U1 [N], U2, U3, U4 [N·m]) to the rotors with §10.2's priority."""
    lo, hi = mixer.w_min, mixer.w_max
    u1 = u1_n
    if u1 < mixer.thrust_min_n:
        u1 = mixer.thrust_min_n
    elif u1 > mixer.thrust_max_n:
        u1 = mixer.thrust_max_n
    w1 = []
    w23 = []
    w4 = []
    base = []
    for i0, i1, i2, i3 in mixer.inverse:
        a = i0 * u1
        b = i1 * u2_nm + i2 * u3_nm
        w1.append(a)
        w23.append(b)
        w4.append(i3 * u4_nm)
        base.append(a + b)
    k23 = 1.0
    k4 = _max_scale(base, w4, lo, hi)
    if k4 < 0.0:
        k23 = _max_scale(w1, w23, lo, hi)  # w1 alone is feasible, so k23 >= 0 up to rounding
        if k23 < 0.0:
            k23 = 0.0
        base = [w1[r] + k23 * w23[r] for r in range(N_ROTORS)]
        k4 = _max_scale(base, w4, lo, hi)
        if k4 < 0.0:
            k4 = 0.0
    w = []
    cmd = []
    f = t_roll = t_pitch = t_yaw = 0.0
    m0, m1, m2, m3 = mixer.mix
    om_min, om_max = mixer.omega_min_rps, mixer.omega_max_rps
    for r in range(N_ROTORS):
        wr = base[r] + k4 * w4[r]
        if wr < lo[r]:
            wr = lo[r]
        elif wr > hi[r]:
            wr = hi[r]
        w.append(wr)
        f += m0[r] * wr
        t_roll += m1[r] * wr
        t_pitch += m2[r] * wr
        t_yaw += m3[r] * wr
        om_lo = om_min[r]
        c = (math.sqrt(wr) - om_lo) / (om_max[r] - om_lo)
        cmd.append(0.0 if c < 0.0 else (1.0 if c > 1.0 else c))
    return MixOutput(tuple(w), tuple(cmd), (f, t_roll, t_pitch, t_yaw),
                     u1 / u1_n if u1_n != 0.0 else 1.0, k23, k4)


def allocate(mixer: Mixer, u1_n: float, u2_nm: float, u3_nm: float, u4_nm: float) -> tuple[float, ...]:
    """Unlimited minimum-norm allocation w = Mix⁺·U [(rad/s)²]; entries may be negative.

    For the paper's channel-level mode, where the mixer only supplies Ω̄ (§1.3).
    """
    return tuple(row[0] * u1_n + row[1] * u2_nm + row[2] * u3_nm + row[3] * u4_nm
                 for row in mixer.inverse)


def omega_bar_rps(mixer: Mixer, omega_rps: Sequence[float]) -> float:
    """Ω̄ = Σ_CCW Ω_r − Σ_CW Ω_r [rad/s], net rotor speed along +z for G_a of §1.2.

    For the paper's hexa: (Ω2 + Ω4 + Ω6) − (Ω1 + Ω3 + Ω5).
    """
    s = 0.0
    for r in range(N_ROTORS):
        s -= mixer.yaw_sign[r] * omega_rps[r]
    return s


def omega_bar_from_w(mixer: Mixer, w_rad2ps2: Sequence[float]) -> float:
    """Ω̄ [rad/s] from squared speeds (negative entries, e.g. an unclipped inverse, count as 0)."""
    s = 0.0
    for r in range(N_ROTORS):
        wr = w_rad2ps2[r]
        s -= mixer.yaw_sign[r] * (math.sqrt(wr) if wr > 0.0 else 0.0)
    return s
