"""``ErrorStateEkf``: the onboard estimator, one compiled kernel call per lockstep exchange.

The object owns the kernel's preallocated arrays (autopilot/estimation/ekf_kernel.py) and its
flat parameter array (autopilot/estimation/estimator_params.py); ``step`` writes the exchange's
IMU sample and any new GPS / baro / magnetometer data into the input array and makes ONE call
of ``ekf_step``; the outputs are read from the state arrays. Frames: NED world, FRD body,
quaternion FRD -> NED (Hamilton, scalar first), as contracts/rotation.py documents.

``warm()`` compiles the kernel, or loads it from numba's file cache (``cache=True``), as
autopilot/control/compiled_controller.py does for the controller.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from autopilot.estimation import ekf_kernel as K
from autopilot.estimation.estimator_params import EstimatorParams, flatten
from contracts.rotation import quat_to_euler

_F1 = "float64[::1]"
_I1 = "int64[::1]"
_F2 = "float64[:, ::1]"
SIGNATURE = f"int64({_F1}, {_I1}, {_F2}, {_F2}, {_F2}, {_F2}, {_F2}, {_F2}, {_F1}, {_F1})"

#: the IMU ring holds this many samples: the fusion horizon may lag the newest sample by at
#: most this many exchanges (0.512 s at 2 ms)
IMU_RING_SAMPLES = K.IMU_CAP


def warm() -> None:
    """Compile ``ekf_step`` (and the helpers it calls), or load it from numba's file cache."""
    K.ekf_step.compile(SIGNATURE)


#: autopilot/fork_server.py compiles (or loads) the kernel once for every vehicle it forks
warm_up = warm


@dataclass(frozen=True)
class GpsSample:
    """One GPS fix as the autopilot receives it (HIL_GPS), position relative to the origin."""
    position_ned_m: tuple[float, float, float]
    velocity_ned_mps: tuple[float, float, float]
    eph_m: float
    epv_m: float
    sacc_mps: float


class TestRatios(NamedTuple):
    """innovation^2 / (gate^2 * innovation variance) of the latest check of each source, as
    PX4's ESTIMATOR_STATUS reports them (> 1: rejected)."""
    vel_horiz: float
    vel_vert: float
    pos_horiz: float
    hgt: float
    mag: float


class Counters(NamedTuple):
    pos_fused: int
    pos_rejected: int
    vel_fused: int
    vel_rejected: int
    hgt_fused: int
    hgt_rejected: int
    mag_fused: int
    mag_rejected: int
    pos_resets: int
    vel_resets: int
    yaw_resets: int
    output_replays: int
    dropped_samples: int
    stale_measurements: int


