"""The main job end to end through real processes, real MAVLink and real Zenoh:
`hexa-fleet up`, `hexa-gcs log`, `upload`, `arm`, `start`, `wait`, `disarm`, `hexa-fleet down`,
`hexa-gcs report` from the .tlog files alone — on free ports, with a short helix so the test
stays affordable. Also: an independent MAVLink client on the API port sees position and mission
progress while the fleet flies, and a SIGKILLed autopilot ends the flight with a one-line
reason and no process left behind."""
from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest
import yaml

from fleet_harness import descendants as _descendants  # noqa: E402
from fleet_harness import bin_path as _bin, make_fleet, pid_alive as _pid_alive, run as _run, up  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
N = 4


def _make_fleet(tmp_path, scenario: str, mission_file: str, helix_s: float):
    return make_fleet(tmp_path, scenario, mission_file, helix_s, N)


@pytest.fixture
def fleet(tmp_path):
    """The paper's decoupled fleet, a 2 s helix; always brought down."""
    f = _make_fleet(tmp_path, "paper_scenario.yaml", "paper_helix.yaml", 2.0)
    yield f
    _run(_bin("hexa-fleet"), "down", str(f["run"]), check=False)


@pytest.fixture
def rigid_fleet(tmp_path):
    """Four rigid six-rotors resting on the ground, the paper's helix (3 s) about their offsets."""
    f = _make_fleet(tmp_path, "fleet_flight.yaml", "paper_helix_fleet.yaml", 3.0)
    yield f
    _run(_bin("hexa-fleet"), "down", str(f["run"]), check=False)


def _up(f) -> int:
    return up(f)


def test_main_job_flies_and_reports_from_tlogs_alone(fleet):
    f = fleet
    launcher = _up(f)
    # router, simulator, N autopilots and nothing else, once the fork server that forked the
    # autopilots has gone (it exits after the last fork; on a loaded machine that can trail `up`)
    deadline = time.monotonic() + 15.0
    while len(children := _descendants(launcher)) != N + 2 and time.monotonic() < deadline:
        time.sleep(0.1)
    assert len(children) == N + 2, [Path(f"/proc/{c}/cmdline").read_bytes()[:120] for c in children
                                     if Path(f"/proc/{c}").exists()]
    logger = subprocess.Popen([_bin("hexa-gcs"), "log", "--out", str(f["tlog"]), "--listen-port", str(f["listen"])],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=REPO)
    os.environ["MAVLINK20"] = "1"
    from pymavlink import mavutil
    observer = mavutil.mavlink_connection(f"udpin:127.0.0.1:{f['api_remote']}", source_system=200)
    try:
        gcs = [_bin("hexa-gcs"), *f["gcs_args"]]
        _run(*gcs, "upload", f["mission"])
        _run(*gcs, "arm")
        _run(*gcs, "start")
        # an independent client on vehicle 1's API link sees position and mission progress
        seen = set()
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and not {"LOCAL_POSITION_NED", "MISSION_CURRENT", "GLOBAL_POSITION_INT"} <= seen:
            m = observer.recv_match(blocking=True, timeout=1)
            if m is not None and m.get_srcSystem() == 1:
                seen.add(m.get_type())
        assert {"LOCAL_POSITION_NED", "MISSION_CURRENT", "GLOBAL_POSITION_INT"} <= seen
        w = _run(*gcs, "wait", "--max", "120", timeout=150)
        assert "mission complete on vehicles 1, 2, 3, 4" in w.stdout
        _run(*gcs, "disarm")
    finally:
        observer.close()
        logger.send_signal(signal.SIGTERM)
        logger.wait(15)
    down = _run(_bin("hexa-fleet"), "down", str(f["run"]))
    assert "fleet stopped" in down.stdout
    assert not _pid_alive(launcher) and not any(_pid_alive(p) for p in children)
    tlogs = sorted(f["tlog"].glob("vehicle-*.tlog"))
    assert [p.name for p in tlogs] == [f"vehicle-{s}.tlog" for s in range(1, N + 1)]
    # the tlog reads back with pymavlink, and holds the plan the logger downloaded
    log = mavutil.mavlink_connection(str(tlogs[0]))
    kinds = set()
    while (m := log.recv_match()) is not None:
        kinds.add(m.get_type())
    assert {"HEARTBEAT", "LOCAL_POSITION_NED", "MISSION_ITEM_INT", "NAMED_VALUE_INT"} <= kinds
    out = f["dir"] / "report.json"
    _run(_bin("hexa-gcs"), "report", *map(str, tlogs), "--json", str(out))
    rep = json.loads(out.read_text())
    vehicles = rep["vehicles"] if isinstance(rep, dict) and "vehicles" in rep else rep
    assert len(vehicles) == N
    for v in vehicles:
        # the vehicle's own per-sample count (VIOL_*) and the check of the logged positions
        assert v["envelope_telemetry"]["violations"] == [0, 0, 0], v["envelope_telemetry"]
        assert v["envelope"]["violation_samples"] == [0, 0, 0], v["envelope"]
        assert v["tracking"]["samples"] > 20 and max(v["tracking"]["rms_m"]) < 0.05
        assert v["events"]["ticks"] >= 2000


