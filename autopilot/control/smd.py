"""Levant's first-order sliding-mode differentiator (SMD), paper eqs. (5), (12), (34);
docs/controller.md §3.1.

Continuous form, input α(t), output η ≈ α̇:
    η     = ζ1 − ε0·|ζ0 − α|^{1/2}·sign(ζ0 − α)
    dζ0/dt = η
    dζ1/dt = −ε1·sign(ζ1 − η) = −ε1·sign(ζ0 − α)        (the two signs agree when ε0 > 0)
Initialisation (docs/controller.md §3.1, not in the paper): ζ0(0) = α(0), ζ1(0) = 0.
Discrete form at step dt (docs/controller.md §3.1): compute η with the current α, then
    ζ0 += dt·η ;  ζ1 += −dt·ε1·sign(ζ0_old − α).
Exact differentiation needs ε1 > sup|α̈| and ε0 ≈ 1.5·√ε1; below that (e.g. the paper's
ε = 0.2) ζ1 is slope-limited to ±ε1 and the estimate lags (docs/controller.md §3.1, §14.3).

Interface shared with ``dsc.py`` so a loop can switch estimators:
    init(params, value) -> state ;  step(params, state, value, dt_s) -> (rate, new_state)
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple


@dataclass(frozen=True, slots=True)
class SmdParams:
    """Gains of eq. (12).

    eps0: ε0 [unit^{1/2}/s] (η = ζ1 − ε0·|ζ0 − α|^{1/2}·sign(ζ0 − α))
    eps1: ε1 [unit/s²], slope limit of ζ1; must exceed sup|α̈| for exact differentiation
    Defaults: the paper's 0.2, 0.2 (docs/controller.md §13.3).
    """

    eps0: float = 0.2
    eps1: float = 0.2


class SmdState(NamedTuple):
    zeta0: float  # ζ0, tracks α [unit]
    zeta1: float  # ζ1, tracks α̇ [unit/s]


def smd_init(params: SmdParams, value: float) -> SmdState:
    """ζ0(0) = α(0), ζ1(0) = 0 (docs/controller.md §3.1)."""
    return SmdState(value, 0.0)


def smd_output(params: SmdParams, state: SmdState, value: float) -> float:
    """η = ζ1 − ε0·|ζ0 − α|^{1/2}·sign(ζ0 − α)  [unit/s]  (eq. 12, first line)."""
    e = state.zeta0 - value
    if e > 0.0:
        return state.zeta1 - params.eps0 * math.sqrt(e)
    if e < 0.0:
        return state.zeta1 + params.eps0 * math.sqrt(-e)
    return state.zeta1


def smd_advance(params: SmdParams, state: SmdState, value: float, eta: float, dt_s: float) -> SmdState:
    """Forward-Euler update with this sample's α = value and η (docs/controller.md §3.1 discrete form)."""
    e = state.zeta0 - value
    z1 = state.zeta1
    if e > 0.0:
        z1 -= dt_s * params.eps1
    elif e < 0.0:
        z1 += dt_s * params.eps1
    return SmdState(state.zeta0 + dt_s * eta, z1)


def smd_step(params: SmdParams, state: SmdState, value: float, dt_s: float) -> tuple[float, SmdState]:
    """One sample: returns (η ≈ dα/dt [unit/s], new state)."""
    eta = smd_output(params, state, value)
    return eta, smd_advance(params, state, value, eta, dt_s)


init = smd_init
step = smd_step
