"""PNG figures of ``hexa-gcs report --plots DIR`` (shell: matplotlib, the ``plot`` extra).

Mirrors the paper's figures from logged telemetry: 3D helix (reference and each vehicle's path,
envelope corner curves), per-axis tracking with the time-varying bounds, the tracking errors of
every vehicle against its envelope, how far each vehicle stays from its envelope (normalised
margin), attitudes (W frame) with the yaw reference, and actuator event counts over time.
Control inputs are not in the ground-link telemetry (GROUND_LINK.md), so that figure is not
drawn. Colours, labels and the tracking-error layout: gcs/plot_style.py.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from gcs.plot_style import (AXIS_NAMES, CHANNEL_NAMES, ENVELOPE, REFERENCE, legend_figure, tracking_error_figure,
                            vehicle_colour)
from gcs.report import decoded_mission, margin_frac, mission_left_s, mission_start_s, vehicle_window
from gcs.tlog_load import VehicleLog

MISSION_TIME = "mission time [s] (0 = helix start)"


def write_plots(logs: list[VehicleLog], out_dir: str | Path) -> list[Path]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    flown = []
    for log in logs:
        mission, _ = decoded_mission(log)
        left = mission_left_s(log)
        t0 = mission_start_s(log, left)
        if mission is not None and t0 is not None:
            flown.append((log, mission, t0, vehicle_window(log, mission, t0, left)))
    n_all = len(logs)
    colour = {log.sysid: vehicle_colour(k, n_all) for k, log in enumerate(logs)}

    def save(fig, name: str) -> None:
        p = out / name
        fig.savefig(p, dpi=90)
        plt.close(fig)
        written.append(p)

    if flown:
        fig = plt.figure(figsize=(7.5, 6.5))
        ax = fig.add_subplot(projection="3d")
        log, mission, t0, w = flown[0]
        ax.plot(*w["ref"].T, **REFERENCE, label=f"reference (vehicle {log.sysid})")
        ax.plot(*w["lo"].T, **{**ENVELOPE, "lw": 0.8}, label=f"envelope corners (vehicle {log.sysid})")
        ax.plot(*w["hi"].T, **{**ENVELOPE, "lw": 0.8})
        for log, mission, t0, w in flown:
            ax.plot(*w["pos"].T, color=colour[log.sysid], lw=1.0, label=f"vehicle {log.sysid}")
        ax.set_xlabel("x north [m]")
        ax.set_ylabel("y west [m]")
        ax.set_zlabel("z up [m]")
        ax.set_title("Flown paths on the helix (W frame: x north, y west, z up)", fontsize=10)
        ax.legend(fontsize=7)
        save(fig, "helix_3d.png")

        # the paper's Figs. 5-7: one vehicle's position inside its time-varying bounds
        fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
        log, mission, t0, w = flown[0]
        for a in range(3):
            axes[a].plot(w["tm_s"], w["lo"][:, a], **ENVELOPE, label="envelope (lower, upper)")
            axes[a].plot(w["tm_s"], w["hi"][:, a], **ENVELOPE)
            axes[a].plot(w["tm_s"], w["ref"][:, a], **REFERENCE, label="reference")
            axes[a].plot(w["tm_s"], w["pos"][:, a], color=colour[log.sysid], lw=0.9, label=f"vehicle {log.sysid}")
            axes[a].set_ylabel(f"position {AXIS_NAMES[a]} [m]", fontsize=8)
            axes[a].grid(True, alpha=0.25)
        axes[-1].set_xlabel(MISSION_TIME)
        fig.suptitle(f"Vehicle {log.sysid}: position, reference and envelope per axis", fontsize=11)
        legend_figure(fig, axes)
        fig.tight_layout(rect=(0, 0.04, 1, 1))
        save(fig, "tracking_axes.png")

        # every vehicle's tracking error s = y - y_d and its own envelope (-k_a, k_b) about the
        # reference (independent of the offsets), on the errors' scale (gcs/plot_style.py)
        fig = tracking_error_figure(
            plt, [w["tm_s"] for *_, w in flown], [w["pos"] - w["ref"] for *_, w in flown],
            [w["lo"] - w["ref"] for *_, w in flown], [w["hi"] - w["ref"] for *_, w in flown],
            [f"vehicle {log.sysid}" for log, *_ in flown],
            "Tracking error (position - reference) of each vehicle and its envelope", MISSION_TIME)
        save(fig, "tracking_errors.png")

        # how far from its envelope each vehicle stays: 1 on the reference, 0 on the envelope
        fig, axes = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True)
        low = 0.0
        for log, mission, t0, w in flown:
            m = margin_frac(w["pos"], w["ref"], w["lo"], w["hi"])
            low = min(low, float(np.nanmin(m)) if m.size else 0.0)
            for a in range(3):
                axes[a].plot(w["tm_s"], m[:, a], color=colour[log.sysid], lw=0.9, label=f"vehicle {log.sysid}")
        for a in range(3):
            axes[a].axhline(0.0, **ENVELOPE, label="envelope edge (margin 0)")
            axes[a].axhline(1.0, **{**REFERENCE, "lw": 0.5}, label="on the reference (margin 1)")
            axes[a].set_ylim(low - 0.05, 1.05)
            axes[a].set_ylabel(f"envelope margin {AXIS_NAMES[a]}", fontsize=8)
            axes[a].grid(True, alpha=0.25)
        axes[-1].set_xlabel(MISSION_TIME)
        fig.suptitle("How far each vehicle stays inside its envelope (normalised margin)", fontsize=11)
        legend_figure(fig, axes, ncol=4)
        fig.tight_layout(rect=(0, 0.07, 1, 1))
        save(fig, "envelope_margin.png")

        fig, axes = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True)
        for log, mission, t0, w in flown:
            t, eul = log.euler_w
            for a in range(3):
                axes[a].plot(t - t0, eul[:, a], color=colour[log.sysid], lw=0.8, label=f"vehicle {log.sysid}")
        for a in range(3):
            axes[a].set_ylabel(f"{CHANNEL_NAMES[a]} [rad]", fontsize=8)
            axes[a].grid(True, alpha=0.25)
        log, mission, t0, w = flown[0]
        tm = np.linspace(0.0, mission.helix.duration_s, 400)
        axes[2].plot(tm, [mission.helix.yaw(float(x)) for x in tm], **{**REFERENCE, "ls": "--"}, label="yaw reference")
        axes[-1].set_xlabel(MISSION_TIME)
        fig.suptitle("Attitude of each vehicle (Euler angles of the body in W: x north, y west, z up)", fontsize=10)
        legend_figure(fig, axes)
        fig.tight_layout(rect=(0, 0.04, 1, 1))
        save(fig, "attitudes.png")

    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for log in logs:
        for a, ch in enumerate("RPY"):
            s = log.named.get(f"EV_{ch}")
            if s is not None and len(s[0]):
                axes[a].step(s[0], s[1], where="post", color=colour[log.sysid], lw=0.9, label=f"vehicle {log.sysid}")
    for a in range(3):
        axes[a].set_ylabel(f"{CHANNEL_NAMES[a]} events (cumulative)", fontsize=8)
        axes[a].grid(True, alpha=0.25)
    axes[-1].set_xlabel("sim time [s]")
    fig.suptitle("Actuator events per channel, cumulative (each one an update of the held input)", fontsize=10)
    legend_figure(fig, axes)
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    save(fig, "events.png")
    return written
