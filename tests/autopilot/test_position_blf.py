"""Position BLF axis loop (docs/controller.md §8.2–§8.3) against hand values, an independent
re-derivation of the first sample, the barrier guard, and closed-loop tracking on a double
integrator inside the paper's envelope."""
import math

import numpy as np
import pytest

from autopilot.control.dsc import DscParams
from autopilot.control.position_blf import BlfAxisParams, BlfState, blf_step
from autopilot.control.smd import SmdParams

M = 2.0
P = BlfAxisParams()  # paper x axis: c1 = c2 = 10, Φ = 0.1, ϖ = 0.02


def psi_numpy(z):
    """Ψ = ‖φ(Z)‖ + 1, 7 nodes on linspace(−2, 2, 7), width 2, exponent /w² (docs/controller.md §2)."""
    z = np.asarray(z, float)
    c = np.linspace(-2.0, 2.0, 7)
    phi = np.exp(-np.sum((z[None, :] - c[:, None]) ** 2, axis=1) / 4.0)
    return float(np.linalg.norm(phi) + 1.0)


def test_xi_and_cbar_hand_values():
    # s1 = 0.05 > 0: upper side active, ξ = 1/(0.1² − 0.05²) = 1/0.0075
    out, _ = blf_step(P, BlfState(), 0.05, 0.0, 0.0, 0.0, 0.0, (0.5, 0.1, 0.1, -0.2), M, 1e-3)
    assert out.xi == pytest.approx(1.0 / 0.0075, rel=1e-13)
    assert out.cbar == pytest.approx(math.sqrt(4.0 + 0.04 + 0.1), rel=1e-13)  # (−0.2/0.1)², (0.1/0.5)², Φ
    assert out.margin_frac == pytest.approx(0.5, rel=1e-13) and not out.barrier_violated
    # s1 = −0.3 < 0: lower side, ξ = 1/(0.25 − 0.09) = 6.25
    out, _ = blf_step(P, BlfState(), 0.7, 0.0, 1.0, 0.0, 0.0, (0.5, 0.1, 0.1, -0.2), M, 1e-3)
    assert out.xi == pytest.approx(6.25, rel=1e-12)
    assert out.margin_frac == pytest.approx(0.4, rel=1e-12)
    # s1 = 0 counts as the lower side (q = 0): ξ = 1/k_a²
    out, _ = blf_step(P, BlfState(), 0.0, 0.0, 0.0, 0.0, 0.0, (0.5, 0.1, 0.0, 0.0), M, 1e-3)
    assert out.xi == pytest.approx(4.0, rel=1e-13) and out.cbar == pytest.approx(math.sqrt(0.1))


def test_first_sample_matches_independent_rederivation():
    eta1, eta2, yd, ydd = 0.12, -0.3, 0.05, 0.4
    ka, kb, kad, kbd = 0.45, 0.2, 0.07, -0.1
    st = BlfState(theta1=0.3, theta2=0.2, d_hat=0.1)
    dt = 1e-3
    out, new = blf_step(P, st, eta1, eta2, yd, ydd, 0.0, (ka, kb, kad, kbd), M, dt)
    s1 = eta1 - yd
    xi = 1.0 / (kb ** 2 - s1 ** 2)
    cbar = math.sqrt((kbd / kb) ** 2 + (kad / ka) ** 2 + 0.1)
    p1 = psi_numpy([eta1])
    a1 = ydd - (10 + cbar) * s1 - 0.3 * p1 * math.tanh(xi * s1 * p1 / 0.02)
    s2 = eta2 - a1
    p2 = psi_numpy([eta1, eta2])
    # first SMD output is 0 (ζ0(0) = a1(0), ζ1(0) = 0)
    u = -M * (10 * s2 + s2 / 2 - 0.0 + 0.1 * math.tanh(s2 / 0.02) + 0.2 * p2 * math.tanh(s2 * p2 / 0.02) + xi * s1)
    assert out.a1_mps == pytest.approx(a1, rel=1e-12)
    assert out.u_n == pytest.approx(u, rel=1e-12)
    assert new.theta1 == pytest.approx(0.3 + dt * (0.1 * xi * s1 * p1 * math.tanh(xi * s1 * p1 / 0.02) - 1.5 * 0.3), rel=1e-12)
    assert new.theta2 == pytest.approx(0.2 + dt * (0.1 * s2 * p2 * math.tanh(s2 * p2 / 0.02) - 1.5 * 0.2), rel=1e-12)
    assert new.d_hat == pytest.approx(0.1 + dt * (0.1 * s2 * math.tanh(s2 / 0.02) - 1.5 * 0.1), rel=1e-12)


