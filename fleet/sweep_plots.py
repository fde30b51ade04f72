"""Sweep plots: each summary figure against each axis, one line per strategy, the worst case
over the other axes at each value (what ``summary.md`` tabulates). PNG files in DIR/plots."""
from __future__ import annotations

from pathlib import Path

from fleet.sweep import SUMMARY_FIGURES, figure_value
from fleet.sweep_file import Sweep

#: the line label of rows from a sweep without a strategy axis (the scenario's strategy)
NO_AXIS = "scenario's"


def axis_words(axis: str) -> str:
    """A sweep axis as a label: ``params.TRIG_LAMBDA`` -> controller parameter TRIG_LAMBDA,
    ``envelope_scale`` -> envelope scale (x the mission's), a scenario key as it is written."""
    if axis.startswith("params."):
        return f"controller parameter {axis[len('params.'):]}"
    if axis == "envelope_scale":
        return "envelope scale (x the mission's envelope)"
    return f"scenario key {axis}" if "." in axis else axis


def write_plots(sweep: Sweep, rows: list[dict], out_dir: Path) -> list[Path]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    strategies = sorted({r.get("strategy", NO_AXIS) for r in rows})
    paths = []
    for name, (smallest_worst, label) in SUMMARY_FIGURES.items():
        for axis, values in sweep.axes:
            if axis == "strategy":
                continue
            fig, ax = plt.subplots(figsize=(6, 4))
            xs = list(range(len(values)))
            for s in strategies:
                ys = []
                for v in values:
                    vals = [x for x in (figure_value(r, name) for r in rows
                                        if r.get(axis) == v and r.get("strategy", NO_AXIS) == s) if x is not None]
                    ys.append((min(vals) if smallest_worst else max(vals)) if vals else float("nan"))
                ax.plot(xs, ys, marker="o", label=s)
            ax.set_xticks(xs, [str(v) for v in values], rotation=20)
            ax.set_xlabel(axis_words(axis))
            ax.set_ylabel(label, fontsize=8)
            ax.set_title(f"{sweep.name}: {label} by {axis_words(axis)}\n(worst over the other axes)", fontsize=9)
            ax.grid(True, alpha=0.3)
            ax.legend(title="strategy", fontsize=8)
            fig.tight_layout()
            p = out_dir / f"{name}_by_{axis.replace('.', '_')}.png"
            fig.savefig(p, dpi=110)
            plt.close(fig)
            paths.append(p)
    grid_axes = [(a, v) for a, v in sweep.axes if a not in ("seed", "strategy")]
    for k, (ya, yv) in enumerate(grid_axes):
        for xa, xv in grid_axes[k + 1:]:
            paths.append(_hold_map(plt, sweep, rows, (ya, yv), (xa, xv), out_dir))
    return paths


def _hold_map(plt, sweep: Sweep, rows: list[dict], y_axis, x_axis, out_dir: Path) -> Path:
    """Fraction of the points at each (y, x) cell that held: status ok and no violation."""
    (ya, yv), (xa, xv) = y_axis, x_axis
    frac = [[0.0] * len(xv) for _ in yv]
    fig, ax = plt.subplots(figsize=(6, 4))
    for i, y in enumerate(yv):
        for j, x in enumerate(xv):
            cell = [r for r in rows if r.get(ya) == y and r.get(xa) == x]
            held = sum(r["status"] == "ok" and not any(r.get("vehicle_violations") or ()) for r in cell)
            frac[i][j] = held / len(cell) if cell else float("nan")
            ax.text(j, i, f"{held}/{len(cell)}", ha="center", va="center", fontsize=8)
    im = ax.imshow(frac, origin="lower", cmap="RdYlGn", vmin=0.0, vmax=1.0, aspect="auto")
    ax.set_xticks(range(len(xv)), [str(v) for v in xv], rotation=20)
    ax.set_yticks(range(len(yv)), [str(v) for v in yv])
    ax.set_xlabel(axis_words(xa))
    ax.set_ylabel(axis_words(ya))
    ax.set_title(f"{sweep.name}: points that held (ok, no envelope violation; held/all in each cell)", fontsize=9)
    fig.colorbar(im, ax=ax, label="fraction held")
    fig.tight_layout()
    p = out_dir / f"held_{ya.replace('.', '_')}_x_{xa.replace('.', '_')}.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    return p

