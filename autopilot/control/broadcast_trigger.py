"""Neighbour-broadcast trigger: when a vehicle republishes the tracking-error vector
e_i = y_i − y_{i,0} that its neighbours use in the consensus error (docs/controller.md §5.1).

Rules:
  "every_tick": publish every sample (the paper's assumption of continuous exchange, §7);
  "relative":   publish when ‖e − e_sent‖₂ ≥ λ·‖e_sent‖₂ + μ (the relative rule of eq. (13),
                with its own λ, μ, applied to the vector), or when ``max_silence_ticks`` samples
                have passed since the last publication (a keep-alive; 0 disables it).
The first sample always publishes. Pure: the caller keeps ``last_sent`` and the tick count.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

from contracts.config_error import ConfigError


@dataclass(frozen=True, slots=True)
class BroadcastTriggerParams:
    """mode: "every_tick" | "relative"; lam: λ ∈ [0, 1) [-]; mu: μ > 0 [rad];
    max_silence_ticks: publish at least every this many samples (0: no keep-alive) [-]."""

    mode: str = "every_tick"
    lam: float = 0.1
    mu: float = 1e-3
    max_silence_ticks: int = 0

    def __post_init__(self) -> None:
        if self.mode not in ("every_tick", "relative"):
            raise ConfigError(f"broadcast.mode: expected every_tick or relative, got {self.mode!r}")
        if not 0.0 <= self.lam < 1.0:
            raise ConfigError(f"broadcast.lam: λ must be in [0, 1), got {self.lam}")
        if not self.mu > 0.0:
            raise ConfigError(f"broadcast.mu: μ must be > 0, got {self.mu}")
        if self.max_silence_ticks < 0:
            raise ConfigError(f"broadcast.max_silence_ticks: must be >= 0, got {self.max_silence_ticks}")


def broadcast_due(params: BroadcastTriggerParams, last_sent: Sequence[float] | None,
                  current: Sequence[float], ticks_since_sent: int) -> bool:
    """True when ``current`` must be published.

    last_sent:        the vector last published, None if nothing was published yet
    current:          this sample's vector (same length)
    ticks_since_sent: samples elapsed since the last publication [-]
    """
    if last_sent is None or params.mode == "every_tick":
        return True
    if params.max_silence_ticks and ticks_since_sent >= params.max_silence_ticks:
        return True
    de2 = 0.0
    s2 = 0.0
    for a, b in zip(current, last_sent, strict=True):
        d = a - b
        de2 += d * d
        s2 += b * b
    return math.sqrt(de2) >= params.lam * math.sqrt(s2) + params.mu
