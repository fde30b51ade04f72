"""DSC first-order filter derivative estimate (docs/controller.md §3.2)."""
import math

import numpy as np
import pytest

from autopilot.control import dsc, smd
from autopilot.control.dsc import DscParams, dsc_init, dsc_step

DT = 1e-3


def test_ramp_converges_to_slope_with_time_constant_tau():
    p = DscParams(tau_s=0.05)
    slope = 0.7
    state = dsc_init(p, 0.0)
    est = []
    for k in range(1000):
        rate, state = dsc_step(p, state, slope * k * DT, DT)
        est.append(rate)
    est = np.array(est)
    k = np.arange(1000)
    # hand derivation: d_k = a_k − a_f,k obeys d_{k+1} = (1 − dt/τ) d_k + s dt, d_0 = 0
    assert est == pytest.approx(slope * (1.0 - (1.0 - DT / 0.05) ** k), abs=1e-12)
    # continuous limit: s (1 − exp(−t/τ)); at t = τ that is 63.2 % of the slope
    at_tau = est[50]
    assert at_tau == pytest.approx(slope * (1.0 - math.exp(-1.0)), rel=0.02)
    assert est[-1] == pytest.approx(slope, rel=1e-6)   # after 20 τ


def test_time_constant_is_respected():
    # a τ twice as long reaches 63 % at t = 2τ_0, not τ_0
    slow = DscParams(tau_s=0.1)
    state = dsc_init(slow, 0.0)
    for k in range(51):
        rate, state = dsc_step(slow, state, 1.0 * k * DT, DT)
    assert rate == pytest.approx(1.0 - math.exp(-0.5), rel=0.03)


def test_rejects_non_positive_tau():
    with pytest.raises(ValueError):
        DscParams(tau_s=0.0)


def test_same_interface_as_smd():
    # both estimators are driven by the same generic loop and both estimate a ramp's slope
    for module, params in ((dsc, dsc.DscParams(0.05)), (smd, smd.SmdParams(2.0, 2.0))):
        state = module.init(params, 0.0)
        for k in range(3000):
            rate, state = module.step(params, state, 0.4 * k * DT, DT)
        assert rate == pytest.approx(0.4, abs=5e-3)
