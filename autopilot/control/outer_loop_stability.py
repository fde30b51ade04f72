"""How stiff the position loop may be before the cascade goes unstable: the sampled-data model of
one horizontal axis behind the bounded barrier gain (docs/envelope_mechanism.md).

Model (per axis, in the error coordinates of docs/controller.md §8.2, reference feed-forward cancelled):

    x' = v,   v' = a,   a' = ω_att (a_held − a)          attitude loop as a first-order lag
    a_held = −K x[k−1] − (c2 + ½) v[k−1]                 computed each outer sample, applied one
                                                         sample later (held T_outer)

with the position stiffness K = (c2 + ½)(c1 + c̄) + ξ: eq. (35)'s ξ s1 on top of the linear
terms of (30) and (35). ω_att is the attitude loop's bandwidth, ATT_C1 (roll/pitch): the rate
loop (1 + λ)(c2_att + 1) is several times faster and hides the rotor lag inside it. The
critical stiffness K_crit is where the discrete closed loop's spectral radius reaches 1.

Checked against the simulation (bench/envelope_mechanism.py --constant-margins): with the flight
preset the model gives K_crit ≈ 50 s⁻², the in-process cascade holds a constant margin of
0.15 m (K = 51.6) and diverges at 0.14 m (K = 58.2): the model is on the safe side by ≤ 15 %.
Without the one-sample delay the model would allow K ≈ 68 (unsafe), with the 30 ms rotor lag
as a second lag K ≈ 35 (safe by 30-40 %).
"""
from __future__ import annotations

import math

import numpy as np


def _spectral_radius(stiffness: float, damping: float, dt_s: float, att_bandwidth_rps: float) -> float:
    """Spectral radius of the model's closed loop over one outer period, state (x, v, a, held
    command). The plant's zero-order-hold step in closed form (numpy only: the autopilot does
    not load scipy): a(T) = u + (a0 - u) e, v(T) = v0 + u T + (a0 - u)(1 - e)/w,
    x(T) = x0 + v0 T + u T^2/2 + (a0 - u)(T/w - (1 - e)/w^2), e = exp(-w T)."""
    w, dt = att_bandwidth_rps, dt_s
    e = math.exp(-w * dt)
    g1 = (1.0 - e) / w
    g2 = dt / w - (1.0 - e) / (w * w)
    closed = np.array([
        [1.0, dt, g2, 0.5 * dt * dt - g2],
        [0.0, 1.0, g1, dt - g1],
        [0.0, 0.0, e, 1.0 - e],
        [-stiffness, -damping, 0.0, 0.0],
    ])
    return float(np.max(np.abs(np.linalg.eigvals(closed))))


def attitude_bandwidth_rps(attitude) -> float:
    """ω_att of the model [rad/s]: the slower of roll's and pitch's ATT_C1 (``attitude``: the
    controller's three AttitudeChannelParams, roll, pitch, yaw)."""
    return min(attitude[0].c1, attitude[1].c1)


def critical_stiffness(c2: float, dt_outer_s: float, att_bandwidth_rps: float) -> float:
    """K_crit [1/s²]: the largest position stiffness K for which the model (module docstring)
    is stable, for the velocity gain c2 + ½ [1/s], outer period [s] and attitude bandwidth [rad/s].
    Raises ValueError if the loop is unstable even at K → 0 (no stiffness budget at all)."""
    if dt_outer_s <= 0.0 or att_bandwidth_rps <= 0.0:
        raise ValueError("the outer period and the attitude bandwidth must be > 0")
    damping = c2 + 0.5
    lo = 1e-6
    if _spectral_radius(lo, damping, dt_outer_s, att_bandwidth_rps) >= 1.0:
        raise ValueError(f"the position loop's velocity gain c2 + 1/2 = {damping:g} 1/s is unstable at "
                         f"{1.0 / dt_outer_s:g} Hz behind a {att_bandwidth_rps:g} rad/s attitude loop")
    hi = 1.0
    while _spectral_radius(hi, damping, dt_outer_s, att_bandwidth_rps) < 1.0:
        hi *= 2.0
        if hi > 1e9:
            return float("inf")
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if _spectral_radius(mid, damping, dt_outer_s, att_bandwidth_rps) < 1.0:
            lo = mid
        else:
            hi = mid
    return lo
