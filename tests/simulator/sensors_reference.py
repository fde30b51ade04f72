"""The test oracle of ``simulator/sensors.py``: the sensor models written with numpy array
operations (the formulation whose float operation order the compiled ``simulator/sensor_kernel.py``
follows). ``ReferenceSensorSuite`` draws from its generator exactly as ``SensorSuite`` does, so
the two, seeded alike and fed the same truths, must agree bit for bit."""
from __future__ import annotations

import collections
import dataclasses
import math

import numpy as np

from contracts.fleet_state import FleetState
from contracts.geodesy import GeoHome, geodetic
from contracts.raw_sensors import UPDATED_BARO, UPDATED_IMU, UPDATED_MAG, GpsFix, ImuSample
from contracts.rotation import FLIP, quat_to_rotmat
from contracts.sensor_models import SensorConfig, TriadModel
from simulator.sensors import ISA_LAPSE_KPM, ISA_T0_K, isa_altitude_m, isa_pressure_pa

GPS_FIX_TYPE_3D, GPS_FIX_TYPE_RTK_FIXED = 3, 6


class _GaussMarkov:
    """Per-axis biases b <- phi b + q n of one model sampled every ``period_s`` (module docstring)."""

    def __init__(self, model: TriadModel, period_s: float, turn_on: np.ndarray) -> None:
        tau = model.bias_correlation_time_s
        self.phi = math.exp(-period_s / tau)
        self.q = model.bias_random_walk_rthz * math.sqrt(0.5 * tau * (1.0 - self.phi * self.phi))
        self.white = model.noise_density_rthz / math.sqrt(period_s)
        self.bias = model.turn_on_bias_std * turn_on

    def measure(self, true: np.ndarray, white_n: np.ndarray, bias_n: np.ndarray) -> np.ndarray:
        out = true + self.bias + self.white * white_n
        self.bias = self.phi * self.bias + self.q * bias_n
        return out