def test_rigid_fleet_takes_off_flies_the_helix_lands_and_disarms(rigid_fleet):
    f = rigid_fleet
    launcher = _up(f)
    logger = subprocess.Popen([_bin("hexa-gcs"), "log", "--out", str(f["tlog"]), "--listen-port", str(f["listen"])],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=REPO)
    try:
        gcs = [_bin("hexa-gcs"), *f["gcs_args"]]
        _run(*gcs, "upload", f["mission"])
        _run(*gcs, "arm")
        _run(*gcs, "start")
        _run(*gcs, "wait", "--max", "240", timeout=300)
        st = _run(*gcs, "status", "--once")
        assert st.stdout.count("READY") == N and " yes " not in st.stdout.lower(), st.stdout  # landed, disarmed
    finally:
        logger.send_signal(signal.SIGTERM)
        logger.wait(15)
    _run(_bin("hexa-fleet"), "down", str(f["run"]))
    assert not _pid_alive(launcher)
    for s in range(1, N + 1):
        text = (f["run"] / f"autopilot-{s}.log").read_text()
        assert "taking off" in text or "mission started" in text
        assert "landed at" in text and "disarmed" in text, text
    out = f["dir"] / "report.json"
    _run(_bin("hexa-gcs"), "report", *map(str, sorted(f["tlog"].glob("vehicle-*.tlog"))), "--json", str(out))
    rep = json.loads(out.read_text())
    vehicles = rep["vehicles"] if isinstance(rep, dict) else rep
    assert len(vehicles) == N
    for v in vehicles:
        assert v["envelope_telemetry"]["violations"] == [0, 0, 0], v["envelope_telemetry"]
        assert v["envelope"]["violation_samples"] == [0, 0, 0], v["envelope"]
    check_telemetry(f, vehicles)


