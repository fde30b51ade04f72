"""The fleet view against one real vehicle (hexa-sim + hexa-autopilot --ground; the rigid plant
of missions/scenarios/fleet_flight.yaml, resting on its ground): ``hexa-gcs status --once`` run as a
subprocess prints a row that agrees, column by column, with what the vehicle's own telemetry
says to a pymavlink listener on its telemetry port; the live view off a terminal prints plain
stamped tables and ends with 0 on SIGTERM; on a terminal (a pty) it redraws in place; a vehicle
that never answers is "no data" with exit 1. Bounded: ~15 s."""
from __future__ import annotations

import os
import pty
import select
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from gcs_harness import REPO, free_port, start_vehicle, stop_vehicle, wait_for  # noqa: E402

from contracts.ground.modes import FlightMode, custom_mode  # noqa: E402
from gcs import cli  # noqa: E402
from gcs.status_table import COLUMNS  # noqa: E402

MISSION = REPO / "missions" / "plans" / "paper_helix_fleet.yaml"
_EXE = Path(sys.executable).parent / "hexa-gcs"
HEXA_GCS = [str(_EXE)] if _EXE.exists() else [sys.executable, "-m", "gcs.cli"]


class Listener:
    """pymavlink on the vehicle's telemetry port (where its GCS link sends), in a thread."""

    def __init__(self, port: int) -> None:
        self.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}")
        self.msgs: list = []
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._run, daemon=True)
        self._t.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            m = self.conn.recv_match(blocking=True, timeout=0.05)
            if m is not None and m.get_srcSystem() == 1 and m.get_srcComponent() == 1:
                self.msgs.append(m)

    def last(self, kind: str, name: str | None = None, since: int = 0):
        for m in reversed(self.msgs[since:]):
            if m.get_type() == kind and (name is None or m.name == name):
                return m
        return None

    def close(self) -> None:
        self._stop.set()
        self._t.join(2)
        self.conn.close()


@pytest.fixture(scope="module")
def vehicle(tmp_path_factory):
    d = tmp_path_factory.mktemp("status")
    t0 = time.monotonic()
    v = start_vehicle(d, "fleet_flight.yaml", "paper_helix_fleet.yaml")
    ear = Listener(v.telemetry_port)
    try:
        def ready() -> bool:
            assert all(p.poll() is None for p in v.procs), (d / "autopilot.log").read_text()
            return ear.last("NAMED_VALUE_FLOAT", "MRG_Z") is not None and ear.last("GPS_RAW_INT") is not None
        wait_for(ready, 30, "the vehicle's first telemetry from its simulator state")
        print(f"vehicle telemetry after {time.monotonic() - t0:.1f} s")
        yield v, ear
    finally:
        ear.close()
        stop_vehicle(v)


def columns(header: str, line: str) -> dict[str, str]:
    """A table line cut into the module's fixed-width columns (checked against the header)."""
    out, pos = {}, 0
    for name, width, _ in COLUMNS:
        assert header[pos:pos + width].strip() == name
        out[name] = line[pos:pos + width].strip()
        pos += width + 1
    out["last text"] = line[pos + 1:].strip()
    return out


# what the GROUND_LINK.md fields mean, written out independently of gcs/status_table.py
FIX = {3: "3D", 4: "DGPS", 5: "RTKflt", 6: "RTK"}
MISSION_STATE = {1: "no mission", 2: "not started", 3: "active", 4: "paused", 5: "complete"}


