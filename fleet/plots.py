"""PNG plots of a run mirroring the paper's figures (Cao et al. 2021, Figs. 4-15).

Needs the optional ``plot`` extra (matplotlib); drawn off-screen with the Agg backend.
fig04: 3-D helix of every vehicle with its reference; fig05-07: x, y, z of UAV1 with the
time-varying bounds; fig08: tracking errors s_{n,1} of every vehicle, one panel per vehicle
and axis with its own envelope on the errors' scale (gcs/plot_style.py); fig09-11: roll, pitch,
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
from gcs.plot_style import AXIS_NAMES, ENVELOPE, REFERENCE, tracking_error_figure, vehicle_colour  # noqa: E402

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
    colours = [vehicle_colour(i, n) for i in range(n)]
    paths = []
    # Fig. 4: 3-D trajectories
    fig = plt.figure(figsize=(6.5, 6.5))
    ax = fig.add_subplot(projection="3d")
    for i in range(n):
        ax.plot(h.pos_w_m[:, i, 0], h.pos_w_m[:, i, 1], h.pos_w_m[:, i, 2], color=colours[i], lw=1, label=f"UAV{i + 1}")
    ax.plot(h.ref_w_m[:, 0, 0], h.ref_w_m[:, 0, 1], h.ref_w_m[:, 0, 2], **{**REFERENCE, "ls": "--"},
            label="reference (UAV1)")
    ax.set_xlabel("x north [m]"), ax.set_ylabel("y west [m]"), ax.set_zlabel("z up [m]")
    ax.legend(fontsize=7)
    ax.set_title(f"Helix tracking, {strategy} triggering (W frame: x north, y west, z up)", fontsize=9)
    paths.append(_save(fig, out_dir / "fig04_helix_3d.png"))
    # the helix's envelope holds on the helix only, 0 <= t <= duration (a whole flight's take-off
    # and landing have their plan's envelope, in the report's "flight" section): not drawn elsewhere
    off_helix = (t < 0.0) | (t > mission.helix.duration_s)

    def envelope(i: int) -> tuple[np.ndarray, np.ndarray]:
        lo_i, hi_i = envelope_arrays(mission, i, t)
        lo_i[off_helix], hi_i[off_helix] = np.nan, np.nan
        return lo_i, hi_i

    # Figs. 5-7: each axis of UAV1 inside its envelope
    lo, hi = envelope(0)
    for k, axis in enumerate(AXES):
        fig, ax = plt.subplots(figsize=(7, 3.4))
        ax.plot(t, lo[:, k], **ENVELOPE, label="envelope (lower, upper)")
        ax.plot(t, hi[:, k], **ENVELOPE)
        ax.plot(t, h.ref_w_m[:, 0, k], **REFERENCE, label="reference")
        ax.plot(t, h.pos_w_m[:, 0, k], color=colours[0], lw=0.9, label="UAV1")
        ax.set_xlabel("mission time [s]"), ax.set_ylabel(f"position {AXIS_NAMES[k]} [m]")
        ax.set_title(f"UAV1: position {AXIS_NAMES[k]} inside its envelope ({strategy})", fontsize=9)
        ax.grid(True, alpha=0.25)
        ax.legend(fontsize=7)
        paths.append(_save(fig, out_dir / f"fig{5 + k:02d}_{axis}_envelope.png"))
    # Fig. 8: tracking errors, one panel per vehicle and axis with its own envelope
    errs, los, his = [], [], []
    for i in range(n):
        lo_i, hi_i = envelope(i)
        errs.append(h.pos_w_m[:, i, :] - h.ref_w_m[:, i, :])
        los.append(lo_i - h.ref_w_m[:, i, :])
        his.append(hi_i - h.ref_w_m[:, i, :])
    fig = tracking_error_figure(plt, [t] * n, errs, los, his, [f"UAV{i + 1}" for i in range(n)],
                                f"Tracking error s = y - y_d of each vehicle and its envelope ({strategy})",
                                "mission time [s]")
    fig.savefig(out_dir / "fig08_tracking_errors.png", dpi=110)
    plt.close(fig)
    paths.append(out_dir / "fig08_tracking_errors.png")
    # Figs. 9-11: attitudes
    for q, ch in enumerate(CHANNELS):
        fig, ax = plt.subplots(figsize=(7, 3.4))
        for i in range(n):
            ax.plot(t, h.euler_rad[:, i, q], color=colours[i], lw=0.8, label=f"UAV{i + 1}")
        ax.plot(t, h.att_ref_rad[:, 0, q], **{**REFERENCE, "ls": "--"}, label="reference (UAV1)")
        ax.set_xlabel("mission time [s]"), ax.set_ylabel(f"{ch} [rad]")
        ax.set_title(f"{ch.capitalize()} of each vehicle against its reference y_i,0 ({strategy})", fontsize=9)
        ax.grid(True, alpha=0.25)
        ax.legend(fontsize=7)
        paths.append(_save(fig, out_dir / f"fig{9 + q:02d}_{ch}.png"))
    # Figs. 12-14: control inputs
    for q, ch in enumerate(CHANNELS):
        fig, ax = plt.subplots(figsize=(7, 3.4))
        for i in range(n):
            ax.plot(t, h.held_cmd[:, i, q], color=colours[i], lw=0.6, label=f"UAV{i + 1}")
        ax.set_xlabel("mission time [s]"), ax.set_ylabel(f"held input theta, {ch} [rad/s^2]")
        ax.set_title(f"Held {ch} control input of each vehicle (changes only at events; {strategy})", fontsize=9)
        ax.grid(True, alpha=0.25)
        ax.legend(fontsize=7)
        paths.append(_save(fig, out_dir / f"fig{12 + q:02d}_input_{ch}.png"))
    # Fig. 15: release instants and inter-event intervals (roll)
    fig, ax = plt.subplots(figsize=(7, 3.7))
    for i in range(n):
        ev = t[h.events[:, i, 0]]
        if len(ev) > 1:
            ax.plot(ev[1:], np.diff(ev), ".", ms=2, color=colours[i], label=f"UAV{i + 1} ({len(ev)} events)")
    ax.set_xlabel("release instant t_h [s]"), ax.set_ylabel("time to the next release [s]")
    ax.set_yscale("log")
    ax.set_title(f"Roll actuator: time between releases t_h+1 - t_h ({strategy})", fontsize=9)
    ax.grid(True, alpha=0.25)
    ax.legend(fontsize=7)
    paths.append(_save(fig, out_dir / "fig15_release_intervals.png"))
    return paths
