"""SITL throughput: real-time factor of the paper scenario through real processes (Zenoh router,
hexa-sim, N hexa-autopilots on the fleet bus), as fast as possible, for N vehicles and both
neighbour-broadcast modes; peak RSS of every autopilot.

    .venv/bin/python bench/bench_sitl.py [--sizes 1,4,8,16] [--modes every_tick,relative]
                                              [--bus-modes peer,client] [--scheds batch,normal]
                                              [--duration 2]
                                              [--repeats 3] [--json OUT]

Fleets of N vehicles are generated into a temp dir: the paper scenario (decoupled plant,
relative actuator trigger) with a binary-tree graph (leader -> UAV1; UAV i+1 receives from
UAV (i-1)//2 + 1: a spanning tree from the leader), the paper's four spawn attitudes and the
paper preset's four instance gain sets repeated cyclically (a generated preset file), and the
paper helix with N zero offsets. Each run uses the real launcher (fleet.launcher).

--bus-modes: fleet-bus session modes to compare (LaunchConfig.bus_mode; default: the scenario's,
i.e. the launcher's default). --scheds: autopilot scheduling policies to compare (hexa-autopilot
--sched; default: its default, batch). Every combination is interleaved run by run. Figures per (N, mode[, bus mode]), medians over the repeats:
  rtf_sim:      the real-time factor hexa-sim reports: sim seconds per wall second from the
                moment every vehicle answered tick 0 to the last tick (excludes process
                start-up) — the lockstep throughput
  rtf_end2end:  sim seconds / wall seconds of the whole launch (start-up and teardown included)
  published_per_vehicle: neighbour messages published per vehicle (mean over vehicles)
  rss_autopilot_mib: peak RSS (VmHWM of /proc/self/status) of each autopilot, read by the
                process itself in an atexit hook just before it exits (the launcher's python is
                a generated wrapper that runs the module with runpy and registers the hook);
                median over autopilots and its max
One uncounted 4-vehicle warm-up launch comes first (numba recompiles and re-caches after a
source change; a cold first launch measured 28 s of wall for 1 s of sim). Prints JSON. Free
loopback ports are searched per run.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import sys
import tempfile
import time
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from contracts.scenario import load_scenario  # noqa: E402
from fleet.launcher import FleetLauncher, LaunchConfig  # noqa: E402
from fleet.ports import free_base_port  # noqa: E402

_WRAPPER = '''"""bench_sitl: run ``-m MODULE ARGS`` and write this process's VmHWM at exit."""
import atexit, os, runpy, sys

def _report():
    hwm = next((l.split()[1] for l in open("/proc/self/status") if l.startswith("VmHWM:")), "0")
    with open(os.path.join(os.environ["BENCH_RSS_DIR"], f"{os.getpid()}.txt"), "w") as f:
        f.write(hwm + " " + " ".join(sys.argv))

