"""Wind gusts and measurement noise: exact discretisation, statistics, zero-std exactness,
independent random streams, determinism of the assembled simulation."""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from contracts.airframe import load_airframe
from contracts.config_error import ConfigError
from contracts.rotation import quat_to_rotmat
from contracts.scenario import FleetConfig, NoiseConfig, PlantConfig, Spawn, WindConfig, load_scenario
from simulator.disturbances import MeasurementNoise, WindGust
from simulator.paper_plant import PaperFleetPlant
from simulator.plant_factory import FleetSimulation, make_fleet_plant
from simulator.rigid_plant import RigidFleetPlant


def test_zero_std_wind_draws_nothing_and_is_the_mean():
    rng = np.random.default_rng(3)
    before = rng.bit_generator.state
    w = WindGust(WindConfig(mean_w_mps=(1.0, -2.0, 0.5)), 3, 0.001, rng)
    for _ in range(10):
        np.testing.assert_array_equal(w.sample(), np.tile([1.0, -2.0, 0.5], (3, 1)))
    assert rng.bit_generator.state == before


def test_gust_is_the_exact_gauss_markov_recursion():
    cfg = WindConfig(mean_w_mps=(2.0, 0.0, 0.0), gust_std_mps=1.5, gust_time_constant_s=0.7)
    dt = 0.01
    w = WindGust(cfg, 2, dt, np.random.default_rng(11))
    # independent re-derivation with the same stream
    rng = np.random.default_rng(11)
    a = math.exp(-dt / 0.7)
    g = 1.5 * rng.standard_normal((2, 3))
    for _ in range(50):
        g = a * g + 1.5 * math.sqrt(1 - a * a) * rng.standard_normal((2, 3))
        np.testing.assert_allclose(w.sample(), np.array([2.0, 0.0, 0.0]) + g, rtol=0, atol=1e-14)


def test_gust_statistics_std_and_correlation():
    sigma, tau, dt, lag = 0.8, 0.5, 0.01, 50
    w = WindGust(WindConfig(gust_std_mps=sigma, gust_time_constant_s=tau), 4000, dt, np.random.default_rng(5))
    g0 = w.sample().ravel()
    for _ in range(lag - 1):
        w.sample()
    g1 = w.sample().ravel()
    assert abs(g0.std() / sigma - 1) < 0.03 and abs(g1.std() / sigma - 1) < 0.03   # stationary
    rho = np.corrcoef(g0, g1)[0, 1]
    assert abs(rho - math.exp(-lag * dt / tau)) < 0.03                             # e^{-1} = 0.368


def _state(n=500):
    rng = np.random.default_rng(0)
    p = PaperFleetPlant(load_airframe("paper"),
                        [Spawn(tuple(rng.uniform(-1, 1, 3)), tuple(rng.uniform(-0.5, 0.5, 3))) for _ in range(n)],
                        0.001, True, 0.1)
    for i in range(n):
        p.set_state(i, vel_w_mps=rng.uniform(-1, 1, 3), omega_b_rps=rng.uniform(-1, 1, 3))
    return p.true_state()


def test_zero_noise_returns_exact_values_and_draws_nothing():
    s = _state(5)
    rng = np.random.default_rng(1)
    before = rng.bit_generator.state
    m = MeasurementNoise(NoiseConfig(), rng).apply(s)
    for f in dataclasses.fields(s):
        assert np.array_equal(getattr(m, f.name), getattr(s, f.name))
    assert rng.bit_generator.state == before


def test_noise_statistics_and_consistent_quaternion():
    s = _state(2000)
    cfg = NoiseConfig(position_std_m=0.01, velocity_std_mps=0.02, angle_std_rad=0.003, rate_std_rps=0.05)
    m = MeasurementNoise(cfg, np.random.default_rng(2)).apply(s)
    for name, std in (("pos_w_m", 0.01), ("vel_w_mps", 0.02), ("euler_rad", 0.003), ("omega_b_rps", 0.05)):
        d = (getattr(m, name) - getattr(s, name)).ravel()
        assert abs(d.std() / std - 1) < 0.04 and abs(d.mean()) < 4 * std / math.sqrt(d.size)
    # the gyro draw reaches the Euler rates too
    np.testing.assert_allclose(m.euler_rate_rps - s.euler_rate_rps, m.omega_b_rps - s.omega_b_rps, atol=1e-15)
    # quaternion matches the noisy Euler angles (checked with scipy's Z-Y-X convention)
    R = Rotation.from_euler("ZYX", m.euler_rad[:, ::-1]).as_matrix()
    np.testing.assert_allclose(quat_to_rotmat(m.quat_wb), R, atol=1e-13)
    assert np.array_equal(m.on_ground, s.on_ground) and m.time_us == s.time_us
    assert not np.array_equal(m.pos_w_m, s.pos_w_m)


def _rigid_fleet(noise: NoiseConfig) -> FleetConfig:
    return FleetConfig(plant=PlantConfig(kind="rigid", airframe="hexa_2kg"),
                       spawns=(Spawn((0, 0, 5.0)), Spawn((3, 0, 5.0), (0.1, 0, 0))), dt_s=0.001, seed=9,
                       wind=WindConfig(mean_w_mps=(2.0, 0.0, 0.0), gust_std_mps=1.0, gust_time_constant_s=1.0),
                       noise=noise)


