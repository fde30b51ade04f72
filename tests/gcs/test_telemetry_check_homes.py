"""The report's ``home_changes`` check on a synthetic .tlog: HEARTBEATs and HOME_POSITIONs packed
by pymavlink, written with the logger's writer, read back by the report's loader.

Truth: the sequence is written here, so the armings (a HEARTBEAT with SAFETY_ARMED after one
without) and the distinct homes are known by construction. Home moves only when the vehicle
arms (GROUND_LINK.md "Telemetry"), so a log may hold at most one home more than armings (the
resting home before the first arming)."""
from __future__ import annotations

import math

import pytest

from contracts.ground.dialect import mavlink2 as M
from gcs.telemetry_check import EARTH_RADIUS_M, telemetry_consistency
from gcs.tlog import TLOG_EPOCH_US, TlogWriter
from gcs.tlog_load import load_vehicle_log

LAT0, LON0, ALT0 = 47.397742, 8.545594, 488.0
READY = 4 << 16 | 1 << 24      # PX4 AUTO.READY
MISSION = 4 << 16 | 4 << 24    # PX4 AUTO.MISSION


def _heartbeat(armed: bool, custom: int = READY):
    base = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (M.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)
    return M.MAVLink_heartbeat_message(M.MAV_TYPE_HEXAROTOR, M.MAV_AUTOPILOT_GENERIC, base, custom,
                                       M.MAV_STATE_ACTIVE if armed else M.MAV_STATE_STANDBY, 3)


def _home(north_m: float, east_m: float, t_us: int):
    """HOME_POSITION of a point on the ground north_m / east_m of the origin, both frames."""
    lat = LAT0 + math.degrees(north_m / EARTH_RADIUS_M)
    lon = LON0 + math.degrees(east_m / (EARTH_RADIUS_M * math.cos(math.radians(LAT0))))
    return M.MAVLink_home_position_message(round(lat * 1e7), round(lon * 1e7), round(ALT0 * 1000), north_m, east_m,
                                           0.0, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, t_us)


def _log(tmp_path, events):
    """``events``: ("hb", armed[, custom]) or ("home", north, east), 0.1 s of sim time apart."""
    path = tmp_path / "vehicle-1.tlog"
    mav = M.MAVLink(None, srcSystem=1, srcComponent=1)
    with TlogWriter(path) as w:
        for k, ev in enumerate(events):
            t_us = 100_000 * (k + 1)
            msg = _heartbeat(*ev[1:]) if ev[0] == "hb" else _home(ev[1], ev[2], t_us)
            w.write(TLOG_EPOCH_US + t_us, bytes(msg.pack(mav)), 10**12 + t_us)
    return telemetry_consistency(load_vehicle_log(path))["home_changes"]


def _flights(n: int, gap_heartbeat: bool = True, on_change_repeats: int = 1):
    """Rest home, then ``n`` flights: arm (home moves to where the vehicle is), mission, land and
    disarm 3 m further north; ``gap_heartbeat`` False drops the disarmed heartbeat between flights
    (what a 1 Hz stream alone misses when the vehicle is re-armed within a second)."""
    ev = [("hb", False), ("home", 0.0, 0.0), ("hb", False)]
    for k in range(n):
        ev += [("hb", True)] * on_change_repeats + [("home", 3.0 * k, 0.5), ("hb", True, MISSION),
                                                     ("home", 3.0 * k, 0.5), ("hb", True, MISSION)]
        if gap_heartbeat or k == n - 1:
            ev += [("hb", False)] * on_change_repeats
    return ev


@pytest.mark.parametrize("n", [1, 2, 5])
def test_every_arming_seen_every_home_accounted_for(tmp_path, n):
    assert _log(tmp_path, _flights(n)) == {"homes": n + 1, "armings": n, "ok": True}


def test_heartbeats_repeated_on_change_count_one_arming_each(tmp_path):
    """A heartbeat sent at once on the change and again by the 1 Hz stream is one transition."""
    assert _log(tmp_path, _flights(3, on_change_repeats=3)) == {"homes": 4, "armings": 3, "ok": True}


def test_a_disarmed_gap_missing_from_the_log_fails_the_check(tmp_path):
    """Five flights whose disarmed gaps left no heartbeat: one arming seen, six homes: FAILED."""
    assert _log(tmp_path, _flights(5, gap_heartbeat=False)) == {"homes": 6, "armings": 1, "ok": False}


def test_a_home_that_moves_without_an_arming_fails_the_check(tmp_path):
    ev = _flights(1) + [("home", 10.0, 10.0)]
    assert _log(tmp_path, ev) == {"homes": 3, "armings": 1, "ok": False}


def test_a_mode_change_while_armed_is_not_an_arming(tmp_path):
    ev = [("hb", False), ("home", 0.0, 0.0), ("hb", True), ("home", 1.0, 0.0), ("hb", True, MISSION),
          ("hb", True), ("hb", True, MISSION), ("home", 1.0, 0.0)]
    assert _log(tmp_path, ev) == {"homes": 2, "armings": 1, "ok": True}
