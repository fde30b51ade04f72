"""``hexa-gcs wait`` and ``status`` decode only the frames whose fields they read (gcs/progress.py
and gcs/status_table.py ``wants``) and fold the rest undecoded: on a telemetry stream of every
kind the vehicle sends at its default rates (plus texts, a completed mission, other components
and other names), the folded state is the one full decoding gives, and most frames stay undecoded."""
from __future__ import annotations

import os

os.environ["MAVLINK20"] = "1"
from contracts.ground.dialect import mavlink2 as M  # noqa: E402
from contracts.ground.step import statustext  # noqa: E402
from gcs.frames import Frame  # noqa: E402
from gcs.link import FrameParser  # noqa: E402
from gcs.progress import FleetProgress  # noqa: E402
from gcs.progress import wants as wait_wants  # noqa: E402
from gcs.status_table import VehicleRow, fold  # noqa: E402
from gcs.status_table import wants as status_wants  # noqa: E402

FLOATS = ("T_MIS", "MRG_X", "MRG_Y", "MRG_Z", "ERR_X", "ERR_Y", "ERR_Z", "EV_X")
INTS = ("EV_R", "EV_P", "EV_Y", "NB_TX", "NB_RX", "TICKS", "VIOL_X", "VIOL_Y", "VIOL_Z", "ENV_BRK", "SIG_DROP", "T_MIS")


def one_vehicle_second(sysid: int, t0_s: float, complete: bool) -> list[bytes]:
    """One sim second of one vehicle's telemetry, each message in its own datagram, as it streams."""
    mav = M.MAVLink(None, srcSystem=sysid, srcComponent=1)
    other = M.MAVLink(None, srcSystem=sysid, srcComponent=190)
    out: list[bytes] = []

    def p(m, tx=mav):
        out.append(bytes(m.pack(tx)))

    for k in range(100):
        t = t0_s + k * 0.01
        ms, us = int(t * 1000), int(t * 1e6)
        if k % 5 == 0:
            p(M.MAVLink_attitude_message(ms, 0.01 * k, 0.02, 0.03, 0.001, 0.002, 0.003))
            p(M.MAVLink_local_position_ned_message(ms, 1.0 + t, 2.0, -3.0 - k, 0.1, 0.2, 0.3))
        if k % 10 == 0:
            p(M.MAVLink_attitude_quaternion_message(ms, 1, 0, 0, 0, 0, 0, 0, [0, 0, 0, 0]))
            p(M.MAVLink_altitude_message(us, 100, 100, 3, 3, 3, 3))
        if k % 20 == 0:
            p(M.MAVLink_global_position_int_message(ms, 473977000 + k, 85455000, 100000, 3000 + k, 1, 2, 3, 9000))
            p(M.MAVLink_gps_raw_int_message(us, 6, 473977000, 85455000, 100000, 70, 90, 120, 0, 20))
            for j, n in enumerate(FLOATS):
                p(M.MAVLink_named_value_float_message(ms, n.encode(), 0.1 * j + t))
            for j, n in enumerate(INTS):
                p(M.MAVLink_named_value_int_message(ms, n.encode(), j + k + int(t0_s)))
        if k % 25 == 0:
            p(M.MAVLink_vfr_hud_message(1, 1, 90, 50, 100, 0.1))
        if k == 0:
            p(M.MAVLink_heartbeat_message(13, 12, 129, 4 << 16, M.MAV_STATE_CRITICAL if t0_s == 2 else 4, 3))
            p(M.MAVLink_sys_status_message(1, 1, 1, 100, 12000, 100, 80 - int(t0_s), 0, 0, 0, 0, 0, 0))
            p(M.MAVLink_mission_current_message(3, 16, M.MISSION_STATE_COMPLETE if complete else 3))
            p(M.MAVLink_extended_sys_state_message(0, 2))
            p(M.MAVLink_fence_status_message(0, 0, 0, 0, 0))
            p(M.MAVLink_system_time_message(1_767_225_600_000_000 + us, ms + 777))
            p(M.MAVLink_battery_status_message(0, 0, 1, 32767, [12000] + [65535] * 9, 100, 10, 10, 77, 0, 1,
                                               [0, 0, 0, 0], 0, 0))
            p(M.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3), other)             # another component
            p(M.MAVLink_named_value_float_message(ms, b"T_MIS", 99.0), other)
        if k == 50:
            for chunk in statustext("failsafe: ground station link lost (no GCS heartbeat for 10.0 s): land",
                                    M.MAV_SEVERITY_WARNING):
                p(chunk)
    return out


def stream(n: int = 3, seconds: int = 4) -> list[bytes]:
    per = [[d for s in range(seconds) for d in one_vehicle_second(v, float(s), s == seconds - 1)]
           for v in range(1, n + 1)]
    return [x for group in zip(*per) for x in group]


def test_wait_folds_the_same_progress_and_decodes_few_frames():
    data = stream()
    full, lean = FleetProgress([1, 2, 3]), FleetProgress([1, 2, 3])
    p_full, p_lean = FrameParser(), FrameParser()
    decoded = frames = 0
    for k, d in enumerate(data):
        for m in p_full.parse(d):
            full.fold(m, k * 0.001)
        for m in p_lean.parse(d, wait_wants):
            frames += 1
            decoded += not isinstance(m, Frame)
            lean.fold(m, k * 0.001)
    assert frames == len(data)
    assert full.all_complete and full.events[1] > 0 and full.violations[2] > 0 and full.mission_s[3] > 3
    for attr in ("complete", "sim_s", "mission_s", "events", "violations", "last_heard"):
        assert getattr(lean, attr) == getattr(full, attr), attr
    assert lean.line(10.0, 0.0) == full.line(10.0, 0.0)
    assert decoded < 0.3 * frames, (decoded, frames)


def test_status_folds_the_same_rows_and_decodes_a_minority_of_frames():
    data = stream()
    full = {s: VehicleRow(s) for s in (1, 2, 3)}
    lean = dict(full)
    p_full, p_lean = FrameParser(), FrameParser()
    decoded = frames = 0
    for k, d in enumerate(data):
        for m in p_full.parse(d):
            full[m.get_srcSystem()] = fold(full[m.get_srcSystem()], m, k * 0.001)
        for m in p_lean.parse(d, status_wants):
            frames += 1
            decoded += not isinstance(m, Frame)
            lean[m.get_srcSystem()] = fold(lean[m.get_srcSystem()], m, k * 0.001)
    for s in (1, 2, 3):
        assert repr(lean[s]) == repr(full[s])
        assert full[s].complete and full[s].last_text.startswith("failsafe") and full[s].sig_drops >= 0
    assert decoded < 0.5 * frames, (decoded, frames)


def test_a_frame_that_wants_declines_is_never_asked_for_a_field_it_lacks():
    """Every undecoded frame of the stream folds without touching a payload field."""
    prog, row = FleetProgress([1]), VehicleRow(1)
    for d in stream(1, 2):
        for f in FrameParser().frames(d):
            if not wait_wants(f):
                prog.fold(f, 0.0)
            if not status_wants(f):
                row = fold(row, f, 0.0)
    assert prog.last_heard and row.heard and "ATTITUDE" in row.seen
