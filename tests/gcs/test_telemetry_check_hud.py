"""The report's ``vfr_hud_alt`` check on a synthetic .tlog. VFR_HUD carries no stamp, so the
report pairs it with the stamp before it; its own instant lies before the next stamped
GLOBAL_POSITION_INT. At a high real-time factor those stamps are far apart in sim time (the
telemetry is paced by the wall clock), and a climbing vehicle's altitude moves in between."""
from __future__ import annotations

from contracts.ground.dialect import mavlink2 as M
from gcs.telemetry_check import telemetry_consistency
from gcs.tlog import TLOG_EPOCH_US, TlogWriter
from gcs.tlog_load import load_vehicle_log

ALT0 = 488.0


def _gpi(t_s: float, climb: float):
    alt = ALT0 + climb * t_s
    return M.MAVLink_global_position_int_message(int(t_s * 1000), 473977420, 85455940, round(alt * 1000),
                                                 round(climb * t_s * 1000), 0, 0, -round(climb * 100), 0)


def _local(t_s: float, climb: float):
    return M.MAVLink_local_position_ned_message(int(t_s * 1000), 0.0, 0.0, -climb * t_s, 0.0, 0.0, -climb)


def _hud(alt_m: float, climb: float):
    return M.MAVLink_vfr_hud_message(0.0, 0.0, 0, 50, alt_m, climb)


def _check(tmp_path, hud_offset_s: float, hud_error_m: float, climb: float):
    """LOCAL_POSITION_NED and GLOBAL_POSITION_INT every 1.0 s of sim time; after each, a VFR_HUD composed
    ``hud_offset_s`` later, its altitude wrong by ``hud_error_m``."""
    case = tmp_path / f"case{len(list(tmp_path.iterdir()))}"   # a log of its own per call
    case.mkdir()
    path = case / "vehicle-1.tlog"
    mav = M.MAVLink(None, srcSystem=1, srcComponent=1)
    with TlogWriter(path) as w:
        for k in range(8):
            t = float(k)
            for j, msg in enumerate((_local(t, climb), _gpi(t, climb),
                                      _hud(ALT0 + climb * (t + hud_offset_s) + hud_error_m, climb))):
                us = int(1e6 * t) + j
                w.write(TLOG_EPOCH_US + us, bytes(msg.pack(mav)), 10**12 + us)
    return telemetry_consistency(load_vehicle_log(path))["vfr_hud_alt"]


def test_a_hud_between_stamps_far_apart_in_sim_time_is_consistent(tmp_path):
    assert _check(tmp_path, 0.8, 0.0, climb=2.0)["ok"]


def test_a_wrong_hud_altitude_is_found(tmp_path):
    assert not _check(tmp_path, 0.0, 0.5, climb=0.0)["ok"]            # level: 0.5 m off is wrong
    assert not _check(tmp_path, 0.8, 3.0, climb=2.0)["ok"]            # more than a span of climb off
