"""The estimator's parameters: one frozen dataclass, units in the names, defaults with sources.

Sensor noise defaults are those of the Gazebo Classic SITL models PX4 flies in simulation
(PX4-SITL_gazebo-classic, ``models/iris/iris.sdf`` IMU plugin, ``gazebo_barometer_plugin``,
``gazebo_magnetometer_plugin``); gates, delays and timeouts are PX4 ekf2's, their parameter
names noted beside each field (PX4 parameter reference, EKF2_* parameters). docs/estimator.md
lists them with their sources.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from autopilot.estimation import ekf_kernel as K

#: 1 Pa of static pressure as height at sea level in the ISA: 1 / (rho0 g0) [m/Pa]
_ISA_M_PER_PA = 1.0 / (1.225 * 9.80665)


@dataclass(frozen=True)
class EstimatorParams:
    gravity_mps2: float = 9.80665
    # IMU (Gazebo Classic iris: gyroscopeNoiseDensity, gyroscopeRandomWalk,
    # accelerometerNoiseDensity, accelerometerRandomWalk)
    gyro_noise_density_radps_rthz: float = 1.8665e-4
    gyro_bias_random_walk_radps2_rthz: float = 3.8785e-5
    accel_noise_density_mps2_rthz: float = 1.86e-3
    accel_bias_random_walk_mps3_rthz: float = 6.0e-3
    # delays of the measurements' time of validity behind the IMU (EKF2_GPS_DELAY: 110 ms in
    # PX4; 120 ms here, the GPS delay of the simulator's sensor model; EKF2_BARO_DELAY,
    # EKF2_MAG_DELAY: 0)
    gps_delay_s: float = 0.12
    baro_delay_s: float = 0.0
    mag_delay_s: float = 0.0
    # floors on the receiver's reported accuracies (EKF2_GPS_P_NOISE, EKF2_GPS_V_NOISE)
    gps_pos_noise_min_m: float = 0.5
    gps_vel_noise_min_mps: float = 0.3
    # per-sample noise: baro 1 Pa RMS (gazebo_barometer_plugin) as height; magnetometer
    # 4e-4 gauss/sqrt(Hz) (gazebo_magnetometer_plugin noiseDensity) sampled every 2 ms
    baro_noise_m: float = 1.0 * _ISA_M_PER_PA
    mag_noise_gauss: float = 4.0e-4 / math.sqrt(0.002)
    # floor on the averaged magnetometer noise per axis [gauss] (0: the white noise alone)
    mag_noise_min_gauss: float = 0.0
    # earth field at home, NED [gauss]: the magnetometer is fused as a 3-axis vector against it
    earth_field_ned_gauss: tuple[float, float, float] = (0.21, 0.015, 0.43)
    # innovation gates [standard deviations]: EKF2_GPS_P_GATE, EKF2_GPS_V_GATE,
    # EKF2_BARO_GATE, EKF2_MAG_GATE (3-axis magnetometer fusion)
    gps_pos_gate_sd: float = 5.0
    gps_vel_gate_sd: float = 5.0
    baro_gate_sd: float = 5.0
    mag_gate_sd: float = 3.0
    # GPS rejected this long -> position / velocity reset to GPS (ekf2's reset_timeout_max, 7 s)
    gps_reset_timeout_s: float = 7.0
    # magnetometer rejected this long -> yaw reset to the magnetometer heading (as ekf2 resets
    # its yaw to the EKF-GSF estimate after 1 s of failing innovations, EKFGSF_reset_delay)
    yaw_reset_timeout_s: float = 1.0
    # a source counts as aiding the solution if it was fused within this time
    aiding_timeout_s: float = 1.0
    # baro and magnetometer samples averaged over this interval before fusion (EKF2_MIN_OBS_DT)
    min_obs_interval_s: float = 0.02
    # ATTITUDE solution flag: every attitude error standard deviation below this
    attitude_good_sd_rad: float = 0.15
    variance_min: float = 1e-14
    # initial standard deviations (EKF2_GBIAS_INIT 0.1 rad/s, EKF2_ABIAS_INIT 0.2 m/s^2,
    # EKF2_ANGERR_INIT 0.1 rad)
    init_pos_sd_m: float = 0.5
    init_vel_sd_mps: float = 0.5
    init_tilt_sd_rad: float = 0.1
    init_yaw_sd_rad: float = 0.1
    init_gyro_bias_sd_radps: float = 0.1
    init_accel_bias_sd_mps2: float = 0.2

    @property
    def mag_declination_rad(self) -> float:
        n, e, _ = self.earth_field_ned_gauss
        return math.atan2(e, n)

    @property
    def horizon_delay_s(self) -> float:
        return max(self.gps_delay_s, self.baro_delay_s, self.mag_delay_s)

    def init_variances(self) -> np.ndarray:
        """Diagonal of the initial error-state covariance (15)."""
        sd = ([self.init_pos_sd_m] * 3 + [self.init_vel_sd_mps] * 3
              + [self.init_tilt_sd_rad] * 2 + [self.init_yaw_sd_rad]
              + [self.init_gyro_bias_sd_radps] * 3 + [self.init_accel_bias_sd_mps2] * 3)
        return np.square(np.array(sd))


def flatten(p: EstimatorParams) -> np.ndarray:
    """The kernel's parameter array (layout: ekf_kernel.PR_*)."""
    if min(p.gps_delay_s, p.baro_delay_s, p.mag_delay_s) < 0.0:
        raise ValueError("measurement delays must not be negative")
    prm = np.zeros(K.PR_SIZE)
    prm[K.PR_GRAVITY] = p.gravity_mps2
    prm[K.PR_GYRO_NOISE] = p.gyro_noise_density_radps_rthz
    prm[K.PR_ACC_NOISE] = p.accel_noise_density_mps2_rthz
    prm[K.PR_GYRO_BIAS_RW] = p.gyro_bias_random_walk_radps2_rthz
    prm[K.PR_ACC_BIAS_RW] = p.accel_bias_random_walk_mps3_rthz
    prm[K.PR_GPS_DELAY] = p.gps_delay_s
    prm[K.PR_BARO_DELAY] = p.baro_delay_s
    prm[K.PR_MAG_DELAY] = p.mag_delay_s
    prm[K.PR_HORIZON_DELAY] = p.horizon_delay_s
    prm[K.PR_GPS_POS_NOISE_MIN] = p.gps_pos_noise_min_m
    prm[K.PR_GPS_VEL_NOISE_MIN] = p.gps_vel_noise_min_mps
    prm[K.PR_BARO_NOISE] = p.baro_noise_m
    prm[K.PR_MAG_NOISE] = p.mag_noise_gauss
    prm[K.PR_MAG_DECL] = p.mag_declination_rad
    prm[K.PR_GPS_P_GATE] = p.gps_pos_gate_sd
    prm[K.PR_GPS_V_GATE] = p.gps_vel_gate_sd
    prm[K.PR_BARO_GATE] = p.baro_gate_sd
    prm[K.PR_MAG_GATE] = p.mag_gate_sd
    prm[K.PR_RESET_TIMEOUT] = p.gps_reset_timeout_s
    prm[K.PR_YAW_RESET_TIMEOUT] = p.yaw_reset_timeout_s
    prm[K.PR_AIDING_TIMEOUT] = p.aiding_timeout_s
    prm[K.PR_MIN_OBS_DT] = p.min_obs_interval_s
    prm[K.PR_ATT_GOOD_VAR] = p.attitude_good_sd_rad ** 2
    prm[K.PR_VAR_MIN] = p.variance_min
    prm[K.PR_MAG_NOISE_MIN] = p.mag_noise_min_gauss
    prm[K.PR_EARTH_FIELD:K.PR_EARTH_FIELD + 3] = p.earth_field_ned_gauss
    return prm
