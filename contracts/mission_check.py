"""Semantic checks of a mission before it may be flown (pure).

The barrier-Lyapunov position loop (docs/controller.md §8.1-§8.2, Assumption 3) needs, over the
whole horizon, a finite envelope with lower < upper and the reference strictly inside it
(k_a > 0, k_b > 0). The same checks serve the mission-file loader and the MAVLink mission
validator, which map each problem to a MISSION_ACK code.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from contracts.mission import AXES, Mission

#: spacing of the horizon scan [s]; the paper's envelope terms vary on ~1 s scales.
SCAN_STEP_S = 0.01


@dataclass(frozen=True)
class MissionProblem:
    """One reason a mission cannot be flown; ``field`` names the offending part."""

    field: str
    reason: str

    def __str__(self) -> str:
        return f"{self.field}: {self.reason}"


def check_mission(mission: Mission, horizon_s: float | None = None) -> list[MissionProblem]:
    """All problems of ``mission`` over [0, horizon_s] (default: the helix duration)."""
    h = mission.helix
    problems: list[MissionProblem] = []
    numbers = [*h.centre_m, h.radius_m, h.angular_rate_rps, h.phase_rad, h.climb_rate_mps,
               h.yaw_amplitude_rad, h.yaw_angular_rate_rps, h.duration_s]
    if not all(math.isfinite(v) for v in numbers):
        problems.append(MissionProblem("helix", "non-finite value"))
        return problems
    if h.radius_m < 0.0:
        problems.append(MissionProblem("helix.radius_m", f"must be >= 0, got {h.radius_m}"))
    if h.duration_s <= 0.0:
        problems.append(MissionProblem("helix.duration_s", f"must be > 0, got {h.duration_s}"))
        return problems
    if abs(h.yaw_amplitude_rad) >= math.pi:
        problems.append(MissionProblem("helix.yaw_amplitude_rad", "must be below pi in magnitude"))
    for k, off in enumerate(mission.offsets_m):
        if not all(math.isfinite(v) for v in off):
            problems.append(MissionProblem(f"offsets_m[{k}]", "non-finite value"))
    for n, env in enumerate(mission.envelope):
        for side, b in (("lower", env.lower), ("upper", env.upper)):
            vals = [b.constant_m, b.rate_mps] + [x for s in b.sines for x in
                                                 (s.amplitude_m, s.angular_rate_rps, s.phase_rad)]
            if not all(math.isfinite(v) for v in vals):
                problems.append(MissionProblem(f"envelope.{AXES[n]}.{side}", "non-finite value"))
    if problems:
        return problems
    horizon = h.duration_s if horizon_s is None else horizon_s
    steps = max(1, int(math.ceil(horizon / SCAN_STEP_S)))
    for n in range(3):
        env = mission.envelope[n]
        for k in range(steps + 1):
            t = min(k * SCAN_STEP_S, horizon)
            lo, hi = env.lower.value(t), env.upper.value(t)
            if lo >= hi:
                problems.append(MissionProblem(f"envelope.{AXES[n]}",
                                               f"lower bound {lo:.4g} m >= upper bound {hi:.4g} m at t = {t:.2f} s"))
                break
            ka, kb, _, _ = mission.margins(n, t)
            if ka <= 0.0 or kb <= 0.0:
                where = "start" if k == 0 else f"t = {t:.2f} s"
                problems.append(MissionProblem(
                    f"envelope.{AXES[n]}",
                    f"reference {mission.helix.position(t)[n]:.4g} m outside ({lo:.4g}, {hi:.4g}) m at {where}"))
                break
    return problems


def vehicle_inside_envelope(mission: Mission, instance: int, pos_w_m: tuple[float, float, float],
                            t_s: float = 0.0) -> list[MissionProblem]:
    """The barrier needs the vehicle itself strictly inside its envelope at the start."""
    off = mission.offset(instance)
    problems = []
    for n in range(3):
        env = mission.envelope[n]
        lo, hi = env.lower.value(t_s) + off[n], env.upper.value(t_s) + off[n]
        if not lo < pos_w_m[n] < hi:
            problems.append(MissionProblem(
                f"vehicle {instance + 1} {AXES[n]}",
                f"position {pos_w_m[n]:.4g} m outside its envelope ({lo:.4g}, {hi:.4g}) m at t = {t_s:.2f} s"))
    return problems
