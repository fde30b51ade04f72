"""The report's estimator section on a synthetic raw-feed .tlog (gcs/report.py estimator_report):
ESTIMATOR_STATUS figures and the GPS sensor against the estimate, expected values computed here
by hand; a log without ESTIMATOR_STATUS (the state feed) has no estimator section.

Truth by construction: LOCAL_POSITION_NED flies north at a constant 2 m/s (so interpolating it is
exact); each fix is stamped half-way between two samples and lies a chosen (north, east) offset
from the estimate there."""
from __future__ import annotations

import json
import math
import re

import pytest

from contracts.ground.dialect import mavlink2 as M
from gcs import cli
from gcs.report import format_report, vehicle_report
from gcs.telemetry_check import EARTH_RADIUS_M, LATLON_STEP_M
from gcs.tlog import TLOG_EPOCH_US, TlogWriter
from gcs.tlog_load import load_vehicle_log

LAT0, LON0, ALT0 = 47.397742, 8.545594, 488.0
SPEED = 2.0                                      # north [m/s]
ALL = M.ESTIMATOR_ATTITUDE | M.ESTIMATOR_VELOCITY_HORIZ | M.ESTIMATOR_POS_HORIZ_ABS | M.ESTIMATOR_POS_VERT_ABS
# ESTIMATOR_STATUS at 0.5 Hz: (vel_ratio, pos_horiz_ratio, pos_vert_ratio, mag_ratio, h_acc, v_acc)
STATUS = ((0.10, 0.05, 0.20, 0.21, 0.020, 0.030),
          (0.32, 0.15, 0.25, 0.05, 0.015, 0.026),
          (0.20, 0.10, 0.10, 0.10, 0.017, 0.040))
# fix minus estimate (north, east) [m], repeated over the fixes: horizontal distances 0.5, 0.1, 0.13
OFFSETS = ((0.3, 0.4), (0.0, 0.1), (-0.05, 0.12))


def _geo(north_m: float, east_m: float) -> tuple[int, int]:
    return (round((LAT0 + math.degrees(north_m / EARTH_RADIUS_M)) * 1e7),
            round((LON0 + math.degrees(east_m / (EARTH_RADIUS_M * math.cos(math.radians(LAT0))))) * 1e7))


