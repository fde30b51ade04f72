"""The fleet's raw sensors: IMU, magnetometer, barometer and GPS of every vehicle, from the
plant's true state, with the noise, bias and delay models of ``contracts/sensor_models.py``.

Per exchange k (period T, at t_k), for every vehicle:
  * accelerometer: the specific force over the exchange just flown,
        f_frd = F R_wb(t_k)^T ((v_k - v_{k-1}) / T - g_w),   g_w = (0, 0, -g),
    i.e. what an IMU that integrates its delta velocity over the sample reports (at rest
    (0, 0, -g)); at tick 0, with no exchange flown yet, the vehicle's acceleration is taken as 0;
  * gyro: the body rate at t_k, F omega_flu;
  * magnetometer (at its rate): the earth field of the model, rotated into FRD;
  * barometer (at its rate): the ISA static pressure and temperature at the true altitude
    AMSL (home altitude + z), the pressure altitude inverted from the noisy pressure;
  * GPS (at its rate): position and velocity measured at the first exchange at or after each
    sample instant, delivered in the first exchange at or after ``delay_s`` later.
Each triad: measured = true + bias + white noise, bias a Gauss-Markov process from a turn-on
bias (``contracts/sensor_models.py``). The GPS error: white noise plus a Gauss-Markov drift.
Randomness only from the generator passed in; the draws per call are fixed in number and
order (turn-on biases at construction; then per exchange one (N, 12) draw — accelerometer and
gyro noise, their bias steps —, plus (N, 6) for a magnetometer sample, (N,) for a barometer
sample and (N, 9) for a GPS sample when they are due), so the same seed gives the same run.

The arithmetic of one exchange runs for the whole fleet in one compiled call
(``simulator/sensor_kernel.py``), bit for bit the numpy formulation of the formulas above; the
draws are numpy's, made here; the barometer's ISA power law stays in numpy.
"""
from __future__ import annotations

import collections
import dataclasses
import math

import numpy as np

from contracts.fleet_state import FleetState
from contracts.geodesy import EARTH_RADIUS_M, GeoHome
from contracts.raw_sensors import UPDATED_BARO, UPDATED_IMU, UPDATED_MAG, GpsFix, ImuSample
from contracts.rotation import FLIP
from contracts.sensor_models import SensorConfig, TriadModel
from simulator import sensor_kernel as K

#: ISA troposphere (ICAO Doc 7488): sea-level pressure [Pa] and temperature [K], lapse rate [K/m]
ISA_P0_PA = 101325.0
ISA_T0_K = 288.15
ISA_LAPSE_KPM = 0.0065
ISA_EXPONENT = 5.25588          # g M / (R L)
GPS_FIX_TYPE_3D, GPS_FIX_TYPE_RTK_FIXED = 3, 6


def isa_pressure_pa(alt_amsl_m):
    """Static pressure [Pa] at a geometric altitude AMSL [m] (ISA troposphere)."""
    return ISA_P0_PA * (1.0 - ISA_LAPSE_KPM / ISA_T0_K * np.asarray(alt_amsl_m, float)) ** ISA_EXPONENT


def isa_altitude_m(pressure_pa):
    """Pressure altitude [m]: the inverse of ``isa_pressure_pa``."""
    return ISA_T0_K / ISA_LAPSE_KPM * (1.0 - (np.asarray(pressure_pa, float) / ISA_P0_PA) ** (1.0 / ISA_EXPONENT))


class _GaussMarkov:
    """The constants of one triad's model sampled every ``period_s`` (module docstring):
    b <- phi b + q n, white noise of std ``white``; ``bias`` the turn-on bias."""

    def __init__(self, model: TriadModel, period_s: float, turn_on: np.ndarray) -> None:
        tau = model.bias_correlation_time_s
        self.phi = math.exp(-period_s / tau)
        self.q = model.bias_random_walk_rthz * math.sqrt(0.5 * tau * (1.0 - self.phi * self.phi))
        self.white = model.noise_density_rthz / math.sqrt(period_s)
        self.bias = model.turn_on_bias_std * turn_on


