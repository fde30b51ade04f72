"""The fleet view's pure fold (gcs/status_table.py) on hand-made messages through real MAVLink 2
framing, values checked by hand: every column, unknown values, a vehicle never heard, mode
names, failsafe texts and their life cycle, the margin minimum; and the in-place redraw on a
fake stream (exactly header + N lines moved over and rewritten; no escape codes off a tty)."""
from __future__ import annotations

import io
import math
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "ground"))
from ground_wire import wire  # noqa: E402

from contracts.ground.dialect import mavlink2 as M  # noqa: E402
from contracts.ground.modes import FlightMode, base_mode, custom_mode  # noqa: E402
from contracts.ground.step import statustext  # noqa: E402
from gcs.status_table import (  # noqa: E402
    COLUMNS,
    HEADER,
    STALE_S,
    TableWriter,
    VehicleRow,
    fold,
    format_row,
    format_table,
    parse_failsafe,
    table_lines,
)

LINK_LOST = "failsafe: ground station link lost (no GCS heartbeat for 10.0 s): land"


def beat(mode=FlightMode.MISSION, armed=True, state=M.MAV_STATE_ACTIVE):
    return M.MAVLink_heartbeat_message(13, 0, base_mode(armed, mode), custom_mode(mode), state, 3)


def feed(row: VehicleRow, *msgs, now_s: float = math.nan, sysid: int | None = None) -> VehicleRow:
    for m in msgs:
        for part in (m if isinstance(m, tuple) else (m,)):       # statustext() gives chunks
            row = fold(row, wire(part, sysid or row.sysid, 1), now_s)
    return row


def cells(line: str) -> dict[str, str]:
    """A table line cut at the header's column positions."""
    out, pos = {}, 0
    for name, width, _ in COLUMNS:
        out[name] = line[pos:pos + width].strip()
        pos += width + 1
    out["last text"] = line[pos + 1:].strip()
    return out


def flying() -> list:
    return [beat(),
            M.MAVLink_gps_raw_int_message(12_500_000, M.GPS_FIX_TYPE_RTK_FIXED, 473977420, 85455940, 498000,
                                          1, 1, 100, 9000, 20),
            M.MAVLink_sys_status_message(0, 0, 0, 120, 15800, 1200, 87, 0, 0, 0, 0, 0, 0),
            M.MAVLink_local_position_ned_message(12500, 1.25, -4.5, -10.04, 0.1, 0.0, 0.0),
            M.MAVLink_global_position_int_message(12500, 473978544, 85455345, 498040, 10040, 10, 0, 0, 0),
            M.MAVLink_mission_current_message(2, 16, M.MISSION_STATE_ACTIVE),
            M.MAVLink_named_value_float_message(12500, b"MRG_X", 0.7),
            M.MAVLink_named_value_float_message(12500, b"MRG_Y", 0.25),
            M.MAVLink_named_value_float_message(12500, b"MRG_Z", 0.9),
            M.MAVLink_named_value_float_message(12500, b"T_MIS", 2.5),
            M.MAVLink_named_value_int_message(12500, b"ENV_BRK", 1),
            M.MAVLink_named_value_int_message(12500, b"SIG_DROP", 7),
            M.MAVLink_statustext_message(6, b"item 2 reached", 0, 0)]


# ----------------------------------------------------------------------------- columns

def test_a_vehicle_never_heard_shows_no_data():
    r = VehicleRow(3)
    assert not r.heard and not r.complete
    assert format_row(r) == "  3 no data"
    assert format_table([VehicleRow(1), r]).splitlines() == [HEADER, "  1 no data", "  3 no data"]


def test_every_column_from_the_documented_messages():
    r = feed(VehicleRow(3), *flying(), now_s=100.0)
    assert r.complete
    assert (r.mode, r.armed, r.state) == ("MISSION", True, "ACTIVE")
    assert (r.fix_type, r.satellites, r.battery_pct) == (6, 20, 87)
    assert (r.mission_seq, r.mission_total, r.mission_state) == (2, 16, 3)
    assert (r.env_breaches, r.sig_drops, r.sim_time_s) == (1, 7, 12.5)
    c = cells(format_row(r, 100.5))
    assert c == {"sys": "3", "mode": "MISSION", "arm": "yes", "failsafe": "-", "gps": "RTK 20", "bat": "87%",
                 "N/E/D m from origin": "1.2/-4.5/-10.0", "mission": "2/16 active", "margin": "0.250 y", "brk": "1",
                 "sigdrp": "7", "last text": "item 2 reached"}
    # the header names the same columns at the same places
    assert cells(HEADER) == {n: n for n in [c[0] for c in COLUMNS] + ["last text"]}


