"""One attitude channel (docs/controller.md §4, §5) against hand formulas and physics."""
import math

import numpy as np
import pytest

from autopilot.control.attitude_consensus import (
    AttitudeChannelParams, AttitudeChannelState, attitude_channel_commit, attitude_channel_step,
    consensus_error, consensus_error_paper, mu_bar_default)
from autopilot.control.rbf import psi
from autopilot.control.saturation import sat
from autopilot.control.trigger import TriggerParams, trigger_step

DT = 1e-3


def paper_params(c1=6.0, c2=0.4, lam=0.7, mu=0.1, **kw):
    """UAV2 roll of docs/controller.md §13.3 by default (c1 = 6, c2 = 0.4, λ = 0.7, μ = 0.1)."""
    base = dict(c1=c1, c2=c2, r1=0.1, sigma1=100.0, r2=0.1, sigma2=80.0, r_bar=0.01, sigma_bar=20.0,
                varpi1=0.1, varpi2=0.1, lam=lam, mu_bar=mu_bar_default(mu, lam), eps0=0.2, eps1=0.2, u_n=40.0)
    base.update(kw)
    return AttitudeChannelParams(**base)


def psi_np(z):
    """Independent Ψ (docs/controller.md §2): 7 centres c·1, c ∈ linspace(−2, 2, 7), exp(−‖Z − c1‖²/2²)."""
    z = np.asarray(z, dtype=float)
    phi = np.exp(-np.array([np.sum((z - c) ** 2) for c in np.linspace(-2, 2, 7)]) / 4.0)
    return float(np.sqrt(np.sum(phi ** 2)) + 1.0)


def test_mu_bar_choice():
    assert mu_bar_default(0.1, 0.7) == pytest.approx(0.4)          # docs/controller.md §5.4: (0.30, 0.40, 0.545, 0.30)
    assert mu_bar_default(0.05, 0.8) == pytest.approx(0.30)
    assert mu_bar_default(0.1, 0.78) == pytest.approx(0.5454545, rel=1e-6)


def test_one_sample_against_hand_computation():
    p = paper_params()
    s = AttitudeChannelState(theta1=0.05, theta2=0.02, dhat=0.1, hbar=0.03, zeta0=-0.4, zeta1=0.01,
                             started=True)
    # UAV2 hears UAV1 only (docs/controller.md §11): a = 1, b = 0, G = 1; y2 = 0.2, y1 = 0.15
    y, y_m, x2 = 0.2, 0.15, -0.3
    z1 = 1.0 * (y - y_m)
    out = attitude_channel_step(p, s, z1, psi([y, y_m]), y, x2, 1.0, DT)
    commit_theta = 2.5
    new = attitude_channel_commit(p, out.pending, commit_theta, DT)

    # the formulas, written out again (eqs. 10, 12, 7, 19, 15, 11, §4)
    P1 = psi_np([y, y_m])
    a1 = -(6.0 * z1 + 0.05 * P1 * np.tanh(z1 * P1 / 0.1)) / 1.0 - 0.03
    e = -0.4 - a1
    eta = 0.01 - 0.2 * np.sqrt(abs(e)) * np.sign(e)
    z2 = x2 - a1 - 0.03
    P2 = psi_np([y, x2])
    a2 = (0.4 + 1) * z2 + 1.0 * z1 + 0.03 - eta + 0.02 * P2 * np.tanh(z2 * P2 / 0.1) + 0.1 * np.tanh(z2 / 0.1)
    mb = 1.2 * 0.1 / 0.3
    om = -(1.7) * (a2 * np.tanh(z2 * a2 / 0.1) + mb * np.tanh(z2 * mb / 0.1))
    th1 = 0.05 + DT * (0.1 * z1 * P1 * np.tanh(z1 * P1 / 0.1) - 100.0 * 0.05)
    th2 = 0.02 + DT * (0.1 * z2 * P2 * np.tanh(z2 * P2 / 0.1) - 80.0 * 0.02)
    dh = 0.1 + DT * (0.01 * z2 * np.tanh(z2 / 0.1) - 20.0 * 0.1)
    hb = 0.03 + DT * (-0.03 + 40.0 * np.tanh(2.5 / 40.0) - 2.5)
    z0n = -0.4 + DT * eta
    z1n = 0.01 - DT * 0.2 * np.sign(e)

    assert out.psi1 == pytest.approx(P1, rel=1e-12)
    assert out.psi2 == pytest.approx(P2, rel=1e-12)
    assert out.alpha1 == pytest.approx(a1, rel=1e-12)
    assert out.eta == pytest.approx(eta, rel=1e-12)
    assert out.z2 == pytest.approx(z2, rel=1e-12)
    assert out.alpha2 == pytest.approx(a2, rel=1e-12)
    assert out.omega == pytest.approx(om, rel=1e-12)
    assert out.ref_rate == 0.0
    assert tuple(new) == pytest.approx((th1, th2, dh, hb, z0n, z1n, 0.0, 0.0, True), rel=1e-12, abs=1e-15)
    # ħ cancels in z2 (docs/controller.md §5.1): z2 = x2 + (c1 z1 + Θ̂1 Ψ1 T1)/G
    assert out.z2 == pytest.approx(x2 + (6.0 * z1 + 0.05 * P1 * np.tanh(z1 * P1 / 0.1)), rel=1e-12)
    # pending leaves ħ to commit
    assert out.pending.hbar == 0.03


