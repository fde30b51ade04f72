"""Mixer (docs/controller.md §10.1–§10.2) against the matrix written out by hand, numpy's pinv, and the
desaturation priority."""
import math

import numpy as np
import pytest

from autopilot.control.mixer import (allocate, build_mixer, mix, omega_bar_from_w, omega_bar_rps,
                                  paper_hexa_mixer)

B, L, UPS = 3e-5, 0.3, 7.5e-7        # docs/controller.md §13.2 choices: b, L, υ
OM_MIN, OM_MAX = 50.0, 600.0


@pytest.fixture(scope="module")
def hexa():
    return paper_hexa_mixer(L, B, UPS, OM_MIN, OM_MAX)


def spec_mix():
    r3 = math.sqrt(3.0) / 2.0
    return np.array([[B] * 6,
                     [B * L / 2, -B * L / 2, -B * L, -B * L / 2, B * L / 2, B * L],
                     [-B * L * r3, -B * L * r3, 0.0, B * L * r3, B * L * r3, 0.0],
                     [UPS, -UPS, UPS, -UPS, UPS, -UPS]])


def test_matrix_is_the_spec_matrix(hexa):
    np.testing.assert_allclose(np.array(hexa.mix), spec_mix(), rtol=0, atol=1e-18)


def test_inverse_equals_numpy_pinv_and_spec_closed_form(hexa):
    inv = np.array(hexa.inverse)
    np.testing.assert_allclose(inv, np.linalg.pinv(spec_mix()), rtol=1e-10, atol=1e-9)  # entries ~1e4..1e5
    p = (0.5, -0.5, -1, -0.5, 0.5, 1)
    q = (-1, -1, 0, 1, 1, 0)
    s = (1, -1, 1, -1, 1, -1)
    closed = np.array([[1 / (6 * B), p[r] / (3 * B * L), q[r] / (2 * math.sqrt(3) * B * L), s[r] / (6 * UPS)]
                       for r in range(6)])
    np.testing.assert_allclose(inv, closed, rtol=1e-12, atol=1e-9)


def test_inverse_of_an_asymmetric_airframe_equals_pinv():
    rng = np.random.default_rng(3)
    az = np.radians([25.0, -35.0, -95.0, -140.0, 155.0, 85.0])
    arm = rng.uniform(0.2, 0.4, 6)
    b = rng.uniform(2e-5, 4e-5, 6)
    m = build_mixer(az, arm, [1, -1, 1, -1, 1, -1], b, UPS, 0.0, 600.0)
    np.testing.assert_allclose(np.array(m.inverse), np.linalg.pinv(np.array(m.mix)), rtol=1e-9, atol=0)


def test_round_trip_for_feasible_wrenches(hexa):
    rng = np.random.default_rng(0)
    mm = spec_mix()
    for _ in range(500):
        w_true = rng.uniform(0.3, 0.6, 6) * OM_MAX ** 2
        u = mm @ w_true
        out = mix(hexa, *u)
        assert (out.thrust_scale, out.tilt_scale, out.yaw_scale) == (1.0, 1.0, 1.0)
        np.testing.assert_allclose(out.applied, u, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(out.w_rad2ps2, np.linalg.pinv(mm) @ u, rtol=1e-10)
        np.testing.assert_allclose(allocate(hexa, *u), np.linalg.pinv(mm) @ u, rtol=1e-10)
        omega = OM_MIN + np.array(out.command) * (OM_MAX - OM_MIN)  # simulator's rotor model
        np.testing.assert_allclose(omega ** 2, out.w_rad2ps2, rtol=1e-12)


def test_huge_yaw_is_cut_first_and_thrust_roll_pitch_kept(hexa):
    hover = 2.0 * 9.81
    out = mix(hexa, hover, 0.3, -0.2, 5.0)   # 5 N·m of yaw is far beyond υ·Ω_max²·3
    assert 0.0 < out.yaw_scale < 1.0 and out.tilt_scale == 1.0 and out.thrust_scale == 1.0
    assert out.applied[0] == pytest.approx(hover, rel=1e-12)
    assert out.applied[1] == pytest.approx(0.3, rel=1e-10)
    assert out.applied[2] == pytest.approx(-0.2, rel=1e-10)
    assert out.applied[3] == pytest.approx(out.yaw_scale * 5.0, rel=1e-10)
    w = np.array(out.w_rad2ps2)
    # the cut is the largest feasible: some rotor sits on a limit
    assert min(np.min(np.abs(w - OM_MIN ** 2)), np.min(np.abs(w - OM_MAX ** 2))) < 1e-6 * OM_MAX ** 2


def test_huge_roll_scales_roll_pitch_together_and_keeps_thrust(hexa):
    hover = 2.0 * 9.81
    out = mix(hexa, hover, 50.0, 25.0, 1e-3)
    assert out.applied[3] == pytest.approx(out.yaw_scale * 1e-3, rel=1e-6, abs=1e-15)
    assert 0.0 < out.tilt_scale < 1.0
    assert out.applied[0] == pytest.approx(hover, rel=1e-12)
    # roll and pitch keep their ratio (scaled together)
    assert out.applied[1] / out.applied[2] == pytest.approx(2.0, rel=1e-10)
    assert out.applied[1] == pytest.approx(out.tilt_scale * 50.0, rel=1e-10)


def test_thrust_out_of_range_is_clamped(hexa):
    out = mix(hexa, 1e3, 0.0, 0.0, 0.0)
    np.testing.assert_allclose(out.w_rad2ps2, [OM_MAX ** 2] * 6, rtol=1e-12)
    assert out.command == pytest.approx((1.0,) * 6)
    assert out.applied[0] == pytest.approx(6 * B * OM_MAX ** 2, rel=1e-12)
    out = mix(hexa, 0.0, 0.0, 0.0, 0.0)
    np.testing.assert_allclose(out.w_rad2ps2, [OM_MIN ** 2] * 6, rtol=1e-12)
    assert out.command == pytest.approx((0.0,) * 6, abs=1e-12)


def test_applied_wrench_is_mix_times_clipped_w(hexa):
    rng = np.random.default_rng(7)
    mm = spec_mix()
    for _ in range(300):
        u = (rng.uniform(-10.0, 60.0), *rng.uniform(-20.0, 20.0, 2), rng.uniform(-1.0, 1.0))
        out = mix(hexa, *u)
        w = np.array(out.w_rad2ps2)
        assert np.all(w >= OM_MIN ** 2) and np.all(w <= OM_MAX ** 2)
        np.testing.assert_allclose(out.applied, mm @ w, rtol=1e-12, atol=1e-12)
        assert all(0.0 <= c <= 1.0 for c in out.command)


def test_omega_bar(hexa):
    om = (100.0, 210.0, 120.0, 230.0, 140.0, 250.0)
    assert omega_bar_rps(hexa, om) == pytest.approx((210 + 230 + 250) - (100 + 120 + 140))
    assert omega_bar_from_w(hexa, [v * v for v in om]) == pytest.approx(690.0 - 360.0)
    assert omega_bar_from_w(hexa, [-1.0, 4.0, 0.0, 0.0, 0.0, 0.0]) == pytest.approx(2.0)
