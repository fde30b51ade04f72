"""Test harness: one real vehicle (hexa-sim + hexa-autopilot --ground) on free loopback ports,
a seeded lossy UDP proxy, bounded waits, terminate -> kill teardown."""
from __future__ import annotations

import os
import select
import socket
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

REPO = Path(__file__).resolve().parents[2]
PY = sys.executable


def free_port(kind: int = socket.SOCK_DGRAM) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def one_vehicle_scenario(tmp: Path, scenario: str = "paper_scenario.yaml", mission: str = "paper_helix.yaml",
                         state_feed: bool = False) -> Path:
    """The first vehicle of ``missions/scenarios/<scenario>`` alone (its own leader), flying ``missions/plans/<mission>``;
    ``state_feed``: on the state feed with the flight noise (fleet/state_feed.py)."""
    d = yaml.safe_load((REPO / "missions" / "scenarios" / scenario).read_text())
    if state_feed:
        from fleet.state_feed import state_feed as on_state_feed
        on_state_feed(d)
    d["mission"] = str(REPO / "missions" / "plans" / mission)
    d["graph"] = {"leader_gains": [1], "adjacency": [[0]]}
    d["vehicles"] = d["vehicles"][:1]
    p = tmp / "one.yaml"
    p.write_text(yaml.safe_dump(d, sort_keys=False))
    return p


@dataclass
class Vehicle:
    gcs_port: int          # vehicle 1's GCS link socket (= --gcs-port-base for hexa-gcs)
    telemetry_port: int    # where its GCS link sends (hexa-gcs log --listen-port)
    api_port: int
    api_remote_port: int   # where its API link sends (MAVSDK udpin://127.0.0.1:PORT)
    procs: list
    logs: list


def _spawn(argv, log: Path):
    fh = open(log, "wb")
    return subprocess.Popen(argv, cwd=REPO, stdin=subprocess.DEVNULL, stdout=fh, stderr=subprocess.STDOUT,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"}), fh


def start_vehicle(tmp: Path, scenario: str = "paper_scenario.yaml", mission: str = "paper_helix.yaml",
                  autopilot_args: tuple[str, ...] = (), sim_speed: str | None = "2", state_feed: bool = False) -> Vehicle:
    """``autopilot_args``: appended to hexa-autopilot's argv (e.g. ("--signing-key", FILE));
    ``sim_speed``: hexa-sim's ``--speed`` (None: as fast as it goes, as ``hexa-fleet up --speed max``);
    ``state_feed``: the scenario on the state feed with the flight noise."""
    scen = one_vehicle_scenario(tmp, scenario, mission, state_feed)
    lock = free_port(socket.SOCK_STREAM)
    g, tel, api, api_rem = free_port(), free_port(), free_port(), free_port()
    pace = ("--speed", sim_speed) if sim_speed is not None else ()
    sim, f1 = _spawn([PY, "-m", "simulator.cli", "--scenario", str(scen), "--base-port", str(lock), "--forever",
                      *pace], tmp / "sim.log")
    ap, f2 = _spawn([PY, "-m", "autopilot.cli", "--instance", "0", "--scenario", str(scen), "--base-port", str(lock),
                     "--ground", "--gcs-port", str(g), "--gcs-remote-port", str(tel), "--api-port", str(api),
                     "--api-remote-port", str(api_rem), *autopilot_args], tmp / "autopilot.log")
    return Vehicle(g, tel, api, api_rem, [ap, sim], [f1, f2])


def stop_vehicle(v: Vehicle) -> None:
    for p in v.procs:
        if p.poll() is None:
            p.terminate()
    for p in v.procs:
        try:
            p.wait(5)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(5)
    for f in v.logs:
        f.close()


def wait_for(pred, timeout_s: float, what: str, poll_s: float = 0.05) -> None:
    t0 = time.monotonic()
    while not pred():
        if time.monotonic() - t0 > timeout_s:
            raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")
        time.sleep(poll_s)


class LossyProxy:
    """UDP proxy GCS <-> vehicle dropping, duplicating and reordering datagrams (seeded), both ways.

    ``port``: where the GCS sends (use it as --gcs-port-base). Bounded: stops on ``close``.
    """

    def __init__(self, vehicle_port: int, rng: np.random.Generator, p_drop: float, p_dup: float,
                 p_hold: float) -> None:
        self.front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.front.bind(("127.0.0.1", 0))
        self.back = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.back.bind(("127.0.0.1", 0))
        self.port = self.front.getsockname()[1]
        self.vehicle = ("127.0.0.1", vehicle_port)
        self.client = None
        self.rng, self.p_drop, self.p_dup, self.p_hold = rng, p_drop, p_dup, p_hold
        self.held: dict[str, bytes | None] = {"up": None, "down": None}
        self.stats = {"dropped": 0, "duplicated": 0, "held": 0, "passed": 0}
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._run, daemon=True)
        self._t.start()

    def _out(self, way: str, data: bytes) -> None:
        sock, dest = (self.back, self.vehicle) if way == "up" else (self.front, self.client)
        if dest is None:
            return
        r = self.rng.random()
        if r < self.p_drop:
            self.stats["dropped"] += 1
            return
        sends = [data]
        if r < self.p_drop + self.p_dup:
            self.stats["duplicated"] += 1
            sends.append(data)
        elif r < self.p_drop + self.p_dup + self.p_hold and self.held[way] is None:
            self.stats["held"] += 1
            self.held[way] = data          # goes out after the next datagram: reordered
            return
        if self.held[way] is not None:
            sends.append(self.held[way])
            self.held[way] = None
        for d in sends:
            self.stats["passed"] += 1
            sock.sendto(d, dest)

    def _run(self) -> None:
        while not self._stop.is_set():
            ready, _, _ = select.select([self.front, self.back], [], [], 0.05)
            for s in ready:
                try:
                    data, addr = s.recvfrom(65535)
                except OSError:
                    continue
                if s is self.front:
                    self.client = addr
                    self._out("up", data)
                else:
                    self._out("down", data)

    def close(self) -> None:
        self._stop.set()
        self._t.join(2)
        self.front.close()
        self.back.close()