class ErrorStateEkf:
    """15-state error-state EKF with a delayed fusion horizon and an output predictor
    (docs/estimator.md). ``compiled=False`` runs the same source in the interpreter."""

    def __init__(self, params: EstimatorParams = EstimatorParams(), compiled: bool = True) -> None:
        if params.horizon_delay_s > 0.8 * IMU_RING_SAMPLES * 0.002:
            raise ValueError(f"horizon delay {params.horizon_delay_s} s does not fit the IMU ring")
        self.params = params
        self._prm = flatten(params)
        self._kernel = K.ekf_step if compiled else K.python_kernel()
        self._sf = np.zeros(K.SF_SIZE)
        self._si = np.zeros(K.SI_SIZE, dtype=np.int64)
        self._P = np.zeros((K.N_ERR, K.N_ERR))
        self._work = np.zeros((K.WORK_ROWS, K.N_ERR))
        self._imu = np.zeros((K.IMU_CAP, K.IMU_W))
        self._gps = np.zeros((K.GPS_CAP, K.GPS_W))
        self._baro = np.zeros((K.BARO_CAP, K.BARO_W))
        self._mag = np.zeros((K.MAG_CAP, K.MAG_W))
        self._inp = np.zeros(K.IN_SIZE)
        self._args = (self._sf, self._si, self._P, self._work, self._imu, self._gps, self._baro,
                      self._mag, self._prm, self._inp)
        self.reset(0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0))

    # -- state ----------------------------------------------------------------------------
    def reset(self, time_s: float, position_ned_m, velocity_ned_mps, quat_frd_to_ned,
              gyro_bias_frd_radps=(0.0, 0.0, 0.0), accel_bias_frd_mps2=(0.0, 0.0, 0.0),
              variances: np.ndarray | None = None) -> None:
        """Start from an initial pose at ``time_s`` (the time of the last IMU sample before the
        first ``step``); buffers emptied, counters and flags cleared. ``variances``: the 15
        initial error-state variances (default: the parameters' initial standard deviations)."""
        sf, si = self._sf, self._si
        sf[:] = 0.0
        si[:] = 0
        q = np.asarray(quat_frd_to_ned, dtype=float)
        q = q / np.linalg.norm(q)
        if q[0] < 0.0:
            q = -q
        x = np.concatenate([np.asarray(position_ned_m, float), np.asarray(velocity_ned_mps, float), q,
                            np.asarray(gyro_bias_frd_radps, float), np.asarray(accel_bias_frd_mps2, float)])
        sf[K.S_H:K.S_H + K.X_SIZE] = x
        sf[K.S_O:K.S_O + K.X_SIZE] = x
        for i in (K.S_T_NOW, K.S_T_HORIZON, K.S_T_POS_PASS, K.S_T_VEL_PASS, K.S_T_MAG_PASS):
            sf[i] = time_s
        never = time_s - 1e9
        for i in (K.S_T_POS_FUSED, K.S_T_VEL_FUSED, K.S_T_HGT_FUSED, K.S_T_MAG_FUSED):
            sf[i] = never
        var = self.params.init_variances() if variances is None else np.asarray(variances, float)
        if var.shape != (K.N_ERR,) or np.any(var <= 0.0):
            raise ValueError("variances: 15 positive numbers")
        self._P[:] = np.diag(var)
        self._work[:] = 0.0
        self._inp[:] = 0.0

    def step(self, time_s: float, dt_s: float, gyro_frd_radps, specific_force_frd_mps2,
             gps: GpsSample | None = None, baro_height_m: float | None = None,
             mag_frd_gauss=None) -> int:
        """One exchange: the IMU sample ending at ``time_s`` (interval ``dt_s``), and whatever
        measurement arrived with it. Returns the kernel's RET_* bits."""
        inp = self._inp
        inp[0] = time_s
        inp[1] = dt_s
        inp[2:5] = gyro_frd_radps
        inp[5:8] = specific_force_frd_mps2
        if gps is not None:
            inp[K.IN_GPS_NEW] = 1.0
            inp[K.IN_GPS_POS:K.IN_GPS_POS + 3] = gps.position_ned_m
            inp[K.IN_GPS_VEL:K.IN_GPS_VEL + 3] = gps.velocity_ned_mps
            inp[K.IN_GPS_EPH] = gps.eph_m
            inp[K.IN_GPS_EPV] = gps.epv_m
            inp[K.IN_GPS_SACC] = gps.sacc_mps
        else:
            inp[K.IN_GPS_NEW] = 0.0
        if baro_height_m is not None:
            inp[K.IN_BARO_NEW] = 1.0
            inp[K.IN_BARO_HGT] = baro_height_m
        else:
            inp[K.IN_BARO_NEW] = 0.0
        if mag_frd_gauss is not None:
            inp[K.IN_MAG_NEW] = 1.0
            inp[K.IN_MAG:K.IN_MAG + 3] = mag_frd_gauss
        else:
            inp[K.IN_MAG_NEW] = 0.0
        return self._kernel(*self._args)

    def step_input(self, inp: np.ndarray) -> int:
        """``step`` from a prepared input row (layout ekf_kernel.IN_*), for replays and benches."""
        self._inp[:] = inp
        return self._kernel(*self._args)

    # -- outputs (the output predictor: the newest IMU sample's time) -----------------------
    @property
    def time_s(self) -> float:
        return float(self._sf[K.S_T_NOW])

    @property
    def horizon_time_s(self) -> float:
        return float(self._sf[K.S_T_HORIZON])

    def output_state(self) -> list[float]:
        """The output predictor's nominal state as Python floats: p NED (3), v NED (3), q (4),
        gyro bias (3), accel bias (3) — one call for the per-exchange readers."""
        return self._sf[K.S_O:K.S_O + K.X_SIZE].tolist()

    @property
    def position_ned_m(self) -> np.ndarray:
        return self._sf[K.S_O + K.X_P:K.S_O + K.X_P + 3].copy()

    @property
    def velocity_ned_mps(self) -> np.ndarray:
        return self._sf[K.S_O + K.X_V:K.S_O + K.X_V + 3].copy()

    @property
    def quat_frd_to_ned(self) -> np.ndarray:
        return self._sf[K.S_O + K.X_Q:K.S_O + K.X_Q + 4].copy()

    @property
    def euler_frd_rad(self) -> np.ndarray:
        """roll, pitch, yaw (Z-Y-X) of FRD in NED [rad]."""
        return quat_to_euler(self.quat_frd_to_ned)

    @property
    def gyro_bias_frd_radps(self) -> np.ndarray:
        return self._sf[K.S_O + K.X_BG:K.S_O + K.X_BG + 3].copy()

    @property
    def accel_bias_frd_mps2(self) -> np.ndarray:
        return self._sf[K.S_O + K.X_BA:K.S_O + K.X_BA + 3].copy()

    # -- the fusion horizon ---------------------------------------------------------------
    def horizon_state(self) -> np.ndarray:
        """Nominal state at the horizon: p NED (3), v NED (3), q (4), gyro bias (3), accel bias (3)."""
        return self._sf[K.S_H:K.S_H + K.X_SIZE].copy()

    def covariance(self) -> np.ndarray:
        """15 x 15 error-state covariance at the horizon: dp NED, dv NED, dtheta FRD (body
        attitude error, q_true = q (x) Exp(dtheta)), d gyro bias, d accel bias."""
        return self._P.copy()

    @property
    def last_position_fusion_s(self) -> float:
        """Time of validity of the last fused GPS position [s] (long before the start if none)."""
        return float(self._sf[K.S_T_POS_FUSED])

    @property
    def variances(self) -> np.ndarray:
        return np.diag(self._P).copy()

    @property
    def test_ratios(self) -> TestRatios:
        s = self._sf
        return TestRatios(float(s[K.S_TR_VEL_H]), float(s[K.S_TR_VEL_V]), float(s[K.S_TR_POS_H]),
                          float(s[K.S_TR_HGT]), float(s[K.S_TR_MAG]))

    @property
    def counters(self) -> Counters:
        si = self._si
        return Counters(*(int(v) for v in si[K.I_N_POS_FUSED:K.I_N_DROPPED + 1]), int(si[K.I_N_STALE]))

    @property
    def solution_flags(self) -> int:
        """MAVLink ESTIMATOR_STATUS_FLAGS (ekf_kernel.EST_*)."""
        return int(self._si[K.I_SOLUTION])

    @property
    def innovation_fail_flags(self) -> int:
        """PX4 innovation_fault_status bits of the latest checks (ekf_kernel.REJECT_*)."""
        return int(self._si[K.I_INNOV_FAIL])

    @property
    def fault_flags(self) -> int:
        """PX4 fault_status bits, sticky until reset (ekf_kernel.BAD_*)."""
        return int(self._si[K.I_FAULT])

    def arrays(self) -> tuple[np.ndarray, ...]:
        """The kernel's arrays (sf, si, P, work, imu, gps, baro, mag, prm, inp), for checks."""
        return self._args
