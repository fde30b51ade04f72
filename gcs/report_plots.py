"""PNG figures of ``hexa-gcs report --plots DIR`` (shell: matplotlib, the ``plot`` extra).

Mirrors the paper's figures from logged telemetry: 3D helix (reference and each vehicle's path,
envelope corner curves), per-axis tracking with the time-varying bounds, attitudes (W frame)
with the yaw reference, and actuator event counts over time. Control inputs are not in the
ground-link telemetry (GROUND_LINK.md), so that figure is not drawn.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from contracts.mission import AXES
from gcs.report import decoded_mission, mission_left_s, mission_start_s, vehicle_window
from gcs.tlog_load import VehicleLog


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

    def save(fig, name: str) -> None:
        p = out / name
        fig.savefig(p, dpi=90)
        plt.close(fig)
        written.append(p)

    if flown:
        fig = plt.figure(figsize=(7, 6))
        ax = fig.add_subplot(projection="3d")
        log, mission, t0, w = flown[0]
        ax.plot(*w["ref"].T, "k--", label="reference")
        ax.plot(*w["lo"].T, color="0.6", lw=0.8, label="envelope (lower/upper)")
        ax.plot(*w["hi"].T, color="0.6", lw=0.8)
        for log, mission, t0, w in flown:
            ax.plot(*w["pos"].T, label=f"vehicle {log.sysid}")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_zlabel("z [m]")
        ax.legend(fontsize=7)
        save(fig, "helix_3d.png")

        # the paper's Figs. 5-7: one vehicle's position inside its time-varying bounds
        fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
        log, mission, t0, w = flown[0]
        for a, name in enumerate(AXES):
            axes[a].plot(w["tm_s"], w["lo"][:, a], "r", lw=0.8, label="bounds")
            axes[a].plot(w["tm_s"], w["hi"][:, a], "r", lw=0.8)
            axes[a].plot(w["tm_s"], w["ref"][:, a], "k--", lw=0.8, label="reference")
            axes[a].plot(w["tm_s"], w["pos"][:, a], lw=0.9, label=f"vehicle {log.sysid}")
            axes[a].set_ylabel(f"{name} [m]")
        axes[0].legend(fontsize=7, ncol=3)
        axes[-1].set_xlabel("mission time [s]")
        save(fig, "tracking_axes.png")

        # every vehicle's tracking error s = y - y_d inside the margin band (-k_a, k_b), which
        # does not depend on the offsets: the constraint at its true scale (9 cm on x, y)
        fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
        for a, name in enumerate(AXES):
            log, mission, t0, w = flown[0]
            axes[a].plot(w["tm_s"], w["lo"][:, a] - w["ref"][:, a], "r", lw=0.8, label="-k_a, k_b")
            axes[a].plot(w["tm_s"], w["hi"][:, a] - w["ref"][:, a], "r", lw=0.8)
            for log, mission, t0, w in flown:
                axes[a].plot(w["tm_s"], w["pos"][:, a] - w["ref"][:, a], lw=0.8, label=f"vehicle {log.sysid}")
            axes[a].axhline(0.0, color="k", lw=0.5)
            axes[a].set_ylabel(f"s_{name} [m]")
        axes[0].legend(fontsize=7, ncol=3)
        axes[-1].set_xlabel("mission time [s]")
        save(fig, "tracking_errors.png")

        fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
        for log, mission, t0, w in flown:
            t, eul = log.euler_w
            for a, name in enumerate(("roll", "pitch", "yaw")):
                axes[a].plot(t - t0, eul[:, a], lw=0.8, label=f"vehicle {log.sysid}")
                axes[a].set_ylabel(f"{name} [rad]")
        log, mission, t0, w = flown[0]
        tm = np.linspace(0.0, mission.helix.duration_s, 400)
        axes[2].plot(tm, [mission.helix.yaw(float(x)) for x in tm], "k--", lw=0.8, label="yaw reference")
        axes[2].legend(fontsize=7)
        axes[-1].set_xlabel("mission time [s]")
        save(fig, "attitudes.png")

    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for log in logs:
        for a, ch in enumerate("RPY"):
            s = log.named.get(f"EV_{ch}")
            if s is not None and len(s[0]):
                axes[a].step(s[0], s[1], where="post", lw=0.9, label=f"vehicle {log.sysid}")
            axes[a].set_ylabel(f"events {ch}")
    axes[0].legend(fontsize=7)
    axes[-1].set_xlabel("sim time [s]")
    save(fig, "events.png")
    return written
