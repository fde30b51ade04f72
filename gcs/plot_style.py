"""One look for every figure (``hexa-gcs report --plots``, ``hexa-fleet run --plots``, sweeps).

Rules: every figure has a title; axes say in words what they show, in which frame and unit;
vehicles take their colour from one qualitative palette, in vehicle order, the same vehicle the
same colour in every figure; the envelope is grey and dashed, the reference black, neither ever
a vehicle colour. Positions and errors are in the controllers' frame W: x north, y west, z up
(contracts/rotation.py).

``tracking_error_figure`` draws the tracking errors s = y - y_d: one panel per vehicle and axis
(all vehicles in one panel per axis beyond ``PANEL_VEHICLES``), each with its own envelope
(-k_a, k_b). Its scale comes from the errors, so that millimetre errors are seen: the envelope
shows where it comes that close and is clipped elsewhere, and each panel states how near the
envelope comes (its nearest lower and upper edge, and that as a multiple of the largest error).
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

#: the axes of W in words
AXIS_NAMES = ("x (north)", "y (west)", "z (up)")
CHANNEL_NAMES = ("roll", "pitch", "yaw")
#: matplotlib's tab10 without its grey (the envelope's) : the vehicles' palette
VEHICLE_PALETTE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#bcbd22",
                   "#17becf")
ENVELOPE = {"color": "0.45", "ls": "--", "lw": 1.0}
REFERENCE = {"color": "k", "ls": "-", "lw": 0.8}
#: one panel per vehicle up to this many vehicles; beyond, all vehicles share a panel per axis
PANEL_VEHICLES = 6
#: the scale reaches out to the envelope's nearest edge when that is within this many times the
#: largest error (the errors then still fill a quarter of the panel); beyond, the note says it
ENVELOPE_IN_VIEW = 4.0


def vehicle_colour(k: int, n: int) -> str | tuple:
    """Colour of the k-th vehicle (0-based) of n: the palette, or tab20's colours beyond it."""
    if n <= len(VEHICLE_PALETTE):
        return VEHICLE_PALETTE[k % len(VEHICLE_PALETTE)]
    import matplotlib
    return matplotlib.colormaps["tab20"](k % 20)


def legend_figure(fig, axes, ncol: int = 8, first: Sequence[str] = ()) -> None:
    """One legend under the figure with every labelled line of ``axes`` once: the vehicles
    (``first``, else the labels that start with "vehicle ") in order, then the rest."""
    seen: dict[str, object] = {}
    for ax in np.ravel(axes):
        for h, lab in zip(*ax.get_legend_handles_labels()):
            seen.setdefault(lab, h)
    # the vehicles first, in order; then the reference, the envelope and the rest
    seen = dict(sorted(seen.items(), key=lambda kv: not (kv[0] in first if first else kv[0].startswith("vehicle "))))
    if seen:
        fig.legend(list(seen.values()), list(seen), loc="lower center", ncol=min(len(seen), ncol), fontsize=8,
                   frameon=False)


def _finite_min(x: np.ndarray) -> float:
    """The smallest finite value of ``x``, inf when there is none (an envelope not defined there)."""
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(x.min()) if x.size else np.inf


def length_unit(largest_m: float) -> tuple[float, str]:
    """(factor, unit) for lengths up to ``largest_m``: millimetres below 0.2 m, else metres."""
    return (1000.0, "mm") if largest_m < 0.2 else (1.0, "m")


def tracking_error_figure(plt, t: Sequence[np.ndarray], err: Sequence[np.ndarray], lo: Sequence[np.ndarray],
                          hi: Sequence[np.ndarray], names: Sequence[str], title: str, time_label: str):
    """The tracking-error figure (module docstring). Per vehicle k: times t[k] (T,), errors
    err[k] (T, 3) [m] and the envelope's lower/upper edges about the reference lo[k], hi[k]
    (T, 3) [m] (-k_a and k_b). Returns the figure."""
    n = len(err)
    cols = n if n <= PANEL_VEHICLES else 1
    fig, axes = plt.subplots(3, cols, figsize=(2.9 * cols + 1.6 if cols > 1 else 9.0, 8.0), sharex=True,
                             sharey="row", squeeze=False)
    finite = [np.abs(e[np.isfinite(e).all(axis=1)]) for e in err]
    for a in range(3):
        largest = max((float(f[:, a].max()) for f in finite if len(f)), default=0.0)
        scale, unit = length_unit(max(largest, 1e-6))
        view = max(largest, 1e-4) * 1.25 * scale
        nearest = min((_finite_min(np.minimum(-lo[k][:, a], hi[k][:, a])) for k in range(n)), default=np.inf)
        if nearest <= ENVELOPE_IN_VIEW * max(largest, 1e-6):   # close enough to be seen with the errors
            view = max(view, 1.15 * nearest * scale)
        for k in range(n):
            ax = axes[a][k if cols > 1 else 0]
            c = vehicle_colour(k, n)
            ax.plot(t[k], err[k][:, a] * scale, color=c, lw=0.9, label=names[k])
            if cols > 1 or k == 0:
                ax.axhline(0.0, **{**REFERENCE, "lw": 0.5})
            # the envelope on the errors' scale: seen where it comes that close, clipped elsewhere
            ax.plot(t[k], lo[k][:, a] * scale, **ENVELOPE, label="envelope (-k_a, +k_b)")
            ax.plot(t[k], hi[k][:, a] * scale, **ENVELOPE)
            ax.fill_between(t[k], hi[k][:, a] * scale, 2.0 * view, color=ENVELOPE["color"], alpha=0.15, lw=0,
                            label="outside the envelope")
            ax.fill_between(t[k], -2.0 * view, lo[k][:, a] * scale, color=ENVELOPE["color"], alpha=0.15, lw=0)
            if cols > 1 or k == n - 1:
                # above the panel, where it covers neither the errors nor the envelope: how near
                # this vehicle's envelope comes (all vehicles' when they share the panel)
                ks = [k] if cols > 1 else list(range(n))
                ka = min(_finite_min(-lo[j][:, a]) for j in ks)
                kb = min(_finite_min(hi[j][:, a]) for j in ks)
                own = max((float(finite[j][:, a].max()) for j in ks if len(finite[j])), default=np.nan)
                whose = "its" if cols > 1 else "the"
                note = "no envelope in this window" if not np.isfinite(min(ka, kb)) else (
                    f"envelope at its nearest: {-ka * scale:+.3g} / {kb * scale:+.3g} {unit}\n"
                    f"= {min(ka, kb) / max(own, 1e-12):.3g}x {whose} largest error")
                ax.set_title(note, loc="left", fontsize=7, color="0.3")
            ax.set_ylim(-view, view)
            ax.grid(True, alpha=0.25)
            if a == 0 and cols > 1:
                ax.set_title(names[k], loc="right", fontsize=9, color=c, fontweight="bold")
            if a == 2:
                ax.set_xlabel(time_label, fontsize=8)
        axes[a][0].set_ylabel(f"tracking error {AXIS_NAMES[a]} [{unit}]", fontsize=8)
    legend_figure(fig, axes, first=names)
    fig.suptitle(title, fontsize=11)
    rows = -(-(n + 2) // 8)                             # legend rows under the panels
    fig.tight_layout(rect=(0, 0.02 + 0.03 * rows, 1, 1))
    return fig
