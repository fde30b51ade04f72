"""Event-triggered actuator update: paper eq. (13) and the comparison rules of Table 1;
docs/controller.md §6.

The actuator holds ϑ = ω(t_h) until the measurement error e = ω − ϑ (checked once per
controller sample) reaches the strategy's threshold:

| strategy    | update when                                              | docs |
|-------------|----------------------------------------------------------|------|
| "fixed"     | |e| ≥ m_fix                                              | §6.1 |
| "switching" | |ϑ| < D: |e| ≥ λ|ϑ| + μ ;  |ϑ| ≥ D: |e| ≥ m_sw           | §6.1 |
| "relative"  | |e| ≥ λ|ϑ| + μ    (eq. 13, the paper's rule)             | §6.1 |

The first sample is always an event. Between events |ω − ϑ| < threshold(ϑ) at every checked
sample, which is eq. (14): ϑ = (ω − k2 μ)/(1 + k1 λ), |k1|, |k2| ≤ 1 for the relative rule.
Defaults of the extras (docs/controller.md §6.2): m_fix = μ, D = 1, m_sw = λ·D + μ.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

from contracts.config_error import ConfigError

STRATEGIES = ("fixed", "switching", "relative")


@dataclass(frozen=True, slots=True)
class TriggerParams:
    """Parameters of one channel's actuator trigger.

    strategy:     "fixed" | "switching" | "relative"
    lam:          λ ∈ (0, 1), relative gain [-]
    mu:           μ > 0, absolute floor [unit of ω, rad/s² for the attitude channels]
    m_fix:        fixed threshold [unit of ω]; None → μ
    switch_level: D, |ϑ| at which "switching" changes rule [unit of ω]; default 1
    m_sw:         fixed threshold of "switching" above D [unit of ω]; None → λ·D + μ
    """

    strategy: str = "relative"
    lam: float = 0.8
    mu: float = 0.05
    m_fix: float | None = None
    switch_level: float = 1.0
    m_sw: float | None = None

    def __post_init__(self) -> None:
        if self.strategy not in STRATEGIES:
            raise ConfigError(f"trigger.strategy: expected fixed, switching or relative, got {self.strategy!r}")
        if not 0.0 < self.lam < 1.0:
            raise ConfigError(f"trigger.lam: λ must be in (0, 1), got {self.lam}")
        if not self.mu > 0.0:
            raise ConfigError(f"trigger.mu: μ must be > 0, got {self.mu}")
        if self.m_fix is None:
            object.__setattr__(self, "m_fix", self.mu)
        if self.m_sw is None:
            object.__setattr__(self, "m_sw", self.lam * self.switch_level + self.mu)
        if not (self.m_fix > 0.0 and self.m_sw > 0.0 and self.switch_level > 0.0):
            raise ConfigError("trigger: m_fix, m_sw and switch_level must be > 0")


def threshold(params: TriggerParams, held: float) -> float:
    """The strategy's threshold on |ω − ϑ| for the held value ϑ [unit of ω]."""
    s = params.strategy
    if s == "relative":
        return params.lam * abs(held) + params.mu
    if s == "fixed":
        return params.m_fix  # type: ignore[return-value]
    a = abs(held)
    if a < params.switch_level:
        return params.lam * a + params.mu
    return params.m_sw  # type: ignore[return-value]


def trigger_step(params: TriggerParams, held: float, omega: float, first: bool) -> tuple[float, bool]:
    """Check the rule at one sample: returns (ϑ to apply, fired).

    held:  ϑ currently held by the actuator [unit of ω]
    omega: the continuous control ω of this sample, eq. (15) [unit of ω]
    first: True at the first sample (always an event)
    """
    if first:
        return omega, True
    e = omega - held
    if e < 0.0:
        e = -e
    s = params.strategy
    if s == "relative":
        thr = params.lam * (held if held >= 0.0 else -held) + params.mu
    elif s == "fixed":
        thr = params.m_fix
    else:
        a = held if held >= 0.0 else -held
        thr = params.lam * a + params.mu if a < params.switch_level else params.m_sw
    if e >= thr:  # type: ignore[operator]
        return omega, True
    return held, False


class TriggerState(NamedTuple):
    """Held actuator value and event counter; events == 0 means no sample seen yet."""

    held: float = 0.0
    events: int = 0


def trigger_tick(params: TriggerParams, state: TriggerState, omega: float) -> tuple[float, bool, TriggerState]:
    """trigger_step plus event counting: returns (ϑ, fired, new state)."""
    held, fired = trigger_step(params, state.held, omega, state.events == 0)
    if fired:
        return held, True, tuple.__new__(TriggerState, (held, state.events + 1))  # = TriggerState(...), per-tick speed
    return held, False, state
