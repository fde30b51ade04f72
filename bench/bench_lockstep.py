"""Lockstep throughput over real TCP: N trivial clients (separate processes), in-process server.

    .venv/bin/python bench/bench_lockstep.py [--ticks 4000] [--n 1 4 16]

Prints JSON: per N and plant ("rigid" = the real rigid plant via FleetSimulation, "bare" =
no physics, a constant state), ticks/s, wall us per tick and the server process's CPU us per
tick (the simulator's own work: codec, sockets, barrier, physics).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from contracts.fleet_state import FleetState
from contracts.scenario import FleetConfig, PlantConfig, Spawn
from fleet.ports import free_base_port
from simulator.lockstep_server import LockstepServer, ServerConfig
from simulator.plant_factory import FleetSimulation

HERE = Path(__file__).resolve().parent


class BarePlant:
    """No physics: time advances, the state stays the spawn state (for the bare round trip)."""

    actuator_mode = "rotor"

    def __init__(self, template: FleetState, dt_s: float) -> None:
        self.n_vehicles = template.n_vehicles
        self.dt_s = dt_s
        self._t = template.time_us
        self._s = template

    @property
    def time_us(self) -> int:
        return self._t

    def step(self, actuators: np.ndarray, wind_w_mps: np.ndarray | None = None,
             armed: np.ndarray | None = None) -> None:
        self._t += round(self.dt_s * 1e6)

    def true_state(self) -> FleetState:
        return FleetState(self._t, *(getattr(self._s, f) for f in
                                     ("pos_w_m", "vel_w_mps", "euler_rad", "quat_wb", "omega_b_rps",
                                      "euler_rate_rps", "on_ground")))


def run_once(n: int, ticks: int, bare: bool, decode: bool) -> dict:
    fleet = FleetConfig(plant=PlantConfig(kind="rigid"), spawns=tuple(Spawn(position_m=(2.0 * i, 0, 0))
                                                                      for i in range(n)))
    sim = FleetSimulation(fleet, np.random.default_rng(1))
    sim.step(np.zeros((n, 6)))  # compile / warm the kernel before timing
    plant = BarePlant(sim.true_state(), fleet.dt_s) if bare else sim.plant
    base = free_base_port(n)
    server = LockstepServer(plant, ServerConfig(base_port=base, duration_s=ticks * fleet.dt_s,
                                                connect_timeout_s=60.0),
                            advance=None if bare else sim.step)
    server.listen()
    env = dict(os.environ, PYTHONPATH=str(HERE.parent))
    args = ["--decode"] if decode else []
    procs = [subprocess.Popen([sys.executable, str(HERE / "trivial_client.py"), "--instance", str(i),
                               "--base-port", str(base), *args], env=env) for i in range(n)]
    try:
        cpu0 = time.process_time()
        summary = server.run()
        cpu = time.process_time() - cpu0
    finally:
        for p in procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
    # the summary's wall time includes the free-wheel start (clients importing): the tick rate
    # is taken after every client answered tick 0
    steady_wall = summary.wall_time_s - summary.startup_wall_s
    return {"n_vehicles": n, "plant": "bare" if bare else "rigid", "client_decodes_state": decode,
            "ticks": summary.ticks, "wall_s": round(summary.wall_time_s, 4),
            "startup_wall_s": round(summary.startup_wall_s, 4),
            "ticks_per_s": round((summary.ticks - 1) / steady_wall, 1),
            "wall_us_per_tick": round(1e6 * steady_wall / (summary.ticks - 1), 1),
            "server_cpu_us_per_tick": round(1e6 * cpu / summary.ticks, 1),
            "anomalies": summary.anomalies}


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--ticks", type=int, default=4000)
    p.add_argument("--n", type=int, nargs="+", default=[1, 4, 16])
    a = p.parse_args()
    results = []
    for n in a.n:
        for bare in (True, False):
            results.append(run_once(n, a.ticks, bare, decode=False))
        results.append(run_once(n, a.ticks, False, decode=True))
    print(json.dumps({"bench": "lockstep", "cpu_count": os.cpu_count(), "results": results}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