def _fly(fleet: FleetConfig, seed: int, steps: int = 300):
    sim = FleetSimulation(fleet, np.random.default_rng(seed))
    c = np.full((2, 6), 0.68)
    winds, true, meas = [], [], []
    for _ in range(steps):
        sim.step(c)
        winds.append(sim.wind.gust_w_mps)
        true.append(sim.true_state().pos_w_m)
        meas.append(sim.measured_state().pos_w_m)
    return np.array(winds), np.array(true), np.array(meas)


def test_noise_does_not_change_the_wind_or_the_truth():
    quiet = _fly(_rigid_fleet(NoiseConfig()), 9)
    noisy = _fly(_rigid_fleet(NoiseConfig(position_std_m=0.05, angle_std_rad=0.01)), 9)
    assert np.array_equal(quiet[0], noisy[0]) and np.array_equal(quiet[1], noisy[1])
    assert np.array_equal(quiet[1], quiet[2]) and not np.array_equal(noisy[1], noisy[2])
    assert np.abs(quiet[0]).max() > 0.1                       # gusts were really on


def test_same_seed_bit_identical_different_seed_differs():
    fleet = _rigid_fleet(NoiseConfig(position_std_m=0.01, rate_std_rps=0.02))
    a, b, c = _fly(fleet, 4), _fly(fleet, 4), _fly(fleet, 5)
    for x, y in zip(a, b):
        assert np.array_equal(x, y)
    assert not np.array_equal(a[1], c[1])


def test_factory_builds_the_configured_plant():
    sc = load_scenario(Path(__file__).resolve().parents[2] / "missions" / "scenarios" / "paper_scenario.yaml")
    plant, wind, noise = make_fleet_plant(sc.fleet, np.random.default_rng(1))
    assert isinstance(plant, PaperFleetPlant) and plant.actuator_mode == "channel"
    assert plant.n_vehicles == 4 and plant.z_disturbance_scale == 0.1
    np.testing.assert_array_equal(plant.true_state().euler_rad[3], [0.5, 0.1, 0.5])
    rigid, _, _ = make_fleet_plant(_rigid_fleet(NoiseConfig()), np.random.default_rng(1))
    assert isinstance(rigid, RigidFleetPlant) and rigid.actuator_mode == "rotor"
    bad = dataclasses.replace(sc.fleet, plant=PlantConfig(kind="paper", airframe="nope"))
    with pytest.raises(ConfigError, match="nope"):
        make_fleet_plant(bad, np.random.default_rng(1))


@pytest.mark.parametrize("cfg", [
    NoiseConfig(position_std_m=0.01, velocity_std_mps=0.02, angle_std_rad=0.003, rate_std_rps=0.05),
    NoiseConfig(angle_std_rad=0.001, rate_std_rps=0.01),      # some quantities without noise
    NoiseConfig(velocity_std_mps=0.02)])
def test_noise_equals_one_draw_per_quantity_and_the_reference_quaternion(cfg):
    """The noise path takes its draws in one generator call and rebuilds the quaternion in a
    compiled loop; an independent re-implementation (one draw per quantity in order, numpy's
    euler_to_quat) gives the same state to the last bit, over many calls."""
    from contracts.rotation import euler_to_quat
    s = _state(7)
    noise, ref_rng = MeasurementNoise(cfg, np.random.default_rng(11)), np.random.default_rng(11)
    for _ in range(50):
        got = noise.apply(s)
        n = {}
        for name, std in (("pos_w_m", cfg.position_std_m), ("vel_w_mps", cfg.velocity_std_mps),
                          ("euler_rad", cfg.angle_std_rad), ("omega_b_rps", cfg.rate_std_rps)):
            n[name] = std * ref_rng.standard_normal(s.pos_w_m.shape) if std > 0.0 else None
        for name in ("pos_w_m", "vel_w_mps", "euler_rad", "omega_b_rps"):
            want = getattr(s, name) if n[name] is None else getattr(s, name) + n[name]
            np.testing.assert_array_equal(getattr(got, name), want)
        want_q = s.quat_wb if n["euler_rad"] is None else euler_to_quat(s.euler_rad + n["euler_rad"])
        np.testing.assert_array_equal(got.quat_wb, want_q)


def test_quaternion_kernel_is_bit_identical_to_the_reference():
    from contracts.rotation import euler_to_quat
    from simulator.quat_kernel import euler_to_quat_into
    e = np.random.default_rng(4).uniform(-np.pi, np.pi, (20000, 3))
    e[:10] = [[0, 0, 0], [np.pi, 0, 0], [0, np.pi / 2, 0], [0, -np.pi / 2, np.pi], [3, 1.5, -3]] * 2
    q = np.empty((e.shape[0], 4))
    euler_to_quat_into(e, q)
    np.testing.assert_array_equal(q, euler_to_quat(e))
    assert (q[:, 0] >= 0).all() and (q[:, 0] < 0.5).any()      # the w >= 0 flip was exercised
