"""hexa-gcs report on a tlog written here with pymavlink-encoded frames of the documented
telemetry (GROUND_LINK.md): a known trajectory = reference + known error, an injected envelope
violation, event and neighbour counters, and a wall clock at half the sim rate (RTF 2)."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from contracts.ground.dialect import mavlink2 as M
from contracts.ground.mission_items import encode_plan
from contracts.mission import Mission
from contracts.mission_file import load_mission
from gcs import cli
from gcs.report import vehicle_report
from gcs.tlog import TLOG_EPOCH_US, TlogWriter
from gcs.tlog_load import load_vehicle_log

REPO = Path(__file__).resolve().parents[2]
SYSID = 2
T0_S = 2.0            # sim time of mission start
DT_S = 0.05           # 20 Hz position telemetry
VIOL = (5.0, 5.2)     # mission-time window where x is pushed 2 m above the reference


def _mission() -> Mission:
    m = load_mission(REPO / "missions" / "plans" / "paper_helix.yaml")
    return Mission(m.helix, m.envelope, ((0.0, 0.0, 0.0), (1.0, -2.0, 0.5)))


def _err(tm: float) -> tuple[float, float, float]:
    ex = 0.01 + (2.0 if VIOL[0] - 1e-9 <= tm <= VIOL[1] + 1e-9 else 0.0)
    return ex, 0.02 * math.sin(tm), -0.005


@pytest.fixture(scope="module")
def tlog(tmp_path_factory):
    d = tmp_path_factory.mktemp("rep")
    path = d / f"vehicle-{SYSID}.tlog"
    mav = M.MAVLink(None, srcSystem=SYSID, srcComponent=1)
    mission = _mission()
    off = mission.offsets_m[SYSID - 1]
    truth = {"e": [], "pos": [], "tm": []}

    with TlogWriter(path) as w:
        def put(msg, sim_us):
            w.write(TLOG_EPOCH_US + sim_us, bytes(msg.pack(mav)), 10**12 + sim_us // 2)

        put(M.MAVLink_heartbeat_message(13, 0, 0, 4 << 16 | 1 << 24, 3, 3), 0)
        items = encode_plan(mission)
        put(M.MAVLink_mission_count_message(255, 155, len(items), 0), 0)
        for it in items:
            put(it, 0)
        for k in range(0, 241):                              # sim 0 .. 12 s
            t = k * DT_S
            us = round(t * 1e6)
            ms = round(t * 1e3)
            tm = t - T0_S
            if tm >= 0:
                ref = mission.helix.position(tm)
                e = _err(tm)
                p = [ref[a] + off[a] + e[a] for a in range(3)]
                truth["e"].append(e)
                truth["pos"].append(p)
                truth["tm"].append(tm)
            else:
                p = [0.1, 0.4, 0.0]
            put(M.MAVLink_local_position_ned_message(ms, p[0], -p[1], -p[2], 0, 0, 0), us)
            put(M.MAVLink_attitude_message(ms, 0.01, -0.02, -0.5 * math.sin(0.5 * max(tm, 0)), 0, 0, 0), us)
            if k % 4 == 0:                                   # 5 Hz named values
                ticks = ms
                for name, v in (("T_MIS", max(tm, 0.0)), ("ERR_X", 0.011), ("ERR_Y", -0.02), ("ERR_Z", 0.0),
                                ("MRG_X", 0.9), ("MRG_Y", 0.8), ("MRG_Z", 0.95)):
                    put(M.MAVLink_named_value_float_message(ms, name.encode(), v), us)
                for name, v in (("EV_R", ticks // 100), ("EV_P", ticks // 200), ("EV_Y", ticks // 400),
                                ("TICKS", ticks), ("NB_TX", ticks // 2), ("NB_RX", ticks),
                                ("VIOL_X", 3), ("VIOL_Y", 0), ("VIOL_Z", 0)):
                    put(M.MAVLink_named_value_int_message(ms, name.encode(), v), us)
    return path, mission, {k: np.array(v) for k, v in truth.items()}


def test_tracking_errors_against_the_injected_truth(tlog):
    path, mission, truth = tlog
    r = vehicle_report(load_vehicle_log(path))
    assert r["sysid"] == SYSID and r["mission"] and r["plan_items"] == 1 + 1 + 6 + 4 + 2   # helix, timing, bounds, sines, offsets
    assert r["mission_start_sim_s"] == pytest.approx(T0_S, abs=1e-3)
    e = truth["e"]
    keep = truth["tm"] <= mission.helix.duration_s
    rms = np.sqrt(np.mean(e[keep] ** 2, axis=0))
    assert r["tracking"]["samples"] == int(keep.sum())
    # float32 positions on the wire: ~1e-7 relative of |p| <= 6 m
    assert r["tracking"]["rms_m"] == pytest.approx(rms.tolist(), abs=2e-5)
    assert r["tracking"]["max_abs_m"] == pytest.approx([2.01, 0.02, 0.005], abs=2e-5)
    # the telemetry's own ERR_* summary: constant 0.011 / -0.02 / 0
    assert r["tracking_telemetry"]["rms_m"] == pytest.approx([0.011, 0.02, 0.0], abs=1e-7)


def test_envelope_violations_and_margins(tlog):
    path, mission, truth = tlog
    r = vehicle_report(load_vehicle_log(path))
    tm = truth["tm"]
    n_viol = int(np.sum((tm >= VIOL[0] - 1e-9) & (tm <= VIOL[1] + 1e-9)))
    assert n_viol == 5
    assert r["envelope"]["violation_samples"] == [n_viol, 0, 0]
    assert r["envelope"]["first_violation_mission_s"][0] == pytest.approx(VIOL[0], abs=1e-3)
    assert r["envelope"]["first_violation_mission_s"][1:] == [None, None]
    assert r["envelope"]["min_margin"][0] < 0
    # y margin by hand: s1 = 0.02 sin(t); room above kb = upper - y_d, below ka = y_d - lower
    env_y = mission.envelope[1]
    best = math.inf
    for t in tm:
        yd = mission.helix.position(t)[1]
        s1 = 0.02 * math.sin(t)
        kb, ka = env_y.upper.value(t) - yd, yd - env_y.lower.value(t)
        best = min(best, (kb - s1) / kb, (ka + s1) / ka)
    assert r["envelope"]["min_margin"][1] == pytest.approx(best, abs=1e-4)
    assert r["envelope_telemetry"]["min_margin"] == pytest.approx([0.9, 0.8, 0.95], abs=1e-6)
    assert r["envelope_telemetry"]["violations"] == [3, 0, 0]


def test_events_neighbours_and_real_time_factor(tlog):
    path, _, _ = tlog
    r = vehicle_report(load_vehicle_log(path))
    ticks = 12000                                           # last 5 Hz sample at sim 12.0 s
    assert r["events"]["ticks"] == ticks
    assert r["events"]["per_channel"] == {"R": 120, "P": 60, "Y": 30}
    assert r["events"]["rate"] == pytest.approx({"R": 0.01, "P": 0.005, "Y": 0.0025})
    assert r["neighbours"]["tx_per_tick"] == pytest.approx(0.5)
    assert r["neighbours"]["rx_per_tick"] == pytest.approx(1.0)
    assert r["real_time_factor"] == pytest.approx(2.0, rel=1e-6)
    assert r["sim_span_s"] == pytest.approx(12.0)


def test_report_cli_writes_json_and_pngs(tlog, tmp_path, capsys):
    path, _, _ = tlog
    out = tmp_path / "r.json"
    assert cli.main(["report", str(path), "--json", str(out), "--plots", str(tmp_path / "plots")]) == 0
    text = capsys.readouterr().out
    assert "  2 " in text and "2.00" in text                 # sysid row, RTF
    data = json.loads(out.read_text())
    assert data[0]["envelope"]["violation_samples"] == [5, 0, 0]
    pngs = sorted(p.name for p in (tmp_path / "plots").iterdir())
    assert pngs == ["attitudes.png", "envelope_margin.png", "events.png", "helix_3d.png", "tracking_axes.png",
                    "tracking_errors.png"]
    for p in (tmp_path / "plots").iterdir():
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 5000


def test_the_printed_table_says_its_columns_in_words_and_none_where_nothing_came(tlog):
    import copy

    from gcs.report import format_report
    path, _, _ = tlog
    r = vehicle_report(load_vehicle_log(path))
    leader = copy.deepcopy(r)
    leader["sysid"], leader["neighbours"]["rx"], leader["neighbours"]["rx_per_tick"] = 1, 0.0, 0.0
    lines = format_report([leader, r]).splitlines()
    assert "RMS tracking error [m]" in lines[0] and "actuator events/tick" in lines[0] and "neighbour msgs/tick" in lines[0]
    assert ["north", "west", "up"] == lines[1].split()[2:5] and lines[1].split()[-2:] == ["sent", "received"]
    row1, row2 = (next(line for line in lines if line.split()[:1] == [str(s)]) for s in (1, 2))
    assert row1.split()[-2:] == ["0.500", "none"]              # no message received: not a rate of 0.000
    assert row2.split()[-2:] == ["0.500", "1.000"]
    assert any("without in-neighbours" in line for line in lines[-2:])
    assert "ev/tick" not in "\n".join(lines) and "nb tx" not in "\n".join(lines)


def test_report_of_a_log_without_plan(tmp_path):
    p = tmp_path / "vehicle-1.tlog"
    mav = M.MAVLink(None, srcSystem=1, srcComponent=1)
    with TlogWriter(p) as w:
        w.write(TLOG_EPOCH_US, bytes(M.MAVLink_heartbeat_message(13, 0, 0, 0, 3, 3).pack(mav)), 0)
    r = vehicle_report(load_vehicle_log(p))
    assert r["note"] == "no plan in the log" and "tracking" not in r and r["real_time_factor"] is None


def test_report_missing_file_is_a_user_error(tmp_path, capsys):
    assert cli.main(["report", str(tmp_path / "nope.tlog")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "nope.tlog: no such log file" in err
