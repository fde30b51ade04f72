"""The onboard estimator's error against the truth, per vehicle: what the reports (in process,
SITL, sweep rows) give beside the envelope figures on the raw feed.

Per exchange the vehicle's estimate (the pose its controller flew on: W position, velocity,
Euler angles of B in W) is compared with the plant's true state at the same instant; exchanges
before the navigator aligned (NaN rows) are left out. Figures per vehicle: RMS and largest norm
of the position error [m] and the velocity error [m/s], and of the attitude error [rad] (the angle
of the rotation between the estimated and the true attitude).
"""
from __future__ import annotations

import numpy as np

from contracts.rotation import euler_to_quat


def _norm_figures(err: np.ndarray) -> dict:
    if not len(err):
        return {"rms": None, "max": None}
    return {"rms": float(np.sqrt(np.mean(err * err))), "max": float(err.max())}


def estimator_error_figures(estimate: np.ndarray, truth: np.ndarray) -> list[dict]:
    """``estimate``, ``truth``: (X, N, 9) rows of position, velocity, Euler angles per exchange and
    vehicle (``estimate`` NaN before alignment); one dict per vehicle (module docstring)."""
    out = []
    for i in range(estimate.shape[1]):
        ok = np.isfinite(estimate[:, i, 0])
        e, t = estimate[ok, i], truth[ok, i]
        q_e, q_t = euler_to_quat(e[:, 6:9]), euler_to_quat(t[:, 6:9])
        dot = np.clip(np.abs(np.sum(q_e * q_t, axis=1)), 0.0, 1.0)
        out.append({"sysid": i + 1, "exchanges": int(ok.sum()),
                    "position_m": _norm_figures(np.linalg.norm(e[:, 0:3] - t[:, 0:3], axis=1)),
                    "velocity_mps": _norm_figures(np.linalg.norm(e[:, 3:6] - t[:, 3:6], axis=1)),
                    "attitude_rad": _norm_figures(2.0 * np.arccos(dot))})
    return out
