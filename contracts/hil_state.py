"""HIL_STATE_QUATERNION (115, common.xml): the plant's true state in the raw feed's bundle, for
the record only (contracts/LOCKSTEP.md "The raw feed": it never reaches the controller).

Payload layout in wire order (fields sorted by type size):
  time_usec u64; attitude_quaternion[4] float32 (w, x, y, z: FRD -> NED); rollspeed pitchspeed
  yawspeed float32 [rad/s] (FRD); lat lon [degE7] i32, alt [mm AMSL] i32; vx vy vz [cm/s] i16
  (NED); ind_airspeed true_airspeed [cm/s] u16 (0: no airspeed model); xacc yacc zacc [mG] i16
  (the true specific force in FRD over standard gravity, the same the IMU measures before its
  bias and noise).
Frames by ``contracts/rotation.py`` (F = diag(1, -1, -1): W -> NED, FLU -> FRD); latitude,
longitude and altitude by ``contracts/geodesy.py`` about home. Integers are rounded to the
nearest unit and clipped to their field; floats are float32.
"""
from __future__ import annotations

import struct
from typing import NamedTuple

import numpy as np

from contracts.fleet_state import FleetState
from contracts.geodesy import GeoHome, geodetic

MSG_HIL_STATE_QUATERNION = 115
STANDARD_GRAVITY_MPS2 = 9.80665   # 1 G of the mG fields
_HIL_STATE = struct.Struct("<Q4f3f3i3hHH3h")
HIL_STATE_QUATERNION_LEN = _HIL_STATE.size   # 64
_INT16_MIN, _INT16_MAX = -32768.0, 32767.0
# W/FLU -> NED/FRD: the quaternion (w, x, -y, -z), the rates F omega; vx vy vz [cm/s] of F vel,
# xacc yacc zacc [mG] of the specific force already in FRD
_FLOAT_SIGNS = np.array([1.0, 1.0, -1.0, -1.0, 1.0, -1.0, -1.0])
_INT_SCALES = np.array([100.0, -100.0, -100.0] + [1000.0 / STANDARD_GRAVITY_MPS2] * 3)


class HilStateTruth(NamedTuple):
    """A decoded HIL_STATE_QUATERNION: one vehicle's true state at ``time_us`` as the wire carries
    it (float32 widened exactly; integers as sent)."""

    time_us: int
    quat_ned_frd: tuple[float, float, float, float]   # w, x, y, z
    omega_frd_rps: tuple[float, float, float]
    lat_e7: int
    lon_e7: int
    alt_mm: int
    vel_ned_cmps: tuple[int, int, int]
    specific_force_frd_mg: tuple[int, int, int]


def hil_state_payloads(truth: FleetState, specific_force_frd_mps2: np.ndarray, home: GeoHome) -> list[bytes]:
    """Every vehicle's HIL_STATE_QUATERNION payload (full length) of the true state ``truth``
    and the true specific force (N, 3) in FRD [m/s^2]."""
    floats = (np.concatenate((truth.quat_wb, truth.omega_b_rps), axis=1) * _FLOAT_SIGNS).tolist()
    ints = np.rint(np.concatenate((truth.vel_w_mps, specific_force_frd_mps2), axis=1) * _INT_SCALES)
    ints = np.minimum(np.maximum(ints, _INT16_MIN), _INT16_MAX).astype(np.int64).tolist()
    pack, t = _HIL_STATE.pack, truth.time_us
    return [pack(t, *f, *geodetic(home, p), i[0], i[1], i[2], 0, 0, i[3], i[4], i[5])
            for f, i, p in zip(floats, ints, truth.pos_w_m.tolist())]


def decode_hil_state(payload: bytes) -> HilStateTruth:
    """A HIL_STATE_QUATERNION payload (possibly zero-truncated) as ``HilStateTruth``."""
    if len(payload) < HIL_STATE_QUATERNION_LEN:
        payload += bytes(HIL_STATE_QUATERNION_LEN - len(payload))
    v = _HIL_STATE.unpack_from(payload)
    return HilStateTruth(v[0], v[1:5], v[5:8], v[8], v[9], v[10], v[11:14], v[16:19])
