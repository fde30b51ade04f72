"""One real vehicle on the raw feed (hexa-sim sending HIL_SENSOR / HIL_GPS, hexa-autopilot --ground
flying on its own estimator), talked to over UDP with pymavlink (GROUND_LINK.md "Telemetry",
"Commands"): an arm command before the navigator aligned is refused TEMPORARILY_REJECTED with
"estimator not ready: not aligned ..." and accepted once the estimate is valid; ESTIMATOR_STATUS
arrives with POS_HORIZ_ABS (at a rate set by SET_MESSAGE_INTERVAL, and by REQUEST_MESSAGE);
GPS_RAW_INT, the sensor, lies within its own stated accuracy of LOCAL_POSITION_NED, the estimate.

The autopilot starts first (its ground link answers before the simulator runs: arming is refused
for want of state), then the simulator at 0.25x real time, so the 120 ms of sim time to the first
GPS fix last at least 0.48 s of wall time: the refusals before alignment are caught by polling."""
from __future__ import annotations

import math
import socket
import sys
import time
from pathlib import Path

import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from gcs_harness import PY, REPO, Vehicle, _spawn, free_port, stop_vehicle, wait_for  # noqa: E402

from contracts.ground.dialect import mavlink2 as M  # noqa: E402
from contracts.ground.mission_items import Item  # noqa: E402
from gcs.command_client import CommandClient  # noqa: E402
from gcs.link import GcsLink, Session, drive  # noqa: E402
from gcs.mission_client import MissionClient  # noqa: E402

LAT0, LON0, ALT0 = 47.397742, 8.545594, 488.0     # the ground link's and the simulator's default home
R = 6378137.0


def _scenario(tmp: Path) -> Path:
    d = yaml.safe_load((REPO / "missions" / "scenarios" / "fleet_flight.yaml").read_text())
    d["mission"] = str(REPO / "missions" / "plans" / "paper_helix_fleet.yaml")
    d["graph"] = {"leader_gains": [1], "adjacency": [[0]]}
    d["vehicles"] = d["vehicles"][:1]
    assert d["sensors"]["feed"] == "raw"   # the main job's fleet flies on raw sensors
    p = tmp / "raw.yaml"
    p.write_text(yaml.safe_dump(d, sort_keys=False))
    return p


def _command(link: GcsLink, command: int, *params: float, limit_s: float = 5.0):
    c = CommandClient(1)
    done = drive(link, [Session(1, c, lambda now: c.start(command, params, now))], limit_s=limit_s)
    assert 1 in done, f"no answer to command {command}"
    return done[1]


