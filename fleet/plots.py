"""PNG plots of a run mirroring the paper's figures (Cao et al. 2021, Figs. 4-15).

Needs the optional ``plot`` extra (matplotlib); drawn off-screen with the Agg backend.
fig04: 3-D helix of every vehicle with its reference; fig05-07: x, y, z of UAV1 with the
time-varying bounds; fig08: tracking errors s_{n,1} of every vehicle; fig09-11: roll, pitch,
yaw of the followers against their references y_{i,0}; fig12-14: held control inputs
theta_{i,q}; fig15: actuator release instants (roll) and inter-event intervals.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from contracts.mission import AXES, Mission  # noqa: E402
from fleet.history import RunHistory  # noqa: E402
from fleet.report import envelope_arrays  # noqa: E402

CHANNELS = ("roll", "pitch", "yaw")


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_plots(hists: dict[str, RunHistory], mission: Mission, out_dir: Path, strategy: str | None = None) -> list[Path]:
    """Write the figure set for one strategy (default: relative if present) into ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    strategy = strategy or ("relative" if "relative" in hists else next(iter(hists)))
    h = hists[strategy]
    t = h.t_s
    n = h.pos_w_m.shape[1]
    paths = []
    # Fig. 4: 3-D trajectories
    fig = plt.figure(figsize=(6, 6))
    ax = fig.add_subplot(projection="3d")
    for i in range(n):
        ax.plot(h.pos_w_m[:, i, 0], h.pos_w_m[:, i, 1], h.pos_w_m[:, i, 2], lw=1, label=f"UAV{i + 1}")
    ax.plot(h.ref_w_m[:, 0, 0], h.ref_w_m[:, 0, 1], h.ref_w_m[:, 0, 2], "k--", lw=1, label="reference")
    ax.set_xlabel("x [m]"), ax.set_ylabel("y [m]"), ax.set_zlabel("z [m]")
    ax.legend(fontsize=7)
    ax.set_title(f"Helix tracking ({strategy})")
    paths.append(_save(fig, out_dir / "fig04_helix_3d.png"))
    # Figs. 5-7: each axis of UAV1 inside its envelope
    lo, hi = envelope_arrays(mission, 0, t)
    for k, axis in enumerate(AXES):
        fig, ax = plt.subplots(figsize=(7, 3.2))
        ax.plot(t, h.pos_w_m[:, 0, k], label=f"UAV1 {axis}")
        ax.plot(t, h.ref_w_m[:, 0, k], "k--", lw=0.8, label="reference")
        ax.plot(t, lo[:, k], "r", lw=0.8, label="bounds")
        ax.plot(t, hi[:, k], "r", lw=0.8)
        ax.set_xlabel("t [s]"), ax.set_ylabel(f"{axis} [m]")
        ax.legend(fontsize=7)
        paths.append(_save(fig, out_dir / f"fig{5 + k:02d}_{axis}_envelope.png"))
    # Fig. 8: tracking errors
    fig, axs = plt.subplots(3, 1, figsize=(7, 6), sharex=True)
    for k, axis in enumerate(AXES):
        for i in range(n):
            axs[k].plot(t, h.pos_w_m[:, i, k] - h.ref_w_m[:, i, k], lw=0.8, label=f"UAV{i + 1}")
        axs[k].set_ylabel(f"s_{axis} [m]")
    axs[0].legend(fontsize=7, ncol=n)
    axs[-1].set_xlabel("t [s]")
    paths.append(_save(fig, out_dir / "fig08_tracking_errors.png"))
    # Figs. 9-11: attitudes
    for q, ch in enumerate(CHANNELS):
        fig, ax = plt.subplots(figsize=(7, 3.2))
        for i in range(n):
            ax.plot(t, h.euler_rad[:, i, q], lw=0.8, label=f"UAV{i + 1}")
        ax.plot(t, h.att_ref_rad[:, 0, q], "k--", lw=0.8, label="reference (UAV1)")
        ax.set_xlabel("t [s]"), ax.set_ylabel(f"{ch} [rad]")
        ax.legend(fontsize=7)
        paths.append(_save(fig, out_dir / f"fig{9 + q:02d}_{ch}.png"))
    # Figs. 12-14: control inputs
    for q, ch in enumerate(CHANNELS):
        fig, ax = plt.subplots(figsize=(7, 3.2))
        for i in range(n):
            ax.plot(t, h.held_cmd[:, i, q], lw=0.6, label=f"UAV{i + 1}")
        ax.set_xlabel("t [s]"), ax.set_ylabel(f"theta_{ch} [rad/s^2]")
        ax.legend(fontsize=7)
        paths.append(_save(fig, out_dir / f"fig{12 + q:02d}_input_{ch}.png"))
    # Fig. 15: release instants and inter-event intervals (roll)
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for i in range(n):
        ev = t[h.events[:, i, 0]]
        if len(ev) > 1:
            ax.plot(ev[1:], np.diff(ev), ".", ms=2, label=f"UAV{i + 1} ({len(ev)} events)")
    ax.set_xlabel("release instant t_h [s]"), ax.set_ylabel("t_{h+1} - t_h [s]")
    ax.set_yscale("log")
    ax.legend(fontsize=7)
    paths.append(_save(fig, out_dir / "fig15_release_intervals.png"))
    return paths
