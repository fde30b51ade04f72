"""Attitude conventions: the one documented place (docs/controller.md §1.1).

Frames
  * ``W`` (world): x, y horizontal, z **up**; gravity is −g e3. ``B`` (body): FLU, x forward,
    y left, z up.
  * ``NED`` / ``FRD``: MAVLink's frames. ``F = diag(1, −1, −1)`` maps W → NED and FLU → FRD
    (F is the rotation by π about x, F = Fᵀ = F⁻¹). So W's x axis is north and W's y axis is
    west; ``pos_ned = F pos_w``, ``vel_ned = F vel_w``, ``omega_frd = F omega_flu``.

Euler angles: Z-Y-X (yaw ψ, pitch θ, roll φ), ``R = Rz(ψ) Ry(θ) Rx(φ)`` maps B → W. Arrays
hold (roll, pitch, yaw) in that order. Angles from matrices/quaternions: roll, yaw in
(−π, π], pitch in [−π/2, π/2].

Quaternions: unit, Hamilton product, scalar first ``(w, x, y, z)``, body → world, i.e. a
vector v_b in B is ``v_w = q ⊗ (0, v_b) ⊗ q*``. The sign is fixed to ``w ≥ 0`` where this
module builds a quaternion from Euler angles or a matrix (q and −q are the same attitude).

NED/FRD attitude: ``R_ned_frd = F R_w_flu F``. Since F Rx(φ) F = Rx(φ), F Ry(θ) F = Ry(−θ),
F Rz(ψ) F = Rz(−ψ): roll_frd = roll, pitch_frd = −pitch, yaw_frd = −yaw, and the quaternion
maps as ``(w, x, y, z) → (w, x, −y, −z)``. Every conversion here is its own inverse.

All functions are numpy-vectorised over leading axes: ``euler`` (..., 3), ``quat`` (..., 4),
rotation matrices (..., 3, 3).
"""
from __future__ import annotations

import numpy as np

FLIP = np.diag([1.0, -1.0, -1.0])  # F: W <-> NED and FLU <-> FRD


def euler_to_rotmat(euler_rad: np.ndarray) -> np.ndarray:
    """(…, 3) roll, pitch, yaw [rad] -> (…, 3, 3) R = Rz Ry Rx, body -> world (docs/controller.md §1.1)."""
    e = np.asarray(euler_rad, dtype=float)
    cf, sf = np.cos(e[..., 0]), np.sin(e[..., 0])
    ct, st = np.cos(e[..., 1]), np.sin(e[..., 1])
    cp, sp = np.cos(e[..., 2]), np.sin(e[..., 2])
    r = np.empty(e.shape[:-1] + (3, 3))
    r[..., 0, 0] = cp * ct
    r[..., 0, 1] = cp * st * sf - sp * cf
    r[..., 0, 2] = sp * sf + cp * st * cf
    r[..., 1, 0] = sp * ct
    r[..., 1, 1] = cp * cf + sp * st * sf
    r[..., 1, 2] = sp * st * cf - cp * sf
    r[..., 2, 0] = -st
    r[..., 2, 1] = ct * sf
    r[..., 2, 2] = ct * cf
    return r


def rotmat_to_euler(r: np.ndarray) -> np.ndarray:
    """(…, 3, 3) body -> world matrix -> (…, 3) roll, pitch, yaw [rad] (Z-Y-X)."""
    r = np.asarray(r, dtype=float)
    roll = np.arctan2(r[..., 2, 1], r[..., 2, 2])
    pitch = np.arcsin(np.clip(-r[..., 2, 0], -1.0, 1.0))
    yaw = np.arctan2(r[..., 1, 0], r[..., 0, 0])
    return np.stack([roll, pitch, yaw], axis=-1)


def euler_to_quat(euler_rad: np.ndarray) -> np.ndarray:
    """(…, 3) roll, pitch, yaw [rad] -> (…, 4) unit quaternion (w, x, y, z), w ≥ 0."""
    e = np.asarray(euler_rad, dtype=float)
    cf, sf = np.cos(e[..., 0] / 2), np.sin(e[..., 0] / 2)
    ct, st = np.cos(e[..., 1] / 2), np.sin(e[..., 1] / 2)
    cp, sp = np.cos(e[..., 2] / 2), np.sin(e[..., 2] / 2)
    q = np.stack([cp * ct * cf + sp * st * sf,
                  cp * ct * sf - sp * st * cf,
                  cp * st * cf + sp * ct * sf,
                  sp * ct * cf - cp * st * sf], axis=-1)
    return np.where(q[..., :1] < 0.0, -q, q)


def quat_to_euler(quat_wb: np.ndarray) -> np.ndarray:
    """(…, 4) unit quaternion (w, x, y, z) -> (…, 3) roll, pitch, yaw [rad]."""
    q = np.asarray(quat_wb, dtype=float)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    roll = np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return np.stack([roll, pitch, yaw], axis=-1)


