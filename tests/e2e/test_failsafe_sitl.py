"""Failsafes flown through the whole SITL stack: the main job's four rigid six-rotors
(`hexa-fleet up` on free ports, an 8 s helix), driven by real ground-station traffic:

  * the operator's ground station (a pymavlink client here, 2 Hz GCS heartbeats to every vehicle)
    falls silent for UAV1 mid-helix; UAV1 has NAV_DLL_ACT = 3 (land), COM_DL_LOSS_T = 2 s: it
    announces the loss, lands where it stopped and disarms;
  * UAV2 got a FENCE plan (`hexa-gcs upload fence.json`) with an exclusion circle across its helix
    and GF_ACTION = 3 (return): it turns back, flies home and lands on its launch point;
  * UAV3 and UAV4 finish the helix and land as in the main job.
The report made from the .tlog files alone (`hexa-gcs log --no-heartbeat`, so the logger does
not keep the links alive) shows the failsafes, the modes flown and FENCE_STATUS."""
from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import threading
import time

import pytest

from fleet_harness import bin_path, make_fleet, pid_alive, run, up  # noqa: E402

os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402

N = 4
HOME_LAT, HOME_LON = 47.397742, 8.545594           # the ground link's default home (GROUND_LINK.md)
R_EARTH = 6378137.0
CIRCLE_W = (2.5, -1.0)                              # UAV2's helix: centre (2.5, 0), radius 0.5
CIRCLE_R = 0.6


def latlon_e7(x: float, y: float) -> tuple[int, int]:
    """W (x North, y West) -> lat/lon * 1e7 by the ground link's GLOBAL_POSITION_INT rule."""
    lat = HOME_LAT + math.degrees(x / R_EARTH)
    lon = HOME_LON + math.degrees(-y / (R_EARTH * math.cos(math.radians(HOME_LAT))))
    return round(lat * 1e7), round(lon * 1e7)


class GroundStation:
    """GCS heartbeats at 2 Hz to each vehicle's GCS port until ``silence(sysid)``."""

    def __init__(self, gcs_port_base: int, n: int) -> None:
        self.conns = {s: mavutil.mavlink_connection(f"udpout:127.0.0.1:{gcs_port_base + s - 1}", source_system=255,
                                                    source_component=190) for s in range(1, n + 1)}
        self.silent: set[int] = set()
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._run, daemon=True)
        self._t.start()

    def _run(self) -> None:
        while not self._stop.wait(0.5):
            for s, c in self.conns.items():
                if s not in self.silent:
                    c.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0,
                                         mavutil.mavlink.MAV_STATE_ACTIVE)

    def close(self) -> None:
        self._stop.set()
        self._t.join(2)
        for c in self.conns.values():
            c.close()


@pytest.fixture
def fleet(tmp_path):
    f = make_fleet(tmp_path, "fleet_flight.yaml", "paper_helix_fleet.yaml", 8.0, N)
    yield f
    run(bin_path("hexa-fleet"), "down", str(f["run"]), check=False)


def _log(f, s: int) -> str:
    return (f["run"] / f"autopilot-{s}.log").read_text(errors="replace")


