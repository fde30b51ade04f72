"""Where the SITL time goes: CPU µs per process per ms of sim time and per lockstep exchange
(the scenario's exchange_dt_s), and optional cProfile dumps.

    .venv/bin/python bench/profile_sitl.py [--durations 1 4] [--profile-dir D] [--scenario S] [--n N]
                                                [--bus-mode peer|client]

Starts the same processes as ``hexa-fleet run`` (zenoh router, hexa-sim, N hexa-autopilot; argv
as fleet/launcher.py) for each duration, reaps each child with os.wait4 to read its
CPU time (user + sys), and reports the CPU of each process per sim ms and per exchange from the difference of
the two durations (start-up cancels), plus the real-time factor of the longer run (sim.log).
With --profile-dir, the sim and autopilots 1 and 4 run under cProfile on their main thread's
CPU clock (dumps sim.prof, ap1.prof, ap4.prof).
Prints JSON.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from contracts.scenario import load_scenario
from fleet.ports import free_base_port

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = str(ROOT / "missions" / "scenarios" / "paper_scenario.yaml")
PY = sys.executable


def _cpu_of(proc: subprocess.Popen) -> float:
    _, status, ru = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    return ru.ru_utime + ru.ru_stime


def run(duration_s: float, n: int, run_dir: Path, profile_dir: Path | None, scenario: str = SCENARIO,
        bus_mode: str = "client") -> dict:
    base = free_base_port(n)
    router_port = free_base_port(1)
    router_ep = f"tcp/127.0.0.1:{router_port}"
    logs = []

    def start(name: str, argv: list[str], prof: str | None = None) -> subprocess.Popen:
        if prof and profile_dir is not None:
            # cProfile on the main thread's CPU clock (time.thread_time): zenoh's own threads are
            # left out of the profile and show as the process CPU the profile does not explain
            mod = argv.index("-m")
            code = ("import cProfile, runpy, sys, time\n"
                    f"sys.argv = [{argv[mod + 1]!r}] + {argv[mod + 2:]!r}\n"
                    "pr = cProfile.Profile(time.thread_time)\npr.enable()\n"
                    f"try:\n    runpy.run_module({argv[mod + 1]!r}, run_name='__main__')\n"
                    f"finally:\n    pr.disable()\n    pr.dump_stats({str(profile_dir / prof)!r})\n")
            argv = argv[:mod] + ["-c", code]
        f = open(run_dir / f"{name}.log", "w")
        logs.append(f)
        return subprocess.Popen(argv, stdout=f, stderr=subprocess.STDOUT, cwd=ROOT)

    router = start("router", [PY, "-m", "fleet.zenoh_router", "--listen", router_ep])
    time.sleep(0.5)
    sim = start("sim", [PY, "-m", "simulator.cli", "--scenario", scenario, "--base-port", str(base),
                        "--duration", repr(duration_s)], "sim.prof")
    bus = ["--bus-mode", bus_mode] + (["--bus-listen", "tcp/127.0.0.1:0"] if bus_mode == "peer" else [])
    aps = [start(f"ap{i + 1}", [PY, "-m", "autopilot.cli", "--instance", str(i), "--scenario", scenario,
                                 "--base-port", str(base), "--router", router_ep, *bus],
                 {0: "ap1.prof", 3: "ap4.prof"}.get(i))
           for i in range(n)]
    cpu = {"sim": _cpu_of(sim)}
    for i, p in enumerate(aps):
        cpu[f"autopilot{i + 1}"] = _cpu_of(p)
    router.terminate()
    cpu["router"] = _cpu_of(router)
    for f in logs:
        f.close()
    last = (run_dir / "sim.log").read_text().strip().splitlines()[-1]
    return {"duration_s": duration_s, "cpu_s": cpu, "sim_log": last}


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--durations", type=float, nargs=2, default=[1.0, 4.0])
    p.add_argument("--n", type=int, help="vehicles (default: all of the scenario's)")
    p.add_argument("--profile-dir", type=Path)
    p.add_argument("--scenario", default=SCENARIO)
    p.add_argument("--bus-mode", choices=("peer", "client"), default="client")
    a = p.parse_args()
    if a.n is None:
        a.n = len(load_scenario(a.scenario).fleet.spawns)
    runs = []
    for d in a.durations:
        with tempfile.TemporaryDirectory() as td:
            runs.append(run(d, a.n, Path(td), a.profile_dir, a.scenario, a.bus_mode))
    sim_ms = (a.durations[1] - a.durations[0]) * 1000.0
    steps = load_scenario(a.scenario).fleet.exchange_steps  # 1 ms physics steps per lockstep exchange
    per_ms = {k: round(1e6 * (runs[1]["cpu_s"][k] - runs[0]["cpu_s"][k]) / sim_ms, 1) for k in runs[0]["cpu_s"]}
    print(json.dumps({"bench": "profile_sitl", "n_vehicles": a.n, "bus_mode": a.bus_mode, "load_avg_1min": os.getloadavg()[0],
                      "exchange_steps": steps,
                      "cpu_us_per_sim_ms": per_ms, "cpu_us_per_sim_ms_total": round(sum(per_ms.values()), 1),
                      "cpu_us_per_exchange": {k: round(v * steps, 1) for k, v in per_ms.items()},
                      "runs": runs}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
