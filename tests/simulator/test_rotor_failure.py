"""Rotor failures of the rigid plant (simulator/rigid_plant.py): an OFF rotor spins down by the
motor lag and its thrust and torque go with it, a STUCK rotor holds its speed, and the other
vehicles of the fleet fly on bit for bit."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from contracts.airframe import load_airframe
from contracts.scenario import Spawn
from simulator.rigid_plant import ROTOR_HEALTHY, ROTOR_OFF, ROTOR_STUCK, RigidFleetPlant


def _hover_plant(af, n=1, dt=0.001):
    p = RigidFleetPlant(af, [Spawn((3.0 * i, 0.0, 20.0), (0.0, 0.0, 0.0)) for i in range(n)], dt)
    for i in range(n):
        p.set_state(i, rotor_speeds_radps=np.full(6, af.hover_rotor_speed_radps()))
    return p, np.full((n, 6), af.hover_command())


def test_off_rotor_decays_with_the_motor_time_constant():
    af = load_airframe("hexa_2kg")
    tau = af.motor_time_constant_s
    p, cmd = _hover_plant(af)
    om0 = p.rotor_speeds_radps()[0, 2]
    p.set_rotor_failure(0, 2, "off")
    for k in range(1, 301):
        p.step(cmd)
        if k in (10, 30, 90, 300):
            om = p.rotor_speeds_radps()[0]
            assert om[2] == pytest.approx(om0 * math.exp(-k * 0.001 / tau), rel=1e-6)
            np.testing.assert_allclose(np.delete(om, 2), om0, rtol=1e-12)   # the others hold
    assert p.rotor_failures()[0].tolist() == [ROTOR_HEALTHY, ROTOR_HEALTHY, ROTOR_OFF] + [ROTOR_HEALTHY] * 3


@pytest.mark.parametrize("rotor", range(6))
def test_lost_rotor_torque_is_the_missing_thrust_times_its_lever_arm(rotor):
    """No motor lag: the rotor stops at once, and the body's angular acceleration from rest is
    what the rotor's thrust b w_h at (x_r, y_r) and its reaction torque no longer cancel."""
    af = dataclasses.replace(load_airframe("hexa_2kg"), motor_time_constant_s=0.0, rotor_inertia_kgm2=0.0,
                             damping_torque_coeff_nmsprad=(0.0, 0.0, 0.0))
    dt = 1e-5
    p, cmd = _hover_plant(af, dt=dt)
    p.set_rotor_failure(0, rotor, "off")
    p.step(cmd)
    assert p.rotor_speeds_radps()[0, rotor] == 0.0
    w_h = af.hover_rotor_speed_radps() ** 2
    x, y = af.rotor_positions_b_m()[rotor]
    b, ups = af.lift_constant_n_per_radps2, af.drag_torque_constant_nm_per_radps2
    torque = np.array([-b * y * w_h, b * x * w_h, -af.rotors[rotor].spin * ups * w_h])
    expect = torque / np.array(af.inertia_kgm2)
    np.testing.assert_allclose(p.true_state().omega_b_rps[0] / dt, expect, rtol=1e-3, atol=1e-9)


def test_stuck_rotor_holds_its_speed_whatever_it_is_commanded():
    af = load_airframe("hexa_2kg")
    p, cmd = _hover_plant(af)
    for _ in range(50):
        p.step(cmd * 0.8)            # spin everything down a little first
    held = p.rotor_speeds_radps()[0, 4]
    p.set_rotor_failure(0, 4, "stuck")
    for _ in range(200):
        p.step(np.clip(cmd * 1.3, 0, 1))
    om = p.rotor_speeds_radps()[0]
    assert om[4] == held and p.rotor_failures()[0, 4] == ROTOR_STUCK
    assert np.all(np.delete(om, 4) > held + 50.0)
    p.clear_rotor_failure(0, 4)
    for _ in range(200):
        p.step(np.clip(cmd * 1.3, 0, 1))
    assert p.rotor_speeds_radps()[0, 4] == pytest.approx(p.rotor_speeds_radps()[0, 0], rel=1e-3)


def test_off_without_motor_lag_is_immediate_and_cleared_rotor_restarts_from_idle():
    af = load_airframe("paper")                    # motor_time_constant_s 0
    p, cmd = _hover_plant(af)
    p.set_rotor_failure(0, 0, "off")
    p.step(cmd)
    assert p.rotor_speeds_radps()[0, 0] == 0.0
    p.clear_rotor_failure(0, 0)
    p.step(cmd)
    assert p.rotor_speeds_radps()[0, 0] == pytest.approx(af.hover_rotor_speed_radps(), rel=1e-12)


def test_failure_on_one_vehicle_leaves_the_others_bit_identical():
    af = load_airframe("hexa_2kg")
    rng = np.random.default_rng(4)
    cmds = np.clip(af.hover_command() + rng.normal(0, 0.02, (300, 3, 6)), 0, 1)
    wind = rng.normal(0, 2.0, (300, 3, 3))
    clean, _ = _hover_plant(af, 3)
    failed, _ = _hover_plant(af, 3)
    failed.set_rotor_failure(1, 3, "off")
    failed.set_rotor_failure(2, 0, "stuck")
    for k in range(300):
        clean.step(cmds[k], wind[k])
        failed.step(cmds[k], wind[k])
    a, b = clean.true_state(), failed.true_state()
    assert np.array_equal(a.pos_w_m[0], b.pos_w_m[0]) and np.array_equal(a.quat_wb[0], b.quat_wb[0])
    assert np.array_equal(clean.rotor_speeds_radps()[0], failed.rotor_speeds_radps()[0])
    assert not np.array_equal(a.pos_w_m[1], b.pos_w_m[1]) and not np.array_equal(a.pos_w_m[2], b.pos_w_m[2])


@pytest.mark.parametrize("args, word", [((0, 6, "off"), "rotor 6"), ((2, 0, "off"), "vehicle 2"),
                                        ((0, 0, "broken"), "kind")])
def test_bad_failure_arguments_name_what_is_wrong(args, word):
    p, _ = _hover_plant(load_airframe("hexa_2kg"), 2)
    with pytest.raises(ValueError, match=word):
        p.set_rotor_failure(*args)
