"""Covariance consistency and bias convergence over seeded helix flights.

Ten flights of the analytic helix (tests/estimation/synthetic_flight.py: radius 4 m, period
12 s, climbing with a vertical wobble, yaw sweeping through about 1.5 turns) with the
Gazebo-iris sensor model; each filter starts from an error drawn from its own initial
covariance (position 0.5 m, velocity 0.3 m/s, tilt 0.02 rad, yaw 0.05 rad, and the biases at
zero against turn-on biases of 0.0087 rad/s and 0.196 m/s^2 standard deviation, the IMU
model's turn-on sigmas, so that P0 states the true spread).

NEES (Bar-Shalom, Li, Kirubarajan 2001, "Estimation with Applications to Tracking and
Navigation", sec. 5.4): for a consistent filter the NEES of a 3-dof block is chi-square with
3 dof; its average over N = 10 independent runs times N is chi-square with 3N = 30 dof, so the
two-sided 95 % band of the run-averaged NEES is [chi2_0.025(30), chi2_0.975(30)] / 10 =
[1.68, 4.70]. Checked on position, velocity and attitude at the fusion horizon (where the
covariance belongs), from 5 s on: the time average must lie in the band, and at least 85 % of
the instants (sampled every 0.5 s; 95 % expected, neighbouring instants are correlated).

Bias observability: the gyro bias is observable through the attitude aiding (GPS velocity and
the magnetometer); the accelerometer bias horizontally only when the specific force turns in the
body frame against the aiding (tilt and yaw changing: the helix's centripetal acceleration and
its yaw sweep), vertically through the baro and the vertical velocity.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from autopilot.estimation.error_state_ekf import ErrorStateEkf
from autopilot.estimation.estimator_params import EstimatorParams
from filter_replay import nees, replay
from synthetic_flight import Helix, SensorModel, fly, initial_error_state

N_RUNS = 10
DURATION_S = 30.0
BAND_30DOF_OVER_10 = (16.791 / 10, 46.979 / 10)  # chi2 0.025 / 0.975 quantiles, 30 dof
SENSORS = SensorModel()
PARAMS = EstimatorParams(init_pos_sd_m=0.5, init_vel_sd_mps=0.3, init_tilt_sd_rad=0.02, init_yaw_sd_rad=0.05,
                         init_gyro_bias_sd_radps=SENSORS.gyro_turn_on_sd,
                         init_accel_bias_sd_mps2=SENSORS.accel_turn_on_sd)


@pytest.fixture(scope="module")
def runs():
    recs = []
    for seed in range(N_RUNS):
        rng = np.random.default_rng(2000 + seed)
        flight = fly(Helix(), DURATION_S, rng, SENSORS)
        sd = np.sqrt(PARAMS.init_variances())
        p0, v0, q0, _, _ = initial_error_state(flight, rng, sd)
        ekf = ErrorStateEkf(PARAMS)
        ekf.reset(0.0, p0, v0, q0)   # biases start at zero: their error is the turn-on bias
        recs.append(replay(ekf, flight, every=250))
    return recs


@pytest.mark.parametrize("block,first", [("position", 0), ("velocity", 3), ("attitude", 6)])
def test_nees_in_chi_square_band(runs, block, first):
    t = runs[0].t_hor
    avg = np.mean([nees(r, first) for r in runs], axis=0)[t >= 5.0]
    lo, hi = BAND_30DOF_OVER_10
    inside = np.mean((avg >= lo) & (avg <= hi))
    print(f"{block}: mean NEES {avg.mean():.2f}, fraction in [{lo:.2f}, {hi:.2f}]: {inside:.2f}")
    assert lo <= avg.mean() <= hi
    assert inside >= 0.85


def test_gyro_bias_converges_to_the_turn_on_bias(runs):
    """From zero against a 0.0087 rad/s turn-on bias: after 20 s every axis of every run within
    1e-3 rad/s (about 10 % of the turn-on sigma; the filter's own sigma there is 1-2e-4)."""
    t = runs[0].t_hor
    late = t >= 20.0
    worst = max(np.abs(r.bias_err[late, 0:3]).max() for r in runs)
    print(f"gyro bias: worst error after 20 s {worst:.2e} rad/s")
    assert worst < 1e-3


def test_accel_bias_converges_with_attitude_excitation(runs):
    """From zero against a 0.196 m/s^2 turn-on bias: after 25 s every axis of every run within
    0.06 m/s^2 (under a third of the turn-on sigma; about 3.5 times the filter's own sigma of
    the horizontal axes there, ~0.017 m/s^2, while the bias itself walks ~0.03 m/s^2 in 30 s)."""
    t = runs[0].t_hor
    late = t >= 25.0
    worst = max(np.abs(r.bias_err[late, 3:6]).max() for r in runs)
    start = max(np.abs(r.bias_err[0, 3:6]).max() for r in runs)
    print(f"accel bias: worst error at start {start:.3f}, after 25 s {worst:.3f} m/s^2")
    assert worst < 0.06


def test_covariance_stays_symmetric_and_positive_definite(runs):
    for r in runs:
        P = r.P_hor
        assert np.array_equal(P, np.transpose(P, (0, 2, 1)))
        assert np.linalg.eigvalsh(P).min() > 0.0
