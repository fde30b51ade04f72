"""Status rows folded from documented telemetry (GROUND_LINK.md), values checked by hand."""
from __future__ import annotations

import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "ground"))
from ground_wire import wire  # noqa: E402

from contracts.ground.dialect import mavlink2 as M  # noqa: E402
from gcs.status_table import VehicleRow, fold, format_row  # noqa: E402


def test_fold_heartbeat_and_named_values():
    r = VehicleRow(3)
    assert format_row(r) == "  3 (no answer)"
    msgs = [M.MAVLink_heartbeat_message(13, 0, 128 | 1, 4 << 16 | 4 << 24, M.MAV_STATE_ACTIVE, 3),
            M.MAVLink_named_value_float_message(12500, b"T_MIS", 2.5),
            M.MAVLink_named_value_float_message(12500, b"ERR_X", 0.03),
            M.MAVLink_named_value_float_message(12500, b"ERR_Y", -0.04),
            M.MAVLink_named_value_float_message(12500, b"ERR_Z", 0.0),
            M.MAVLink_named_value_float_message(12500, b"MRG_X", 0.7),
            M.MAVLink_named_value_float_message(12500, b"MRG_Y", 0.25),
            M.MAVLink_named_value_float_message(12500, b"MRG_Z", 0.9),
            M.MAVLink_named_value_int_message(12500, b"EV_R", 11),
            M.MAVLink_named_value_int_message(12500, b"EV_P", 12),
            M.MAVLink_named_value_int_message(12500, b"EV_Y", 13),
            M.MAVLink_named_value_int_message(12500, b"VIOL_Y", 4),
            M.MAVLink_mission_current_message(2, 16, 3)]
    for m in msgs:
        r = fold(r, wire(m, 3, 1))
    assert (r.mode, r.armed, r.state) == ("MISSION", True, "ACTIVE")
    assert r.sim_time_s == 12.5 and abs(r.mission_time_s - 2.5) < 1e-7
    assert r.events == (11, 12, 13) and r.violations == (-1, 4, -1)
    assert (r.mission_seq, r.mission_total) == (2, 16)
    line = format_row(r)
    assert "MISSION" in line and "yes" in line and "11/12/13" in line and "2/16" in line
    assert f"{math.hypot(0.03, 0.04):8.4f}" in line                # |err| = 0.05
    assert " 0.250" in line                                       # min margin


def test_statustext_is_shown():
    r = fold(VehicleRow(1), wire(M.MAVLink_statustext_message(4, b"Arming denied: no mission", 0, 0), 1, 1))
    assert r.last_text == "Arming denied: no mission" and r.heard
