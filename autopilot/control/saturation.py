"""Input saturation, its smooth stand-in ρ and the auxiliary anti-windup system;
docs/controller.md §4 (paper Step i,2).

    sat_N(v) = sign(v)·min(|v|, N)
    ρ_N(v)   = N·tanh(v/N),   sat(ϑ) = ρ(ϑ) + ς(ϑ),  |ς| ≤ N·(1 − tanh 1)   (§4)
    dħ/dt    = −ħ + ρ(ϑ) − ϑ,  ħ(0) = 0                                      (§4)

The auxiliary input ϑ is the value actually sent to the actuator: the held event-triggered
command (paper), or — when rotor limits bind — the mixer's applied channel input (§10.2).
ħ is forward-Euler integrated (§13.4). For |ϑ| ≪ N, ρ(ϑ) − ϑ ≈ −ϑ³/(3N²), so ħ stays ≈ 0.
"""
from __future__ import annotations

import math


def sat(value: float, limit: float) -> float:
    """sat_N(v) = sign(v)·min(|v|, N) [unit of v]; limit N > 0."""
    if value > limit:
        return limit
    if value < -limit:
        return -limit
    return value


def rho(value: float, limit: float) -> float:
    """ρ_N(v) = N·tanh(v/N) [unit of v] (§4)."""
    return limit * math.tanh(value / limit)


def saturation_gap_bound(limit: float) -> float:
    """D = N·(1 − tanh 1): the bound on |sat(v) − ρ(v)|, reached at |v| = N (§4)."""
    return limit * (1.0 - math.tanh(1.0))


def aux_rate(hbar: float, vartheta: float, limit: float) -> float:
    """dħ/dt = −ħ + ρ(ϑ) − ϑ [unit/s] (§4)."""
    return -hbar + limit * math.tanh(vartheta / limit) - vartheta


def aux_step(hbar: float, vartheta: float, limit: float, dt_s: float) -> float:
    """ħ after one forward-Euler step of dt_s [s] with the applied ϑ held (§4, §13.4)."""
    return hbar + dt_s * (-hbar + limit * math.tanh(vartheta / limit) - vartheta)
