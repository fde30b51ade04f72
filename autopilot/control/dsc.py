"""Dynamic-surface (DSC) first-order filter as a derivative estimator; docs/controller.md §3.2
(the paper's Fig. 8 comparison against the SMD).

    τ·ȧ_f + a_f = a,      ȧ ≈ (a − a_f)/τ
Discrete (forward Euler, docs/controller.md §13.4): rate = (a − a_f)/τ with this sample's a, then
a_f += dt·rate. Initialisation a_f(0) = a(0), so the first estimate is 0 (like the SMD).
For a ramp a = s·t the estimate converges to s as 1 − (1 − dt/τ)^k ≈ 1 − exp(−t/τ).

Same interface as ``smd.py``: init(params, value) -> state ; step(params, state, value, dt_s)
-> (rate, new_state).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple


@dataclass(frozen=True, slots=True)
class DscParams:
    """tau_s: filter time constant τ [s] (docs/controller.md §13.2 default 0.05 s)."""

    tau_s: float = 0.05

    def __post_init__(self) -> None:
        if not self.tau_s > 0.0:
            raise ValueError(f"DscParams.tau_s must be > 0, got {self.tau_s}")


class DscState(NamedTuple):
    filtered: float  # a_f [unit]


def dsc_init(params: DscParams, value: float) -> DscState:
    """a_f(0) = a(0)."""
    return DscState(value)


def dsc_step(params: DscParams, state: DscState, value: float, dt_s: float) -> tuple[float, DscState]:
    """One sample: returns (ȧ estimate (a − a_f)/τ [unit/s], new state)."""
    rate = (value - state.filtered) / params.tau_s
    return rate, DscState(state.filtered + dt_s * rate)


init = dsc_init
step = dsc_step
