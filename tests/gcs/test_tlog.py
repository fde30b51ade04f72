"""tlog format: record layout by hand, round trip through pymavlink's reader, crash safety,
signing-key masking, stamps."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402

from contracts.ground.dialect import mavlink2  # noqa: E402
from gcs.tlog import (TLOG_EPOCH_US, TlogWriter, encode_record, frame_length, mask_signing_key,  # noqa: E402
                      read_records, read_wall_us)
from gcs.tlog_stamps import Stamper, sim_time_us  # noqa: E402

HERE = Path(__file__).parent


def _frame(msg, sysid=1, compid=1) -> bytes:
    return bytes(msg.pack(mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)))


def test_epoch_is_2026_new_year_utc():
    # 2026-01-01 = 1970-01-01 + 56 years with 14 leap days (1972..2024) -> 20454 days
    days = 56 * 365 + 14
    assert TLOG_EPOCH_US == days * 86400 * 10**6


def test_record_is_big_endian_stamp_then_frame():
    f = _frame(mavlink2.MAVLink_heartbeat_message(13, 0, 0, 0, 3, 3))
    rec = encode_record(0x0102030405060708, f)
    assert rec[:8] == bytes([1, 2, 3, 4, 5, 6, 7, 8])
    assert rec[8:] == f
    # MAVLink 2 heartbeat: 10-byte header + 9-byte payload + 2 CRC
    assert frame_length(f) == 21 == len(f)


def test_round_trip_through_pymavlink(tmp_path):
    p = tmp_path / "vehicle-2.tlog"
    msgs = [mavlink2.MAVLink_heartbeat_message(13, 0, 128, 4 << 16, 4, 3),
            mavlink2.MAVLink_attitude_message(1500, 0.1, -0.2, 0.3, 0.0, 0.0, 0.0),
            mavlink2.MAVLink_named_value_float_message(1600, b"ERR_X", 0.25)]
    stamps = [TLOG_EPOCH_US + 1_000_000, TLOG_EPOCH_US + 1_500_000, TLOG_EPOCH_US + 1_600_000]
    with TlogWriter(p) as w:
        for k, (m, s) in enumerate(zip(msgs, stamps)):
            w.write(s, _frame(m, sysid=2), 5_000_000 + k)
    conn = mavutil.mavlink_connection(str(p))
    got = []
    while (m := conn.recv_match()) is not None:
        got.append(m)
    assert [m.get_type() for m in got] == ["HEARTBEAT", "ATTITUDE", "NAMED_VALUE_FLOAT"]
    assert [round(m._timestamp * 1e6) for m in got] == stamps
    assert got[1].time_boot_ms == 1500 and abs(got[1].pitch - (-0.2)) < 1e-7
    assert got[2].get_srcSystem() == 2
    assert read_wall_us(p) == [5_000_000, 5_000_001, 5_000_002]
    assert [s for s, _ in read_records(p)] == stamps


def test_partial_tail_is_ignored(tmp_path):
    p = tmp_path / "t.tlog"
    f = _frame(mavlink2.MAVLink_system_time_message(0, 7))
    data = encode_record(TLOG_EPOCH_US, f) * 3
    p.write_bytes(data + encode_record(TLOG_EPOCH_US, f)[:13])
    assert len(read_records(p)) == 3


def test_killed_writer_leaves_whole_records(tmp_path):
    p = tmp_path / "k.tlog"
    env = dict(os.environ, PYTHONPATH=str(HERE.parents[1]))
    proc = subprocess.Popen([sys.executable, str(HERE / "tlog_writer_proc.py"), str(p)],
                            stdout=subprocess.PIPE, text=True, env=env)
    try:
        for _ in range(40):        # at least 2000 records written, then kill mid-stream
            line = proc.stdout.readline()
            assert line.startswith("ready"), line
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait(timeout=10)
    records = read_records(p)
    assert len(records) >= 2000
    # every whole record is exactly what the writer wrote: stamps and time_boot_ms = 0, 1, 2, ...
    assert [s - TLOG_EPOCH_US for s, _ in records] == [k * 1000 for k in range(len(records))]
    conn = mavutil.mavlink_connection(str(p))
    n = 0
    while (m := conn.recv_match(type="SYSTEM_TIME")) is not None:
        assert m.time_boot_ms == n
        n += 1
    assert n == len(records)
    # the file holds those records and at most one partial one
    size = p.stat().st_size
    whole = sum(8 + len(f) for _, f in records)
    assert 0 <= size - whole < 8 + 10 + 12 + 2


def test_setup_signing_key_is_masked_and_frame_still_parses(tmp_path):
    key = bytes(range(1, 33))
    f = _frame(mavlink2.MAVLink_setup_signing_message(1, 1, key, 123456))
    assert key in f
    masked = mask_signing_key(f)
    assert key not in masked and len(masked) == len(f)
    out = mavlink2.MAVLink(None).parse_buffer(masked)
    assert out and out[0].get_type() == "SETUP_SIGNING"
    assert bytes(out[0].secret_key) == bytes(32) and out[0].initial_timestamp == 123456
    p = tmp_path / "s.tlog"
    with TlogWriter(p) as w:
        w.write(TLOG_EPOCH_US, f, 0)
    assert key not in p.read_bytes()
    other = _frame(mavlink2.MAVLink_heartbeat_message(13, 0, 0, 0, 3, 3))
    assert mask_signing_key(other) == other


def test_stamper_epoch_plus_latest_sim_time_and_monotonic():
    s = Stamper()
    hb = mavlink2.MAVLink_heartbeat_message(13, 0, 0, 0, 3, 3)
    assert s.stamp(hb) == TLOG_EPOCH_US                       # nothing timed yet
    assert s.stamp(mavlink2.MAVLink_attitude_message(2500, 0, 0, 0, 0, 0, 0)) == TLOG_EPOCH_US + 2_500_000
    assert s.stamp(hb) == TLOG_EPOCH_US + 2_500_000          # untimed -> latest seen
    assert s.stamp(mavlink2.MAVLink_attitude_message(2000, 0, 0, 0, 0, 0, 0)) == TLOG_EPOCH_US + 2_500_000
    hil = mavlink2.MAVLink_hil_actuator_controls_message(3_000_123, [0.0] * 16, 0, 1)
    assert s.stamp(hil) == TLOG_EPOCH_US + 3_000_123          # time_usec in us
    assert s.stamp(None) == TLOG_EPOCH_US + 3_000_123


def test_unix_time_usec_is_not_sim_time():
    m = mavlink2.MAVLink_system_time_message(1_767_225_600_000_000, 0)
    assert sim_time_us(m) == 0                                # time_boot_ms wins
    gps = mavlink2.MAVLink_gps_raw_int_message(1_767_225_600_000_000, 3, 0, 0, 0, 0, 0, 0, 0, 0)
    assert sim_time_us(gps) is None