@pytest.mark.parametrize("s1", [0.1, 0.1 + 1e-15, 0.2, 5.0, -0.5, -0.6, -50.0])
def test_barrier_guard_sets_flag_and_never_nan(s1):
    for p in (P, BlfAxisParams(use_dsc=True, dsc_classic_s2=True)):
        st = BlfState()
        for _ in range(3):
            out, st = blf_step(p, st, s1, 0.0, 0.0, 0.0, 0.0, (0.5, 0.1, 0.0, 0.0), M, 1e-3)
            assert out.barrier_violated
            assert all(math.isfinite(v) for v in (out.u_n, out.xi, out.a1_dot, *st[:3]))
            assert out.margin_frac <= 0.0
            assert out.xi == 1e6  # 1/denom_min_m2


def test_nonpositive_margin_is_a_violation_without_nan():
    out, st = blf_step(P, BlfState(), 0.0, 0.0, 0.0, 0.0, 0.0, (0.0, 0.0, 0.1, 0.1), M, 1e-3)
    assert out.barrier_violated and math.isfinite(out.u_n) and math.isfinite(out.cbar)


def paper_x_margins(t):
    ka = 0.1 * math.sin(t) + 0.5
    kb = 0.1 * math.cos(t) + 0.6 - 0.5 * math.sin(t)
    return ka, kb, 0.1 * math.cos(t), -0.1 * math.sin(t) - 0.5 * math.cos(t)


def paper_y_margins(t):
    ka = 0.1 * math.cos(t) + 0.5
    kb = 0.1 * math.sin(t) + 0.6 - 0.5 * math.cos(t)
    return ka, kb, -0.1 * math.sin(t), 0.1 * math.cos(t) + 0.5 * math.sin(t)


def fly(p, margins_fn, ref, x0, t_end=8.0, dt=1e-3, v0=0.0):
    """Double integrator η̇1 = η2, η̇2 = u/m, RK4 with u held over each step (ZOH)."""
    x, v = x0, v0
    st = BlfState()
    worst = math.inf
    errs = []
    for k in range(int(round(t_end / dt))):
        t = k * dt
        yd, ydd, yddd = ref(t)
        out, st = blf_step(p, st, x, v, yd, ydd, yddd, margins_fn(t), M, dt)
        assert not out.barrier_violated, t
        worst = min(worst, out.margin_frac)
        errs.append(abs(out.s1_m))
        a = out.u_n / M
        # exact ZOH solution of a double integrator with constant acceleration (== RK4 here)
        x, v = x + v * dt + 0.5 * a * dt * dt, v + a * dt
    return worst, np.array(errs)


def sin_ref(t):
    return 0.5 * math.sin(t), 0.5 * math.cos(t), -0.5 * math.sin(t)


def cos_ref(t):
    return 0.5 * math.cos(t), -0.5 * math.sin(t), -0.5 * math.cos(t)


@pytest.mark.parametrize("p", [P, BlfAxisParams(use_dsc=True), BlfAxisParams(use_dsc=True, dsc_classic_s2=True),
                               BlfAxisParams(accel_ff=True)], ids=["smd", "dsc", "dsc-classic", "smd-ff"])
def test_tracks_half_sine_inside_paper_x_envelope(p):
    worst, errs = fly(p, paper_x_margins, sin_ref, x0=0.1)
    assert worst > 0.0                       # never reached a barrier
    assert errs[3000:].max() < 0.01          # after 3 s: below a centimetre (docs/controller.md §14.3: ~1 cm)


def test_tracks_y_axis_gains_from_the_tight_start():
    # y starts where the envelope is tightest (k_b,y(0) = 0.1 m), gains c1 = 18, c2 = 40
    p = BlfAxisParams(c1=18.0, c2=40.0)
    worst, errs = fly(p, paper_y_margins, cos_ref, x0=0.4)
    assert worst > 0.0 and errs[3000:].max() < 0.02


def test_barrier_holds_when_started_next_to_it_moving_outward():
    # 5 cm inside the upper x bound (k_b(0) = 0.7 m), moving out at 1 m/s
    worst, errs = fly(P, paper_x_margins, sin_ref, x0=0.65, v0=1.0, t_end=5.0)
    assert 0.0 < worst < 0.2 and errs[-1] < 0.01


def test_feedforward_reduces_the_smd_lag():
    # with ε = 0.2 the SMD cannot follow ä1 ≈ ÿ_d; feeding ÿ_d forward must shrink the error
    _, e_plain = fly(P, paper_x_margins, sin_ref, x0=0.0, t_end=10.0)
    _, e_ff = fly(BlfAxisParams(accel_ff=True), paper_x_margins, sin_ref, x0=0.0, t_end=10.0)
    assert e_ff[4000:].max() < 0.5 * e_plain[4000:].max()


