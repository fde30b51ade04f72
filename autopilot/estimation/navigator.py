"""``Navigator``: what the vehicle knows of itself on the raw feed — the raw sensors of each
exchange in, the pose the controller and the flight manager fly on out (pure; one estimator
kernel call per exchange).

Per exchange (``update(sensors)``, ``contracts.raw_sensors.VehicleSensors``):
  * **before alignment** the vehicle rests where it was spawned; the navigator averages the
    accelerometer, the gyro, the magnetometer and the static pressure. At the exchange that brings the
    first GPS fix (3D or better) it **aligns**: the gyro bias from the mean rate at rest (as
    PX4's gyro calibration estimates it on the ground: at rest the rate is zero, and the part of
    the bias about the earth field is seen by nothing else in a hover), roll and pitch from the
    mean specific force (at rest f = -R^T g), yaw from the tilt-compensated mean magnetometer and the declination of
    the earth field the vehicle knows for its home (``EstimatorParams.earth_field_ned_gauss``,
    as PX4 looks it up in its world magnetic model), position and velocity from the fix, the
    barometer's reference pressure the mean pressure at rest. Until then ``aligned`` is False
    and the vehicle cannot fly (``pose`` raises);
  * **after alignment** the IMU sample is predicted, and the GPS fix (converted to NED about
    home with ``contracts/geodesy.py``), the barometric height (``isa_altitude.py``, about the
    alignment height) and the magnetometer are fused when new (autopilot/estimation/
    error_state_ekf.py: delayed fusion on the 120 ms horizon, innovation gates, resets);
  * the **pose** is the output predictor's state at the exchange, in the controller's frames:
    W position and velocity (``F`` of NED), Euler angles of B in W ((phi, -theta, -psi) of
    the FRD-in-NED angles), body rate FLU = F (gyro - estimated gyro bias).

The land detector (``land_detector.py``) decides the ground contact the flight manager plans with.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from autopilot.control.vehicle_controller import Measurement
from autopilot.estimation.error_state_ekf import ErrorStateEkf, GpsSample
from autopilot.estimation.estimator_params import EstimatorParams
from autopilot.estimation.isa_altitude import height_above_reference_m
from autopilot.estimation.land_detector import LandDetector
from contracts.geodesy import GeoHome, geo_to_w
from contracts.raw_sensors import VehicleSensors
from contracts.rotation import euler_to_quat

#: GPS_FIX_TYPE_3D_FIX: the least fix the navigator aligns on and fuses
GPS_FIX_3D = 3
#: added to the at-rest gyro bias's standard deviation (the mean of n samples) at alignment [rad/s]
GYRO_BIAS_FLOOR_RADPS = 0.001


class EstimatorStatus(NamedTuple):
    """What the ground link reports of the estimator (ESTIMATOR_STATUS, SYS_STATUS health):
    MAVLink ESTIMATOR_STATUS_FLAGS, PX4's innovation test ratios (innovation^2 / (gate^2
    variance); > 1: rejected), the 1-sigma horizontal and vertical position accuracy at the
    fusion horizon [m] and PX4's innovation_fault_status bits of the latest checks."""

    flags: int
    vel_ratio: float
    pos_horiz_ratio: float
    pos_vert_ratio: float
    mag_ratio: float
    pos_horiz_accuracy_m: float
    pos_vert_accuracy_m: float
    innovation_fail_flags: int


def gps_sample(fix, home: GeoHome) -> GpsSample:
    """A HIL_GPS fix as the estimator's sample: NED position about home [m], velocity [m/s],
    accuracies [m], [m/s] (the receiver's eph/epv; speed accuracy taken as its eph per second)."""
    x, y = geo_to_w(home, fix.lat_e7 * 1e-7, fix.lon_e7 * 1e-7)
    down = -(fix.alt_mm * 1e-3 - home.alt_m)
    vn, ve, vd = fix.vel_ned_cmps
    eph, epv = fix.eph_cm * 1e-2, fix.epv_cm * 1e-2
    return GpsSample((x, -y, down), (vn * 1e-2, ve * 1e-2, vd * 1e-2), eph, epv, eph)


def tilt_from_specific_force(fx: float, fy: float, fz: float) -> tuple[float, float]:
    """(roll, pitch) [rad] of FRD in NED from the specific force at rest (f = -R^T (0, 0, g))."""
    return math.atan2(-fy, -fz), math.atan2(fx, math.hypot(fy, fz))


def heading_from_mag(roll: float, pitch: float, mx: float, my: float, mz: float, declination_rad: float) -> float:
    """Yaw [rad] of FRD in NED from a body-frame magnetometer reading and the tilt."""
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    hx = mx * cp + my * sr * sp + mz * cr * sp      # the field in the level (yaw-only) frame
    hy = my * cr - mz * sr
    return math.atan2(-hy, hx) + declination_rad


