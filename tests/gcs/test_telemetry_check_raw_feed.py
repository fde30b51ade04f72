"""The report's ``gps_raw`` check on a synthetic raw-feed .tlog (gcs/telemetry_check.py): GPS_RAW_INT
is the sensor, delivered GPS_DELAY_S after it measured, LOCAL_POSITION_NED the estimate, so they
agree within the fix's accuracy plus the distance flown in the delay, not to the wire's precision.

Truth by construction: the vehicle flies north at a constant 2 m/s; each fix reports where it was
0.12 s before its stamp plus an offset chosen here; tolerances computed here by hand."""
from __future__ import annotations

import math

import pytest

from contracts.ground.dialect import mavlink2 as M
from gcs.telemetry_check import EARTH_RADIUS_M, GPS_DELAY_S, LATLON_STEP_M, telemetry_consistency
from gcs.tlog import TLOG_EPOCH_US, TlogWriter
from gcs.tlog_load import load_vehicle_log

LAT0, LON0, ALT0 = 47.397742, 8.545594, 488.0
SPEED = 2.0          # north [m/s]
EPH, EPV = 2, 4      # cm


def _geo(north_m: float, east_m: float) -> tuple[int, int]:
    return (round((LAT0 + math.degrees(north_m / EARTH_RADIUS_M)) * 1e7),
            round((LON0 + math.degrees(east_m / (EARTH_RADIUS_M * math.cos(math.radians(LAT0))))) * 1e7))


def _log(tmp_path, north_err_m: float, up_err_m: float = 0.0, estimator: bool = True):
    path = tmp_path / "vehicle-1.tlog"
    mav = M.MAVLink(None, srcSystem=1, srcComponent=1)
    msgs = []
    for k in range(60):                                   # 3 s of LOCAL_POSITION_NED at 20 Hz
        t = 0.05 * k
        msgs.append((t, M.MAVLink_local_position_ned_message(round(t * 1000), SPEED * t, 0.0, -1.0, SPEED, 0.0, 0.0)))
        if k % 10 == 0:
            lat, lon = _geo(0.0, 0.0)
            msgs.append((t, M.MAVLink_home_position_message(lat, lon, round(ALT0 * 1000), 0.0, 0.0, 0.0,
                                                            [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, round(t * 1e6))))
        if k % 4 == 3:                                    # fixes at 5 Hz, measured GPS_DELAY_S earlier
            lat, lon = _geo(SPEED * (t - GPS_DELAY_S) + north_err_m, 0.0)
            msgs.append((t, M.MAVLink_gps_raw_int_message(round(t * 1e6), 6, lat, lon, round((ALT0 + 1.0 + up_err_m)
                                                                                             * 1000), EPH, EPV,
                                                          round(SPEED * 100), 0, 16, 0, 10 * EPH, 10 * EPV, 10 * EPH,
                                                          0, 0)))
        if estimator and k % 20 == 0:
            msgs.append((t, M.MAVLink_estimator_status_message(round(t * 1e6), 0x33F, 0.1, 0.1, 0.1, 0.1, 0.0, 0.0,
                                                               0.02, 0.03)))
    with TlogWriter(path) as w:
        for t, m in msgs:
            w.write(TLOG_EPOCH_US + round(t * 1e6), bytes(m.pack(mav)), 10**12 + round(t * 1e6))
    return telemetry_consistency(load_vehicle_log(path))


# horizontal tolerance at 2 m/s: 5 eph + speed x delay + 0 (constant velocity) + quantisation
TOL_H = 5 * EPH / 100 + SPEED * GPS_DELAY_S + 2 * LATLON_STEP_M
TOL_V = 5 * EPV / 100 + 0.001


def test_a_delayed_noisy_fix_passes_within_its_accuracy(tmp_path):
    tc = _log(tmp_path, 0.05)
    g = tc["gps_raw"]
    assert g["horizontal_m"]["n"] >= 10 and g["horizontal_m"]["ok"], g
    # the fix lags by speed x delay, less the 5 cm offset
    assert g["horizontal_m"]["max_dev"] == pytest.approx(SPEED * GPS_DELAY_S - 0.05, abs=LATLON_STEP_M)
    assert g["horizontal_m"]["tolerance"] == pytest.approx(TOL_H, rel=1e-9)
    assert g["altitude_m"]["ok"] and g["altitude_m"]["tolerance"] == pytest.approx(TOL_V, rel=1e-9)
    assert "ESTIMATOR_STATUS" in tc["rates_hz"]


@pytest.mark.parametrize("north_err,up_err,which", [(-(5 * EPH / 100 + 2 * LATLON_STEP_M) - 0.01, 0.0, "horizontal_m"),
                                                    (0.0, TOL_V + 0.003, "altitude_m")])
def test_a_fix_beyond_its_accuracy_fails(tmp_path, north_err, up_err, which):
    tc = _log(tmp_path, north_err, up_err)
    assert not tc["gps_raw"][which]["ok"] and not tc["ok"], tc["gps_raw"]
    other = "altitude_m" if which == "horizontal_m" else "horizontal_m"
    assert tc["gps_raw"][other]["ok"]


def test_without_an_estimator_the_state_feed_rule_holds(tmp_path):
    """The same log without ESTIMATOR_STATUS is a state-feed log: GPS_RAW_INT must then match
    LOCAL_POSITION_NED of its own stamp to the wire's precision, which a delayed fix does not."""
    tc = _log(tmp_path, 0.0, estimator=False)
    assert not tc["gps_raw"]["horizontal_m"]["ok"]
    assert tc["gps_raw"]["horizontal_m"]["tolerance"] == 2 * LATLON_STEP_M
    assert "ESTIMATOR_STATUS" not in tc["rates_hz"]
