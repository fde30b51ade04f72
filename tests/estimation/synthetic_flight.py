"""Synthetic flights for the estimator tests: an analytic trajectory, its exact truth, and an
independent truth -> sensor generator (numpy + scipy's Rotation, nothing from the estimator
but the layout of its input row).

Truth. Position, velocity and acceleration NED are closed-form functions of time. The attitude
is the one a multirotor flies that trajectory with: body z (FRD, down) against the specific
force, z_b = -(a - g e_down) / |a - g e_down|, and a prescribed yaw psi(t) (x_b in the vertical
plane of heading psi).

Sensors, per IMU interval (t_{k-1}, t_k], dt = 2 ms, as a delta-angle / delta-velocity IMU
reports them:
  gyro_k  = Log(R_{k-1}^T R_k) / dt + b_g(t_k) + n_g,      n_g ~ N(0, N_g^2 / dt)
  accel_k = R_mid^T (a_mid - g e_down) + b_a(t_k) + n_a,   n_a ~ N(0, N_a^2 / dt)
  (mid = t_k - dt/2), biases = a turn-on value plus a random walk of density N_bg, N_ba.
  baro_k  = -p_D(t_k) + N(0, sigma_baro^2)                 every exchange
  mag_k   = R_k^T B_ned + N(0, sigma_mag^2)                every exchange
  GPS     every 0.2 s: p, v at (arrival - delay) + N(0, sigma_p^2), N(0, sigma_v^2); it reports
          eph = sigma_p, sacc = sigma_v.
B_ned = (0.21, 0.015, 0.43) gauss: about the earth's field at PX4's default SITL home
(Zurich, 47.3977 N 8.5456 E) from the NOAA/BGS World Magnetic Model, rounded (horizontal
~0.21 G, vertical ~0.43 G, declination ~4 deg east).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from autopilot.estimation import ekf_kernel as K

G = 9.80665
EARTH_FIELD_NED_G = np.array([0.21, 0.015, 0.43])


@dataclass(frozen=True)
class Helix:
    """Circle of radius r about the origin's north offset, climbing with a vertical wobble, yaw
    sweeping: psi = psi0 + yaw_rate t + yaw_amp sin(2 pi t / yaw_period)."""
    radius_m: float = 4.0
    period_s: float = 12.0
    climb_mps: float = 0.3
    wobble_m: float = 0.5
    wobble_period_s: float = 7.0
    yaw0_rad: float = 0.3
    yaw_rate_radps: float = 0.25
    yaw_amp_rad: float = 0.8
    yaw_period_s: float = 10.0

    def kinematics(self, t):
        w = 2 * math.pi / self.period_s
        wz = 2 * math.pi / self.wobble_period_s
        r = self.radius_m
        p = np.stack([r * np.cos(w * t) - r, r * np.sin(w * t),
                      -(2.0 + self.climb_mps * t + self.wobble_m * np.sin(wz * t))], axis=-1)
        v = np.stack([-r * w * np.sin(w * t), r * w * np.cos(w * t),
                      -(self.climb_mps + self.wobble_m * wz * np.cos(wz * t))], axis=-1)
        a = np.stack([-r * w * w * np.cos(w * t), -r * w * w * np.sin(w * t),
                      self.wobble_m * wz * wz * np.sin(wz * t)], axis=-1)
        wy = 2 * math.pi / self.yaw_period_s
        yaw = self.yaw0_rad + self.yaw_rate_radps * t + self.yaw_amp_rad * np.sin(wy * t)
        return p, v, a, yaw


@dataclass(frozen=True)
class Hover:
    position_ned_m: tuple[float, float, float] = (1.0, -2.0, -5.0)
    yaw_rad: float = 0.7

    def kinematics(self, t):
        n = np.shape(t)
        p = np.broadcast_to(np.array(self.position_ned_m), n + (3,)).copy()
        z = np.zeros(n + (3,))
        return p, z, z.copy(), np.full(n, self.yaw_rad)


def attitude(a_ned, yaw):
    """Body FRD -> NED rotation matrices of a multirotor accelerating at a_ned with heading yaw."""
    f = a_ned - np.array([0.0, 0.0, G])
    zb = -f / np.linalg.norm(f, axis=-1, keepdims=True)
    xc = np.stack([np.cos(yaw), np.sin(yaw), np.zeros_like(yaw)], axis=-1)
    yb = np.cross(zb, xc)
    yb /= np.linalg.norm(yb, axis=-1, keepdims=True)
    xb = np.cross(yb, zb)
    return np.stack([xb, yb, zb], axis=-1)


@dataclass(frozen=True)
class SensorModel:
    gyro_noise_density: float = 1.8665e-4
    gyro_bias_rw: float = 3.8785e-5
    gyro_turn_on_sd: float = 0.0087       # gyroscopeTurnOnBiasSigma
    accel_noise_density: float = 1.86e-3
    accel_bias_rw: float = 6.0e-3
    accel_turn_on_sd: float = 0.196       # accelerometerTurnOnBiasSigma
    baro_sd_m: float = 1.0 / (1.225 * G)  # 1 Pa
    mag_sd_g: float = 4.0e-4 / math.sqrt(0.002)
    gps_pos_sd_m: float = 0.5
    gps_vel_sd_mps: float = 0.3
    gps_period_s: float = 0.2
    gps_delay_s: float = 0.12


@dataclass
class Flight:
    t: np.ndarray            # (N+1,) sample times, t[0] = 0 the initial state
    p: np.ndarray            # (N+1, 3) truth NED
    v: np.ndarray
    rot: np.ndarray          # (N+1, 3, 3) truth FRD -> NED
    gyro_bias: np.ndarray    # (N+1, 3)
    accel_bias: np.ndarray
    inputs: np.ndarray       # (N, IN_SIZE) the estimator's input row per exchange k = 1..N
    gps_rows: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))  # exchanges carrying GPS

    def quat(self, k):
        """Truth quaternion (w, x, y, z) at sample k."""
        x, y, z, w = Rotation.from_matrix(self.rot[k]).as_quat()
        return np.array([w, x, y, z])


def fly(trajectory, duration_s: float, rng: np.random.Generator, sensors: SensorModel = SensorModel(),
        dt_s: float = 0.002, gps_offset_s: float = 0.05) -> Flight:
    """Truth and sensor samples of ``trajectory`` over ``duration_s``."""
    n = int(round(duration_s / dt_s))
    t = np.arange(n + 1) * dt_s
    p, v, a, yaw = trajectory.kinematics(t)
    rot = attitude(a, yaw)
    tm = t[1:] - 0.5 * dt_s
    _, _, a_mid, yaw_mid = trajectory.kinematics(tm)
    rot_mid = attitude(a_mid, yaw_mid)
    s = sensors
    bg = s.gyro_turn_on_sd * rng.standard_normal(3) + np.concatenate(
        [np.zeros((1, 3)), np.cumsum(s.gyro_bias_rw * math.sqrt(dt_s) * rng.standard_normal((n, 3)), axis=0)])
    ba = s.accel_turn_on_sd * rng.standard_normal(3) + np.concatenate(
        [np.zeros((1, 3)), np.cumsum(s.accel_bias_rw * math.sqrt(dt_s) * rng.standard_normal((n, 3)), axis=0)])
    rel = Rotation.from_matrix(np.einsum("kji,kjl->kil", rot[:-1], rot[1:]))  # R_{k-1}^T R_k
    gyro = rel.as_rotvec() / dt_s + bg[1:] + s.gyro_noise_density / math.sqrt(dt_s) * rng.standard_normal((n, 3))
    f_ned = a_mid - np.array([0.0, 0.0, G])
    accel = (np.einsum("kji,kj->ki", rot_mid, f_ned) + ba[1:]
             + s.accel_noise_density / math.sqrt(dt_s) * rng.standard_normal((n, 3)))
    baro = -p[1:, 2] + s.baro_sd_m * rng.standard_normal(n)
    mag = np.einsum("kji,j->ki", rot[1:], EARTH_FIELD_NED_G) + s.mag_sd_g * rng.standard_normal((n, 3))
    inp = np.zeros((n, K.IN_SIZE))
    inp[:, K.IN_T] = t[1:]
    inp[:, K.IN_DT] = dt_s
    inp[:, K.IN_GYRO:K.IN_GYRO + 3] = gyro
    inp[:, K.IN_ACC:K.IN_ACC + 3] = accel
    inp[:, K.IN_BARO_NEW] = 1.0
    inp[:, K.IN_BARO_HGT] = baro
    inp[:, K.IN_MAG_NEW] = 1.0
    inp[:, K.IN_MAG:K.IN_MAG + 3] = mag
    # GPS: arrivals every period from gps_offset_s + delay on, each the truth at arrival - delay
    arrivals = np.arange(gps_offset_s + s.gps_delay_s, duration_s + 1e-9, s.gps_period_s)
    rows = np.round(arrivals / dt_s).astype(int) - 1          # exchange index k-1 of t_k = arrival
    valid = np.round((arrivals - s.gps_delay_s) / dt_s).astype(int)
    m = len(rows)
    inp[rows, K.IN_GPS_NEW] = 1.0
    inp[rows, K.IN_GPS_POS:K.IN_GPS_POS + 3] = p[valid] + s.gps_pos_sd_m * rng.standard_normal((m, 3))
    inp[rows, K.IN_GPS_VEL:K.IN_GPS_VEL + 3] = v[valid] + s.gps_vel_sd_mps * rng.standard_normal((m, 3))
    inp[rows, K.IN_GPS_EPH] = s.gps_pos_sd_m
    inp[rows, K.IN_GPS_EPV] = 1.5 * s.gps_pos_sd_m
    inp[rows, K.IN_GPS_SACC] = s.gps_vel_sd_mps
    return Flight(t, p, v, rot, bg, ba, inp, rows)


def initial_error_state(flight: Flight, rng: np.random.Generator, sd: np.ndarray):
    """A filter start drawn about the truth at t = 0 with standard deviations sd (15: p, v,
    attitude body, gyro bias, accel bias): (p, v, q, bg, ba) for ErrorStateEkf.reset."""
    e = sd * rng.standard_normal(15)
    p0 = flight.p[0] + e[0:3]
    v0 = flight.v[0] + e[3:6]
    # q_est = q_true (x) Exp(-dtheta): the estimate's error dtheta = Log(R_est^T R_true)
    r_est = Rotation.from_matrix(flight.rot[0]) * Rotation.from_rotvec(-e[6:9])
    x, y, z, w = r_est.as_quat()
    bg0 = flight.gyro_bias[0] + e[9:12]
    ba0 = flight.accel_bias[0] + e[12:15]
    return p0, v0, np.array([w, x, y, z]), bg0, ba0


def attitude_error(q_est_wxyz: np.ndarray, rot_true: np.ndarray) -> np.ndarray:
    """Body attitude error dtheta = Log(R_est^T R_true) [rad] (q_true = q_est (x) Exp(dtheta))."""
    w, x, y, z = q_est_wxyz
    r_est = Rotation.from_quat([x, y, z, w])
    return (r_est.inv() * Rotation.from_matrix(rot_true)).as_rotvec()
