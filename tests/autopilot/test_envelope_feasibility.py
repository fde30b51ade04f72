"""The upload/arming check against the sampled design rule (autopilot/control/envelope_feasibility.py),
re-derived here for the paper's envelope (docs/controller.md §14.1) with numpy."""
import math
from pathlib import Path

import numpy as np
import pytest

from autopilot.control.envelope_feasibility import envelope_problem
from autopilot.control.outer_loop_stability import critical_stiffness
from autopilot.params.vehicle_params import load_params
from contracts.mission_file import load_mission
from fleet.envelope_scale import scale_envelope

MISSION = Path(__file__).resolve().parents[2] / "missions" / "plans" / "paper_helix_fleet.yaml"


def _x_margin_min(scale: float) -> float:
    """Tightest x margin of the paper's envelope scaled about the reference: k_b = 0.6 + 0.1 cos t
    - 0.5 sin t has its minimum 0.6 - sqrt(0.26)."""
    return scale * (0.6 - math.sqrt(0.26))


@pytest.mark.parametrize("scale,holdable", [(1.0, True), (0.5, True), (0.3, True), (0.23, True), (0.2, False),
                                             (0.1, False)])
def test_bounded_barrier_refuses_only_margins_below_the_disturbance_floor(scale, holdable):
    """POS_XI_BOUND 1: refused iff the tightest margin <= POS_DIST_ACC / K_crit (~20 mm)."""
    p = load_params("flight", 0)
    k_crit = critical_stiffness(p.position[0].c2, 0.02, min(p.attitude[0].c1, p.attitude[1].c1))
    floor = p.value("POS_DIST_ACC") / k_crit
    assert (_x_margin_min(scale) > floor) == holdable                      # the re-derived verdict
    problem = envelope_problem(scale_envelope(load_mission(MISSION), scale), p, 0.02)
    assert (problem is None) == holdable, problem
    if not holdable:
        assert problem.startswith(f"x: the {_x_margin_min(scale) * 1e3:.1f} mm margin"), problem
        assert f"{floor * 1e3:.1f} mm" in problem


def test_paper_barrier_refuses_where_the_stiffness_it_asks_for_passes_k_crit():
    """POS_XI_BOUND 0: K_req = (c2 + 1/2)(c1 + cbar) + 1/k^2 against K_crit, scanned with numpy."""
    p = load_params("flight", 0, {"POS_XI_BOUND": 0})
    x = p.position[0]
    k_crit = critical_stiffness(x.c2, 0.02, min(p.attitude[0].c1, p.attitude[1].c1))
    t = np.arange(0.0, 30.0, 0.01)
    for scale in (1.0, 2.0, 3.0):
        ka = scale * (0.1 * np.sin(t) + 0.5)
        kb = scale * (0.6 + 0.1 * np.cos(t) - 0.5 * np.sin(t))
        cbar = np.sqrt((np.gradient(ka, t) / ka) ** 2 + (np.gradient(kb, t) / kb) ** 2 + x.phi)
        k_req = (x.c2 + 0.5) * (x.c1 + cbar) + 1.0 / np.minimum(ka, kb) ** 2
        expected = bool((k_req > k_crit).any())
        problem = envelope_problem(scale_envelope(load_mission(MISSION), scale), p, 0.02)
        assert (problem is not None) == expected, (scale, problem)
    assert "needs a position stiffness of 130 1/s^2" in envelope_problem(load_mission(MISSION), p, 0.02)


def test_a_faster_attitude_loop_holds_what_a_slower_one_cannot():
    m = scale_envelope(load_mission(MISSION), 2.0)   # 0.18 m tightest margin
    slow = load_params("flight", 0, {"POS_XI_BOUND": 0, "ATT_C1_R": 8.0, "ATT_C1_P": 8.0})
    fast = load_params("flight", 0, {"POS_XI_BOUND": 0})
    assert envelope_problem(m, slow, 0.02) is not None and envelope_problem(m, fast, 0.02) is None


def test_the_estimators_error_bound_widens_what_a_margin_must_exceed():
    """On the raw feed the truth's error is the control error plus the estimator's: the smallest
    envelope scale the state feed's check accepts is refused with a 20 mm estimator bound (the
    reason names it), and accepted again once its tightest margin (90 mm at scale 1) has grown
    by those 20 mm."""
    from autopilot.control.envelope_feasibility import estimation_error_bound_m
    from autopilot.params.vehicle_params import with_param

    p = with_param(load_params("flight", 0), "POS_XI_BOUND", 1)
    m = load_mission(MISSION)
    assert estimation_error_bound_m(0.02, 0.083) == (0.02, 0.02, 0.083)
    lo, hi = 0.01, 1.0                         # bisect the smallest scale accepted on the state feed
    assert envelope_problem(scale_envelope(m, hi), p, 0.02) is None
    assert envelope_problem(scale_envelope(m, lo), p, 0.02) is not None
    for _ in range(14):                        # to 6e-5 of scale (5 um of margin)
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if envelope_problem(scale_envelope(m, mid), p, 0.02) is None else (mid, hi)
    est = (0.02, 0.02, 0.0)
    why = envelope_problem(scale_envelope(m, hi), p, 0.02, est)
    assert why is not None and "estimator's 20 mm" in why
    assert envelope_problem(scale_envelope(m, hi + 0.02 / 0.0901 + 1e-3), p, 0.02, est) is None