def test_unknown_values_show_a_dash():
    hb = feed(VehicleRow(1), beat(FlightMode.READY, armed=False, state=M.MAV_STATE_STANDBY))
    assert not hb.complete
    c = cells(format_row(hb))
    assert (c["mode"], c["arm"], c["failsafe"]) == ("READY", "no", "-")
    assert all(c[k] == "-" for k in ("gps", "bat", "N/E/D m from origin", "mission", "margin", "brk", "sigdrp"))
    assert c["last text"] == ""
    # heard, but no heartbeat yet: mode, armed and failsafe unknown
    c = cells(format_row(feed(VehicleRow(1), M.MAVLink_named_value_float_message(1, b"MRG_X", 0.5))))
    assert (c["mode"], c["arm"], c["failsafe"], c["margin"]) == ("?", "?", "?", "-")   # two axes missing
    # SYS_STATUS -1: no battery; BATTERY_STATUS wins when known, not when it says -1 itself
    no_batt = M.MAVLink_sys_status_message(0, 0, 0, 0, 65535, -1, -1, 0, 0, 0, 0, 0, 0)
    assert cells(format_row(feed(hb, no_batt)))["bat"] == "-"
    pack = M.MAVLink_battery_status_message(0, 0, 1, 32767, [15800] + [65535] * 9, 800, 1200, 60, 64)
    assert cells(format_row(feed(hb, no_batt, pack)))["bat"] == "64%"
    unknown_pack = M.MAVLink_battery_status_message(0, 0, 1, 32767, [65535] * 10, -1, -1, -1, -1)
    sys_87 = M.MAVLink_sys_status_message(0, 0, 0, 0, 15800, 100, 87, 0, 0, 0, 0, 0, 0)
    assert cells(format_row(feed(hb, sys_87, unknown_pack)))["bat"] == "87%"
    # GPS without a fix, satellites unknown (255)
    gps = M.MAVLink_gps_raw_int_message(0, M.GPS_FIX_TYPE_NO_FIX, 0, 0, 0, 65535, 65535, 0, 65535, 255)
    assert cells(format_row(feed(hb, gps)))["gps"] == "nofix"
    gps3d = M.MAVLink_gps_raw_int_message(0, M.GPS_FIX_TYPE_3D_FIX, 0, 0, 0, 1, 1, 0, 0, 9)
    assert cells(format_row(feed(hb, gps3d)))["gps"] == "3D 9"
    # an empty plan
    assert cells(format_row(feed(hb, M.MAVLink_mission_current_message(0, 0, 1))))["mission"] == "no mission"
    assert cells(format_row(feed(hb, M.MAVLink_mission_current_message(0, 5, 2))))["mission"] == "0/5 not started"


def test_position_local_first_else_global():
    gpi = M.MAVLink_global_position_int_message(1, 473978544, 85455345, 498040, -250, 0, 0, 0, 0)
    r = feed(VehicleRow(2), beat(), gpi)
    assert cells(format_row(r))["N/E/D m from origin"] == "47.397854,8.545535 -0.2"   # lat, lon, relative alt
    r = feed(r, M.MAVLink_local_position_ned_message(2, -3.0, 2.5, 0.5, 0, 0, 0))
    assert cells(format_row(r))["N/E/D m from origin"] == "-3.0/2.5/0.5"      # as sent: NED, z down
    assert r.complete is False                                              # GPS, SYS_STATUS... missing


@pytest.mark.parametrize("mode", list(FlightMode))
def test_mode_names_from_px4_custom_mode(mode):
    r = feed(VehicleRow(1), beat(mode))
    assert r.mode == mode.name and cells(format_row(r))["mode"] == mode.name