def test_once_row_agrees_with_the_vehicle_telemetry(vehicle):
    v, ear = vehicle
    assert cli.main(["--gcs-port-base", str(v.gcs_port), "upload", str(MISSION)]) == 0
    since = len(ear.msgs)
    t0 = time.monotonic()
    proc = subprocess.Popen([*HEXA_GCS, "--gcs-port-base", str(v.gcs_port), "status", "--once", "--wait", "6"],
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    # every column comes from a stream (MISSION_CURRENT included: 1 Hz and on change, GROUND_LINK.md)
    out, err = proc.communicate(timeout=15)
    took = time.monotonic() - t0
    print(f"status --once: {took:.2f} s\n{out}")
    assert proc.returncode == 0, err
    assert err == ""
    header, row = out.rstrip("\n").split("\n")
    assert "\x1b" not in out
    c = columns(header, row)
    hb = ear.last("HEARTBEAT", since=since)
    assert c["sys"] == "1"
    assert hb.custom_mode == custom_mode(FlightMode[c["mode"]])
    assert c["mode"] == "READY"                                   # resting on the ground, disarmed
    assert c["arm"] == ("yes" if hb.base_mode & 128 else "no") == "no"
    assert hb.system_status == mavutil.mavlink.MAV_STATE_STANDBY and c["failsafe"] == "-"
    gps = ear.last("GPS_RAW_INT", since=since)
    assert c["gps"] == f"{FIX[gps.fix_type]} {gps.satellites_visible}"
    pct = ear.last("SYS_STATUS", since=since).battery_remaining
    pack = ear.last("BATTERY_STATUS", since=since)
    if pack is not None and pack.battery_remaining >= 0:
        pct = pack.battery_remaining
    if pct < 0:
        assert c["bat"] == "-"                                    # no battery on this plant (yet)
    else:
        assert abs(int(c["bat"].rstrip("%")) - pct) <= 1, (c["bat"], pct)
    pos = ear.last("LOCAL_POSITION_NED", since=since)
    shown = [float(s) for s in c["N/E/D m from origin"].split("/")]
    for got, want in zip(shown, (pos.x, pos.y, pos.z)):
        assert abs(got - want) <= 0.05 + 0.01, (c["N/E/D m from origin"], pos)   # 0.1 m display, at rest
    mc = ear.last("MISSION_CURRENT", since=since)
    assert mc is not None, "no MISSION_CURRENT reached the listener while status ran"
    assert mc.total > 0 and c["mission"] == f"{mc.seq}/{mc.total} {MISSION_STATE[mc.mission_state]}"
    mrg = [ear.last("NAMED_VALUE_FLOAT", f"MRG_{a}", since=since).value for a in "XYZ"]
    value, axis = c["margin"].split()
    assert abs(float(value) - min(mrg)) <= 5e-4 and mrg["xyz".index(axis)] == min(mrg)
    assert c["brk"] == str(ear.last("NAMED_VALUE_INT", "ENV_BRK", since=since).value)
    assert c["sigdrp"] == str(ear.last("NAMED_VALUE_INT", "SIG_DROP", since=since).value)
    assert took < 6.0, "status --once waited for --wait although every column had arrived"


def read_until(fd: int, enough, limit_s: float = 10.0) -> bytes:
    """Bytes from ``fd`` until ``enough(data)`` or ``limit_s`` (a loaded machine starts slowly)."""
    data = b""
    end = time.monotonic() + limit_s
    while not enough(data) and time.monotonic() < end:
        if select.select([fd], [], [], 0.1)[0]:
            try:
                chunk = os.read(fd, 65536)
            except OSError:                                       # EIO: a pty whose writer is gone
                break
            if not chunk:
                break
            data += chunk
    return data


def test_live_view_off_a_terminal_prints_plain_stamped_tables_and_ends_on_sigterm(vehicle):
    v, _ = vehicle
    proc = subprocess.Popen([*HEXA_GCS, "--gcs-port-base", str(v.gcs_port), "status"], cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    data = read_until(proc.stdout.fileno(), lambda d: d.count(b"\n-- ") >= 3)   # 4 tables, 0.5 s apart
    proc.send_signal(signal.SIGTERM)
    rest, err = proc.communicate(timeout=10)
    out = (data + rest).decode()
    assert proc.returncode == 0 and err == b"", err
    assert "\x1b" not in out and "\r" not in out
    lines = out.splitlines()
    stamps = [k for k, line in enumerate(lines) if line.startswith("-- ")]
    assert len(stamps) >= 4, out                                  # one table per refresh
    for k in stamps:
        assert lines[k + 1].startswith("sys mode") and lines[k + 2].startswith("  1 ")
    assert len(lines) == 3 * len(stamps)


def test_live_view_on_a_terminal_redraws_in_place(vehicle):
    v, _ = vehicle
    main, sub = pty.openpty()
    proc = subprocess.Popen([*HEXA_GCS, "--gcs-port-base", str(v.gcs_port), "status"], cwd=REPO,
                            stdout=sub, stderr=subprocess.PIPE, env={**os.environ, "COLUMNS": "200"})
    os.close(sub)
    data = read_until(main, lambda d: d.count(b"\r\x1b[2A") >= 3)  # header + 1 vehicle moved over
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(10) == 0
    data += read_until(main, lambda d: False, 0.5)               # the rest, up to its end
    os.close(main)
    text = data.decode()
    assert "-- " not in text                                      # no stamps on a terminal
    moves = text.count("\r\x1b[2A")
    assert moves >= 3 and text.count("\x1b[2K") == 2 * (moves + 1), text
    assert text.count("\x1b[") == text.count("\x1b[2K") + moves  # no other escape: no screen clearing


def test_a_vehicle_that_never_answers_is_no_data_and_exit_1():
    port = free_port()                                            # nobody there
    t0 = time.monotonic()
    r = subprocess.run([*HEXA_GCS, "--gcs-port-base", str(port), "--vehicles", "1,2", "status", "--once",
                        "--wait", "1"], cwd=REPO, capture_output=True, text=True, timeout=15)
    took = time.monotonic() - t0
    assert r.returncode == 1
    lines = r.stdout.splitlines()
    assert lines[0].startswith("sys mode") and lines[1:] == ["  1 no data", "  2 no data"]
    assert r.stderr.splitlines() == [f"hexa-gcs: vehicle {s}: no data (no telemetry within 1 s)" for s in (1, 2)] + [
        f"hexa-gcs: nothing answered on udp:127.0.0.1:{port}-{port + 1} (is a fleet up? "
        f"`.venv/bin/hexa-fleet up missions/scenarios/fleet_flight.yaml`; a signed fleet answers only with "
        f"--signing-key FILE)"]                                          # none heard: where it looked
    assert took < 5.0
