"""CPU cost of one idle vehicle's ground link at the default telemetry rates.

    .venv/bin/python bench/bench_ground_link_cpu.py [--window 20] [--settle 3] [--speed 0.01]
        [--repeats 1] [--scenario missions/scenarios/flight_helix.yaml] [--json OUT] [--tree DIR]

Each repeat brings up one vehicle of the rigid scenario alone on free loopback ports, as the
ground-link tests do (hexa-sim paced at ``--speed`` x wall time, slow enough that the lockstep
costs almost nothing, and hexa-autopilot --ground), never armed. A UDP listener bound on the
GCS link's remote port receives the telemetry (the API link sends to its remote port, where
nobody listens). After ``--settle`` wall seconds it reads the autopilot process's CPU time
(utime + stime, /proc/PID/stat) and the ground-link thread's (/proc/PID/task/*/stat, thread
name ``ground-link-N``), and again ``--window`` wall seconds later. Both processes are always
terminated (then killed). ``--tree DIR`` runs both processes from another work tree of this
repository (``git worktree add DIR COMMIT``: a before/after comparison on the same machine state).

Prints one JSON object: medians over the repeats of ``process_ms_per_s`` and
``link_thread_ms_per_s`` (ms of CPU per wall second), the messages received per second by
kind, and every run (with the 1-minute load average).
"""
from __future__ import annotations

import argparse
import collections
import json
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests" / "gcs"))
from gcs_harness import free_port, one_vehicle_scenario  # noqa: E402

os.environ["MAVLINK20"] = "1"
from pymavlink.dialects.v20 import common as M  # noqa: E402

TICKS = os.sysconf("SC_CLK_TCK")


def _stat_cpu_s(path: Path) -> float:
    fields = path.read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICKS


def process_cpu_s(pid: int) -> float:
    return _stat_cpu_s(Path(f"/proc/{pid}/stat"))


def link_thread(pid: int) -> Path | None:
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            if (task / "comm").read_text().strip().startswith("ground-link-"):
                return task / "stat"
        except OSError:
            continue
    return None


class Listener:
    """Counts the MAVLink messages arriving on one UDP port, by kind."""

    def __init__(self, port: int) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", port))
        self.sock.settimeout(0.1)
        self.counts: collections.Counter = collections.Counter()
        self.counting = False
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._run, daemon=True)
        self._t.start()

    def _run(self) -> None:
        rx = M.MAVLink(None)
        rx.robust_parsing = True
        while not self._stop.is_set():
            try:
                data, _ = self.sock.recvfrom(65535)
            except socket.timeout:
                continue
            except OSError:
                return
            msgs = rx.parse_buffer(data) or []
            if self.counting:
                for m in msgs:
                    self.counts[m.get_type()] += 1
            elif msgs:
                self.counts["_before"] += len(msgs)

    def close(self) -> None:
        self._stop.set()
        self._t.join(2)
        self.sock.close()


def _stop(procs) -> None:
    for p in procs:
        if p.poll() is None:
            p.terminate()
    for p in procs:
        try:
            p.wait(5)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(5)


def one_run(args, tmp: Path) -> dict:
    scen = one_vehicle_scenario(tmp, Path(args.scenario).name, args.mission)
    lock = free_port(socket.SOCK_STREAM)
    g, tel, api, api_rem = free_port(), free_port(), free_port(), free_port()
    listener = Listener(tel)
    procs, logs = [], []
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    try:
        for name, argv in (("sim", [sys.executable, "-m", "simulator.cli", "--scenario", str(scen), "--base-port",
                                    str(lock), "--forever", "--speed", str(args.speed)]),
                           ("autopilot", [sys.executable, "-m", "autopilot.cli", "--instance", "0", "--scenario",
                                          str(scen), "--base-port", str(lock), "--ground", "--gcs-port", str(g),
                                          "--gcs-remote-port", str(tel), "--api-port", str(api),
                                          "--api-remote-port", str(api_rem)])):
            fh = open(tmp / f"{name}.log", "wb")
            logs.append(fh)
            procs.append(subprocess.Popen(argv, cwd=args.tree or REPO, stdin=subprocess.DEVNULL, stdout=fh,
                                          stderr=subprocess.STDOUT, env=env))
        ap = procs[1]
        t0 = time.monotonic()
        while listener.counts["_before"] == 0 or link_thread(ap.pid) is None:
            if ap.poll() is not None or time.monotonic() - t0 > 60:
                raise RuntimeError("the vehicle did not come up:\n" + (tmp / "autopilot.log").read_text()[-2000:])
            time.sleep(0.1)
        time.sleep(args.settle)
        thread_stat = link_thread(ap.pid)
        listener.counts.clear()
        listener.counting = True
        w0, p0, l0 = time.monotonic(), process_cpu_s(ap.pid), _stat_cpu_s(thread_stat)
        time.sleep(args.window)
        w1, p1, l1 = time.monotonic(), process_cpu_s(ap.pid), _stat_cpu_s(thread_stat)
        listener.counting = False
        wall = w1 - w0
        return {"process_ms_per_s": round(1000 * (p1 - p0) / wall, 2),
                "link_thread_ms_per_s": round(1000 * (l1 - l0) / wall, 2),
                "rx_per_s": {k: round(v / wall, 2) for k, v in sorted(listener.counts.items())},
                "wall_s": round(wall, 2), "load1": os.getloadavg()[0]}
    finally:
        _stop(procs)
        listener.close()
        for fh in logs:
            fh.close()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="missions/scenarios/flight_helix.yaml")
    ap.add_argument("--mission", default="flight_helix_mission.yaml")
    ap.add_argument("--window", type=float, default=20.0)
    ap.add_argument("--settle", type=float, default=3.0)
    ap.add_argument("--speed", type=float, default=0.01)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--json")
    ap.add_argument("--tree", help="run the vehicle from this work tree (default: this one)")
    args = ap.parse_args(argv)
    runs = []
    for _ in range(args.repeats):
        with tempfile.TemporaryDirectory(prefix="bench-gl-") as d:
            runs.append(one_run(args, Path(d)))
    kinds = sorted({k for r in runs for k in r["rx_per_s"]})
    out = {"process_ms_per_s": statistics.median(r["process_ms_per_s"] for r in runs),
           "link_thread_ms_per_s": statistics.median(r["link_thread_ms_per_s"] for r in runs),
           "rx_per_s": {k: statistics.median(r["rx_per_s"].get(k, 0.0) for r in runs) for k in kinds},
           "runs": runs}
    text = json.dumps(out, indent=1)
    print(text)
    if args.json:
        Path(args.json).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