def check_telemetry(f, vehicles) -> None:
    """A map-based ground station's view: at rest and in flight every position-bearing
    message agrees with every other (the report's check), home is where each vehicle armed, the
    vehicle at rest is where the scenario put it on the ground plane z = 0 (within the noise
    model: on the raw feed the GPS receiver's 1-sigma, white plus drift), and the messages arrive
    at their documented rates."""
    from contracts.sensor_models import parse_sensors
    from gcs.tlog_load import load_vehicle_log
    scen = yaml.safe_load(Path(f["scenario"]).read_text())
    if scen.get("sensors", {}).get("feed") == "raw":
        gps = parse_sensors("sensors", scen["sensors"]).gps
        std, satellites = math.hypot(gps.horizontal_std_m, gps.horizontal_drift_std_m), gps.satellites
    else:
        std, satellites = scen["noise"]["position_std_m"], 20
    for v in vehicles:
        tc = v["telemetry_consistency"]
        assert tc["ok"], (v["sysid"], tc)
        for key in ("global_position", "gps_raw"):
            assert tc[key]["horizontal_m"]["n"] >= 10 and tc[key]["altitude_m"]["n"] >= 10   # same-stamp pairs
        assert tc["attitude"]["n"] >= 10 and tc["altitude"]["n"] >= 10
        assert tc["home_changes"]["ok"] and tc["home_changes"]["homes"] <= 2   # first state, then arming
        for name, r in tc["rates_hz"].items():
            if name in ("MISSION_CURRENT", "HOME_POSITION", "FENCE_STATUS") or r["default"] > 10.0:
                continue   # also on change / only with a fence; 20 Hz streams share the link thread
            # HEARTBEAT also goes out at once on every arming and mode change (GROUND_LINK.md): a
            # short flight's handful of changes adds a few tenths of a hertz on top of the 1 Hz stream
            top = 2.0 if name == "HEARTBEAT" else 1.3
            assert 0.6 * r["default"] <= r["measured"] <= top * r["default"], (v["sysid"], name, r)
        log = load_vehicle_log(v["file"])
        spawn = scen["vehicles"][v["sysid"] - 1]["position_m"]
        local = log.raw["LOCAL_POSITION_NED"]
        armed_at = min((t for t, m in log.raw["HEARTBEAT"] if m.base_mode & 128), default=0.0)
        rest = [m for t, m in local if t < armed_at]            # disarmed, resting (the log may start later)
        for m in rest:
            assert abs(m.x - spawn[0]) < 5 * std and abs(-m.y - spawn[1]) < 5 * std and abs(m.z) < 5 * std
        home = log.raw["HOME_POSITION"][-1][1]
        assert abs(home.x - spawn[0]) < 5 * std and abs(-home.y - spawn[1]) < 5 * std and abs(home.z) < 5 * std
        assert tc["battery"]["ok"], tc["battery"]                   # BATTERY_STATUS = SYS_STATUS's fields
        b = v["battery"]                                            # the default 5000 mAh pack, a short flight
        assert b["remaining_start_pct"] == 100 and 90 <= b["remaining_end_pct"] < 100 and b["consumed_mah"] > 20
        assert 14.0 < b["min_voltage_v"] < 16.8 and 10.0 < b["max_current_a"] < 60.0
        fix = log.raw["GPS_RAW_INT"][-1][1]
        # RTK fixed below 5 cm; h_acc the 1-sigma to the centimetre of the receiver's eph
        assert fix.fix_type == 6 and abs(fix.h_acc - std * 1000) < 10 and fix.satellites_visible == satellites


def test_killed_autopilot_ends_the_flight_with_a_reason_and_no_orphans(fleet):
    f = fleet
    launcher = _up(f)
    children = _descendants(launcher)
    gcs = [_bin("hexa-gcs"), *f["gcs_args"]]
    long_mission = yaml.safe_load(Path(f["mission"]).read_text())
    long_mission["helix"]["duration_s"] = 30.0
    Path(f["mission"]).write_text(yaml.safe_dump(long_mission))
    _run(*gcs, "upload", f["mission"])
    _run(*gcs, "arm")
    _run(*gcs, "start")
    victim = next(p for p in children if "--instance" in Path(f"/proc/{p}/cmdline").read_text().replace("\0", " ")
                  and " --instance 2 " in Path(f"/proc/{p}/cmdline").read_text().replace("\0", " ") + " ")
    os.kill(victim, signal.SIGKILL)
    t0 = time.monotonic()
    w = _run(*gcs, "wait", "--max", "60", timeout=90, check=False)
    # one line with the reason: vehicles heard and then silent for 3 s, or, when the launcher has
    # already stopped the fleet before this wait heard anyone, nothing answering at all (1.5 s)
    assert w.returncode == 1 and w.stderr.strip().count("\n") == 0, w.stderr
    assert "no telemetry for 3 s" in w.stderr or "no vehicle answered on udp:" in w.stderr, w.stderr
    assert time.monotonic() - t0 < 15
    # the launcher named the dead autopilot, stopped everything and exited
    deadline = time.monotonic() + 15
    while time.monotonic() < deadline and (_pid_alive(launcher) or any(_pid_alive(p) for p in children)):
        time.sleep(0.1)
    assert not _pid_alive(launcher) and not any(_pid_alive(p) for p in children)
    text = (f["run"] / "launcher.log").read_text()
    assert "autopilot sysid 3" in text and "killed by SIGKILL" in text