class SensorSuite:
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
        accel = _GaussMarkov(cfg.accel, exchange_dt_s, turn_on[:, 0:3])
        gyro = _GaussMarkov(cfg.gyro, exchange_dt_s, turn_on[:, 3:6])
        mag_period = 1.0 / cfg.mag.rate_hz
        mag = _GaussMarkov(cfg.mag.triad, mag_period, turn_on[:, 6:9])
        self.mag_period_us = round(1e6 * mag_period)
        field_w = FLIP @ np.asarray(cfg.mag.field_ned_gauss, float)   # the earth field in W [G]
        self.baro_period_us = round(1e6 / cfg.baro.rate_hz)
        self.gps_period_us = round(1e6 / cfg.gps.rate_hz)
        self.gps_delay_us = round(1e6 * cfg.gps.delay_s)
        g = cfg.gps
        gps_drift_phi = math.exp(-1.0 / (g.rate_hz * g.drift_correlation_time_s))
        scale = math.sqrt(1.0 - gps_drift_phi ** 2)
        gps_drift_q = np.array([g.horizontal_drift_std_m, g.horizontal_drift_std_m, g.vertical_drift_std_m]) * scale
        gps_white = np.array([g.horizontal_std_m, g.horizontal_std_m, g.vertical_std_m])
        p = np.zeros(K.N_PARAMS)
        p[K.P_PERIOD_S] = exchange_dt_s
        p[K.P_G_W:K.P_G_W + 3] = self.g_w
        for at, m in ((K.P_ACCEL, accel), (K.P_GYRO, gyro), (K.P_MAG, mag)):
            p[at:at + 3] = m.phi, m.q, m.white
        p[K.P_FIELD_W:K.P_FIELD_W + 3] = field_w
        p[K.P_GPS_PHI] = gps_drift_phi
        p[K.P_GPS_DRIFT_Q:K.P_GPS_DRIFT_Q + 3] = gps_drift_q
        p[K.P_GPS_WHITE:K.P_GPS_WHITE + 3] = gps_white
        p[K.P_GPS_VEL_STD] = g.velocity_std_mps
        p[K.P_LAT0_DEG], p[K.P_LON0_DEG], p[K.P_ALT0_M] = home.lat_deg, home.lon_deg, home.alt_m
        p[K.P_EARTH_RADIUS_M] = EARTH_RADIUS_M
        p[K.P_EAST_RADIUS_M] = EARTH_RADIUS_M * math.cos(math.radians(home.lat_deg))
        p[K.P_RAD_TO_DEG] = math.degrees(1.0)
        self._params = p
        #: (N, 15) the models' state: biases (FRD), the last velocity (W), the GPS drift (NED; starts at 0)
        self._state = np.zeros((n_vehicles, K.N_STATE))
        self._state[:, K.S_ACCEL_BIAS:K.S_ACCEL_BIAS + 3] = accel.bias
        self._state[:, K.S_GYRO_BIAS:K.S_GYRO_BIAS + 3] = gyro.bias
        self._state[:, K.S_MAG_BIAS:K.S_MAG_BIAS + 3] = mag.bias
        self._has_prev = False
        self._mag_frd = np.zeros((n_vehicles, 3))
        self._pressure_hpa = np.zeros(n_vehicles)
        self._pressure_alt_m = np.zeros(n_vehicles)
        self._temperature_degc = np.zeros(n_vehicles)
        self._gps_ints = np.zeros((n_vehicles, K.N_GPS_INTS), dtype=np.int64)
        self._no_draw = np.zeros((n_vehicles, 9))
        self._fix_type = GPS_FIX_TYPE_RTK_FIXED if g.horizontal_std_m < 0.05 else GPS_FIX_TYPE_3D
        self._eph_cm = max(1, round(100.0 * math.hypot(g.horizontal_std_m, g.horizontal_drift_std_m)))
        self._epv_cm = max(1, round(100.0 * math.hypot(g.vertical_std_m, g.vertical_drift_std_m)))
        self._next_mag_us = self._next_baro_us = self._next_gps_us = 0
        self._pending: collections.deque[GpsFix] = collections.deque()
        #: (N, 3) the true specific force in FRD of the last ``sample`` (before bias and noise) [m/s^2]
        self.specific_force_frd_mps2 = np.zeros((n_vehicles, 3))

    def sample(self, truth: FleetState) -> tuple[ImuSample, list[GpsFix]]:
        """The HIL_SENSOR of every vehicle at ``truth.time_us`` and the GPS fixes delivered then.
        The arrays of the ImuSample are new at every call (never written afterwards)."""
        t = truth.time_us
        n = self.n
        rng = self._rng
        d = rng.standard_normal((n, 12))
        flags = UPDATED_IMU
        mag_due = t >= self._next_mag_us
        if mag_due:
            self._next_mag_us += self.mag_period_us * (1 + (t - self._next_mag_us) // self.mag_period_us)
            d_mag = rng.standard_normal((n, 6))
            flags |= UPDATED_MAG
        else:
            d_mag = self._no_draw
        if t >= self._next_baro_us:
            self._next_baro_us += self.baro_period_us * (1 + (t - self._next_baro_us) // self.baro_period_us)
            alt = self.home.alt_m + truth.pos_w_m[:, 2]
            p_pa = isa_pressure_pa(alt) + self.cfg.baro.noise_std_pa * rng.standard_normal(n)
            self._pressure_hpa = p_pa / 100.0
            self._pressure_alt_m = isa_altitude_m(p_pa)
            self._temperature_degc = ISA_T0_K - ISA_LAPSE_KPM * alt - 273.15
            flags |= UPDATED_BARO
        gps_due = t >= self._next_gps_us
        if gps_due:
            self._next_gps_us += self.gps_period_us * (1 + (t - self._next_gps_us) // self.gps_period_us)
            d_gps = rng.standard_normal((n, 9))
        else:
            d_gps = self._no_draw
        out = np.empty((n, K.N_OUT))
        updated = np.empty(n, dtype=np.uint32)
        K.sample_sensors(truth.quat_wb, truth.vel_w_mps, truth.omega_b_rps, truth.pos_w_m, self._has_prev,
                         self._params, self._state, d, mag_due, d_mag, self._mag_frd, gps_due, d_gps, flags, out,
                         updated, self._gps_ints)
        self._has_prev = True
        self._mag_frd = mag_frd = out[:, K.O_MAG:K.O_MAG + 3]
        self.specific_force_frd_mps2 = out[:, K.O_FORCE:K.O_FORCE + 3]
        if gps_due:
            self._queue_fixes(t)
        imu = ImuSample(t, out[:, K.O_ACCEL:K.O_ACCEL + 3], out[:, K.O_GYRO:K.O_GYRO + 3], mag_frd,
                        self._pressure_hpa, self._pressure_alt_m, self._temperature_degc, updated)
        delivered = []
        while self._pending and self._pending[0].time_us <= t:
            delivered.append(dataclasses.replace(self._pending.popleft(), time_us=t))   # stamped when delivered
        return imu, delivered

    def _queue_fixes(self, t: int) -> None:
        """The fixes measured at t (``sensor_kernel`` wrote their integers), delivered after the delay."""
        sats = self.cfg.gps.satellites
        for i, (lat, lon, alt, vn, ve, vd) in enumerate(self._gps_ints.tolist()):
            self._pending.append(GpsFix(i, t + self.gps_delay_us, t, lat, lon, alt, (vn, ve, vd), self._eph_cm,
                                        self._epv_cm, self._fix_type, sats))
