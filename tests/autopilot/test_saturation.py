"""Saturation, ρ and the auxiliary anti-windup system (docs/controller.md §4)."""
import math

import numpy as np
import pytest

from autopilot.control.saturation import aux_rate, aux_step, rho, sat, saturation_gap_bound

UN = 40.0
DT = 1e-3


def test_sat_by_hand():
    assert sat(12.5, UN) == 12.5
    assert sat(55.0, UN) == 40.0
    assert sat(-41.0, UN) == -40.0
    assert sat(-40.0, UN) == -40.0


def test_rho_and_gap_bound():
    assert rho(40.0, UN) == pytest.approx(40.0 * 0.7615941559557649, rel=1e-15)
    assert rho(-1e9, UN) == pytest.approx(-40.0)
    assert rho(0.4, UN) == pytest.approx(0.4 - 0.4 ** 3 / (3 * UN ** 2), rel=1e-8)  # tanh series
    v = np.linspace(-200.0, 200.0, 40001)
    gap = np.array([sat(x, UN) - rho(x, UN) for x in v])
    bound = saturation_gap_bound(UN)
    assert bound == pytest.approx(40.0 * (1.0 - math.tanh(1.0)))
    assert np.abs(gap).max() == pytest.approx(bound, rel=1e-9)
    assert abs(v[np.argmax(np.abs(gap))]) == pytest.approx(UN)  # reached at |v| = N


def simulate_aux(vartheta, t_end):
    h, hist = 0.0, []
    for _ in range(int(round(t_end / DT))):
        h = aux_step(h, vartheta, UN, DT)
        hist.append(h)
    return np.array(hist)


def test_aux_stays_near_zero_for_small_commands():
    for v in (0.5, -2.0, 5.0):
        hist = simulate_aux(v, 10.0)
        # ħ → ρ(ϑ) − ϑ ≈ −ϑ³/(3N²), monotonically from 0
        assert np.abs(hist).max() <= abs(v) ** 3 / (3 * UN ** 2) + 1e-15
    assert aux_rate(0.0, 0.0, UN) == 0.0


def test_aux_settles_to_rho_minus_theta_above_saturation():
    for v in (60.0, -60.0, 40.0):
        target = UN * math.tanh(v / UN) - v
        hist = simulate_aux(v, 20.0)
        k = np.arange(1, hist.size + 1)
        # forward Euler of ḣ = −h + c from 0: h_k = c (1 − (1 − dt)^k), by hand
        assert hist == pytest.approx(target * (1.0 - (1.0 - DT) ** k), rel=1e-9, abs=1e-12)
        assert hist[-1] == pytest.approx(target, rel=1e-8)
        assert hist[999] == pytest.approx(target * (1 - math.exp(-1.0)), rel=1e-3)  # t = 1 s
    assert simulate_aux(60.0, 1.0)[-1] < -5.0      # sign: the unsaturated part is subtracted
    assert simulate_aux(-60.0, 1.0)[-1] > 5.0
