"""Levant first-order SMD of docs/controller.md §3.1 (eqs. 5, 12)."""
import math

import numpy as np
import pytest

from autopilot.control import smd
from autopilot.control.smd import SmdParams, SmdState, smd_advance, smd_init, smd_output, smd_step

DT = 1e-3


def run(params, signal, t_end):
    ts = np.arange(0.0, t_end + DT / 2, DT)
    state = smd_init(params, signal(0.0))
    etas, z1s = [], []
    for t in ts:
        eta, state = smd_step(params, state, signal(float(t)), DT)
        etas.append(eta)
        z1s.append(state.zeta1)
    return ts, np.array(etas), np.array(z1s)


def test_discrete_form_by_hand():
    p = SmdParams(eps0=0.5, eps1=2.0)
    s = SmdState(zeta0=1.0, zeta1=0.3)
    # α = 0.75: ζ0 − α = 0.25, η = 0.3 − 0.5·0.5 = 0.05; ζ0 = 1 + 1e-3·0.05; ζ1 = 0.3 − 1e-3·2
    eta, s2 = smd_step(p, s, 0.75, DT)
    assert eta == pytest.approx(0.05, abs=1e-15)
    assert s2 == pytest.approx((1.00005, 0.298), abs=1e-15)
    # α = 1.09: ζ0 − α = −0.09, η = 0.3 + 0.5·0.3 = 0.45, ζ1 rises by ε1·dt
    eta, s3 = smd_step(p, s, 1.09, DT)
    assert eta == pytest.approx(0.45, abs=1e-15)
    assert s3 == pytest.approx((1.00045, 0.302), abs=1e-15)
    # split form agrees
    assert smd_advance(p, s, 1.09, smd_output(p, s, 1.09), DT) == s3


def test_init_gives_zero_first_estimate():
    p = SmdParams()
    assert smd_init(p, 0.7) == (0.7, 0.0)
    eta, _ = smd_step(p, smd_init(p, 0.7), 0.7, DT)
    assert eta == 0.0


def test_tracks_derivative_of_sine_with_well_chosen_gains():
    # α = sin t: sup|α̈| = 1, so ε1 = 2 > 1 and ε0 = 1.5·√ε1 (docs/controller.md §3.1).
    eps1 = 2.0
    p = SmdParams(eps0=1.5 * math.sqrt(eps1), eps1=eps1)
    ts, eta, _ = run(p, math.sin, 10.0)
    late = ts >= 3.0  # transient of the differentiator is well under 3 s
    err = np.abs(eta[late] - np.cos(ts[late]))
    # Discrete Levant accuracy is O(ε1·dt) on η; 0.01 rad/s = 5·ε1·dt.
    assert err.max() < 0.01
    assert err.mean() < 0.003


def test_paper_gains_are_rate_limited_and_lag_a_fast_signal():
    p = SmdParams(eps0=0.2, eps1=0.2)
    ts, eta, z1 = run(p, lambda t: math.sin(3.0 * t), 10.0)
    slopes = np.abs(np.diff(z1)) / DT
    assert slopes.max() <= 0.2 + 1e-9           # |dζ1/dt| ≤ ε1 (eq. 12, 2nd line)
    assert np.all(np.abs(z1) <= 0.2 * (ts + DT) + 1e-12)   # ζ1(0) = 0 and slope-limited
    late = ts >= 5.0
    # α̇ = 3 cos 3t swings ±3, far beyond what ε = 0.2 can follow: the estimate lags badly.
    assert np.abs(eta[late] - 3.0 * np.cos(3.0 * ts[late])).max() > 1.5


def test_paper_gains_follow_a_slow_signal():
    # α = 0.5 sin(0.3 t): sup|α̈| = 0.045 < ε1 = 0.2, so even the paper's gains differentiate it
    p = SmdParams(eps0=0.2, eps1=0.2)
    ts, eta, _ = run(p, lambda t: 0.5 * math.sin(0.3 * t), 30.0)
    late = ts >= 15.0
    assert np.abs(eta[late] - 0.15 * np.cos(0.3 * ts[late])).max() < 0.02


def test_module_interface_aliases():
    assert smd.init is smd_init and smd.step is smd_step