def test_smd_with_fast_gains_differentiates_a1():
    p = BlfAxisParams(smd=SmdParams(eps0=6.0, eps1=16.0))
    st = BlfState()
    dt = 1e-3
    # a1 = ẏ_d when the vehicle sits on the reference: ȧ1 = ÿ_d = −0.5 sin t
    for k in range(3000):
        t = k * dt
        yd, ydd, yddd = sin_ref(t)
        out, st = blf_step(p, st, yd, ydd, yd, ydd, yddd, paper_x_margins(t), M, dt)
    assert out.a1_dot == pytest.approx(-0.5 * math.sin(t), abs=0.05)
    p = BlfAxisParams(use_dsc=True, dsc=DscParams(tau_s=0.01))
    st = BlfState()
    for k in range(3000):
        t = k * dt
        yd, ydd, yddd = sin_ref(t)
        out, st = blf_step(p, st, yd, ydd, yd, ydd, yddd, paper_x_margins(t), M, dt)
    assert out.a1_dot == pytest.approx(-0.5 * math.sin(t), abs=0.01)


def test_bounded_barrier_gain_caps_xi_at_the_stiffness_budget():
    """stiffness_max = K: ξ is min(1/(k² − s1²), K − (c2 + ½)(c1 + c̄)), and at or beyond the barrier
    the force stays the budget's spring instead of the guard's 1/denom_min."""
    import dataclasses
    p = dataclasses.replace(BlfAxisParams(c1=1.0, c2=5.0), stiffness_max=50.0)
    margins = (0.5, 0.1, 0.0, 0.0)
    cbar = math.sqrt(0.1)
    budget = 50.0 - 5.5 * (1.0 + cbar)
    # inside the budget: the paper's ξ (s1 = 0.01 on the lower side: 1/(0.25 - 1e-4))
    out, _ = blf_step(p, BlfState(), -0.01, 0.0, 0.0, 0.0, 0.0, margins, M, 0.02)
    assert out.xi == pytest.approx(1.0 / (0.25 - 1e-4), rel=1e-12)
    # upper side, 1/(0.01 - 0.0025) = 133 > budget: capped
    out, _ = blf_step(p, BlfState(), 0.05, 0.0, 0.0, 0.0, 0.0, margins, M, 0.02)
    assert out.xi == pytest.approx(budget, rel=1e-12)
    # beyond the barrier: still the budget, and u finite and of the spring's size
    out, _ = blf_step(p, BlfState(), 0.2, 0.0, 0.0, 0.0, 0.0, margins, M, 0.02)
    assert out.barrier_violated and out.xi == pytest.approx(budget, rel=1e-12)
    a1 = -(1.0 + cbar) * 0.2
    s2 = 0.0 - a1
    assert out.u_n == pytest.approx(-M * (5.5 * s2 + budget * 0.2), rel=1e-9)
    # off (the paper): the guard's clamp
    out, _ = blf_step(BlfAxisParams(c1=1.0, c2=5.0), BlfState(), 0.2, 0.0, 0.0, 0.0, 0.0, margins, M, 0.02)
    assert out.xi == pytest.approx(1e6)


def test_the_spring_cap_limits_only_the_barrier_term():
    import dataclasses
    p = dataclasses.replace(BlfAxisParams(c1=1.0, c2=5.0), stiffness_max=1e9, spring_max_mps2=2.0)
    margins = (0.5, 0.5, 0.0, 0.0)
    s1 = 0.4  # ξ s1 = 0.4 / (0.25 - 0.16) = 4.44 m/s² > 2
    out, _ = blf_step(p, BlfState(), s1, 0.0, 0.0, 0.0, 0.0, margins, M, 0.02)
    a1 = -(1.0 + math.sqrt(0.1)) * s1
    assert out.xi == pytest.approx(1.0 / 0.09, rel=1e-12)          # ξ itself is the paper's here
    assert out.u_n == pytest.approx(-M * (5.5 * (0.0 - a1) + 2.0), rel=1e-12)
    out, _ = blf_step(p, BlfState(), -s1, 0.0, 0.0, 0.0, 0.0, margins, M, 0.02)
    assert out.u_n == pytest.approx(-M * (5.5 * a1 - 2.0), rel=1e-12)


def test_the_flight_presets_spring_caps_are_half_the_limits():
    """x, y: g tan(0.6 rad) / 2; z: the smaller of (35 N/2 kg - g) and (g - 3.9 N/2 kg), halved."""
    from autopilot.params.vehicle_params import load_params
    from autopilot.control.vehicle_controller import _spring_caps
    g = 9.81
    assert _spring_caps(load_params("flight", 0)) == pytest.approx(
        (g * math.tan(0.6) / 2, g * math.tan(0.6) / 2, min(35.0 / 2 - g, g - 3.9 / 2) / 2), rel=1e-12)
