"""Allocation on the remaining rotors (autopilot/control/failed_rotor_allocation.py): the mixer
itself when all are healthy (bit for bit), the requested wrench when the failure set keeps all
four axes, and the least yaw torque a linear programme finds when yaw must be given up."""
from __future__ import annotations

import numpy as np
import pytest

from autopilot.control.control_authority import hover_yaw_torque_range, rotor_limits_with_failures
from autopilot.control.failed_rotor_allocation import allocate, build_failed_rotor_allocation
from autopilot.control.mixer import mix
from autopilot.vehicle_setup import airframe_mixer
from contracts.airframe import load_airframe, with_spin_layout


def _setup(layout="PNPNPN", name="hexa_2kg"):
    af = with_spin_layout(load_airframe(name), layout)
    return af, airframe_mixer(af)


def _random_wrenches(af, rng, n):
    """Hover-scale wrenches, a third of them far beyond the rotor limits (saturation paths)."""
    w = af.weight_n()
    for k in range(n):
        big = 4.0 if k % 3 == 0 else 1.0
        yield (w * rng.uniform(0.2, 1.8) if k % 7 else w * rng.uniform(-0.5, 3.0),
               big * rng.normal(0, 1.0), big * rng.normal(0, 1.0), big * rng.normal(0, 0.2))


@pytest.mark.parametrize("name", ["hexa_2kg", "paper"])
def test_all_healthy_is_the_mixer_bit_for_bit(name):
    af, m = _setup(name=name)
    alloc = build_failed_rotor_allocation(m, [True] * 6, af.weight_n())
    rng = np.random.default_rng(11)
    paths = set()
    for u in _random_wrenches(af, rng, 3000):
        ref = mix(m, *u)
        paths.add((ref.thrust_scale == 1.0, ref.tilt_scale == 1.0, ref.yaw_scale == 1.0))
        w, cmd, applied, ks, kt, ky = allocate(alloc, *u, compiled=False)
        assert tuple(w) == ref.w_rad2ps2 and tuple(cmd) == ref.command
        assert tuple(applied) == ref.applied and (ks, kt, ky) == (ref.thrust_scale, ref.tilt_scale, ref.yaw_scale)
    # every desaturation branch was taken: unsaturated, yaw scaled, roll/pitch scaled, thrust clamped
    assert {(True, True, True), (True, True, False), (True, False, False)} <= paths
    assert any(not p[0] for p in paths)


def _near_hover(af, rng):
    """Wrenches within the reach of the allocation after a failure: hover thrust ±3 %, roll and
    pitch to ±0.1 N·m (a quarter of the least single-axis reach), yaw to ±0.02 N·m."""
    return (af.weight_n() * rng.uniform(0.97, 1.03), rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1),
            rng.uniform(-0.02, 0.02))


@pytest.mark.parametrize("failed", [0, 1, 2, 3])
def test_ppnnpn_keeps_all_four_axes_for_rotors_one_to_four(failed):
    """The failures whose control authority index is positive (§3): every wrench near hover
    is met exactly, the failed rotor stopped and the others within their limits."""
    af, m = _setup("PPNNPN")
    healthy = np.ones(6, bool)
    healthy[failed] = False
    alloc = build_failed_rotor_allocation(m, healthy, af.weight_n())
    assert alloc.keeps_yaw
    rng = np.random.default_rng(failed)
    mm = af.mixing_matrix()
    for _ in range(200):
        u = np.array(_near_hover(af, rng))
        w, cmd, applied, ks, kt, ky = allocate(alloc, *u)
        assert (ks, kt, ky) == (1.0, 1.0, 1.0)
        assert w[failed] == 0.0 and cmd[failed] == 0.0
        np.testing.assert_allclose(mm @ w, u, rtol=1e-9, atol=1e-9)     # the plant's wrench, from w
        assert np.all(w[healthy] >= m.w_min[0] * (1 - 1e-12)) and np.all(w <= m.w_max[0] * (1 + 1e-12))


@pytest.mark.parametrize("layout, failed", [("PNPNPN", f) for f in range(6)] + [("PPNNPN", 4), ("PPNNPN", 5)])
def test_yaw_given_up_holds_thrust_roll_pitch_with_the_least_yaw_torque(layout, failed):
    af, m = _setup(layout)
    healthy = np.ones(6, bool)
    healthy[failed] = False
    alloc = build_failed_rotor_allocation(m, healthy, af.weight_n())
    assert not alloc.keeps_yaw
    mm = af.mixing_matrix()
    w, cmd, applied, ks, kt, ky = allocate(alloc, af.weight_n(), 0.0, 0.0, 0.0)
    assert w[failed] == 0.0 and ks == 1.0 and kt == 1.0
    u = mm @ w
    assert u[0] == pytest.approx(af.weight_n(), rel=1e-12)
    assert abs(u[1]) < 1e-12 and abs(u[2]) < 1e-12
    # the yaw torque left is the least |U4| any hover allocation within the limits can have
    lo, hi = rotor_limits_with_failures(np.array(m.w_min), np.array(m.w_max), healthy)
    yaw_lo, yaw_hi = hover_yaw_torque_range(mm, lo, hi, np.array([af.weight_n(), 0, 0, 0]))
    assert yaw_lo * yaw_hi > 0.0                                          # 0 is out of reach
    assert abs(u[3]) == pytest.approx(min(abs(yaw_lo), abs(yaw_hi)), rel=1e-6)
    # roll and pitch requests are still met (yaw absorbs what it can)
    rng = np.random.default_rng(failed)
    for _ in range(100):
        req = np.array([af.weight_n(), rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2), rng.uniform(-0.05, 0.05)])
        w, cmd, applied, ks, kt, ky = allocate(alloc, *req)
        assert kt == 1.0
        np.testing.assert_allclose((mm @ w)[:3], req[:3], rtol=1e-9, atol=1e-9)


def test_compiled_core_equals_the_plain_function():
    af, m = _setup("PPNNPN")
    rng = np.random.default_rng(2)
    for healthy in ([True] * 6, [True, True, False, True, True, True], [True, True, True, True, False, True],
                    [True, False, True, True, False, True]):
        alloc = build_failed_rotor_allocation(m, healthy, af.weight_n())
        for u in _random_wrenches(af, rng, 100):
            a = allocate(alloc, *u, compiled=False)
            b = allocate(alloc, *u, compiled=True)
            assert all(np.array_equal(x, y) for x, y in zip(a, b))
