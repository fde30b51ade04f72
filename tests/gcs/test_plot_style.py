"""The tracking-error figure a person reads at a glance: a title, axes in words with the frame
and unit, one panel per vehicle in its palette colour with its own grey dashed envelope, and a
scale from the errors (millimetre errors fill the panel; the envelope's distance is stated)."""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from gcs.plot_style import ENVELOPE, VEHICLE_PALETTE, tracking_error_figure  # noqa: E402


def _figure(n: int, err_m: float, lower_m: float, upper_m: float):
    t = np.linspace(0.0, 30.0, 600)
    errs = [err_m * np.stack([np.sin(t + k), np.cos(t + k), -0.5 + 0.1 * np.sin(t)], axis=1) for k in range(n)]
    lo = [np.full((600, 3), -lower_m) for _ in range(n)]
    hi = [np.full((600, 3), upper_m) for _ in range(n)]
    return tracking_error_figure(plt, [t] * n, errs, lo, hi, [f"vehicle {k + 1}" for k in range(n)], "Title",
                                 "mission time [s]")


def test_millimetre_errors_fill_the_panel_and_the_far_envelope_is_stated():
    fig = _figure(4, 0.015, 0.4, 0.8)                 # 15 mm errors, envelope 400 / 800 mm away
    try:
        axes = np.array(fig.axes).reshape(3, 4)
        assert fig._suptitle.get_text() == "Title"
        assert axes[0][0].get_ylabel() == "tracking error x (north) [mm]"
        assert [a.get_ylabel() for a in axes[1:, 0]] == ["tracking error y (west) [mm]",
                                                         "tracking error z (up) [mm]"]
        lo, hi = axes[0][0].get_ylim()
        assert 15 < hi <= 20 and lo == -hi               # the errors' scale, not the envelope's
        note = axes[0][0].get_title(loc="left")
        assert axes[0][1].get_title(loc="right") == "vehicle 2"
        assert "-400 / +800 mm" in note and "26.7x its largest error" in note
        colours = [a.get_lines()[0].get_color() for a in axes[0]]
        assert colours == list(VEHICLE_PALETTE[:4])      # one colour per vehicle, in order
        for a in axes.ravel():
            env = [ln for ln in a.get_lines() if ln.get_linestyle() == "--"]
            assert len(env) == 2 and all(ln.get_color() == ENVELOPE["color"] for ln in env)   # its own envelope
        assert ENVELOPE["color"] not in VEHICLE_PALETTE
        labels = [t.get_text() for t in fig.legends[0].get_texts()]
        assert labels[:4] == [f"vehicle {k}" for k in range(1, 5)] and "envelope (-k_a, +k_b)" in labels
    finally:
        plt.close(fig)


def test_a_near_envelope_is_brought_into_view():
    fig = _figure(2, 0.03, 0.09, 0.09)                # 30 mm errors, envelope 90 mm away: in view
    try:
        lo, hi = fig.axes[0].get_ylim()
        assert hi >= 90 and hi <= 1.2 * 90
    finally:
        plt.close(fig)


def test_many_vehicles_share_one_panel_per_axis():
    fig = _figure(8, 0.01, 0.1, 0.1)
    try:
        assert len(fig.axes) == 3 and len({ln.get_color() for ln in fig.axes[0].get_lines()[::1]}) >= 8
        assert "x the largest error" in fig.axes[0].get_title(loc="left")
    finally:
        plt.close(fig)