atexit.register(_report)
assert sys.argv[1] == "-m", sys.argv
mod = sys.argv[2]
sys.argv = [mod] + sys.argv[3:]
runpy.run_module(mod, run_name="__main__", alter_sys=True)
'''


def write_wrapper(d: Path) -> Path:
    (d / "rss_wrap.py").write_text(_WRAPPER)
    exe = d / "rss_python"
    exe.write_text(f'#!/bin/sh\nexec "{sys.executable}" "{d / "rss_wrap.py"}" "$@"\n')
    exe.chmod(0o755)
    return exe


def write_fleet(d: Path, n: int, mode: str) -> Path:
    """Scenario, preset and mission files of an N-vehicle paper fleet; returns the scenario path."""
    preset = yaml.safe_load((REPO / "autopilot/params/presets/paper.yaml").read_text())
    preset["description"] = f"bench_sitl: paper preset, instances repeated cyclically for {n} vehicles"
    preset["instances"] = [preset["instances"][i % 4] for i in range(n)]
    preset_path = d / f"preset-{n}.yaml"
    preset_path.write_text(yaml.safe_dump(preset, sort_keys=False))
    mission = yaml.safe_load((REPO / "missions/plans/paper_helix.yaml").read_text())
    mission["offsets_m"] = [[0.0, 0.0, 0.0]] * n
    mission_path = d / f"helix-{n}.yaml"
    mission_path.write_text(yaml.safe_dump(mission, sort_keys=False))
    sc = yaml.safe_load((REPO / "missions/scenarios/paper_scenario.yaml").read_text())
    sc["name"] = f"bench-{n}-{mode}"
    sc["mission"] = str(mission_path)
    sc["controller"] = {"preset": str(preset_path), "strategy": "relative"}
    sc["broadcast"] = {"mode": mode}
    sc["vehicles"] = [sc["vehicles"][i % 4] for i in range(n)]
    sc["graph"] = {"leader_gains": [1] + [0] * (n - 1),
                   "adjacency": [[1 if i > 0 and j == (i - 1) // 2 else 0 for j in range(n)] for i in range(n)]}
    path = d / f"scenario-{n}-{mode}.yaml"
    path.write_text(yaml.safe_dump(sc, sort_keys=False))
    return path


def one_run(d: Path, scenario_path: Path, duration_s: float, python: Path, bus_mode: str | None = None,
            sched: str | None = None) -> dict:
    scenario = load_scenario(scenario_path)
    n = scenario.fleet.n_vehicles
    base = free_base_port(n + 1)
    run_dir = d / f"run-{base}-{time.monotonic_ns()}"
    rss_dir = run_dir / "rss"
    rss_dir.mkdir(parents=True)
    os.environ["BENCH_RSS_DIR"] = str(rss_dir)
    cfg = LaunchConfig(scenario_path=str(scenario_path), run_dir=run_dir, base_port=base,
                       router_endpoint=f"tcp/127.0.0.1:{base + n}", duration_s=duration_s, python=str(python),
                       bus_mode=bus_mode, autopilot_args=("--sched", sched) if sched else ())
    t0 = time.perf_counter()
    FleetLauncher(scenario, cfg).run()
    wall = time.perf_counter() - t0
    sim_log = (run_dir / "sim.log").read_text()
    m = re.search(r"real-time factor ([0-9.]+)", sim_log)
    if not m:
        raise RuntimeError(f"{run_dir / 'sim.log'}: no summary line")
    published = [int(re.search(r"published (\d+)", (run_dir / f"autopilot-{i + 1}.log").read_text()).group(1))
                 for i in range(n)]
    rss = {}
    for f in rss_dir.iterdir():
        kb, *argv = f.read_text().split()
        if "autopilot.cli" in argv[0] or "autopilot/cli.py" in argv[0]:
            rss[argv[argv.index("--instance") + 1]] = int(kb) / 1024
    if len(rss) != n:
        raise RuntimeError(f"{rss_dir}: VmHWM of {len(rss)} autopilots, expected {n}")
    return {"run_dir": run_dir, "rtf_sim": float(m.group(1)), "rtf_end2end": duration_s / wall,
            "published_per_vehicle": statistics.mean(published), "rss_mib": list(rss.values())}


def _row(n: int, mode: str, variant: tuple[str | None, str | None], a: argparse.Namespace,
         runs: list[dict]) -> dict:
    rss = [r for run in runs for r in run["rss_mib"]]
    bus_mode, sched = variant
    return {"n_vehicles": n, "broadcast": mode, "bus_mode": bus_mode or "default",
            "sched": sched or "default", "repeats": a.repeats,
            "sim_s": a.duration,
            "rtf_sim": round(statistics.median(r["rtf_sim"] for r in runs), 3),
            "rtf_sim_all": [round(r["rtf_sim"], 3) for r in runs],
            "rtf_end2end": round(statistics.median(r["rtf_end2end"] for r in runs), 3),
            "published_per_vehicle": round(statistics.median(r["published_per_vehicle"] for r in runs), 1),
            "ticks": round(a.duration / 0.001),
            "rss_autopilot_mib": {"median": round(statistics.median(rss), 1), "max": round(max(rss), 1)}}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", default="1,4,8,16")
    ap.add_argument("--modes", default="every_tick,relative")
    ap.add_argument("--bus-modes", default="", help="e.g. peer,client (default: the launcher's default)")
    ap.add_argument("--scheds", default="", help="e.g. batch,normal (default: hexa-autopilot's default)")
    ap.add_argument("--duration", type=float, default=2.0, help="sim seconds per run")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", help="also write the JSON here")
    a = ap.parse_args()
    results = []
    with tempfile.TemporaryDirectory(prefix="bench_sitl-") as tmp:
        d = Path(tmp)
        python = write_wrapper(d)
        # warm-up, not counted: the first launch after a source change pays numba's JIT/cache
        one_run(d, write_fleet(d, 4, "every_tick"), 0.2, python)
        for n in (int(x) for x in a.sizes.split(",")):
            for mode in a.modes.split(","):
                scen = write_fleet(d, n, mode)
                variants = [(b, s) for b in (a.bus_modes.split(",") if a.bus_modes else [None])
                            for s in (a.scheds.split(",") if a.scheds else [None])]
                # variants interleaved run by run: an A/B back to back on a shared, noisy machine
                runs = {v: [] for v in variants}
                for _ in range(a.repeats):
                    for v in variants:
                        runs[v].append(one_run(d, scen, a.duration, python, *v))
                for v in variants:
                    results.append(_row(n, mode, v, a, runs[v]))
                    print(json.dumps(results[-1]), file=sys.stderr, flush=True)
    out = {"bench": "bench_sitl", "cpu_count": os.cpu_count(), "rss_source": "VmHWM at exit (atexit hook)",
           "results": results}
    text = json.dumps(out, indent=1)
    print(text)
    if a.json:
        Path(a.json).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
