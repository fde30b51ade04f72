"""Per-vehicle controller tick and in-process scenario wall time (issue 3 targets).

    .venv/bin/python bench/bench_controller.py [--ticks 30000] [--no-scenario]

1. Realistic inputs: the paper scenario (relative strategy) is flown once in process while every
   vehicle's (measurement, mission sample, neighbour states) is recorded per tick.
2. ``vehicle_step`` is replayed on those inputs for each vehicle, from its initial state, timing
   every call with perf_counter_ns; the median [us] per vehicle-tick is the figure of merit
   (target <= 20 us). The replay is checked to reproduce the recorded run's actuator values.
3. The in-process scenario: ``run_strategy`` over the full 30 s (target <= 3 s wall).

Prints JSON.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

from autopilot.core.vehicle_controller import initial_state, vehicle_step
from contracts.mission_file import load_mission
from contracts.scenario import load_scenario
import fleet.in_process as ip

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "missions" / "paper_scenario.yaml"


def record_inputs(ticks: int) -> tuple[list, dict[int, list]]:
    """Fly the scenario once; returns (configs, {instance: [(meas, ref, neighbours, actuators)]})."""
    sc = load_scenario(SCENARIO)
    mission = load_mission(sc.mission_path)
    rec: dict[int, list] = {}
    cfgs: dict[int, object] = {}
    orig = ip.vehicle_step

    def spy(cfg, st, meas, ref, nbrs):
        out, new = orig(cfg, st, meas, ref, nbrs)
        cfgs[cfg.instance] = cfg
        rec.setdefault(cfg.instance, []).append((meas, ref, tuple(nbrs), out.actuators))
        return out, new

    ip.vehicle_step = spy
    try:
        ip.run_strategy(sc, mission, "relative", ticks * sc.fleet.dt_s)
    finally:
        ip.vehicle_step = orig
    return [cfgs[i] for i in sorted(cfgs)], rec


def time_vehicle(cfg, inputs: list) -> dict:
    clock = time.perf_counter_ns
    st = initial_state()
    dts = []
    append = dts.append
    mismatches = 0
    for meas, ref, nbrs, act in inputs:
        t0 = clock()
        out, st = vehicle_step(cfg, st, meas, ref, nbrs)
        append(clock() - t0)
        if out.actuators != act:
            mismatches += 1
    dts.sort()
    n = len(dts)
    return {"instance": cfg.instance, "in_neighbours": len(cfg.in_neighbours),
            "median_us": round(statistics.median(dts) / 1e3, 2),
            "p10_us": round(dts[n // 10] / 1e3, 2), "p90_us": round(dts[9 * n // 10] / 1e3, 2),
            "replay_mismatches": mismatches}


def scenario_wall() -> dict:
    sc = load_scenario(SCENARIO)
    mission = load_mission(sc.mission_path)
    t0 = time.perf_counter()
    c0 = time.process_time()
    report, _ = ip.run_strategy(sc, mission, "relative", 30.0)
    total = time.perf_counter() - t0
    cpu = time.process_time() - c0
    # cpu_s: this process's CPU time, the figure that survives a shared, loaded machine
    return {"duration_s": 30.0, "loop_wall_s": round(report["wall_s"], 3), "total_wall_s": round(total, 3),
            "total_cpu_s": round(cpu, 3), "load_avg_1min": os.getloadavg()[0],
            "real_time_factor": round(30.0 / total, 2),
            "events_v1": report["vehicles"][0]["events"]}


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--ticks", type=int, default=30000)
    p.add_argument("--no-scenario", action="store_true")
    a = p.parse_args()
    cfgs, rec = record_inputs(a.ticks)
    per = [time_vehicle(c, rec[c.instance]) for c in cfgs]
    res = {"bench": "controller", "cpu_count": os.cpu_count(), "ticks": a.ticks,
           "vehicle_step": per,
           "vehicle_step_median_us_mean": round(sum(v["median_us"] for v in per) / len(per), 2)}
    if not a.no_scenario:
        res["in_process"] = scenario_wall()
    print(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
