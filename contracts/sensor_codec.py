"""The raw feed's wire format: HIL_SENSOR (107) and HIL_GPS (113) of common.xml, as PX4's
simulator MAVLink API carries them (https://docs.px4.io/main/en/simulation/#simulator-mavlink-api),
both directions in one place (the simulator encodes, the autopilot decodes).

Payload layouts are common.xml's in wire order (fields sorted by type size, extensions last):
  HIL_SENSOR  time_usec u64; xacc yacc zacc [m/s^2], xgyro ygyro zgyro [rad/s], xmag ymag zmag
              [gauss], abs_pressure [hPa], diff_pressure [hPa], pressure_alt [m], temperature
              [degC] (13 float32); fields_updated u32; id u8 (extension)
  HIL_GPS     time_usec u64; lat lon [degE7] i32, alt [mm AMSL] i32; eph epv [cm] u16, vel [cm/s]
              u16; vn ve vd [cm/s] i16; cog [cdeg] u16; fix_type u8, satellites_visible u8;
              id u8, yaw [cdeg] u16 (extensions; yaw 0 = not provided)
Body frame FRD, velocities NED (contracts/raw_sensors.py). ``diff_pressure`` is 0 (no airspeed
sensor); ``cog`` is the course over ground from (vn, ve), 65535 when the vehicle is still
(ground speed below 1 cm/s), as common.xml allows.
"""
from __future__ import annotations

import math
import struct

import numpy as np

from contracts.mavlink_frame import Frame, encode_frame
from contracts.raw_sensors import GpsFix, ImuSample

MSG_HIL_SENSOR = 107
MSG_HIL_GPS = 113

_HIL_SENSOR = struct.Struct("<Q13fIB")
_HIL_GPS = struct.Struct("<QiiiHHHhhhHBBBH")
HIL_SENSOR_LEN = _HIL_SENSOR.size    # 65
HIL_GPS_LEN = _HIL_GPS.size          # 39
_UINT16_MAX = 65535
#: HIL_SENSOR's payload layout (for decoders reading it at known offsets)
HIL_SENSOR_LAYOUT = _HIL_SENSOR
#: the largest eph / epv HIL_GPS carries (65535 means unknown): larger values are clipped to it
GPS_EPH_MAX_CM = _UINT16_MAX - 1


def hil_sensor_payload(imu: ImuSample, vehicle: int) -> bytes:
    """Vehicle ``vehicle``'s row of ``imu`` as one HIL_SENSOR payload (full length)."""
    a, g, m = imu.accel_frd_mps2[vehicle], imu.gyro_frd_rps[vehicle], imu.mag_frd_gauss[vehicle]
    return _HIL_SENSOR.pack(imu.time_us, a[0], a[1], a[2], g[0], g[1], g[2], m[0], m[1], m[2],
                            imu.abs_pressure_hpa[vehicle], 0.0, imu.pressure_alt_m[vehicle],
                            imu.temperature_degc[vehicle], int(imu.fields_updated[vehicle]), 0)


def hil_sensor_payloads(imu: ImuSample) -> list[bytes]:
    """Every vehicle's HIL_SENSOR payload (full length): ``hil_sensor_payload`` of each row."""
    rows = np.concatenate((imu.accel_frd_mps2, imu.gyro_frd_rps, imu.mag_frd_gauss, imu.abs_pressure_hpa[:, None],
                           np.zeros((len(imu.fields_updated), 1)), imu.pressure_alt_m[:, None],
                           imu.temperature_degc[:, None]), axis=1).tolist()
    pack, t = _HIL_SENSOR.pack, imu.time_us
    return [pack(t, *r, u, 0) for r, u in zip(rows, imu.fields_updated.tolist())]


def hil_sensor_frame(imu: ImuSample, vehicle: int, seq: int, sysid: int, compid: int) -> bytes:
    """Vehicle ``vehicle``'s row of ``imu`` as one HIL_SENSOR frame."""
    return encode_frame(MSG_HIL_SENSOR, hil_sensor_payload(imu, vehicle), seq, sysid, compid)


def _cog_cdeg(vn: int, ve: int) -> int:
    if vn * vn + ve * ve < 1:
        return _UINT16_MAX
    return int(round(math.degrees(math.atan2(ve, vn)) * 100.0)) % 36000


def hil_gps_payload(fix: GpsFix) -> bytes:
    """One HIL_GPS payload (full length); eph and epv clipped to 65534 (65535: unknown)."""
    vn, ve, vd = fix.vel_ned_cmps
    return _HIL_GPS.pack(fix.time_us, fix.lat_e7, fix.lon_e7, fix.alt_mm, min(fix.eph_cm, GPS_EPH_MAX_CM),
                         min(fix.epv_cm, GPS_EPH_MAX_CM), min(fix.ground_speed_cmps, _UINT16_MAX - 1),
                         vn, ve, vd, _cog_cdeg(vn, ve), fix.fix_type, fix.satellites, 0, 0)


def hil_gps_frame(fix: GpsFix, seq: int, sysid: int, compid: int) -> bytes:
    return encode_frame(MSG_HIL_GPS, hil_gps_payload(fix), seq, sysid, compid)


def _full(frame: Frame, size: int) -> bytes:
    p = frame.payload
    return p if len(p) >= size else p + bytes(size - len(p))   # MAVLink 2 trailing-zero truncation


def decode_hil_sensor(frame: Frame) -> tuple[int, tuple[float, float, float], tuple[float, float, float],
                                             tuple[float, float, float], float, float, float, int]:
    v = _HIL_SENSOR.unpack(_full(frame, HIL_SENSOR_LEN))
    return v[0], v[1:4], v[4:7], v[7:10], v[10], v[12], v[13], v[14]


def decode_hil_gps(frame: Frame, vehicle: int) -> GpsFix:
    """HIL_GPS as a ``GpsFix`` (``measured_us`` unknown on the wire: the delivery time; the
    autopilot's delay parameter says how old it is)."""
    (t, lat, lon, alt, eph, epv, _vel, vn, ve, vd, _cog, fix_type, sats, _id, _yaw) = \
        _HIL_GPS.unpack(_full(frame, HIL_GPS_LEN))
    return GpsFix(vehicle, t, t, lat, lon, alt, (vn, ve, vd), eph, epv, fix_type, sats)