def test_first_step_initialises_smd_on_alpha1():
    p = paper_params()
    out = attitude_channel_step(p, AttitudeChannelState(), 0.2, psi([0.3, 0.1]), 0.3, 0.0, 1.0, DT)
    assert out.alpha1 == pytest.approx(-6.0 * 0.2)       # Θ̂1 = ħ = 0
    assert out.eta == 0.0                                # ζ0(0) = α1(0), ζ1(0) = 0
    assert out.pending.zeta0 == pytest.approx(out.alpha1) and out.pending.zeta1 == 0.0
    assert out.pending.started


def test_z2_times_omega_is_never_positive():
    rng = np.random.default_rng(7)
    for _ in range(5000):
        p = paper_params(c1=float(rng.uniform(0.5, 10)), c2=float(rng.uniform(0.1, 10)),
                         lam=float(rng.uniform(0.1, 0.9)), mu=float(rng.uniform(0.01, 0.2)))
        s = AttitudeChannelState(*rng.normal(0, [1, 1, 2, 1, 3, 1]), 0.0, 0.0, True)
        y = float(rng.normal(0, 0.5))
        x2 = float(rng.normal(0, 2))
        nbrs = list(rng.normal(0, 0.5, size=int(rng.integers(0, 3))))
        z1 = float(rng.normal(0, 0.5))
        out = attitude_channel_step(p, s, z1, psi([y, *nbrs]), y, x2, float(rng.uniform(0.5, 3)), DT)
        assert out.z2 * out.omega <= 0.0
        # and ω is not trivially zero: |ω| ≥ (1+λ) μ̄ tanh(|z2| μ̄/ϖ2)
        assert abs(out.omega) >= (1 + p.lam) * p.mu_bar * math.tanh(abs(out.z2) * p.mu_bar / 0.1) - 1e-12


def simulate(p, tp, ref, y0, t_end):
    """One follower hearing the leader (b = 1, G = 1) on ẋ1 = x2, ẋ2 = sat(ϑ) (exact ZOH)."""
    s = AttitudeChannelState()
    theta, x1, x2, events = 0.0, y0, 0.0, 0
    errs = []
    n = int(round(t_end / DT))
    for k in range(n):
        r = ref(k * DT)
        out = attitude_channel_step(p, s, x1 - r, psi([x1, r]), x1, x2, 1.0, DT, r)
        theta, fired = trigger_step(tp, theta, out.omega, k == 0)
        events += fired
        u = sat(theta, p.u_n)
        s = attitude_channel_commit(p, out.pending, theta, DT)
        x1, x2 = x1 + x2 * DT + 0.5 * u * DT * DT, x2 + u * DT
        errs.append(x1 - ref((k + 1) * DT))
    return np.array(errs), events


