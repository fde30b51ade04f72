"""hexa-gcs over real UDP against a real vehicle (hexa-sim + hexa-autopilot --ground processes):
upload/download identity, every validation error path with the previous plan kept, a seeded
lossy proxy, parameters, arming refused without a mission, and `hexa-gcs log` tlogs."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import time

import numpy as np
import pytest

os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402

from gcs import cli  # noqa: E402
from gcs.link import GcsLink  # noqa: E402
from gcs.plan_file import item_to_dict, items_to_json, load_plan  # noqa: E402
from gcs.tlog import TLOG_EPOCH_US, read_records  # noqa: E402
from gcs_harness import PY, REPO, LossyProxy, start_vehicle, stop_vehicle, wait_for  # noqa: E402

HELIX = REPO / "missions" / "plans" / "paper_helix.yaml"


@pytest.fixture(scope="module")
def vehicle(tmp_path_factory):
    d = tmp_path_factory.mktemp("veh")
    v = start_vehicle(d)
    try:
        link = GcsLink([1], gcs_port_base=v.gcs_port)
        heard = []

        def up() -> bool:
            link.heartbeat(time.monotonic())
            heard.extend(m for m in link.recv(0.1) if m.get_type() == "NAMED_VALUE_FLOAT")
            assert all(p.poll() is None for p in v.procs), (d / "autopilot.log").read_text()
            return bool(heard)

        wait_for(up, 60, "vehicle telemetry")
        link.close()
        yield v
    finally:
        stop_vehicle(v)


def gcs(v, *args, port=None) -> list[str]:
    return ["--gcs-port-base", str(port or v.gcs_port), *args]


def run_cli(capsys, argv) -> tuple[int, str, str]:
    code = cli.main(argv)
    out = capsys.readouterr()
    return code, out.out, out.err


def download_items(v, capsys) -> list[dict]:
    code, out, err = run_cli(capsys, gcs(v, "download"))
    assert code == 0, err
    return json.loads(out)["items"]


def _as_dicts(items):
    """Items as JSON dicts with float fields rounded to float32, as they travel on the wire."""
    out = json.loads(items_to_json(items))["items"]
    for d in out:
        for k in ("param1", "param2", "param3", "param4", "z"):
            if d[k] is not None:
                d[k] = float(np.float32(d[k]))
    return out


def test_arming_refused_without_a_mission(vehicle, capsys):
    assert run_cli(capsys, gcs(vehicle, "clear"))[0] == 0
    code, out, err = run_cli(capsys, gcs(vehicle, "arm"))
    assert code == 1
    assert err.count("\n") == 1, err
    assert "vehicle 1: arm rejected MAV_RESULT_DENIED: Arming denied: no mission" in err


def test_upload_download_round_trip_is_identical(vehicle, capsys, tmp_path):
    code, out, err = run_cli(capsys, gcs(vehicle, "upload", str(HELIX)))
    assert code == 0, err
    assert "16 items" in out
    assert download_items(vehicle, capsys) == _as_dicts(load_plan(HELIX))
    # and the YAML download reloads to the same items
    assert run_cli(capsys, gcs(vehicle, "download", "--out", str(tmp_path / "d.yaml")))[0] == 0
    assert _as_dicts(load_plan(tmp_path / "d.yaml")) == _as_dicts(load_plan(HELIX))


def _bad_plans():
    good = _as_dicts(load_plan(HELIX))
    cases = {}

    def case(name, result, edit):
        items = json.loads(json.dumps(good))
        items = edit(items) or items
        cases[name] = (result, items)

    case("unsupported", "MAV_MISSION_UNSUPPORTED", lambda it: it[2].update(command=31014))
    case("frame", "MAV_MISSION_UNSUPPORTED_FRAME", lambda it: it[2].update(frame=0))
    case("nan_radius", "MAV_MISSION_INVALID_PARAM1", lambda it: it[0].update(param1=None))
    case("no_timing", "MAV_MISSION_INVALID",
         lambda it: [dict(x, seq=k) for k, x in enumerate(it[:1] + it[2:])])
    case("sine_count", "MAV_MISSION_INVALID_PARAM5_X", lambda it: it[2].update(x=65))
    case("duration", "MAV_MISSION_INVALID_PARAM3", lambda it: it[1].update(param3=0.0))
    # the client numbers items by position, so the sequence error is a sine moved off its bound
    case("sine_order", "MAV_MISSION_INVALID_SEQUENCE", lambda it: it[:3] + [it[4], it[3]] + it[5:])
    return cases


@pytest.mark.parametrize("name", list(_bad_plans()))
def test_validation_errors_answer_the_right_code_and_keep_the_plan(vehicle, capsys, tmp_path, name):
    result, items = _bad_plans()[name]
    assert run_cli(capsys, gcs(vehicle, "upload", str(HELIX)))[0] == 0
    p = tmp_path / f"{name}.json"
    p.write_text(json.dumps({"mission_type": 0, "items": items}))
    code, out, err = run_cli(capsys, gcs(vehicle, "upload", str(p)))
    assert code == 1
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"hexa-gcs: vehicle 1: upload rejected {result}: "), err
    assert len(lines[0]) > len(f"hexa-gcs: vehicle 1: upload rejected {result}: ") + 5   # a STATUSTEXT reason
    assert download_items(vehicle, capsys) == _as_dicts(load_plan(HELIX))


def test_rejection_is_one_line_without_traceback_as_a_process(vehicle, tmp_path):
    result, items = _bad_plans()["nan_radius"]
    p = tmp_path / "bad.json"
    p.write_text(json.dumps({"items": items}))
    r = subprocess.run([PY, "-m", "gcs.cli", *gcs(vehicle, "upload", str(p))], cwd=REPO, capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 1 and "Traceback" not in r.stderr
    assert r.stderr.strip().splitlines() == [r.stderr.strip()]
    assert "MAV_MISSION_INVALID_PARAM1" in r.stderr and "param1 is not finite" in r.stderr


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_upload_through_a_lossy_proxy_completes_identically_or_fails_cleanly(vehicle, capsys, seed):
    assert run_cli(capsys, gcs(vehicle, "clear"))[0] == 0
    proxy = LossyProxy(vehicle.gcs_port, np.random.default_rng(seed), p_drop=0.15, p_dup=0.1, p_hold=0.1)
    try:
        code, out, err = run_cli(capsys, gcs(vehicle, "upload", str(HELIX), port=proxy.port))
    finally:
        proxy.close()
    assert proxy.stats["dropped"] > 0 and proxy.stats["duplicated"] > 0 and proxy.stats["held"] > 0
    got = download_items(vehicle, capsys)
    if code == 0:
        assert got == _as_dicts(load_plan(HELIX))
    else:
        assert code == 1 and err.count("\n") == 1 and "vehicle 1: upload" in err, err
        assert got == []                   # atomic: the cleared plan stays cleared


def test_params_set_get_and_rejected_set(vehicle, capsys):
    code, out, err = run_cli(capsys, gcs(vehicle, "params", "list"))
    assert code == 0, err
    rows = [line.split("\t") for line in out.strip().splitlines()]
    assert len(rows) > 50 and all(r[0] == "1" for r in rows)
    name, old = rows[0][1], float(rows[0][2])
    new = float(np.float32(old * 1.5 + 0.25))
    assert run_cli(capsys, gcs(vehicle, "params", "set", name, repr(new)))[0] == 0
    code, out, _ = run_cli(capsys, gcs(vehicle, "params", "get", name))
    assert code == 0 and float(out.split("\t")[2]) == pytest.approx(new, rel=1e-7)
    code, out, err = run_cli(capsys, gcs(vehicle, "params", "set", name, "1e30"))
    assert code == 1 and "rejected REJECTED" in err and "outside" in err and name in err
    code, out, _ = run_cli(capsys, gcs(vehicle, "params", "get", name))
    assert float(out.split("\t")[2]) == pytest.approx(new, rel=1e-7)          # kept
    assert run_cli(capsys, gcs(vehicle, "params", "set", name, repr(old)))[0] == 0


def test_an_unknown_parameter_name_suggests_the_vehicle_s_nearest(vehicle, capsys):
    code, out, err = run_cli(capsys, gcs(vehicle, "params", "get", "TRIG_LAMDA"))
    assert code == 1 and out == "", err
    assert err.count("\n") == 1 and err.startswith(
        "hexa-gcs: params get TRIG_LAMDA: vehicle 1: no parameter TRIG_LAMDA (did you mean TRIG_LAMBDA"), err
    code, out, err = run_cli(capsys, gcs(vehicle, "params", "set", "trig_lambda", "0.5"))
    assert code == 1 and err.count("\n") == 1 and "no parameter trig_lambda (did you mean TRIG_LAMBDA?)" in err, err


def test_status_once_shows_the_vehicle(vehicle, capsys):
    code, out, err = run_cli(capsys, gcs(vehicle, "status", "--once"))
    assert code == 0, err
    row = out.strip().splitlines()[1].split()
    assert row[0] == "1" and row[1] == "READY" and row[2] == "no"


def test_log_writes_a_tlog_with_the_plan_while_an_upload_runs(vehicle, capsys, tmp_path):
    assert run_cli(capsys, gcs(vehicle, "clear"))[0] == 0
    out_dir = tmp_path / "logs"
    log = subprocess.Popen([PY, "-m", "gcs.cli", "log", "--out", str(out_dir), "--listen-port",
                            str(vehicle.telemetry_port)], cwd=REPO, stderr=subprocess.PIPE, text=True)
    try:
        tl = out_dir / "vehicle-1.tlog"
        wait_for(lambda: tl.exists() and tl.stat().st_size > 2000, 30, "tlog growing")
        code, _, err = run_cli(capsys, gcs(vehicle, "upload", str(HELIX)))     # concurrently with the logger
        assert code == 0, err
        # MISSION_CURRENT (1 Hz) shows the new total; the logger downloads the plan into its tlog
        n_items = len(load_plan(HELIX))

        def plan_logged() -> bool:
            parser = mavutil.mavlink.MAVLink(None)
            seqs = set()
            for _, raw in read_records(tl):
                if int.from_bytes(raw[7:10], "little") == mavutil.mavlink.MAVLINK_MSG_ID_MISSION_ITEM_INT:
                    seqs.update(m.seq for m in parser.parse_buffer(raw) or [] if m.mission_type == 0)
            return seqs == set(range(n_items))
        wait_for(plan_logged, 30, f"the logger's download of the {n_items}-item plan in its tlog")
    finally:
        log.send_signal(signal.SIGTERM)
        _, stderr = log.communicate(timeout=10)
    assert log.returncode == 0, stderr
    assert "vehicle 1:" in stderr and "records" in stderr
    conn = mavutil.mavlink_connection(str(tl))
    kinds, items, stamps = {}, {}, []
    while (m := conn.recv_match()) is not None:
        kinds[m.get_type()] = kinds.get(m.get_type(), 0) + 1
        stamps.append(m._timestamp)
        if m.get_type() == "MISSION_ITEM_INT":
            items[m.seq] = item_to_dict(m)
    for k in ("HEARTBEAT", "ATTITUDE", "LOCAL_POSITION_NED", "NAMED_VALUE_FLOAT", "MISSION_COUNT"):
        assert kinds.get(k, 0) > 0, kinds
    assert [items[k] for k in sorted(items)] == _as_dicts(load_plan(HELIX))
    recs = read_records(tl)
    assert len(recs) == sum(kinds.values())
    s = [st for st, _ in recs]
    assert all(b >= a for a, b in zip(s, s[1:])) and s[0] >= TLOG_EPOCH_US and s[-1] > s[0]
    assert abs(stamps[-1] - s[-1] / 1e6) < 1e-6
    assert (out_dir / "vehicle-1.tlog.wall").stat().st_size == 8 * len(recs)
