"""HIL_SENSOR / HIL_GPS frames of the raw feed: pymavlink (an independent implementation of
common.xml) reads exactly what was encoded, and the autopilot's decoder reads it back."""
from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from contracts.mavlink_frame import FrameParser
from contracts.raw_sensors import GpsFix, ImuSample
from contracts.sensor_codec import (decode_hil_gps, decode_hil_sensor, hil_gps_frame, hil_sensor_frame,
                                    hil_sensor_payload, hil_sensor_payloads)


def _pymavlink(data: bytes):
    mav = mavlink.MAVLink(None)
    msgs = mav.parse_buffer(data)
    assert msgs is not None and len(msgs) == 1
    return msgs[0]


def _ours(data: bytes):
    items = list(FrameParser().feed(data))
    assert len(items) == 1
    return items[0]


IMU = ImuSample(123_456_789, np.array([[0.1, -0.2, -9.81], [1.0, 2.0, 3.0]]),
                np.array([[0.01, 0.02, -0.03], [0.0, 0.0, 0.0]]), np.array([[0.21, 0.01, 0.43], [0.0, 0.0, 0.0]]),
                np.array([955.12, 1013.25]), np.array([500.25, 0.0]), np.array([11.75, 15.0]),
                np.array([0x1FFF, 0x3F], dtype=np.uint32))


def test_hil_sensor_reads_the_same_in_pymavlink_and_back():
    data = hil_sensor_frame(IMU, 0, seq=7, sysid=3, compid=25)
    m = _pymavlink(data)
    assert m.get_type() == "HIL_SENSOR" and m.get_srcSystem() == 3 and m.get_seq() == 7
    assert m.time_usec == 123_456_789 and m.fields_updated == 0x1FFF
    for name, want in zip(("xacc", "yacc", "zacc", "xgyro", "ygyro", "zgyro", "xmag", "ymag", "zmag",
                           "abs_pressure", "pressure_alt", "temperature"),
                          (0.1, -0.2, -9.81, 0.01, 0.02, -0.03, 0.21, 0.01, 0.43, 955.12, 500.25, 11.75)):
        assert getattr(m, name) == pytest.approx(want, rel=1e-6), name
    assert m.diff_pressure == 0.0
    t, acc, gyro, mag, p, alt, temp, flags = decode_hil_sensor(_ours(data))
    assert (t, flags) == (123_456_789, 0x1FFF)
    assert acc == pytest.approx((0.1, -0.2, -9.81), rel=1e-6) and gyro == pytest.approx((0.01, 0.02, -0.03), rel=1e-6)
    assert mag == pytest.approx((0.21, 0.01, 0.43), rel=1e-6)
    assert (p, alt, temp) == pytest.approx((955.12, 500.25, 11.75), rel=1e-6)


def test_a_second_vehicles_row_and_trailing_zeros():
    data = hil_sensor_frame(IMU, 1, seq=0, sysid=2, compid=25)
    m = _pymavlink(data)
    assert (m.xacc, m.yacc, m.zacc, m.abs_pressure, m.fields_updated) == pytest.approx((1.0, 2.0, 3.0, 1013.25, 0x3F))
    assert decode_hil_sensor(_ours(data))[7] == 0x3F


@pytest.mark.parametrize("vel, cog", [((300, 100, -50), round(math.degrees(math.atan2(100, 300)) * 100)),
                                      ((0, -200, 0), 27000), ((0, 0, 10), 65535)])
def test_hil_gps_reads_the_same_in_pymavlink_and_back(vel, cog):
    fix = GpsFix(0, 5_000_000, 4_880_000, 473977420, 85455940, 500250, vel, 2, 4, 6, 16)
    data = hil_gps_frame(fix, seq=255, sysid=1, compid=25)
    m = _pymavlink(data)
    assert m.get_type() == "HIL_GPS"
    assert (m.time_usec, m.lat, m.lon, m.alt, m.eph, m.epv, m.fix_type, m.satellites_visible) == \
        (5_000_000, 473977420, 85455940, 500250, 2, 4, 6, 16)
    assert (m.vn, m.ve, m.vd) == vel
    assert m.vel == round(math.hypot(vel[0], vel[1]))
    assert m.cog == cog
    back = decode_hil_gps(_ours(data), 0)
    assert (back.time_us, back.lat_e7, back.lon_e7, back.alt_mm, back.vel_ned_cmps, back.eph_cm, back.epv_cm,
            back.fix_type, back.satellites) == (5_000_000, 473977420, 85455940, 500250, vel, 2, 4, 6, 16)


def test_the_fleets_payloads_at_once_are_each_rows_payload():
    assert hil_sensor_payloads(IMU) == [hil_sensor_payload(IMU, 0), hil_sensor_payload(IMU, 1)]