def quat_to_rotmat(quat_wb: np.ndarray) -> np.ndarray:
    """(…, 4) unit quaternion (w, x, y, z) -> (…, 3, 3) body -> world matrix."""
    q = np.asarray(quat_wb, dtype=float)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    r = np.empty(q.shape[:-1] + (3, 3))
    r[..., 0, 0] = 1 - 2 * (y * y + z * z)
    r[..., 0, 1] = 2 * (x * y - w * z)
    r[..., 0, 2] = 2 * (x * z + w * y)
    r[..., 1, 0] = 2 * (x * y + w * z)
    r[..., 1, 1] = 1 - 2 * (x * x + z * z)
    r[..., 1, 2] = 2 * (y * z - w * x)
    r[..., 2, 0] = 2 * (x * z - w * y)
    r[..., 2, 1] = 2 * (y * z + w * x)
    r[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return r


def rotmat_to_quat(r: np.ndarray) -> np.ndarray:
    """(…, 3, 3) rotation matrix -> (…, 4) unit quaternion (w, x, y, z), w ≥ 0.

    Shepperd's extraction: of 4w², 4x², 4y², 4z² (each 1 ± the diagonal terms) the largest
    is taken as the pivot and the other three components come from the off-diagonal sums and
    differences divided by it, so no division is by a small number (valid at |pitch| = π/2
    and for rotations by π)."""
    r = np.asarray(r, dtype=float)
    r00, r11, r22 = r[..., 0, 0], r[..., 1, 1], r[..., 2, 2]
    four_sq = np.stack([1.0 + r00 + r11 + r22, 1.0 + r00 - r11 - r22,
                        1.0 - r00 + r11 - r22, 1.0 - r00 - r11 + r22], axis=-1)
    pivot = np.argmax(four_sq, axis=-1)
    big = 0.5 * np.sqrt(np.maximum(np.take_along_axis(four_sq, pivot[..., None], -1)[..., 0], 0.0))
    d = 0.25 / big
    s_wx, s_wy, s_wz = r[..., 2, 1] - r[..., 1, 2], r[..., 0, 2] - r[..., 2, 0], r[..., 1, 0] - r[..., 0, 1]
    s_xy, s_xz, s_yz = r[..., 0, 1] + r[..., 1, 0], r[..., 0, 2] + r[..., 2, 0], r[..., 1, 2] + r[..., 2, 1]
    candidates = np.stack([np.stack([big, s_wx * d, s_wy * d, s_wz * d], -1),
                           np.stack([s_wx * d, big, s_xy * d, s_xz * d], -1),
                           np.stack([s_wy * d, s_xy * d, big, s_yz * d], -1),
                           np.stack([s_wz * d, s_xz * d, s_yz * d, big], -1)], axis=-2)
    q = np.take_along_axis(candidates, pivot[..., None, None], -2)[..., 0, :]
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., :1] < 0.0, -q, q)


def euler_rate_matrix(euler_rad: np.ndarray) -> np.ndarray:
    """(…, 3) Euler angles -> (…, 3, 3) T(Θ) with Θ̇ = T(Θ)·ω_b (docs/controller.md §1.1).
    Singular at |pitch| = π/2 (Assumption |φ|, |θ| < π/2)."""
    e = np.asarray(euler_rad, dtype=float)
    cf, sf = np.cos(e[..., 0]), np.sin(e[..., 0])
    ct, tt = np.cos(e[..., 1]), np.tan(e[..., 1])
    t = np.zeros(e.shape[:-1] + (3, 3))
    t[..., 0, 0] = 1.0
    t[..., 0, 1] = sf * tt
    t[..., 0, 2] = cf * tt
    t[..., 1, 1] = cf
    t[..., 1, 2] = -sf
    t[..., 2, 1] = sf / ct
    t[..., 2, 2] = cf / ct
    return t


def body_rates_to_euler_rates(euler_rad: np.ndarray, omega_b_rps: np.ndarray) -> np.ndarray:
    """Θ̇ = T(Θ)·ω_b [rad/s]; shapes (…, 3)."""
    return np.einsum("...ij,...j->...i", euler_rate_matrix(euler_rad), np.asarray(omega_b_rps, float))


def quat_multiply(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product p ⊗ q, scalar first; shapes (…, 4)."""
    p = np.asarray(p, float)
    q = np.asarray(q, float)
    pw, px, py, pz = p[..., 0], p[..., 1], p[..., 2], p[..., 3]
    qw, qx, qy, qz = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack([pw * qw - px * qx - py * qy - pz * qz,
                     pw * qx + px * qw + py * qz - pz * qy,
                     pw * qy - px * qz + py * qw + pz * qx,
                     pw * qz + px * qy - py * qx + pz * qw], axis=-1)


# --- W/FLU <-> NED/FRD (F = diag(1, −1, −1)); each function is its own inverse -----------

def vec_w_to_ned(v_w: np.ndarray) -> np.ndarray:
    """Position or velocity in W -> NED (and back): (x, y, z) -> (x, −y, −z)."""
    return np.asarray(v_w, float) * np.array([1.0, -1.0, -1.0])


def vec_flu_to_frd(v_b: np.ndarray) -> np.ndarray:
    """Body-frame vector (e.g. ω) FLU -> FRD (and back): (x, y, z) -> (x, −y, −z)."""
    return np.asarray(v_b, float) * np.array([1.0, -1.0, -1.0])


def euler_w_to_ned(euler_rad: np.ndarray) -> np.ndarray:
    """Z-Y-X Euler angles of B in W -> of FRD in NED (and back): (φ, θ, ψ) -> (φ, −θ, −ψ)."""
    return np.asarray(euler_rad, float) * np.array([1.0, -1.0, -1.0])


def quat_w_to_ned(quat_wb: np.ndarray) -> np.ndarray:
    """Quaternion FLU->W -> FRD->NED (and back): (w, x, y, z) -> (w, x, −y, −z)
    (R_ned_frd = F R F with F the π-rotation about x)."""
    return np.asarray(quat_wb, float) * np.array([1.0, 1.0, -1.0, -1.0])
