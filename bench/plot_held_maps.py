"""Held maps of several sweeps side by side (e.g. one variant against another), one panel per sweep
output folder: the fraction of points at each (Y, X) cell that held (status ok, no envelope
violation on any vehicle), with the count in each cell.

    .venv/bin/python bench/plot_held_maps.py OUT_DIR [OUT_DIR ...] --y envelope_scale
        --x wind.mean_w_mps --out docs/figure.png [--titles "TITLE_A,TITLE_B"]

Reads each OUT_DIR/results.parquet as `hexa-fleet sweep` wrote it. Prints JSON: per sweep and
cell, held / points.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import pyarrow.parquet as pq


def _key(v):
    return json.dumps(v.tolist() if hasattr(v, "tolist") else v)


def held_table(out_dir: Path, y: str, x: str) -> tuple[list, list, dict]:
    rows = pq.read_table(out_dir / "results.parquet").to_pylist()
    ys = sorted({_key(r[y]) for r in rows}, key=json.loads)
    xs = sorted({_key(r[x]) for r in rows}, key=json.loads)
    cells: dict = {}
    for r in rows:
        held = r["status"] == "ok" and not any(r.get("vehicle_violations") or ())
        c = cells.setdefault((_key(r[y]), _key(r[x])), [0, 0])
        c[0] += held
        c[1] += 1
    return ys, xs, cells


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dirs", nargs="+", type=Path)
    ap.add_argument("--y", required=True)
    ap.add_argument("--x", required=True)
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--titles", help="panel titles, comma-separated")
    a = ap.parse_args()
    titles = a.titles.split(",") if a.titles else [d.name for d in a.dirs]
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(a.dirs), figsize=(5.4 * len(a.dirs), 4), squeeze=False)
    fig.subplots_adjust(wspace=0.35)
    out = {}
    for ax, d, title in zip(axes[0], a.dirs, titles):
        ys, xs, cells = held_table(d, a.y, a.x)
        frac = [[cells[(yv, xv)][0] / cells[(yv, xv)][1] if (yv, xv) in cells else float("nan") for xv in xs]
                for yv in ys]
        im = ax.imshow(frac, origin="lower", cmap="RdYlGn", vmin=0.0, vmax=1.0, aspect="auto")
        for i, yv in enumerate(ys):
            for j, xv in enumerate(xs):
                if (yv, xv) in cells:
                    h, n = cells[(yv, xv)]
                    ax.text(j, i, f"{h}/{n}", ha="center", va="center", fontsize=8)
        ax.set_xticks(range(len(xs)), xs, rotation=20)
        ax.set_yticks(range(len(ys)), ys)
        ax.set_xlabel(a.x)
        ax.set_ylabel(a.y)
        ax.set_title(title, fontsize=9)
        out[title] = {f"{yv} x {xv}": cells[(yv, xv)] for yv in ys for xv in xs if (yv, xv) in cells}
    fig.colorbar(im, ax=axes[0].tolist(), label="fraction held (ok, no violation)")
    a.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(a.out, dpi=110, bbox_inches="tight")
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
