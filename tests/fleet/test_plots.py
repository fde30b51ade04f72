"""hexa-fleet run --plots: the paper's figure set is written, every figure with a title and
axes in words, the vehicles in the palette's colours and the envelope grey dashed."""
from __future__ import annotations

from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from contracts.mission_file import load_mission  # noqa: E402
from contracts.scenario import load_scenario  # noqa: E402
from fleet import plots  # noqa: E402
from fleet.in_process import run_scenario  # noqa: E402
from gcs.plot_style import ENVELOPE, VEHICLE_PALETTE  # noqa: E402

REPO = Path(__file__).resolve().parents[2]


def test_every_figure_has_a_title_words_and_the_house_colours(tmp_path, monkeypatch):
    sc = load_scenario(REPO / "missions" / "scenarios" / "paper_scenario.yaml")
    _, hists = run_scenario(sc, ["relative"], 0.3)
    figures = []
    real_save, real_close = plots._save, plt.close

    def keep(fig, path):
        figures.append(fig)
        return real_save(fig, path)

    monkeypatch.setattr(plots, "_save", keep)
    monkeypatch.setattr(plt, "close", lambda fig=None: figures.append(fig) if fig is not None else None)
    try:
        paths = plots.write_plots(hists, load_mission(sc.mission_path), tmp_path)
        assert sorted(p.name for p in paths) == sorted(p.name for p in tmp_path.iterdir()) and len(paths) == 12
        for fig in {id(f): f for f in figures if f is not None}.values():
            axes = [a for a in fig.axes]
            titled = fig._suptitle is not None or all(a.get_title() for a in axes)
            assert titled, [a.get_ylabel() for a in axes]
            for a in axes:
                assert "s_" not in a.get_ylabel() and "theta_" not in a.get_ylabel()
                for ln in a.get_lines():
                    if ln.get_linestyle() == "--" and ln.get_color() not in ("k", "black"):
                        assert ln.get_color() == ENVELOPE["color"]
                    if ln.get_label().startswith("UAV"):
                        assert ln.get_color() in VEHICLE_PALETTE
    finally:
        for f in figures:
            if f is not None:
                real_close(f)


@pytest.mark.parametrize("axis, words", [("params.TRIG_LAMBDA", "controller parameter TRIG_LAMBDA"),
                                         ("envelope_scale", "envelope scale (x the mission's envelope)"),
                                         ("noise.enabled", "scenario key noise.enabled"), ("seed", "seed")])
def test_sweep_axes_in_words(axis, words):
    from fleet.sweep_plots import axis_words
    assert axis_words(axis) == words
