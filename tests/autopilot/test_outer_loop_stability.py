"""The sampled cascade model behind the bounded barrier gain (autopilot/control/outer_loop_stability.py)
against Routh's criterion in its continuous limit (docs/controller.md §8.6) and the
simulation's own boundary."""
import math

import pytest

from autopilot.control.outer_loop_stability import critical_stiffness
from autopilot.params.vehicle_params import load_params


@pytest.mark.parametrize("c2,bandwidth", [(5.0, 15.0), (2.0, 40.0), (10.0, 4.0)])
def test_continuous_limit_is_rouths_criterion(c2, bandwidth):
    """x''' + w x'' + w (c2 + 1/2) x' + w K x = 0 is stable iff K < w (c2 + 1/2) - the model's
    sample period and delay vanish as dt -> 0."""
    assert critical_stiffness(c2, 1e-5, bandwidth) == pytest.approx(bandwidth * (c2 + 0.5), rel=2e-3)


def test_slower_sampling_or_attitude_lowers_the_budget():
    base = critical_stiffness(5.0, 0.02, 15.0)
    assert critical_stiffness(5.0, 0.04, 15.0) < base < critical_stiffness(5.0, 0.01, 15.0)
    assert critical_stiffness(5.0, 0.02, 10.0) < base < critical_stiffness(5.0, 0.02, 30.0)
    assert base < 15.0 * 5.5  # the sample period and its delay cost stiffness against Routh


def test_flight_preset_budget_is_inside_the_simulated_boundary():
    """The in-process cascade (flight preset, calm) holds a constant 0.15 m margin and diverges
    at 0.14 m (bench/envelope_mechanism.py --constant-margins, docs/envelope_mechanism.md): total
    stiffness 5.5 (1 + sqrt(0.1)) + 1/k^2 = 51.6 and 58.2. The model's K_crit must sit below the
    held case (safe) and not far below it (useful)."""
    p = load_params("flight", 0)
    x = p.position[0]
    k = critical_stiffness(x.c2, p.rates.outer_divisor * 1e-3, min(p.attitude[0].c1, p.attitude[1].c1))
    held = (x.c2 + 0.5) * (x.c1 + math.sqrt(x.phi)) + 1 / 0.15 ** 2
    assert 0.85 * held < k < held


def test_a_loop_unstable_without_any_stiffness_is_refused():
    with pytest.raises(ValueError, match="unstable"):
        critical_stiffness(200.0, 0.02, 15.0)
