"""Typed raw sensor data of a fleet at one exchange: what the simulator's sensor models produce
and the raw feed carries (HIL_SENSOR and HIL_GPS of PX4's simulator API; contracts/LOCKSTEP.md).

Frames are MAVLink's: body FRD, local NED about home (``contracts/rotation.py``: F = diag(1, -1, -1)
maps W -> NED and FLU -> FRD). Every array has a leading axis of length N (vehicles).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: HIL_SENSOR.fields_updated bits (common.xml HIL_SENSOR_UPDATED_FLAGS)
UPDATED_ACCEL = 0x7           # XACC | YACC | ZACC
UPDATED_GYRO = 0x38           # XGYRO | YGYRO | ZGYRO
UPDATED_MAG = 0x1C0           # XMAG | YMAG | ZMAG
UPDATED_ABS_PRESSURE = 0x200
UPDATED_PRESSURE_ALT = 0x800
UPDATED_TEMPERATURE = 0x1000
UPDATED_BARO = UPDATED_ABS_PRESSURE | UPDATED_PRESSURE_ALT | UPDATED_TEMPERATURE
UPDATED_IMU = UPDATED_ACCEL | UPDATED_GYRO


@dataclass(frozen=True)
class ImuSample:
    """HIL_SENSOR of every vehicle at ``time_us``. Magnetometer and barometer fields hold their
    last sample between updates; ``fields_updated`` (N,) says which fields are new (the IMU's
    always, the magnetometer's and barometer's at their own rates)."""

    time_us: int
    accel_frd_mps2: np.ndarray       # (N, 3) specific force (at rest about (0, 0, -g))
    gyro_frd_rps: np.ndarray         # (N, 3) angular rate
    mag_frd_gauss: np.ndarray        # (N, 3) magnetic field
    abs_pressure_hpa: np.ndarray     # (N,) static pressure
    pressure_alt_m: np.ndarray       # (N,) altitude AMSL from the pressure (ISA)
    temperature_degc: np.ndarray     # (N,)
    fields_updated: np.ndarray       # (N,) uint32


@dataclass(frozen=True)
class GpsFix:
    """One HIL_GPS of one vehicle: delivered at ``time_us``, measured ``delay`` earlier at
    ``measured_us`` (the autopilot knows the delay only by its own parameter, as a real one)."""

    vehicle: int
    time_us: int
    measured_us: int
    lat_e7: int
    lon_e7: int
    alt_mm: int                      # AMSL
    vel_ned_cmps: tuple[int, int, int]
    eph_cm: int
    epv_cm: int
    fix_type: int                    # GPS_FIX_TYPE (6 RTK_FIXED, 3 3D_FIX, ...)
    satellites: int

    @property
    def ground_speed_cmps(self) -> int:
        vn, ve, _ = self.vel_ned_cmps
        return int(round((vn * vn + ve * ve) ** 0.5))


@dataclass(frozen=True)
class VehicleSensors:
    """One vehicle's raw sensors at one exchange, as its autopilot holds them: the HIL_SENSOR
    of the exchange's bundle (float32 on the wire, widened exactly) and the HIL_GPS delivered with
    it, if any. The same values reach the in-process runner's autopilots (contracts/LOCKSTEP.md)."""

    time_us: int
    accel_frd_mps2: tuple[float, float, float]
    gyro_frd_rps: tuple[float, float, float]
    mag_frd_gauss: tuple[float, float, float]
    abs_pressure_hpa: float
    pressure_alt_m: float
    temperature_degc: float
    fields_updated: int
    gps: GpsFix | None = None

    @property
    def mag_updated(self) -> bool:
        return bool(self.fields_updated & UPDATED_MAG)

    @property
    def baro_updated(self) -> bool:
        return bool(self.fields_updated & UPDATED_PRESSURE_ALT)
