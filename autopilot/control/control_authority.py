"""Control authority of a rotor set: the available control authority index and static hover.

Pure analysis (numpy + scipy, not per tick); docs/rotor_failure.md gives the method and the
results for ``hexa_2kg``. Every function takes plain arrays:

  B       (d, n) effectiveness: wrench rows (U1 [N], U2, U3, U4 [N·m], or a subset of them) per
          squared rotor speed w_r = Ω_r² [(rad/s)²] (``Airframe.mixing_matrix``);
  lo, hi  (n,) per-rotor range of w [(rad/s)²]; a failed (OFF) rotor has lo = hi = 0, a stuck
          one lo = hi = its stuck w.

The attainable wrench set ``{B w : lo ≤ w ≤ hi}`` is a zonotope: the centre ``B (lo + hi)/2``
plus the sum of the segments ``[−1, 1] · b_j (hi_j − lo_j)/2``. The available control authority
index (ACAI) of Du, Quan, Yang and Cai, "Controllability analysis for multirotor helicopter rotor
degradation and failure", J. Guidance, Control, and Dynamics 38(5), 2015, doi:10.2514/1.G000731
(arXiv:1403.5986) is the distance from a wrench g (hover: (m g, 0, 0, 0)) to the boundary of
that set, negative when g lies outside. Each facet of a zonotope in d dimensions is spanned by
d − 1 of its generators, so the index is the minimum over those normals ξ (unit) of

    Σ_j |ξ·b_j| (hi_j − lo_j)/2 − |ξ·(B (lo + hi)/2 − g)|

(the support half-width along ξ minus the offset of g from the centre), which is this file's
own implementation of that definition. The linearised hover is controllable iff the index is
positive (Du et al., with the rank condition that holds for these airframes).
"""
from __future__ import annotations

import itertools
import math

import numpy as np
from scipy.optimize import linprog

_RANGE_EPS = 1e-12  # relative: a generator shorter than this (failed/stuck rotor) spans nothing


def available_control_authority(b: np.ndarray, lo: np.ndarray, hi: np.ndarray, g: np.ndarray) -> float:
    """ACAI: signed distance from the wrench ``g`` (d,) to the boundary of ``{B w : lo ≤ w ≤ hi}``,
    in the units of B's rows (positive inside). 0 when the set is flat (its generators span
    fewer than d dimensions): no neighbourhood of any wrench is attainable then."""
    b = np.asarray(b, float)
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    g = np.asarray(g, float)
    d = b.shape[0]
    half = 0.5 * (hi - lo)
    gens = b * half                       # (d, n) generator half-lengths as columns
    scale = np.abs(gens).max()
    live = [j for j in range(b.shape[1]) if np.abs(gens[:, j]).max() > _RANGE_EPS * scale]
    if len(live) < d or np.linalg.matrix_rank(gens[:, live]) < d:
        return 0.0
    offset = b @ (0.5 * (lo + hi)) - g    # centre − g
    best = math.inf
    for subset in itertools.combinations(live, d - 1):
        sub = gens[:, list(subset)]
        # ξ: the unit normal of the hyperplane the d − 1 generators span (none if they are dependent)
        u, s, _ = np.linalg.svd(sub, full_matrices=True)
        if s[-1] <= 1e-9 * s[0]:
            continue
        xi = u[:, -1]
        width = float(np.abs(xi @ gens[:, live]).sum())
        best = min(best, width - abs(float(xi @ offset)))
    return best


def _hover_rows(b: np.ndarray, g: np.ndarray, axes: tuple[int, ...]):
    return np.asarray(b, float)[list(axes)], np.asarray(g, float)[list(axes)]


def min_max_hover(b: np.ndarray, lo: np.ndarray, hi: np.ndarray, g: np.ndarray,
                  axes: tuple[int, ...] = (0, 1, 2, 3)) -> np.ndarray | None:
    """The allocation w (n,) with ``B[axes] w = g[axes]`` and ``w ≥ lo`` whose largest entry is
    the smallest (a linear programme); the upper limits ``hi`` bind only rotors with lo = hi
    (failed or stuck), so the result says how far above the others' ``hi`` hover would need.
    None if no such allocation exists at any rotor speed."""
    bb, gg = _hover_rows(b, g, axes)
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    n = bb.shape[1]
    fixed = hi - lo <= _RANGE_EPS * max(float(hi.max()), 1.0)
    # variables (w_1..w_n, t): minimise t subject to w_r − t ≤ 0 for the free rotors
    cost = np.zeros(n + 1)
    cost[-1] = 1.0
    a_ub = np.zeros((n, n + 1))
    for r in range(n):
        if not fixed[r]:
            a_ub[r, r] = 1.0
            a_ub[r, -1] = -1.0
    a_eq = np.hstack([bb, np.zeros((bb.shape[0], 1))])
    bounds = [(lo[r], hi[r] if fixed[r] else None) for r in range(n)] + [(0.0, None)]
    # rows scaled to O(1): thrust and torque coefficients differ by orders of magnitude
    row_scale = 1.0 / np.abs(bb).max(axis=1)
    res = linprog(cost, A_ub=a_ub, b_ub=np.zeros(n), A_eq=a_eq * row_scale[:, None],
                  b_eq=gg * row_scale, bounds=bounds, method="highs")
    if res.status != 0:
        return None
    return np.asarray(res.x[:n])


def hover_yaw_torque_range(b: np.ndarray, lo: np.ndarray, hi: np.ndarray, g: np.ndarray,
                           yaw_row: int = 3) -> tuple[float, float] | None:
    """[min, max] of the yaw torque ``B[yaw_row] w`` over the allocations within ``lo ≤ w ≤ hi``
    that hold thrust, roll and pitch at ``g`` (the other rows); None if none does. Hover with yaw
    held needs 0 inside the interval; with yaw given up the vehicle turns under the torque."""
    b = np.asarray(b, float)
    g = np.asarray(g, float)
    rows = [k for k in range(b.shape[0]) if k != yaw_row]
    bb, gg = b[rows], g[rows]
    row_scale = 1.0 / np.abs(bb).max(axis=1)
    bounds = list(zip(np.asarray(lo, float), np.asarray(hi, float)))
    out = []
    for sign in (1.0, -1.0):
        res = linprog(sign * b[yaw_row] / np.abs(b[yaw_row]).max(), A_eq=bb * row_scale[:, None],
                      b_eq=gg * row_scale, bounds=bounds, method="highs")
        if res.status != 0:
            return None
        out.append(float(b[yaw_row] @ res.x))
    return out[0], out[1]


def rotor_limits_with_failures(w_min: np.ndarray, w_max: np.ndarray, healthy: np.ndarray):
    """(lo, hi) per rotor [(rad/s)²]: a failed rotor (``healthy`` False) is OFF, lo = hi = 0."""
    h = np.asarray(healthy, bool)
    return np.where(h, w_min, 0.0), np.where(h, w_max, 0.0)