def test_unknown_custom_mode_shows_its_value():
    r = feed(VehicleRow(1), M.MAVLink_heartbeat_message(13, 0, 1, 3 << 16, 3, 3))   # PX4 POSCTL
    assert r.mode == "0x30000"


def test_margin_is_the_minimum_of_three_axes_and_names_it():
    r = VehicleRow(1)
    for name, v in ((b"MRG_X", 0.4), (b"MRG_Y", 0.8)):
        r = feed(r, M.MAVLink_named_value_float_message(1, name, v))
    assert r.min_margin[1] == -1 and cells(format_row(r))["margin"] == "-"     # MRG_Z not heard yet
    r = feed(r, M.MAVLink_named_value_float_message(1, b"MRG_Z", -0.125))
    assert r.min_margin == (-0.125, 2) and cells(format_row(r))["margin"] == "-0.125 z"
    r = feed(r, M.MAVLink_named_value_float_message(2, b"MRG_Z", 1.0))   # newest value wins
    assert cells(format_row(r))["margin"] == "0.400 x"


# ----------------------------------------------------------------------------- failsafe

@pytest.mark.parametrize("text, shown", [
    (LINK_LOST, "LINK LOST: land"),
    ("failsafe: ground station link lost (no GCS heartbeat for 3.0 s); land impossible (no ground): holding: hold",
     "LINK LOST: hold"),
    ("failsafe: geofence breached: 12.3 m from home > GF_MAX_HOR_DIST 10 m: return", "FENCE: return"),
    ("failsafe: geofence breached: inside the exclusion circle (item 0): hold", "FENCE: hold"),
    ("failsafe: envelope breach 1 on x at t_sim = 12.345 s (margin fraction -0.010): land", "ENVELOPE: land"),
    ("failsafe: battery low (14.0 V): return", "BATTERY LOW: return"),
    ("ground station link regained: land stays until you command a mode", "FAILSAFE: land"),
    ("ground station link regained", None),
    ("geofence breached: inside the exclusion circle (item 0)", None),
    ("Arming denied: no mission", None),
])
def test_failsafe_texts_are_parsed(text, shown):
    assert parse_failsafe(text) == shown


def test_failsafe_life_cycle_pending_active_ended_and_cleared_at_the_next_arming():
    r = feed(VehicleRow(1), *flying())
    r = feed(r, statustext(LINK_LOST, M.MAV_SEVERITY_CRITICAL))             # 71 chars: two chunks
    assert r.last_text == LINK_LOST and r.failsafe == "LINK LOST: land" and r.failsafe_phase == "pending"
    assert cells(format_row(r))["failsafe"] == "LINK LOST: land"
    r = feed(r, beat(FlightMode.LAND, state=M.MAV_STATE_CRITICAL))
    assert r.failsafe_phase == "active" and cells(format_row(r))["failsafe"] == "LINK LOST: land"
    r = feed(r, beat(FlightMode.LAND, armed=False, state=M.MAV_STATE_STANDBY))   # landed, disarmed
    assert cells(format_row(r))["failsafe"] == "was LINK LOST: land"
    r = feed(r, beat(FlightMode.READY, armed=False, state=M.MAV_STATE_STANDBY))
    assert cells(format_row(r))["failsafe"] == "was LINK LOST: land"
    r = feed(r, beat(FlightMode.MISSION, armed=True, state=M.MAV_STATE_ACTIVE))  # the next flight
    assert cells(format_row(r))["failsafe"] == "-"


def test_an_unconfirmed_failsafe_survives_one_stale_heartbeat():
    r = feed(VehicleRow(1), beat())
    r = feed(r, statustext(LINK_LOST, M.MAV_SEVERITY_CRITICAL), beat())      # heartbeat from an older snapshot
    assert cells(format_row(r))["failsafe"] == "LINK LOST: land"
    r = feed(r, beat())                                                     # never confirmed: over
    assert cells(format_row(r))["failsafe"] == "was LINK LOST: land"


