"""Rigid-body plant (eq. 1) against physics truths and an independent Euler-angle
implementation integrated by scipy; attitude conventions and NED conversion."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from contracts.airframe import Airframe, load_airframe
from contracts.rotation import (body_rates_to_euler_rates, euler_to_quat, euler_to_rotmat,
                                euler_w_to_ned, quat_to_euler, quat_to_rotmat, quat_w_to_ned,
                                rotmat_to_euler, rotmat_to_quat, vec_flu_to_frd, vec_w_to_ned)
from contracts.scenario import Spawn
from simulator.rigid_plant import RigidFleetPlant

G = 9.81


def frame(name: str = "hexa_2kg", **changes) -> Airframe:
    return dataclasses.replace(load_airframe(name), **changes)


def speed_to_cmd(a: Airframe, om: np.ndarray) -> np.ndarray:
    return (np.asarray(om) - a.rotor_speed_min_radps) / (a.rotor_speed_max_radps - a.rotor_speed_min_radps)


def spec_mix(b, L, ups):
    r3 = math.sqrt(3.0) / 2.0
    return np.array([[b] * 6,
                     [b * L / 2, -b * L / 2, -b * L, -b * L / 2, b * L / 2, b * L],
                     [-b * L * r3, -b * L * r3, 0.0, b * L * r3, b * L * r3, 0.0],
                     [ups, -ups, ups, -ups, ups, -ups]])


# ------------------------------------------------------------------ physics truths

@pytest.mark.parametrize("yaw", [0.0, 1.0, -2.5])
def test_hover_balances_weight(yaw):
    a = frame(motor_time_constant_s=0.0)
    p = RigidFleetPlant(a, [Spawn((1.0, 2.0, 5.0), (0.0, 0.0, yaw))], 0.001)
    c = np.full((1, 6), a.hover_command())
    for _ in range(200):
        p.step(c)
    s = p.true_state()
    assert np.abs(s.vel_w_mps).max() < 1e-9
    assert np.abs(s.pos_w_m - [1.0, 2.0, 5.0]).max() < 1e-9
    assert np.abs(s.omega_b_rps).max() < 1e-9
    assert not s.on_ground[0]


def test_free_fall_without_thrust():
    a = frame("paper", drag_coeff_nspm=(0.0, 0.0, 0.0))  # Ω_min = 0: zero thrust possible
    p = RigidFleetPlant(a, [Spawn((0.0, 0.0, 50.0), (0.1, -0.2, 0.3))] * 2, 0.002)
    for _ in range(1000):
        p.step(np.zeros((2, 6)))
    t = 2.0
    s = p.true_state()
    assert s.time_us == 2_000_000
    np.testing.assert_allclose(s.pos_w_m[:, 2], 50.0 - G * t * t / 2, rtol=0, atol=1e-9)
    np.testing.assert_allclose(s.vel_w_mps[:, 2], -G * t, rtol=0, atol=1e-9)
    np.testing.assert_allclose(s.euler_rad[0], [0.1, -0.2, 0.3], atol=1e-12)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_pure_torque_gives_inverse_inertia_acceleration(axis):
    a = frame(motor_time_constant_s=0.0, rotor_inertia_kgm2=0.0, damping_torque_coeff_nmsprad=(0.0, 0.0, 0.0))
    b, L, ups = a.lift_constant_n_per_radps2, 0.275, a.drag_torque_constant_nm_per_radps2
    mix = spec_mix(b, L, ups)
    U = np.array([a.weight_n(), 0.0, 0.0, 0.0])
    U[1 + axis] = [0.2, 0.2, 0.02][axis]
    w = np.linalg.lstsq(mix, U, rcond=None)[0]
    p = RigidFleetPlant(a, [Spawn((0.0, 0.0, 10.0), (0.0, 0.0, 0.0))], 0.001)
    c = speed_to_cmd(a, np.sqrt(w))[None, :]
    for _ in range(100):
        p.step(c)
    expect = np.zeros(3)
    expect[axis] = U[1 + axis] / a.inertia_kgm2[axis] * 0.1   # ω = J⁻¹ M t
    np.testing.assert_allclose(p.true_state().omega_b_rps[0], expect, rtol=1e-9, atol=1e-12)


def test_gyroscopic_torque_sign():
    # Only odd (clockwise) rotors at speed: Ω̄ = −ΣΩ_odd < 0. With ωx > 0, eq. (1) gives
    # Jy ω̇y = +J_r Ω̄ ωx + (Jz − Jx) ωz ωx (ωz ≈ 0 at t = 0).
    a = frame(motor_time_constant_s=0.0, damping_torque_coeff_nmsprad=(0.0, 0.0, 0.0),
              rotor_speed_min_radps=0.0)
    om = np.array([600.0, 0.0, 600.0, 0.0, 600.0, 0.0])
    p = RigidFleetPlant(a, [Spawn((0.0, 0.0, 10.0), (0.0, 0.0, 0.0))], 1e-5)
    p.set_state(0, omega_b_rps=(1.0, 0.0, 0.0))
    p.step(speed_to_cmd(a, om)[None, :])
    obar = -1800.0
    wy_dot_expect = a.rotor_inertia_kgm2 * obar * 1.0 / a.inertia_kgm2[1]
    wy = p.true_state().omega_b_rps[0, 1]
    assert wy_dot_expect < 0
    assert abs(wy / 1e-5 - wy_dot_expect) < 0.02 * abs(wy_dot_expect) + 1e-3


def test_torque_free_asymmetric_body_conserves_momentum_and_energy():
    a = frame("paper", inertia_kgm2=(0.02, 0.03, 0.045), damping_torque_coeff_nmsprad=(0.0, 0.0, 0.0),
              drag_coeff_nspm=(0.0, 0.0, 0.0))
    p = RigidFleetPlant(a, [Spawn((0.0, 0.0, 100.0), (0.2, 0.1, -0.4))], 0.001)
    p.set_state(0, omega_b_rps=(0.5, 3.0, 0.8))      # near the unstable intermediate axis

    def invariants():
        s = p.true_state()
        J = np.array(a.inertia_kgm2)
        om = s.omega_b_rps[0]
        return quat_to_rotmat(s.quat_wb[0]) @ (J * om), 0.5 * om @ (J * om), om.copy()

    L0, E0, om0 = invariants()
    for _ in range(3000):
        p.step(np.zeros((1, 6)))
    L1, E1, om1 = invariants()
    assert np.abs(om1 - om0).max() > 0.1             # it really tumbles
    assert np.linalg.norm(L1 - L0) < 1e-8 * np.linalg.norm(L0)
    assert abs(E1 - E0) < 1e-8 * E0


def test_drag_decays_velocity_exponentially_towards_the_wind():
    a = frame("paper", drag_coeff_nspm=(0.3, 0.5, 0.0))
    p = RigidFleetPlant(a, [Spawn((0.0, 0.0, 100.0), (0.0, 0.0, 0.0))], 0.001)
    p.set_state(0, vel_w_mps=(4.0, -2.0, 0.0))
    wind = np.array([[1.0, 0.5, 0.0]])
    for _ in range(2000):
        p.step(np.zeros((1, 6)), wind)
    t, m = 2.0, a.mass_kg
    v = p.true_state().vel_w_mps[0]
    assert abs(v[0] - (1.0 + 3.0 * math.exp(-0.3 * t / m))) < 1e-10
    assert abs(v[1] - (0.5 - 2.5 * math.exp(-0.5 * t / m))) < 1e-10


# ------------------------------------------------------------------ independent implementation

def reference_rhs(a: Airframe, om_cmd: np.ndarray):
    """Eq. (1) in Euler angles with the R and T of docs/controller.md §1.1 (§1.2), rotor lag; no quaternions."""
    m, J = a.mass_kg, np.array(a.inertia_kgm2)
    K, d = np.array(a.drag_coeff_nspm), np.array(a.damping_torque_coeff_nmsprad)
    mix = spec_mix(a.lift_constant_n_per_radps2, 0.275, a.drag_torque_constant_nm_per_radps2)
    tau = a.motor_time_constant_s

    def rhs(_t, y):
        P, V, Th, W, Om = y[0:3], y[3:6], y[6:9], y[9:12], y[12:18]
        f, th, ps = Th
        R = np.array([[math.cos(ps) * math.cos(th),
                       math.cos(ps) * math.sin(th) * math.sin(f) - math.sin(ps) * math.cos(f),
                       math.sin(ps) * math.sin(f) + math.cos(ps) * math.sin(th) * math.cos(f)],
                      [math.sin(ps) * math.cos(th),
                       math.cos(ps) * math.cos(f) + math.sin(ps) * math.sin(th) * math.sin(f),
                       math.sin(ps) * math.sin(th) * math.cos(f) - math.cos(ps) * math.sin(f)],
                      [-math.sin(th), math.cos(th) * math.sin(f), math.cos(th) * math.cos(f)]])
        T = np.array([[1, math.sin(f) * math.tan(th), math.cos(f) * math.tan(th)],
                      [0, math.cos(f), -math.sin(f)],
                      [0, math.sin(f) / math.cos(th), math.cos(f) / math.cos(th)]])
        U = mix @ Om ** 2
        obar = (Om[1] + Om[3] + Om[5]) - (Om[0] + Om[2] + Om[4])
        Thd = T @ W
        Ga = a.rotor_inertia_kgm2 * obar * np.array([W[1], -W[0], 0.0])
        Wd = (-np.cross(W, J * W) + U[1:] - Ga + d * Thd) / J
        Vd = (U[0] * R[:, 2] - K * V) / m - np.array([0, 0, G])
        return np.concatenate([V, Vd, Thd, Wd, (om_cmd - Om) / tau])
    return rhs


def run_plant(a, om_cmd, dt, t_end, y0):
    p = RigidFleetPlant(a, [Spawn(tuple(y0[0:3]), tuple(y0[6:9]))], dt)
    p.set_state(0, vel_w_mps=y0[3:6], omega_b_rps=y0[9:12], rotor_speeds_radps=y0[12:18])
    c = speed_to_cmd(a, om_cmd)[None, :]
    for _ in range(round(t_end / dt)):
        p.step(c)
    s = p.true_state()
    return np.concatenate([s.pos_w_m[0], s.vel_w_mps[0], s.euler_rad[0], s.omega_b_rps[0],
                           p.rotor_speeds_radps()[0]])


def test_agrees_with_scipy_and_rk4_error_falls_16x():
    a = frame()   # full model: lag, drag, negative damping, gyroscopic term
    om_h = a.hover_rotor_speed_radps()
    om_cmd = om_h * np.array([1.04, 0.98, 1.01, 0.97, 1.03, 1.0])
    y0 = np.concatenate([[0.0, 0.0, 10.0], [0.5, -0.3, 0.2], [0.1, -0.05, 0.3], [0.4, -0.6, 0.5],
                         np.full(6, 0.9 * om_h)])
    t_end = 1.0
    ref = solve_ivp(reference_rhs(a, om_cmd), (0, t_end), y0, method="DOP853", rtol=1e-12, atol=1e-12).y[:, -1]
    errs = []
    for dt in (0.008, 0.004):
        errs.append(np.abs(run_plant(a, om_cmd, dt, t_end, y0) - ref)[:12].max())
    ratio = errs[0] / errs[1]
    assert 12.0 < ratio < 20.0, (errs, ratio)
    fine = run_plant(a, om_cmd, 0.001, t_end, y0)
    assert np.abs(fine[:12] - ref[:12]).max() < 1e-9     # measured 3.5e-10
    assert np.abs(fine[12:] - ref[12:]).max() < 1e-6


def test_fleet_step_equals_single_vehicle_runs():
    a = frame()
    spawns = [Spawn((0, 0, 5.0), (0.1, 0.0, 0.0)), Spawn((2, 0, 3.0), (0.0, -0.2, 1.0)),
              Spawn((0, 0, 0.0), (0.0, 0.0, 0.5))]
    rng = np.random.default_rng(7)
    cmds = rng.uniform(0.5, 0.9, (300, 3, 6))
    fleet = RigidFleetPlant(a, spawns, 0.001)
    singles = [RigidFleetPlant(a, [s], 0.001) for s in spawns]
    for c in cmds:
        fleet.step(c)
        for i, p in enumerate(singles):
            p.step(c[i:i + 1])
    f = fleet.true_state()
    for i, p in enumerate(singles):
        s = p.true_state()
        assert np.array_equal(f.pos_w_m[i], s.pos_w_m[0]) and np.array_equal(f.quat_wb[i], s.quat_wb[0])


def test_determinism_bit_identical():
    a = frame()
    runs = []
    for _ in range(2):
        rng = np.random.default_rng(42)
        p = RigidFleetPlant(a, [Spawn((0, 0, 1.0), (0.1, 0.1, 0.1))] * 4, 0.001)
        traj = []
        for _ in range(200):
            p.step(rng.uniform(0.6, 0.75, (4, 6)), rng.normal(0, 2, (4, 3)))
            traj.append(p.true_state().pos_w_m.copy())
        runs.append(np.array(traj))
    assert np.array_equal(runs[0], runs[1])


# ------------------------------------------------------------------ ground contact

def test_resting_vehicle_stays_on_ground_below_hover():
    a = frame(motor_time_constant_s=0.0)
    p = RigidFleetPlant(a, [Spawn((1.0, -2.0, 0.0), (0.2, 0.1, 0.7))], 0.001)
    s = p.true_state()
    assert s.on_ground[0] and abs(s.euler_rad[0, 0]) < 1e-15 and abs(s.euler_rad[0, 2] - 0.7) < 1e-12
    om = a.hover_rotor_speed_radps() * math.sqrt(0.95) * np.array([1.0, 1.02, 0.98, 1.0, 1.01, 0.99])
    for _ in range(500):
        p.step(speed_to_cmd(a, om)[None, :], np.array([[3.0, 0.0, 0.0]]))
    s = p.true_state()
    assert s.on_ground[0]
    np.testing.assert_array_equal(s.pos_w_m[0], [1.0, -2.0, 0.0])
    assert np.all(s.vel_w_mps == 0.0) and np.all(s.omega_b_rps == 0.0)
    assert abs(s.euler_rad[0, 2] - 0.7) < 1e-12


def test_lift_off_above_hover_follows_net_acceleration():
    a = frame(motor_time_constant_s=0.0)
    p = RigidFleetPlant(a, [Spawn((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))], 0.001)
    om = a.hover_rotor_speed_radps() * math.sqrt(1.2)      # thrust = 1.2 m g
    for _ in range(500):
        p.step(speed_to_cmd(a, np.full(6, om))[None, :])
    s = p.true_state()
    assert not s.on_ground[0]
    # z̈ = 0.2 g − (k3/m) ż : with drag, compare to the analytic solution
    k, m, t, acc = a.drag_coeff_nspm[2], a.mass_kg, 0.5, 0.2 * G
    lam = k / m
    z = acc / lam * (t - (1 - math.exp(-lam * t)) / lam)
    assert abs(s.pos_w_m[0, 2] - z) < 1e-9


def test_touchdown_is_inelastic_and_levels():
    a = frame("paper")
    p = RigidFleetPlant(a, [Spawn((0.0, 0.0, 0.2), (0.2, -0.1, 1.2))], 0.001)
    for _ in range(400):
        p.step(np.zeros((1, 6)))
    s = p.true_state()
    assert s.on_ground[0] and s.pos_w_m[0, 2] == 0.0 and np.all(s.vel_w_mps == 0.0)
    np.testing.assert_allclose(s.euler_rad[0], [0.0, 0.0, 1.2], atol=1e-12)


def test_bad_inputs_are_loud():
    a = frame()
    p = RigidFleetPlant(a, [Spawn((0, 0, 1.0))], 0.001)
    with pytest.raises(ValueError):
        p.step(np.zeros((2, 6)))
    with pytest.raises(ValueError):
        p.step(np.full((1, 6), np.nan))
    from contracts.config_error import ConfigError
    with pytest.raises(ConfigError):
        RigidFleetPlant(a, [Spawn((0, 0, -1.0))], 0.001)
    with pytest.raises(ConfigError):
        RigidFleetPlant(a, [Spawn((0, 0, 1.0))], 0.0010005)


# ------------------------------------------------------------------ conventions (rotation.py)

def test_euler_matrix_quaternion_conventions_against_scipy():
    rng = np.random.default_rng(0)
    e = np.column_stack([rng.uniform(-1.5, 1.5, 200), rng.uniform(-1.5, 1.5, 200), rng.uniform(-3.1, 3.1, 200)])
    ref = Rotation.from_euler("ZYX", e[:, ::-1]).as_matrix()       # Rz(ψ) Ry(θ) Rx(φ)
    np.testing.assert_allclose(euler_to_rotmat(e), ref, atol=1e-14)
    q = euler_to_quat(e)
    xyzw = Rotation.from_matrix(ref).as_quat()
    ref_q = np.column_stack([xyzw[:, 3], xyzw[:, :3]]) * np.sign(xyzw[:, 3:4])
    np.testing.assert_allclose(q, ref_q, atol=1e-14)
    np.testing.assert_allclose(quat_to_rotmat(q), ref, atol=1e-14)
    np.testing.assert_allclose(quat_to_euler(q), e, atol=1e-12)
    np.testing.assert_allclose(rotmat_to_euler(ref), e, atol=1e-12)
    np.testing.assert_allclose(rotmat_to_quat(ref), q, atol=1e-14)


def test_euler_rates_match_finite_difference():
    e0, om = np.array([0.3, -0.4, 1.0]), np.array([0.7, -0.2, 0.5])
    h = 1e-6
    R1 = euler_to_rotmat(e0) @ Rotation.from_rotvec(om * h).as_matrix()   # body-frame rate
    fd = (rotmat_to_euler(R1) - e0) / h
    np.testing.assert_allclose(body_rates_to_euler_rates(e0, om), fd, atol=1e-5)


def test_ned_conversion_round_trips_and_hand_values():
    np.testing.assert_array_equal(vec_w_to_ned(np.array([1.0, 2.0, 3.0])), [1.0, -2.0, -3.0])
    np.testing.assert_array_equal(vec_flu_to_frd(np.array([0.1, 0.2, 0.3])), [0.1, -0.2, -0.3])
    rng = np.random.default_rng(1)
    e = rng.uniform(-1.2, 1.2, (50, 3))
    F = np.diag([1.0, -1.0, -1.0])
    R_ned = F @ euler_to_rotmat(e) @ F
    np.testing.assert_allclose(euler_to_rotmat(euler_w_to_ned(e)), R_ned, atol=1e-14)
    np.testing.assert_allclose(quat_to_rotmat(quat_w_to_ned(euler_to_quat(e))), R_ned, atol=1e-14)
    np.testing.assert_allclose(euler_w_to_ned(euler_w_to_ned(e)), e, atol=0)
    q = euler_to_quat(e)
    np.testing.assert_allclose(quat_w_to_ned(quat_w_to_ned(q)), q, atol=0)
    # a vehicle yawed +90° in W (nose to +y = west) has NED yaw −90° (nose west)
    assert abs(euler_w_to_ned(np.array([0.0, 0.0, math.pi / 2]))[2] + math.pi / 2) < 1e-15


def test_motor_lag_is_first_order_and_commands_clip():
    a = frame()                                           # τ = 0.03 s, Ω ∈ [100, 1000] rad/s
    p = RigidFleetPlant(a, [Spawn((0, 0, 50.0))] * 2, 0.001)
    for _ in range(30):
        p.step(np.array([[1.0] * 6, [1.5] * 6]))          # 1.5 is clipped to full speed
    om = p.rotor_speeds_radps()
    expect = 1000.0 - 900.0 * math.exp(-0.03 / a.motor_time_constant_s)
    np.testing.assert_allclose(om, expect, rtol=0, atol=1e-5)
    assert np.array_equal(om[0], om[1])


def test_true_state_euler_angles_and_rates_match_scipy_and_the_numpy_reference():
    """true_state derives Euler angles and rates in one compiled call: the angles are scipy's
    (independent) roll-pitch-yaw of q and the spawn's, the rates T(Θ)·ω of the numpy reference,
    both to rounding (numpy's SIMD atan2 and libm's differ in the last bit)."""
    rng = np.random.default_rng(4)
    n = 64
    euler = np.column_stack([rng.uniform(-3.0, 3.0, n), rng.uniform(-1.4, 1.4, n), rng.uniform(-3.0, 3.0, n)])
    omega = rng.normal(0.0, 3.0, (n, 3))
    plant = RigidFleetPlant(load_airframe("hexa_2kg"), [Spawn(position_m=(0.0, 0.0, 5.0)) for _ in range(n)], 0.001)
    for i in range(n):
        plant.set_state(i, euler_rad=euler[i], omega_b_rps=omega[i], on_ground=False)
    st = plant.true_state()
    scipy_rpy = Rotation.from_quat(st.quat_wb[:, [1, 2, 3, 0]]).as_euler("ZYX")[:, ::-1]
    np.testing.assert_allclose(st.euler_rad, scipy_rpy, rtol=0, atol=1e-12)
    np.testing.assert_allclose(st.euler_rad, euler, rtol=0, atol=1e-12)
    np.testing.assert_allclose(st.euler_rad, quat_to_euler(st.quat_wb), rtol=0, atol=1e-15)
    np.testing.assert_allclose(st.euler_rate_rps, body_rates_to_euler_rates(st.euler_rad, st.omega_b_rps),
                               rtol=1e-13, atol=1e-13)
    assert np.array_equal(st.omega_b_rps, omega)


def test_rotmat_to_quat_against_scipy_at_singular_attitudes():
    """Shepperd's extraction against scipy's at pitch ±π/2, rotations by π about each axis and
    random attitudes (every pivot of the extraction is taken)."""
    rng = np.random.default_rng(3)
    special = [[0.3, np.pi / 2, -1.0], [0.0, -np.pi / 2, 2.0], [np.pi, 0.0, 0.0], [0.0, 0.0, np.pi],
               [np.pi, 0.0, np.pi / 2], [0.0, 0.0, 0.0]]
    e = np.vstack([special, np.column_stack([rng.uniform(-np.pi, np.pi, 500), rng.uniform(-1.57, 1.57, 500),
                                             rng.uniform(-np.pi, np.pi, 500)])])
    mats = Rotation.from_euler("ZYX", e[:, ::-1]).as_matrix()
    xyzw = Rotation.from_matrix(mats).as_quat()
    ref = np.column_stack([xyzw[:, 3], xyzw[:, :3]])
    ref = np.where(ref[:, :1] < 0, -ref, ref)
    q = rotmat_to_quat(mats)
    # q and -q are one attitude: at w = 0 the sign is free, so compare up to sign there
    sign = np.where(np.abs(ref[:, 0]) < 1e-12, np.sign(np.sum(q * ref, axis=1)), 1.0)
    np.testing.assert_allclose(q * sign[:, None], ref, atol=1e-12)
    np.testing.assert_allclose(quat_to_rotmat(q), mats, atol=1e-12)
    assert rotmat_to_quat(mats.reshape(2, -1, 3, 3)).shape == (2, (len(e)) // 2, 4)
