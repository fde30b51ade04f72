"""Several flights in one `hexa-gcs log`: one real vehicle (hexa-sim as fast as it goes +
hexa-autopilot --ground, the rigid six-rotor of the main job taking off from the ground and
landing), upload / arm / start / wait again at once after every landing, so the vehicle is
disarmed for less than a second of wall time between flights. `hexa-gcs report` on that log must
pass its telemetry consistency with one home per arming (plus the resting one) and every arming
counted; the truth for the armings is the test's own commands and the autopilot's own log."""
from __future__ import annotations

import json
import signal
import subprocess
import time

import yaml

from contracts.ground.dialect import mavlink2 as M
from gcs import cli
from gcs.link import GcsLink
from gcs.tlog import read_records, read_wall_us
from gcs_harness import PY, REPO, start_vehicle, stop_vehicle, wait_for

FLIGHTS = 2
HELIX_S = 1.0        # the shortest helix: take-off, 1 s of helix, landing
OFFSET_UP_M = 1.0    # the helix starts 1 m above where the vehicle rests (the take-off goes to 0.25 m)


def _logged(tl, msg_id: int, wall_s: float = 0.0) -> list:
    """The vehicle's messages of ``msg_id`` the logger wrote at or after wall time ``wall_s`` [s, epoch]."""
    if not tl.exists():
        return []
    recs, wall = read_records(tl), read_wall_us(tl)
    parser = M.MAVLink(None)
    out = []
    for (_, raw), w in zip(recs, wall):
        if w / 1e6 >= wall_s and int.from_bytes(raw[7:10], "little") == msg_id:   # MAVLink 2 header
            out += [m for m in parser.parse_buffer(raw) or [] if m.get_srcSystem() == 1]
    return out


def test_back_to_back_flights_log_every_arming_and_pass_the_report(tmp_path, capsys):
    mission = yaml.safe_load((REPO / "missions" / "plans" / "paper_helix_fleet.yaml").read_text())
    mission["helix"]["duration_s"] = HELIX_S
    mission["offsets_m"] = [[0.0, 0.0, OFFSET_UP_M]] * len(mission["offsets_m"])
    plan = tmp_path / "mission.yaml"
    plan.write_text(yaml.safe_dump(mission))
    # On the state feed. Gap of the raw feed here: the test arms as soon as the resting home is
    # logged, and on the raw feed that arm can come before the estimator reports its attitude
    # (TEMPORARILY_REJECTED "estimator not ready: no attitude estimate"); the test arms once.
    v = start_vehicle(tmp_path, "fleet_flight.yaml", "paper_helix_fleet.yaml", sim_speed=None, state_feed=True)
    out_dir = tmp_path / "logs"
    tl = out_dir / "vehicle-1.tlog"
    logger = None
    try:
        link = GcsLink([1], gcs_port_base=v.gcs_port)
        try:
            def telemetry() -> bool:
                link.heartbeat(time.monotonic())
                assert all(p.poll() is None for p in v.procs), (tmp_path / "autopilot.log").read_text()
                return any(m.get_type() == "NAMED_VALUE_FLOAT" for m in link.recv(0.1))
            wait_for(telemetry, 60, "vehicle telemetry")
        finally:
            link.close()
        logger = subprocess.Popen([PY, "-m", "gcs.cli", "log", "--out", str(out_dir), "--listen-port",
                                   str(v.telemetry_port)], cwd=REPO, stderr=subprocess.PIPE, text=True)
        # the resting home is in the log before the first arming moves it (HOME_POSITION: 0.5 Hz)
        wait_for(lambda: bool(_logged(tl, M.MAVLINK_MSG_ID_HOME_POSITION)), 30, "a logged HOME_POSITION")
        gcs = ["--gcs-port-base", str(v.gcs_port)]
        gaps = []
        landed_at = None
        for _ in range(FLIGHTS):
            for args in (("upload", str(plan)), ("arm",)):
                assert cli.main([*gcs, *args]) == 0, capsys.readouterr().err
            if landed_at is not None:
                gaps.append(time.monotonic() - landed_at)
            assert cli.main([*gcs, "start"]) == 0, capsys.readouterr().err
            assert cli.main([*gcs, "wait", "--max", "60"]) == 0, capsys.readouterr().err
            landed_at = time.monotonic()
        done_wall = time.time()
        # the last landing's disarmed state reaches the log (1 Hz at the latest)
        wait_for(lambda: any(not hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
                             for hb in _logged(tl, M.MAVLINK_MSG_ID_HEARTBEAT, done_wall)),
                 10, "a disarmed HEARTBEAT in the log after the last landing")
    finally:
        if logger is not None:
            logger.send_signal(signal.SIGTERM)
            try:
                logger.communicate(timeout=10)
            except subprocess.TimeoutExpired:
                logger.kill()
                logger.communicate()
        stop_vehicle(v)
    assert logger.returncode == 0
    # the case under test: re-armed within a second of wall time after each landing
    assert len(gaps) == FLIGHTS - 1 and max(gaps) < 1.0, f"disarmed gaps {gaps} s: not all below a second"
    text = (tmp_path / "autopilot.log").read_text()
    assert text.count(": armed\n") == FLIGHTS and text.count(": disarmed\n") == FLIGHTS, text   # "landed at ...: disarmed"
    capsys.readouterr()
    js = tmp_path / "report.json"
    assert cli.main(["report", str(tl), "--json", str(js)]) == 0
    printed = capsys.readouterr().out
    assert "telemetry consistency FAILED" not in printed, printed
    rep = json.loads(js.read_text())
    tc = (rep["vehicles"] if isinstance(rep, dict) else rep)[0]["telemetry_consistency"]
    assert tc["home_changes"] == {"homes": FLIGHTS + 1, "armings": FLIGHTS, "ok": True}, tc["home_changes"]
    assert tc["ok"], tc