def test_closed_loop_double_integrator_converges_with_relative_trigger():
    for c1, c2, lam, mu in ((2.0, 2.0, 0.8, 0.05), (6.0, 0.4, 0.7, 0.1)):   # UAV1, UAV2 roll
        p = paper_params(c1=c1, c2=c2, lam=lam, mu=mu)
        errs, events = simulate(p, TriggerParams("relative", lam, mu), lambda t: 0.3, 0.1, 10.0)
        assert abs(errs[0]) == pytest.approx(0.2, abs=1e-3)
        assert np.abs(errs[-2000:]).max() < 0.02       # from 0.2 rad to < 0.02 rad
        assert np.abs(errs[-2000:]).max() < np.abs(errs[1000:3000]).max()  # still decaying, not a limit cycle at the start level
        assert 1 <= events < 500                        # ≪ 10000 samples


def test_leader_rate_lag_and_feedforward():
    # docs/controller.md §5.2: without feed-forward the lag is ≈ |ẏ0|/c1; with it (§5.6) it nearly vanishes.
    ref = lambda t: 0.2 * math.sin(t)                    # |ẏ0| ≤ 0.2 rad/s
    strong = dict(eps0=1.5 * math.sqrt(2.0), eps1=2.0)   # SMD able to follow α̈1
    tp = TriggerParams("relative", 0.8, 0.05)
    errs_off, _ = simulate(paper_params(c1=2.0, c2=2.0, lam=0.8, mu=0.05, **strong), tp, ref, 0.0, 15.0)
    errs_on, _ = simulate(paper_params(c1=2.0, c2=2.0, lam=0.8, mu=0.05, ref_rate_feedforward=True, **strong),
                          tp, ref, 0.0, 15.0)
    lag_off = np.abs(errs_off[-5000:]).max()
    lag_on = np.abs(errs_on[-5000:]).max()
    assert lag_off == pytest.approx(0.2 / 2.0, rel=0.25)
    assert lag_on < 0.3 * lag_off


def test_feedforward_off_ignores_the_reference_input():
    p = paper_params()
    s = AttitudeChannelState(0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.0, 0.0, True)
    a = attitude_channel_step(p, s, 0.1, psi([0.2, 0.1]), 0.2, 0.3, 2.0, DT, 0.0)
    b = attitude_channel_step(p, s, 0.1, psi([0.2, 0.1]), 0.2, 0.3, 2.0, DT, 1.7)
    assert a == b


def test_generalised_consensus_error_reduces_to_eq7():
    rng = np.random.default_rng(11)
    for _ in range(2000):
        m = int(rng.integers(1, 6))
        a_row = list(rng.uniform(0, 2, size=m) * (rng.uniform(size=m) > 0.3))
        b_i = float(rng.uniform(0, 2) * (rng.uniform() > 0.5))
        y_i, y0 = rng.normal(0, 1, size=2)
        y_m = list(rng.normal(0, 1, size=m))
        # all references coincide: e = y − y0 (docs/controller.md §5.1)
        z_gen = consensus_error(a_row, b_i, y_i - y0, [v - y0 for v in y_m])
        z_pap = consensus_error_paper(a_row, b_i, y_i, y_m, y0)
        assert z_gen == pytest.approx(z_pap, abs=1e-12)
        # independent: row i of (L + B) times e, with L = diag(Σa) − A
        e = np.array([y_i - y0, *[v - y0 for v in y_m]])
        row = np.array([sum(a_row) + b_i, *[-a for a in a_row]])
        assert z_gen == pytest.approx(float(row @ e), abs=1e-12)


def test_generalised_error_differs_when_references_differ():
    # own references differ: the §5.1 form uses e, not y
    z = consensus_error([1.0], 1.0, 0.1 - 0.5, [0.2 - 0.0])
    assert z == pytest.approx((-0.4 - 0.2) + (-0.4))
    with pytest.raises(ValueError):
        consensus_error([1.0, 1.0], 0.0, 0.0, [0.0])
