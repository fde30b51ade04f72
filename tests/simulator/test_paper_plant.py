"""Paper plant (eqs. 6, 24) against an independent scipy solve_ivp of the same equations,
analytic solutions, and the saturation / disturbance-scaling choices of docs/controller.md §15."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from contracts.airframe import load_airframe
from contracts.scenario import Spawn
from simulator.paper_plant import PaperFleetPlant

A = load_airframe("paper")
M, G = 2.0, 9.81
J = np.array([1.2416, 1.2416, 2.4832])
K, D, JR, UN = 0.01, 0.1, 6e-5, 40.0
B, L, UPS = 3e-5, 0.3, 7.5e-7


def spec_obar(u: np.ndarray) -> float:
    """Ω̄ = Σeven − Σodd from the §10.2 closed-form inverse, Ω² clipped at 0 (docs/controller.md §1.3)."""
    U1 = math.sqrt(u[0] ** 2 + u[1] ** 2 + (u[2] + M * G) ** 2)
    U2, U3, U4 = J * np.clip(u[3:], -UN, UN)
    p = np.array([0.5, -0.5, -1.0, -0.5, 0.5, 1.0])
    q = np.array([-1.0, -1.0, 0.0, 1.0, 1.0, 0.0])
    s = np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])
    w = U1 / (6 * B) + p * U2 / (3 * B * L) + q * U3 / (2 * math.sqrt(3) * B * L) + s * U4 / (6 * UPS)
    om = np.sqrt(np.maximum(w, 0.0))
    return float(om[1] + om[3] + om[5] - om[0] - om[2] - om[4])


def spec_rhs(u: np.ndarray, dist: bool, zscale: float, wind=np.zeros(3), jr: float = JR):
    ua = np.clip(u[3:], -UN, UN)
    ob = spec_obar(u)
    k = 1.0 if dist else 0.0

    def rhs(_t, y):
        eta1, eta2, x1, x2 = y[0:3], y[3:6], y[6:9], y[9:12]
        g1 = k * 0.1 * np.sin(eta1 * eta2)
        g2 = k * (eta1 + eta2) * np.cos(eta1) * np.array([1.0, 1.0, zscale])
        deta1 = eta2 + g1
        deta2 = u[:3] / M + g2 - K * (eta2 - wind) / M
        dx1 = x2 + k * 0.1 * np.sin(x1) * np.sin(x2)
        fd, td, pd = dx1
        d = np.array([D * fd / J[0] + td * pd * (J[1] - J[2]) / J[0] - jr * td * ob / J[0],
                      D * td / J[1] + fd * pd * (J[2] - J[0]) / J[1] + jr * fd * ob / J[1],
                      D * pd / J[2] + fd * td * (J[0] - J[1]) / J[2]])
        return np.concatenate([deta1, deta2, dx1, ua + d])
    return rhs


Y0 = np.array([0.1, 0.4, 0.2, 0.3, -0.2, 0.5, 0.3, 0.4, 0.1, 0.5, -0.8, 1.2])


def run(u, dist, zscale, t_end=1.0, dt=0.001, y0=Y0, wind=None, airframe=A):
    p = PaperFleetPlant(airframe, [Spawn(tuple(y0[0:3]), tuple(y0[6:9]))], dt, dist, zscale)
    p.set_state(0, vel_w_mps=y0[3:6], omega_b_rps=y0[9:12])
    for _ in range(round(t_end / dt)):
        p.step(u[None, :], None if wind is None else wind[None, :])
    s = p.true_state()
    return np.concatenate([s.pos_w_m[0], s.vel_w_mps[0], s.euler_rad[0], s.omega_b_rps[0]]), s


@pytest.mark.parametrize("dist, zscale", [(True, 0.1), (True, 1.0), (False, 0.1)])
def test_agrees_with_scipy_of_spec_equations(dist, zscale):
    u = np.array([1.5, -0.7, 3.0, 12.0, -25.0, 55.0])     # yaw input above u_N: saturates
    wind = np.array([0.5, -1.0, 0.2])
    ref = solve_ivp(spec_rhs(u, dist, zscale, wind), (0, 0.3), Y0, method="DOP853",
                    rtol=1e-12, atol=1e-12).y[:, -1]
    got, _ = run(u, dist, zscale, 0.3, wind=wind)
    assert np.abs(got - ref).max() < 5e-9      # measured 1.1e-9 (RK4 truncation, ψ̇ up to 13 rad/s)


def test_rk4_error_falls_16x():
    u = np.array([1.0, 0.5, -2.0, 5.0, -3.0, 2.0])
    ref = solve_ivp(spec_rhs(u, True, 0.1), (0, 2.0), Y0, method="DOP853", rtol=1e-12, atol=1e-12).y[:, -1]
    e1 = np.abs(run(u, True, 0.1, 2.0, 0.02)[0] - ref).max()
    e2 = np.abs(run(u, True, 0.1, 2.0, 0.01)[0] - ref).max()
    assert 12.0 < e1 / e2 < 20.0, (e1, e2)


def test_z_scale_applies_to_g32_only():
    # With scale 0 the z axis still has g_{3,1} = 0.1 sin(z ż): it differs from no disturbance.
    u = np.zeros(6)
    y0 = Y0.copy()
    y0[2], y0[5] = 1.0, 0.8
    none = run(u, False, 0.0, 0.5, y0=y0)[0]
    scaled0 = run(u, True, 0.0, 0.5, y0=y0)[0]
    ref = solve_ivp(spec_rhs(u, True, 0.0), (0, 0.5), y0, method="DOP853", rtol=1e-12, atol=1e-12).y[:, -1]
    assert abs(scaled0[2] - ref[2]) < 1e-10
    assert abs(scaled0[2] - none[2]) > 1e-3
    # and the z velocity with scale 0 sees no g_{3,2}: only drag (and ż is not coupled to z)
    assert abs(scaled0[5] - 0.8 * math.exp(-K / M * 0.5)) < 1e-10


def test_double_integrator_without_disturbances_analytic():
    u = np.array([2.0, -1.0, 0.5, 0.0, 0.0, 0.0])
    y0 = np.zeros(12)
    got, s = run(u, False, 0.1, 2.0, y0=y0)
    t, lam = 2.0, K / M
    v = (u[:3] / K) * (1 - math.exp(-lam * t))
    x = (u[:3] / K) * (t - (1 - math.exp(-lam * t)) / lam)
    np.testing.assert_allclose(got[3:6], v, atol=1e-11)
    np.testing.assert_allclose(got[0:3], x, atol=1e-11)
    assert np.abs(got[6:]).max() == 0.0
    assert s.time_us == 2_000_000


def test_attitude_input_saturates_at_uN():
    y0 = np.zeros(12)
    nogyro = dataclasses.replace(A, rotor_inertia_kgm2=0.0)
    at_limit = run(np.array([0, 0, 0, 40.0, 0, 0]), False, 0.1, 0.1, y0=y0, airframe=nogyro)[0]
    above = run(np.array([0, 0, 0, 400.0, 0, 0]), False, 0.1, 0.1, y0=y0, airframe=nogyro)[0]
    below = run(np.array([0, 0, 0, 39.0, 0, 0]), False, 0.1, 0.1, y0=y0, airframe=nogyro)[0]
    np.testing.assert_array_equal(at_limit, above)
    assert above[9] > below[9] + 0.09
    # anti-damping d = +0.1 on roll: φ̈ = u + dφ φ̇/Jx (J_r = 0: no gyroscopic coupling)
    a = D / J[0]
    assert abs(above[9] - 40.0 / a * (math.exp(a * 0.1) - 1)) < 1e-9


def test_state_mapping():
    p = PaperFleetPlant(A, [Spawn((0.1, 0.4, 0.0), (0.3, 0.4, 0.1)), Spawn((1, 2, 3), (0.5, 0.1, 0.5))],
                        0.001, True, 0.1)
    p.set_state(0, omega_b_rps=(0.5, -0.8, 1.2))
    s = p.true_state()
    e, w = s.euler_rad[0], s.omega_b_rps[0]
    np.testing.assert_allclose(s.euler_rate_rps[0], w + 0.1 * np.sin(e) * np.sin(w), atol=1e-15)
    R = Rotation.from_euler("ZYX", s.euler_rad[1][::-1]).as_matrix()
    from contracts.rotation import quat_to_rotmat
    np.testing.assert_allclose(quat_to_rotmat(s.quat_wb[1]), R, atol=1e-14)
    assert not s.on_ground.any() and s.on_ground.shape == (2,)
    np.testing.assert_array_equal(s.pos_w_m[1], [1, 2, 3])


def test_fleet_matches_single_vehicle_runs_and_no_ground():
    spawns = [Spawn((0.1, 0.4, 0.0), (0.1, 0.2, 0.2)), Spawn((0.1, 0.4, 0.0), (0.5, 0.1, 0.5))]
    rng = np.random.default_rng(5)
    u = rng.uniform(-30, 30, (300, 2, 6))
    u[:, :, 2] = -15.0                                    # pushes z below 0: no ground in this plant
    fleet = PaperFleetPlant(A, spawns, 0.001, True, 0.1)
    singles = [PaperFleetPlant(A, [s], 0.001, True, 0.1) for s in spawns]
    for k in range(300):
        fleet.step(u[k])
        for i, p in enumerate(singles):
            p.step(u[k, i:i + 1])
    f = fleet.true_state()
    assert (f.pos_w_m[:, 2] < -0.1).all()
    for i, p in enumerate(singles):
        assert np.array_equal(f.euler_rad[i], p.true_state().euler_rad[0])


def test_gyroscopic_term_uses_mixer_speeds():
    # J_r scaled up 10x so the term is clearly visible; the reference uses the same J_r.
    big = dataclasses.replace(A, rotor_inertia_kgm2=6e-4)
    u = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 30.0])          # yaw demand -> Ω̄ ≠ 0
    y0 = np.zeros(12)
    y0[9] = 0.5                                           # roll rate -> pitch gyroscopic torque
    p = PaperFleetPlant(big, [Spawn()], 0.001, False, 0.1)
    p.set_state(0, omega_b_rps=y0[9:12])
    for _ in range(100):
        p.step(u[None, :])
    ref = solve_ivp(spec_rhs(u, False, 0.1, jr=6e-4), (0, 0.1), y0, method="DOP853",
                    rtol=1e-12, atol=1e-12).y[:, -1]
    got = p.true_state().omega_b_rps[0]
    assert abs(ref[10]) > 1e-3                            # the gyroscopic pitch rate is there
    np.testing.assert_allclose(got, ref[9:12], atol=1e-10)