def test_escalation_replaces_and_a_late_regained_notice_does_not_hide_the_cause():
    r = feed(VehicleRow(1), beat(), statustext("failsafe: geofence breached: 12.3 m from home > GF_MAX_HOR_DIST 10 m: "
                                               "hold", M.MAV_SEVERITY_CRITICAL),
             beat(FlightMode.HOLD, state=M.MAV_STATE_CRITICAL))
    assert r.failsafe == "FENCE: hold"
    r = feed(r, statustext(LINK_LOST, M.MAV_SEVERITY_CRITICAL), beat(FlightMode.LAND, state=M.MAV_STATE_CRITICAL))
    assert r.failsafe == "LINK LOST: land" and r.failsafe_phase == "active"
    r = feed(r, statustext("ground station link regained: land stays until you command a mode",
                           M.MAV_SEVERITY_NOTICE))
    assert r.failsafe == "LINK LOST: land"
    # a station started after the failsafe learns only its action from the regained notice
    late = feed(VehicleRow(2), beat(FlightMode.LAND, state=M.MAV_STATE_CRITICAL))
    assert cells(format_row(late))["failsafe"] == "CRITICAL"
    late = feed(late, statustext("ground station link regained: land stays until you command a mode",
                                 M.MAV_SEVERITY_NOTICE), beat(FlightMode.LAND, state=M.MAV_STATE_CRITICAL))
    assert cells(format_row(late))["failsafe"] == "FAILSAFE: land"


def test_fence_breach_and_envelope_breach_and_unexplained_critical():
    fence = M.MAVLink_fence_status_message(1, 1, M.FENCE_BREACH_BOUNDARY, 9000, 0)
    r = feed(VehicleRow(1), *flying(), statustext("geofence breached: inside the exclusion circle (item 0)", 4),
             fence, beat(state=M.MAV_STATE_CRITICAL))                        # GF_ACTION 1: warning only
    assert cells(format_row(r))["failsafe"] == "FENCE BREACH"
    r = feed(r, M.MAVLink_fence_status_message(0, 1, M.FENCE_BREACH_BOUNDARY, 9000, 0), beat())
    assert cells(format_row(r))["failsafe"] == "-"
    # a fence failsafe with the breach current names the fence once
    r = feed(r, statustext("failsafe: geofence breached: inside the exclusion circle (item 0): return", 2), fence,
             beat(FlightMode.RTL, state=M.MAV_STATE_CRITICAL))
    assert cells(format_row(r))["failsafe"] == "FENCE: return"
    # another failsafe while the fence is breached: both
    r = feed(r, statustext(LINK_LOST, 2), beat(FlightMode.LAND, state=M.MAV_STATE_CRITICAL))
    assert cells(format_row(r))["failsafe"] == "LINK LOST: land; FENCE BREACH"
    # ENV_BREACH_ACT 0: a warning text and CRITICAL while outside
    env = feed(VehicleRow(2), *flying(), statustext("envelope breach 1 on y at t_sim = 4.000 s (margin fraction "
                                                    "-0.010)", 4), beat(state=M.MAV_STATE_CRITICAL))
    assert cells(format_row(env))["failsafe"] == "ENVELOPE BREACH"
    env = feed(env, beat())
    assert cells(format_row(env))["failsafe"] == "-"
    # a negative margin with CRITICAL says envelope even if the text was missed
    neg = feed(VehicleRow(3), *flying(), M.MAVLink_named_value_float_message(1, b"MRG_Y", -0.02),
               beat(state=M.MAV_STATE_CRITICAL))
    assert cells(format_row(neg))["failsafe"] == "ENVELOPE BREACH"
    # CRITICAL and nothing known to explain it
    crit = feed(VehicleRow(4), *flying(), beat(state=M.MAV_STATE_CRITICAL))
    assert cells(format_row(crit))["failsafe"] == "CRITICAL"


def test_silent_vehicle_and_stalled_sim_are_flagged():
    r = feed(VehicleRow(1), *flying(), now_s=100.0)
    assert cells(format_row(r, 100.0 + STALE_S - 0.1))["failsafe"] == "-"
    assert cells(format_row(r, 104.2))["failsafe"] == "SILENT 4s"
    assert cells(format_row(r))["failsafe"] == "-"                          # no clock given: not tracked
    # heartbeats keep coming (wall time) while the sim time stands still (lockstep paused)
    for t in (101.0, 102.0, 103.0, 104.0, 105.0):
        r = feed(r, beat(), M.MAVLink_local_position_ned_message(12500, 1.25, -4.5, -10.04, 0, 0, 0), now_s=t)
    assert cells(format_row(r, 105.0))["failsafe"] == "SIM STALLED 5s"
    r = feed(r, M.MAVLink_local_position_ned_message(12600, 1.25, -4.5, -10.04, 0, 0, 0), now_s=105.5)
    assert cells(format_row(r, 105.6))["failsafe"] == "-"