class Navigator:
    """One vehicle's estimator, alignment and land detector on the raw feed (module docstring).
    ``exchange_dt_s``: the IMU sample interval (one HIL_SENSOR per exchange)."""

    def __init__(self, params: EstimatorParams, home: GeoHome, exchange_dt_s: float,
                 compiled: bool = True) -> None:
        self.params = params
        self.home = home
        self.dt_s = exchange_dt_s
        self.ekf = ErrorStateEkf(params, compiled=compiled)
        self.land = LandDetector(dt_s=exchange_dt_s)
        self.aligned = False
        self.aligned_us: int | None = None
        self._n = 0
        self._f = [0.0, 0.0, 0.0]
        self._w = [0.0, 0.0, 0.0]
        self._m = [0.0, 0.0, 0.0]
        self._n_mag = 0
        self._p_sum_hpa = 0.0
        self._n_baro = 0
        self._ref_hpa = 0.0
        self._ref_up_m = 0.0
        self._gyro = (0.0, 0.0, 0.0)
        self.last_gps = None           # the latest GPS fix received (for GPS_RAW_INT)

    def update(self, s: VehicleSensors) -> bool:
        """One exchange's sensors (module docstring); returns ``aligned``."""
        self._gyro = s.gyro_frd_rps
        if s.gps is not None:
            self.last_gps = s.gps
        if not self.aligned:
            self._accumulate(s)
            if s.gps is not None and s.gps.fix_type >= GPS_FIX_3D and self._n_mag and self._n_baro:
                self._align(s)
            return self.aligned
        gps = None
        if s.gps is not None and s.gps.fix_type >= GPS_FIX_3D:
            gps = gps_sample(s.gps, self.home)
        baro = (height_above_reference_m(s.abs_pressure_hpa, self._ref_hpa) + self._ref_up_m
                if s.baro_updated else None)
        self.ekf.step(s.time_us * 1e-6, self.dt_s, s.gyro_frd_rps, s.accel_frd_mps2, gps, baro,
                      s.mag_frd_gauss if s.mag_updated else None)
        return True

    def _accumulate(self, s: VehicleSensors) -> None:
        f, w, m = self._f, self._w, self._m
        a, g = s.accel_frd_mps2, s.gyro_frd_rps
        f[0] += a[0]
        f[1] += a[1]
        f[2] += a[2]
        w[0] += g[0]
        w[1] += g[1]
        w[2] += g[2]
        self._n += 1
        if s.mag_updated:
            b = s.mag_frd_gauss
            m[0] += b[0]
            m[1] += b[1]
            m[2] += b[2]
            self._n_mag += 1
        if s.baro_updated:
            self._p_sum_hpa += s.abs_pressure_hpa
            self._n_baro += 1

    def _align(self, s: VehicleSensors) -> None:
        n, nm = self._n, self._n_mag
        roll, pitch = tilt_from_specific_force(self._f[0] / n, self._f[1] / n, self._f[2] / n)
        yaw = heading_from_mag(roll, pitch, self._m[0] / nm, self._m[1] / nm, self._m[2] / nm,
                               self.params.mag_declination_rad)
        g = gps_sample(s.gps, self.home)
        self._ref_hpa = self._p_sum_hpa / self._n_baro
        self._ref_up_m = -g.position_ned_m[2]
        gyro_bias = (self._w[0] / n, self._w[1] / n, self._w[2] / n)
        var = self.params.init_variances()
        var[9:12] = self.params.gyro_noise_density_radps_rthz ** 2 / (n * self.dt_s) + GYRO_BIAS_FLOOR_RADPS ** 2
        self.ekf.reset(s.time_us * 1e-6, g.position_ned_m, g.velocity_ned_mps, euler_to_quat(np.array([roll, pitch, yaw])),
                       gyro_bias, variances=var)
        self.land.reset(self._ref_up_m)
        self.aligned = True
        self.aligned_us = s.time_us

    def pose(self) -> Measurement:
        """The pose the controller flies on (module docstring), in W / FLU."""
        if not self.aligned:
            raise RuntimeError("the navigator has not aligned yet")
        pn, pe, pd, vn, ve, vd, qw, qx, qy, qz, bgx, bgy, bgz, _, _, _ = self.ekf.output_state()
        roll = math.atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
        pitch = math.asin(max(-1.0, min(1.0, 2.0 * (qw * qy - qz * qx))))
        yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        gx, gy, gz = self._gyro
        return Measurement((pn, -pe, -pd), (vn, -ve, -vd), (roll, -pitch, -yaw),
                           (gx - bgx, -(gy - bgy), -(gz - bgz)))

    def status(self) -> EstimatorStatus:
        """The estimator's health for the ground link (``EstimatorStatus``); all zero before alignment."""
        if not self.aligned:
            return EstimatorStatus(0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0)
        ekf = self.ekf
        r = ekf.test_ratios
        var = ekf.variances
        return EstimatorStatus(ekf.solution_flags, max(r.vel_horiz, r.vel_vert), r.pos_horiz, r.hgt, r.mag,
                               math.sqrt(var[0] + var[1]), math.sqrt(var[2]), ekf.innovation_fail_flags)

    def position_health(self, time_us: int) -> tuple[float, float]:
        """(seconds since a GPS position was last fused, 1-sigma horizontal position accuracy [m])
        for the position-loss failsafe (autopilot/mission/failsafe.py)."""
        var = self.ekf.variances
        last_s = max(self.ekf.last_position_fusion_s, self.aligned_us * 1e-6)   # aligned on a GPS fix
        return time_us * 1e-6 - last_s, math.sqrt(var[0] + var[1])

    def on_ground(self, meas: Measurement, armed: bool = True) -> bool:
        """The land detector's verdict for this exchange's pose (``land_detector.py``)."""
        return self.land.update(meas.pos_w_m[2], meas.vel_w_mps, armed)