def test_link_loss_lands_fence_returns_the_others_fly_on(fleet):
    f = fleet
    launcher = up(f)
    lat, lon = latlon_e7(*CIRCLE_W)
    fence = {"mission_type": 1, "items": [{"seq": 0, "frame": 0, "command": 5004, "param1": CIRCLE_R, "param2": 0.0,
                                           "param3": 0.0, "param4": 0.0, "x": lat, "y": lon, "z": 0.0}]}
    (f["dir"] / "fence.json").write_text(json.dumps(fence))
    logger = subprocess.Popen([bin_path("hexa-gcs"), "log", "--no-heartbeat", "--out", str(f["tlog"]),
                               "--listen-port", str(f["listen"])], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                              text=True)
    observer = mavutil.mavlink_connection(f"udpin:127.0.0.1:{f['api_remote']}", source_system=201)
    gs = GroundStation(f["gcs"], N)
    try:
        hexa = [bin_path("hexa-gcs"), "--gcs-port-base", str(f["gcs"])]
        run(*hexa, "--vehicles", "1", "params", "set", "NAV_DLL_ACT", "3")
        run(*hexa, "--vehicles", "1", "params", "set", "COM_DL_LOSS_T", "2")
        run(*hexa, "--vehicles", "2", "params", "set", "GF_ACTION", "3")
        run(*hexa, "--vehicles", "2", "upload", str(f["dir"] / "fence.json"))
        down = run(*hexa, "--vehicles", "2", "download", "--type", "fence")
        assert json.loads(down.stdout)["items"][0]["command"] == 5004
        run(*hexa, "--all", str(N), "upload", f["mission"])
        run(*hexa, "--all", str(N), "arm")
        run(*hexa, "--all", str(N), "start")
        # silence UAV1's ground station 2 s into its helix (mission time from its T_MIS telemetry)
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline:
            m = observer.recv_match(type="NAMED_VALUE_FLOAT", blocking=True, timeout=1)
            if m is not None and m.get_srcSystem() == 1 and m.name.startswith("T_MIS") and m.value >= 2.0:
                break
        else:
            pytest.fail("UAV1 never reached mission time 2 s")
        gs.silent.add(1)
        w = run(*hexa, "--vehicles", "2,3,4", "wait", "--max", "150", timeout=180)
        assert "mission complete on vehicles 2, 3, 4" in w.stdout
        deadline = time.monotonic() + 60
        while "landed at" not in _log(f, 1) and time.monotonic() < deadline:
            time.sleep(0.2)
    finally:
        gs.close()
        observer.close()
        logger.send_signal(signal.SIGTERM)
        logger.wait(15)
    run(bin_path("hexa-fleet"), "down", str(f["run"]))
    assert not pid_alive(launcher)

    one, two = _log(f, 1), _log(f, 2)
    assert "ground station link lost" in one and "failsafe: ground station link lost" in one and ": land" in one, one
    assert "landed at" in one and "disarmed" in one, one
    assert "failsafe: geofence breached: inside the exclusion circle" in two and ": return" in two, two
    assert "mode RTL" in two and "landed at" in two, two
    assert two.count("geofence breached") == 1, two        # one episode: no chatter on the circle's edge
    for s in (3, 4):
        text = _log(f, s)
        assert "failsafe:" not in text and "landed at" in text, text

    out = f["dir"] / "report.json"
    run(bin_path("hexa-gcs"), "report", *map(str, sorted(f["tlog"].glob("vehicle-*.tlog"))), "--json", str(out))
    rep = json.loads(out.read_text())
    vehicles = {v["sysid"]: v for v in (rep["vehicles"] if isinstance(rep, dict) else rep)}
    fs1, fs2 = vehicles[1]["failsafe"], vehicles[2]["failsafe"]
    assert fs1["acted"] and any("link lost" in x["text"] for x in fs1["texts"]), fs1
    assert [m["mode"] for m in fs1["modes"] if m["armed"]][-1] == "LAND"
    assert any(m["system_status"] == "CRITICAL" for m in fs1["modes"])
    assert fs2["acted"] and any("geofence breached" in x["text"] for x in fs2["texts"]), fs2
    assert "RTL" in [m["mode"] for m in fs2["modes"] if m["armed"]]
    assert not fs1["modes"][-1]["armed"] and not fs2["modes"][-1]["armed"]          # landed and disarmed
    for s in (3, 4):
        assert not vehicles[s]["failsafe"]["acted"]
        assert "MISSION" in [m["mode"] for m in vehicles[s]["failsafe"]["modes"]]
    for s in (1, 2):   # the helix figures stop where the failsafe took the vehicle off the mission
        assert "a failsafe took the vehicle off the mission" in vehicles[s]["note"]
    for s in range(1, N + 1):
        assert vehicles[s]["envelope_telemetry"]["violations"] == [0, 0, 0], (s, vehicles[s]["envelope_telemetry"])
        assert vehicles[s]["envelope"]["violation_samples"] == [0, 0, 0], (s, vehicles[s]["envelope"])
    # FENCE_STATUS in UAV2's log: breached at least once
    log = mavutil.mavlink_connection(str(f["tlog"] / "vehicle-2.tlog"))
    counts = [m.breach_count for m in iter(lambda: log.recv_match(type="FENCE_STATUS"), None)]
    assert counts and max(counts) >= 1
