"""The raw feed's tick bundle (contracts/LOCKSTEP.md "The raw feed"): its frame order, the
autopilot's decode, and the in-process twin of that decode.

One bundle per vehicle and exchange, in this order: HIL_STATE_QUATERNION (the truth, for the
record only), [HIL_GPS] (a fix delivered at this exchange), [DEBUG_FLOAT_ARRAY "BUS_SEQ"],
[BATTERY_STATUS], HIL_SENSOR (its time_usec is the tick stamp t_k; it closes the bundle).

``decode_raw_bundle`` is the autopilot's per-tick fast path (one recv that is one clean bundle);
``assemble_raw_bundle`` checks and decodes the frames of one bundle however they arrived.
``sensors_as_received`` is what the in-process runner's autopilots get instead: from the sensor
models' samples, exactly the values the decode yields (the floats rounded to float32 as the wire
carries them, the integers as they are, a GPS fix's ``measured_us`` the delivery time because
the wire does not say when it was measured).
"""
from __future__ import annotations

import dataclasses

import numpy as np

from contracts.battery_state import MSG_BATTERY_STATUS
from contracts.hil_state import MSG_HIL_STATE_QUATERNION, HilStateTruth, decode_hil_state
from contracts.lockstep_codec import MSG_DEBUG_FLOAT_ARRAY
from contracts.mavlink_frame import Frame, clean_frames
from contracts.raw_sensors import GpsFix, ImuSample, VehicleSensors
from contracts.sensor_codec import (GPS_EPH_MAX_CM, HIL_SENSOR_LAYOUT, HIL_SENSOR_LEN, MSG_HIL_GPS, MSG_HIL_SENSOR,
                                    decode_hil_gps)

#: the optional frames between HIL_STATE_QUATERNION and HIL_SENSOR, in this order
RAW_BUNDLE_OPTIONAL = (MSG_HIL_GPS, MSG_DEBUG_FLOAT_ARRAY, MSG_BATTERY_STATUS)
_MIDDLES = frozenset(tuple(m for k, m in enumerate(RAW_BUNDLE_OPTIONAL) if bits >> k & 1) for bits in range(8))
_PAD = bytes(HIL_SENSOR_LEN)


def assemble_raw_bundle(frames: list[Frame], vehicle: int
                        ) -> tuple[VehicleSensors, HilStateTruth, tuple[Frame, ...]]:
    """The frames of one raw bundle -> (the vehicle's sensors, the truth, the DEBUG_FLOAT_ARRAY and
    BATTERY_STATUS frames as extras). ``vehicle``: the receiver's index (a GpsFix names it).
    Raises ValueError (one line) when the frames are not a raw bundle."""
    if len(frames) < 2 or frames[-1].msg_id != MSG_HIL_SENSOR or frames[0].msg_id != MSG_HIL_STATE_QUATERNION:
        raise ValueError(f"raw bundle is not HIL_STATE_QUATERNION ... HIL_SENSOR: message ids "
                         f"{[f.msg_id for f in frames]}")
    middle = frames[1:-1]
    if tuple(f.msg_id for f in middle) not in _MIDDLES:
        raise ValueError(f"raw bundle holds message ids {[f.msg_id for f in middle]} between HIL_STATE_QUATERNION "
                         f"and HIL_SENSOR (expected a subset of {list(RAW_BUNDLE_OPTIONAL)}, in order)")
    p = frames[-1].payload
    v = HIL_SENSOR_LAYOUT.unpack_from(p if len(p) >= HIL_SENSOR_LEN else p + _PAD[len(p):])
    t = v[0]
    truth = decode_hil_state(frames[0].payload)
    gps = None
    if middle and middle[0].msg_id == MSG_HIL_GPS:
        gps = decode_hil_gps(middle[0], vehicle)
        middle = middle[1:]
        if gps.time_us != t:
            raise ValueError(f"raw bundle of t={t} us carries HIL_GPS stamped {gps.time_us} us")
    if truth.time_us != t:
        raise ValueError(f"raw bundle of t={t} us carries HIL_STATE_QUATERNION stamped {truth.time_us} us")
    return VehicleSensors(t, v[1:4], v[4:7], v[7:10], v[10], v[12], v[13], v[14], gps), truth, tuple(middle)


def decode_raw_bundle(data: bytes, vehicle: int
                      ) -> tuple[VehicleSensors, HilStateTruth, tuple[Frame, ...]] | None:
    """The per-tick fast path: ``data`` exactly one clean raw bundle -> ``assemble_raw_bundle``'s
    result; anything else -> None, for the generic parser to report."""
    frames = clean_frames(data)
    if frames is None:
        return None
    try:
        return assemble_raw_bundle(frames, vehicle)
    except ValueError:
        return None


#: VehicleSensors' fields in order; ``sensors_as_received`` fills an instance's __dict__ with them
#: at once, what the generated __init__ of this frozen dataclass (no __post_init__, no slots) does
#: one ``object.__setattr__`` at a time (about half the twin's cost at N = 16)
_VS_FIELDS = tuple(f.name for f in dataclasses.fields(VehicleSensors))
assert not hasattr(VehicleSensors, "__post_init__") and not hasattr(VehicleSensors, "__slots__")
_new = object.__new__


def sensors_as_received(imu: ImuSample, fixes: list[GpsFix]) -> list[VehicleSensors]:
    """Each vehicle's ``VehicleSensors`` of one exchange exactly as its autopilot decodes it off
    the wire (module docstring), from the sensor models' ``(ImuSample, [GpsFix])``."""
    rows = np.concatenate((imu.accel_frd_mps2, imu.gyro_frd_rps, imu.mag_frd_gauss, imu.abs_pressure_hpa[:, None],
                           imu.pressure_alt_m[:, None], imu.temperature_degc[:, None]),
                          axis=1, dtype=np.float64).astype(np.float32).tolist()   # HIL_SENSOR's floats
    flags = np.asarray(imu.fields_updated).tolist()
    gps: list[GpsFix | None] = [None] * len(flags)
    for fix in fixes:
        gps[fix.vehicle] = dataclasses.replace(fix, measured_us=fix.time_us, eph_cm=min(fix.eph_cm, GPS_EPH_MAX_CM),
                                               epv_cm=min(fix.epv_cm, GPS_EPH_MAX_CM))
    t = imu.time_us
    out = []
    for r, u, g in zip(rows, flags, gps):
        v = _new(VehicleSensors)
        v.__dict__.update(zip(_VS_FIELDS, (t, (r[0], r[1], r[2]), (r[3], r[4], r[5]), (r[6], r[7], r[8]), r[9], r[10],
                                           r[11], u, g)))
        out.append(v)
    return out