def test_raw_feed_arming_estimator_status_and_gps_raw(tmp_path):
    scen = _scenario(tmp_path)
    lock = free_port(socket.SOCK_STREAM)
    g, tel, api, api_rem = free_port(), free_port(), free_port(), free_port()
    ap, f_ap = _spawn([PY, "-m", "autopilot.cli", "--instance", "0", "--scenario", str(scen), "--base-port",
                       str(lock), "--ground", "--gcs-port", str(g), "--gcs-remote-port", str(tel), "--api-port",
                       str(api), "--api-remote-port", str(api_rem)], tmp_path / "autopilot.log")
    v = Vehicle(g, tel, api, api_rem, [ap], [f_ap])
    link = GcsLink([1], gcs_port_base=g)
    try:
        wait_for(lambda: any(m.get_type() == "HEARTBEAT" for m in (link.heartbeat(time.monotonic()) or
                                                                   link.recv(0.2))), 30.0, "the ground link")
        takeoff = Item(1, 1, 0, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_TAKEOFF, 0, 1, 0.0, 0.0, 0.0,
                       math.nan, round(LAT0 * 1e7), round((LON0 + math.degrees(-0.5 / (R * math.cos(
                           math.radians(LAT0))))) * 1e7), 2.0, 0)
        mc = MissionClient(1)
        up = drive(link, [Session(1, mc, lambda now: mc.start_upload([takeoff], now))], limit_s=10.0)
        assert up[1].ok, up[1]
        first = _command(link, M.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)
        assert (first.result_name, first.reason) == ("MAV_RESULT_DENIED", "Arming denied: no state from the "
                                                                          "simulator yet")
        sim, f_sim = _spawn([PY, "-m", "simulator.cli", "--scenario", str(scen), "--base-port", str(lock),
                             "--forever", "--speed", "0.25"], tmp_path / "sim.log")
        v.procs.append(sim)
        v.logs.append(f_sim)
        answers = []
        t_end = time.monotonic() + 120.0   # a cold numba cache compiles the estimator at the first step: ~1 min
        while time.monotonic() < t_end:
            r = _command(link, M.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)
            answers.append((r.result_name, r.reason))
            if r.ok:
                break
            time.sleep(0.02)
        assert answers[-1][0] == "MAV_RESULT_ACCEPTED", answers[-6:]
        refusals = set(answers[:-1])
        not_aligned = ("MAV_RESULT_TEMPORARILY_REJECTED", "Arming denied: estimator not ready: not aligned (it "
                                                          "aligns at the first GPS fix, at rest)")
        assert not_aligned in refusals, answers
        for result, reason in refusals:   # before the first tick; then the estimator's reasons only
            assert (result, reason) == (first.result_name, first.reason) or (result == "MAV_RESULT_TEMPORARILY_REJECTED"
                                                     and reason.startswith("Arming denied: estimator not ready: ")), \
                (result, reason)

        ack = _command(link, M.MAV_CMD_SET_MESSAGE_INTERVAL, float(M.MAVLINK_MSG_ID_ESTIMATOR_STATUS), 1e5)
        assert ack.ok, ack
        got: dict[str, list] = {"ESTIMATOR_STATUS": [], "GPS_RAW_INT": [], "LOCAL_POSITION_NED": []}

        def enough() -> bool:
            link.heartbeat(time.monotonic())
            for m in link.recv(0.05):
                if m.get_type() in got and m.get_srcSystem() == 1:
                    got[m.get_type()].append(m)
            return len(got["ESTIMATOR_STATUS"]) >= 5 and len(got["GPS_RAW_INT"]) >= 5
        wait_for(enough, 20.0, "ESTIMATOR_STATUS and GPS_RAW_INT", poll_s=0.0)
        for e in got["ESTIMATOR_STATUS"]:
            assert e.flags & M.ESTIMATOR_POS_HORIZ_ABS and e.flags & M.ESTIMATOR_ATTITUDE, e
            assert (e.hagl_ratio, e.tas_ratio) == (0.0, 0.0) and 0.0 < e.pos_horiz_accuracy < 0.5
        local = got["LOCAL_POSITION_NED"]
        for gps in got["GPS_RAW_INT"]:
            assert gps.fix_type >= M.GPS_FIX_TYPE_3D_FIX and gps.h_acc == 10 * gps.eph and gps.v_acc == 10 * gps.epv
            # the estimate nearest in sim time (the vehicle rests: it does not move in the 120 ms delay)
            p = min(local, key=lambda m: abs(m.time_boot_ms * 1000 - gps.time_usec))
            north = R * math.radians(gps.lat * 1e-7 - LAT0)
            east = R * math.cos(math.radians(LAT0)) * math.radians(gps.lon * 1e-7 - LON0)
            assert max(abs(north - p.x), abs(east - p.y)) <= 5 * gps.eph / 100 + 0.012, (gps, p)
            assert abs(gps.alt / 1000 - (ALT0 - p.z)) <= 5 * gps.epv / 100 + 0.002, (gps, p)
        ack = _command(link, M.MAV_CMD_REQUEST_MESSAGE, float(M.MAVLINK_MSG_ID_ESTIMATOR_STATUS))
        assert ack.ok, ack
    finally:
        link.close()
        stop_vehicle(v)
