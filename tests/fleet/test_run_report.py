"""The run report's figures against values computed by hand on a constructed history."""
import math
from pathlib import Path

import numpy as np

from contracts.mission_file import load_mission
from fleet.history import RunHistory
from fleet.report import vehicle_report

MISSIONS = Path(__file__).resolve().parents[2] / "missions"


def test_figures_on_a_constructed_history():
    m = load_mission(MISSIONS / "plans" / "paper_helix.yaml")
    T = 1000
    h = RunHistory.allocate(T, 1)
    h.n_ticks = T
    h.t_s[:] = np.arange(T) * 0.01                       # 0 .. 9.99 s
    ref = np.array([m.helix.position(t) for t in h.t_s])
    h.ref_w_m[:, 0] = ref
    h.pos_w_m[:, 0] = ref
    h.pos_w_m[:, 0, 0] += 0.01                           # 1 cm steady x error
    h.pos_w_m[700:710, 0, 2] += 0.9                      # 10 samples above the z bound (margin 0.8 m)
    h.held_cmd[:, 0] = [39.0, 0.0, 6.0]
    h.held_cmd[:100, 0, 0] = 45.0                        # 100 samples at/above u_N = 40 on roll
    h.events[::10, 0, 1] = True
    rep = vehicle_report(h, m, 0, (40.0, 40.0, 6.0), 7, 5)
    assert rep["envelope_violations"] == {"x": 0, "y": 0, "z": 10}
    assert math.isclose(rep["first_violation_s"]["z"], 7.0)
    assert rep["first_violation_s"]["x"] is None
    assert math.isclose(rep["max_abs_error_m"]["x"], 0.01, rel_tol=1e-9)
    assert math.isclose(rep["rms_error_m_after_5s"]["x"], 0.01, rel_tol=1e-9)
    # normalised margin 1 - |s|/k with k the active side's margin: x at t = 0 has k_b = 0.7
    assert rep["min_normalised_margin"]["z"] < 0.0
    assert rep["saturated_fraction"] == {"roll": 0.1, "pitch": 0.0, "yaw": 1.0}
    assert rep["events"] == {"roll": 0, "pitch": 100, "yaw": 0}
    assert rep["neighbour_messages"] == {"sent": 7, "received": 5}
