"""Sweep plots: each summary figure against each axis, one line per strategy, the worst case
over the other axes at each value (what ``summary.md`` tabulates). PNG files in DIR/plots."""
from __future__ import annotations

from pathlib import Path

from fleet.sweep import SUMMARY_FIGURES, figure_value
from fleet.sweep_file import Sweep

#: the line label of rows from a sweep without a strategy axis (the scenario's strategy)
NO_AXIS = "scenario's"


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
            ax.set_xlabel(axis)
            ax.set_ylabel(label, fontsize=8)
            ax.set_title(f"{sweep.name}: {label} by {axis}\n(worst over the other axes)", fontsize=9)
            ax.grid(True, alpha=0.3)
            ax.legend(title="strategy", fontsize=8)
            fig.tight_layout()
            p = out_dir / f"{name}_by_{axis.replace('.', '_')}.png"
            fig.savefig(p, dpi=110)
            plt.close(fig)
            paths.append(p)
    return paths

