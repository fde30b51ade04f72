"""The run report: per-vehicle figures from a ``RunHistory`` and the mission (pure numpy).

JSON schema (one entry of ``runs``; all figures over the recorded samples)::

    {"strategy": "relative", "diverged_at_s": null,
     "vehicles": [{"sysid": 1, "samples": 30000,
        "events": {"roll": n, "pitch": n, "yaw": n},          # actuator events (eq. 13)
        "event_fraction": {...},                              # events / samples
        "envelope_violations": {"x": n, "y": n, "z": n},       # samples with y outside (k_c, kbar_c)
        "first_violation_s": {"x": t | null, ...},            # mission time of the first one
        "min_normalised_margin": {"x": m, ...},                # min over t of 1 - |chi|, chi = s/k_b (s>0) or s/k_a
        "max_abs_error_m": {...}, "rms_error_m": {...}, "rms_error_m_after_5s": {...},
        "attitude_error_rad": {"max_after_5s": {...}, "rms_after_5s": {...}},   # y_i - y_{i,0}
        "saturated_fraction": {"roll": f, ...},                # |theta| >= u_N of that vehicle and channel
        "barrier_guard_samples": {"x": n, ...},
        "neighbour_messages": {"sent": n, "received": n}}]}
"""
from __future__ import annotations

import math

import numpy as np

from contracts.mission import AXES, Bound, Mission
from fleet.history import RunHistory

CHANNELS = ("roll", "pitch", "yaw")

#: Table 1 of the paper (events, read as the roll channel, 30 s at 1 ms).
PAPER_TABLE_1 = {
    "fixed": (4287, 4081, 4383, 3813),
    "switching": (1538, 1694, 2367, 2103),
    "relative": (1192, 1438, 2089, 1624),
}


def bound_values(bound: Bound, t_s: np.ndarray) -> np.ndarray:
    """Vectorised ``Bound.value`` [m]."""
    v = bound.constant_m + bound.rate_mps * t_s
    for s in bound.sines:
        v = v + s.amplitude_m * np.sin(s.angular_rate_rps * t_s + s.phase_rad)
    return v


def envelope_arrays(mission: Mission, instance: int, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) absolute bounds [m] of one vehicle, shape (T, 3)."""
    off = mission.offset(instance)
    lo = np.stack([bound_values(mission.envelope[n].lower, t_s) + off[n] for n in range(3)], axis=1)
    hi = np.stack([bound_values(mission.envelope[n].upper, t_s) + off[n] for n in range(3)], axis=1)
    return lo, hi


def _per_axis(values) -> dict:
    return {AXES[n]: float(values[n]) for n in range(3)}


def _per_channel(values) -> dict:
    return {CHANNELS[q]: float(values[q]) for q in range(3)}


def vehicle_report(h: RunHistory, mission: Mission, i: int, u_limit: tuple[float, float, float],
                   neighbour_sent: int, neighbour_received: int) -> dict:
    t = h.t_s
    T = len(t)
    pos, ref = h.pos_w_m[:, i, :], h.ref_w_m[:, i, :]
    lo, hi = envelope_arrays(mission, i, t)
    s = pos - ref
    ka, kb = ref - lo, hi - ref
    with np.errstate(divide="ignore", invalid="ignore"):
        chi = np.where(s > 0.0, s / kb, s / ka)
    margin = 1.0 - np.abs(chi)
    outside = (pos <= lo) | (pos >= hi) | ~np.isfinite(pos)
    violations = outside.sum(axis=0)
    first = [float(t[np.argmax(outside[:, n])]) if outside[:, n].any() else None for n in range(3)]
    late = t >= 5.0
    err = np.abs(s)
    att_err = h.euler_rad[:, i, :] - h.att_ref_rad[:, i, :]
    att_err = (att_err + math.pi) % (2.0 * math.pi) - math.pi
    events = h.events[:, i, :].sum(axis=0)

    def rms(x):
        return np.sqrt(np.mean(x * x, axis=0)) if len(x) else np.full(3, math.nan)

    def mx(x):
        return np.max(x, axis=0) if len(x) else np.full(3, math.nan)

    return {
        "sysid": i + 1,
        "samples": T,
        "events": {CHANNELS[q]: int(events[q]) for q in range(3)},
        "event_fraction": _per_channel(events / max(T, 1)),
        "envelope_violations": {AXES[n]: int(violations[n]) for n in range(3)},
        "first_violation_s": {AXES[n]: first[n] for n in range(3)},
        "min_normalised_margin": _per_axis(np.nanmin(np.where(np.isfinite(margin), margin, -np.inf), axis=0)
                                           if T else np.full(3, math.nan)),   # no sample: a flight cut before the helix
        "max_abs_error_m": _per_axis(mx(err)),
        "rms_error_m": _per_axis(rms(s)),
        "rms_error_m_after_5s": _per_axis(rms(s[late])),
        "attitude_error_rad": {"max_after_5s": _per_channel(mx(np.abs(att_err[late]))),
                               "rms_after_5s": _per_channel(rms(att_err[late]))},
        "saturated_fraction": _per_channel((np.abs(h.held_cmd[:, i, :]) >= np.asarray(u_limit)).mean(axis=0)
                                           if T else np.zeros(3)),
        "barrier_guard_samples": {AXES[n]: int(h.barrier[:, i, n].sum()) for n in range(3)},
        "neighbour_messages": {"sent": int(neighbour_sent), "received": int(neighbour_received)},
    }


def table1_markdown(runs: list[dict]) -> str:
    """Measured roll-channel events beside Table 1 of the paper, one row per strategy."""
    if not runs:
        return ""
    n = len(runs[0]["vehicles"])
    head = "| strategy | " + " | ".join(f"UAV{i + 1} measured (paper)" for i in range(n)) + " |"
    sep = "|---|" + "---|" * n
    caption = ("Roll-channel actuator events per vehicle over the run, measured, with the paper's Table 1 "
               "figure in brackets (30 s at 1 ms):")
    rows = [caption, "", head, sep]
    for run in runs:
        paper = PAPER_TABLE_1.get(run["strategy"], ())
        cells = []
        for i, v in enumerate(run["vehicles"]):
            p = f" ({paper[i]})" if i < len(paper) else ""
            cells.append(f"lost{p}" if "lost" in v else f"{v['events']['roll']}{p}")
        rows.append(f"| {run['strategy']} | " + " | ".join(cells) + " |")
    return "\n".join(rows) + "\n"