def _write(tmp_path, flags=(ALL, ALL, ALL), estimator=True):
    path = tmp_path / "vehicle-1.tlog"
    mav = M.MAVLink(None, srcSystem=1, srcComponent=1)
    msgs = []
    fixes = 0
    for k in range(100):                                  # 5 s of LOCAL_POSITION_NED at 20 Hz
        t = 0.05 * k
        msgs.append((t, M.MAVLink_local_position_ned_message(round(t * 1000), SPEED * t, 0.0, -1.0, SPEED, 0.0, 0.0)))
        if k % 10 == 0:
            lat, lon = _geo(0.0, 0.0)
            msgs.append((t, M.MAVLink_home_position_message(lat, lon, round(ALT0 * 1000), 0.0, 0.0, 0.0,
                                                            [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, round(t * 1e6))))
        if k % 4 == 3 and k < 99:                         # fixes at 5 Hz, half-way to the next sample
            ts = t + 0.025
            dn, de = OFFSETS[fixes % len(OFFSETS)]
            fixes += 1
            lat, lon = _geo(SPEED * ts + dn, de)
            msgs.append((ts, M.MAVLink_gps_raw_int_message(round(ts * 1e6), 6, lat, lon, round((ALT0 + 1.0) * 1000),
                                                           2, 4, round(SPEED * 100), 0, 16, 0, 20, 40, 20, 0, 0)))
        if estimator and k % 40 == 0:                     # 0.5 Hz
            vr, hr, zr, mr, ha, va = STATUS[k // 40]
            msgs.append((t, M.MAVLink_estimator_status_message(round(t * 1e6), flags[k // 40], vr, hr, zr, mr, 0.0,
                                                               0.0, ha, va)))
    with TlogWriter(path) as w:
        for t, m in sorted(msgs, key=lambda x: x[0]):
            w.write(TLOG_EPOCH_US + round(t * 1e6), bytes(m.pack(mav)), 10**12 + round(t * 1e6))
    return path, fixes


def test_the_estimator_figures_and_the_gps_against_the_estimate(tmp_path, capsys):
    path, fixes = _write(tmp_path)
    es = vehicle_report(load_vehicle_log(path))["estimator"]
    assert es["samples"] == 3
    f32 = 1e-7                                            # float32 on the wire
    assert es["horiz_accuracy_median_m"] == pytest.approx(0.017, abs=f32)
    assert es["horiz_accuracy_max_m"] == pytest.approx(0.020, abs=f32)
    assert es["vert_accuracy_median_m"] == pytest.approx(0.030, abs=f32)
    assert es["vert_accuracy_max_m"] == pytest.approx(0.040, abs=f32)
    assert [es[k] for k in ("max_vel_ratio", "max_pos_horiz_ratio", "max_pos_vert_ratio", "max_mag_ratio")] == \
        pytest.approx([0.32, 0.15, 0.25, 0.21], abs=f32)
    assert es["flags_required"] == "ATTITUDE|VEL_HORIZ|POS_HORIZ_ABS|POS_VERT_ABS"
    assert es["required_flags_always"] and es["samples_without_required_flags"] == 0
    # 24 fixes, 8 of each offset: distances 0.5, 0.1, 0.13 -> RMS sqrt((0.25 + 0.01 + 0.0169) / 3)
    assert fixes == 24 and es["gps_fixes"] == 24
    assert es["gps_vs_estimate_horiz_rms_m"] == pytest.approx(math.sqrt((0.25 + 0.01 + 0.0169) / 3),
                                                              abs=LATLON_STEP_M)
    assert es["gps_vs_estimate_horiz_max_m"] == pytest.approx(0.5, abs=LATLON_STEP_M)

    out = tmp_path / "r.json"
    assert cli.main(["report", str(path), "--json", str(out)]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if x.strip().startswith("estimator:"))
    assert ("horizontal accuracy median 0.017 m (max 0.020), vertical 0.030 m (max 0.040), largest test ratios "
            "velocity 0.32 / position 0.15 / height 0.25 / magnetometer 0.21 (> 1: rejected), flags always "
            "ATTITUDE|VEL_HORIZ|POS_HORIZ_ABS|POS_VERT_ABS after alignment: yes; GPS fix vs estimate horizontally "
            "RMS ") in line and line.endswith(", 24 fixes)")
    # the fixes' lat/lon are whole 1e-7 deg (1.1 cm): the printed mm within that of the hand values
    rms, mx = (float(x) for x in re.search(r"RMS ([0-9.]+) m \(max ([0-9.]+),", line).groups())
    assert rms == pytest.approx(0.304, abs=LATLON_STEP_M) and mx == pytest.approx(0.5, abs=LATLON_STEP_M)
    assert json.loads(out.read_text())[0]["estimator"]["gps_fixes"] == 24


def test_a_status_without_a_required_flag_says_no(tmp_path):
    path, _ = _write(tmp_path, flags=(ALL, ALL & ~M.ESTIMATOR_POS_VERT_ABS, ALL))
    r = vehicle_report(load_vehicle_log(path))
    assert not r["estimator"]["required_flags_always"] and r["estimator"]["samples_without_required_flags"] == 1
    assert "after alignment: no (1 of 3 without)" in format_report([r])


def test_a_state_feed_log_has_no_estimator_section(tmp_path):
    path, _ = _write(tmp_path, estimator=False)
    r = vehicle_report(load_vehicle_log(path))
    assert r["estimator"] is None
    assert "estimator:" not in format_report([r])