def test_statustext_chunks_are_reassembled_and_a_lost_start_dropped():
    long = "x" * 50 + "y" * 30
    first, second = statustext(long)
    r = feed(VehicleRow(1), first)
    assert r.last_text == ""                                                # not complete yet
    r = feed(r, second)
    assert r.last_text == long
    r = feed(r, M.MAVLink_statustext_message(4, b"z" * 20, 1, 1))           # a continuation without a start
    assert r.last_text == long
    exact = "w" * 50                                                        # one full chunk, id 0: done
    assert feed(r, M.MAVLink_statustext_message(4, exact.encode(), 0, 0)).last_text == exact
    r = feed(r, *statustext("a" * 100))                                     # 2 full chunks, no terminator
    assert r.last_text == long
    r = feed(r, M.MAVLink_statustext_message(6, b"next", 0, 0))             # ends at the next text
    assert r.last_text == "next"


def test_only_a_new_message_kind_grows_seen():
    r = feed(VehicleRow(1), beat())
    again = fold(r, wire(beat(), 1, 1))
    assert again.seen is r.seen


# ----------------------------------------------------------------------------- the redraw

class FakeTty(io.StringIO):
    def isatty(self) -> bool:
        return True


def _rows(n: int, now: float) -> list[VehicleRow]:
    return [feed(VehicleRow(s), *flying(), now_s=now, sysid=s) for s in range(1, n + 1)]


def test_redraw_moves_up_exactly_header_plus_n_lines_and_rewrites_each():
    n = 4
    tty = FakeTty()
    w = TableWriter(tty, width=lambda: 200)
    assert w.tty
    first = table_lines(_rows(n, 10.0), 10.0)
    w.show(first, "-- stamp")
    out = tty.getvalue()
    assert out == "".join("\x1b[2K" + line + "\n" for line in first)    # no move, no stamp on a tty
    tty.seek(0)
    tty.truncate()
    second = table_lines(_rows(n, 11.0), 14.5)                          # SILENT now
    w.show(second, "-- stamp")
    out = tty.getvalue()
    assert out.startswith(f"\r\x1b[{n + 1}A")
    body = out[len(f"\r\x1b[{n + 1}A"):]
    assert body == "".join("\x1b[2K" + line + "\n" for line in second)
    assert body.count("\x1b[2K") == n + 1 and body.count("\n") == n + 1 and "\x1b[" not in body.replace("\x1b[2K", "")
    assert "SILENT" in body


def test_redraw_clips_lines_to_the_terminal_and_clears_leftovers():
    tty = FakeTty()
    w = TableWriter(tty, width=lambda: 40)
    w.show(["a" * 100, "b", "c"])
    assert tty.getvalue().splitlines()[0] == "\x1b[2K" + "a" * 39         # never wraps
    tty.seek(0)
    tty.truncate()
    w.show(["d"])                                                       # shorter: two lines cleared
    assert tty.getvalue() == "\r\x1b[3A" + "\x1b[2Kd\n" + "\x1b[2K\n\x1b[2K\n" + "\x1b[2A"
    tty.seek(0)
    tty.truncate()
    w.show(["e"])
    assert tty.getvalue() == "\r\x1b[1A\x1b[2Ke\n"


def test_not_a_tty_prints_every_table_plainly_with_its_stamp():
    pipe = io.StringIO()
    w = TableWriter(pipe, width=lambda: 40)
    assert not w.tty
    lines = table_lines(_rows(2, 10.0) + [VehicleRow(3)], 10.2)
    w.show(lines, "-- t1")
    w.show(lines, "-- t2")
    out = pipe.getvalue()
    assert "\x1b" not in out and "\r" not in out
    assert out.splitlines() == ["-- t1", *lines, "-- t2", *lines]       # unclipped, whole time series
    assert lines[-1] == "  3 no data"