class ReferenceSensorSuite:
    """Raw sensors of N vehicles sampled once per exchange (``sample``)."""

    def __init__(self, cfg: SensorConfig, n_vehicles: int, exchange_dt_s: float, gravity_mps2: float,
                 home: GeoHome, rng: np.random.Generator) -> None:
        self.cfg = cfg
        self.n = n_vehicles
        self.period_s = exchange_dt_s
        self.period_us = round(exchange_dt_s * 1e6)
        self.g_w = np.array([0.0, 0.0, -gravity_mps2])
        self.home = home
        self._rng = rng
        turn_on = rng.standard_normal((n_vehicles, 9))
        self.accel = _GaussMarkov(cfg.accel, exchange_dt_s, turn_on[:, 0:3])
        self.gyro = _GaussMarkov(cfg.gyro, exchange_dt_s, turn_on[:, 3:6])
        mag_period = 1.0 / cfg.mag.rate_hz
        self.mag = _GaussMarkov(cfg.mag.triad, mag_period, turn_on[:, 6:9])
        self.mag_period_us = round(1e6 * mag_period)
        self._field_w = FLIP @ np.asarray(cfg.mag.field_ned_gauss, float)   # the earth field in W [G]
        self.baro_period_us = round(1e6 / cfg.baro.rate_hz)
        self.gps_period_us = round(1e6 / cfg.gps.rate_hz)
        self.gps_delay_us = round(1e6 * cfg.gps.delay_s)
        g = cfg.gps
        self._gps_drift_phi = math.exp(-1.0 / (g.rate_hz * g.drift_correlation_time_s))
        scale = math.sqrt(1.0 - self._gps_drift_phi ** 2)
        self._gps_drift_q = np.array([g.horizontal_drift_std_m, g.horizontal_drift_std_m, g.vertical_drift_std_m]) * scale
        self._gps_drift = np.zeros((n_vehicles, 3))   # NED [m]; starts at 0, grows to its stationary std
        self._gps_white = np.array([g.horizontal_std_m, g.horizontal_std_m, g.vertical_std_m])
        self._mag_frd = np.zeros((n_vehicles, 3))
        self._pressure_hpa = np.zeros(n_vehicles)
        self._pressure_alt_m = np.zeros(n_vehicles)
        self._temperature_degc = np.zeros(n_vehicles)
        self._next_mag_us = self._next_baro_us = self._next_gps_us = 0
        self._prev_vel_w: np.ndarray | None = None
        self._pending: collections.deque[GpsFix] = collections.deque()
        #: (N, 3) the true specific force in FRD of the last ``sample`` (before bias and noise) [m/s^2]
        self.specific_force_frd_mps2 = np.zeros((n_vehicles, 3))

    def sample(self, truth: FleetState) -> tuple[ImuSample, list[GpsFix]]:
        """The HIL_SENSOR of every vehicle at ``truth.time_us`` and the GPS fixes delivered then."""
        t = truth.time_us
        n = self.n
        r_wb = quat_to_rotmat(truth.quat_wb)                       # (N, 3, 3) FLU -> W
        acc_w = (np.zeros((n, 3)) if self._prev_vel_w is None
                 else (truth.vel_w_mps - self._prev_vel_w) / self.period_s)
        self._prev_vel_w = truth.vel_w_mps.copy()
        f_flu = np.einsum("nji,nj->ni", r_wb, acc_w - self.g_w)   # R^T (a - g)
        self.specific_force_frd_mps2 = f_flu @ FLIP
        d = self._rng.standard_normal((n, 12))
        accel = self.accel.measure(self.specific_force_frd_mps2, d[:, 0:3], d[:, 6:9])
        gyro = self.gyro.measure(truth.omega_b_rps @ FLIP, d[:, 3:6], d[:, 9:12])
        updated = np.full(n, UPDATED_IMU, dtype=np.uint32)
        if t >= self._next_mag_us:
            self._next_mag_us += self.mag_period_us * (1 + (t - self._next_mag_us) // self.mag_period_us)
            m_flu = np.einsum("nji,j->ni", r_wb, self._field_w)   # m_frd = F R_wb^T F m_ned
            dm = self._rng.standard_normal((n, 6))
            self._mag_frd = self.mag.measure(m_flu @ FLIP, dm[:, 0:3], dm[:, 3:6])
            updated |= UPDATED_MAG
        if t >= self._next_baro_us:
            self._next_baro_us += self.baro_period_us * (1 + (t - self._next_baro_us) // self.baro_period_us)
            alt = self.home.alt_m + truth.pos_w_m[:, 2]
            p_pa = isa_pressure_pa(alt) + self.cfg.baro.noise_std_pa * self._rng.standard_normal(n)
            self._pressure_hpa = p_pa / 100.0
            self._pressure_alt_m = isa_altitude_m(p_pa)
            self._temperature_degc = ISA_T0_K - ISA_LAPSE_KPM * alt - 273.15
            updated |= UPDATED_BARO
        if t >= self._next_gps_us:
            self._next_gps_us += self.gps_period_us * (1 + (t - self._next_gps_us) // self.gps_period_us)
            self._measure_gps(truth)
        imu = ImuSample(t, accel, gyro, self._mag_frd.copy(), self._pressure_hpa.copy(),
                        self._pressure_alt_m.copy(), self._temperature_degc.copy(), updated)
        delivered = []
        while self._pending and self._pending[0].time_us <= t:
            delivered.append(dataclasses.replace(self._pending.popleft(), time_us=t))   # stamped when delivered
        return imu, delivered

    def _measure_gps(self, truth: FleetState) -> None:
        g = self.cfg.gps
        d = self._rng.standard_normal((self.n, 9))
        self._gps_drift = self._gps_drift_phi * self._gps_drift + self._gps_drift_q * d[:, 6:9]
        err_ned = self._gps_white * d[:, 0:3] + self._gps_drift
        pos_ned = truth.pos_w_m @ FLIP + err_ned
        vel_ned = truth.vel_w_mps @ FLIP + g.velocity_std_mps * d[:, 3:6]
        fix_type = GPS_FIX_TYPE_RTK_FIXED if g.horizontal_std_m < 0.05 else GPS_FIX_TYPE_3D
        eph = max(1, round(100.0 * math.hypot(g.horizontal_std_m, g.horizontal_drift_std_m)))
        epv = max(1, round(100.0 * math.hypot(g.vertical_std_m, g.vertical_drift_std_m)))
        t = truth.time_us
        for i in range(self.n):
            lat, lon, alt = geodetic(self.home, (pos_ned[i, 0], -pos_ned[i, 1], -pos_ned[i, 2]))
            v = tuple(int(round(100.0 * x)) for x in vel_ned[i])
            self._pending.append(GpsFix(i, t + self.gps_delay_us, t, lat, lon, alt, v, eph, epv, fix_type,
                                        g.satellites))

