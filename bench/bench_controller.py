"""Per-vehicle controller tick, reference and compiled, and in-process scenario wall time.

    .venv/bin/python bench/bench_controller.py [--ticks 30000] [--repeats 5] [--no-scenario] [--no-compile]

1. Realistic inputs: the paper scenario (decoupled, relative strategy) and the flight helix
   (cascade on the rigid hexa, flight preset) are flown closed loop with the reference
   controller while every vehicle's (measurement, mission sample, neighbour states) and output
   is recorded per call (the wire's float32 rounding and one-exchange neighbour delay).
2. ``vehicle_step`` is replayed on those inputs for each vehicle, from its initial state, timing
   every call with perf_counter_ns; the median [us] per vehicle-tick is the figure of merit
   (target <= 20 us). The replay is checked to reproduce the recorded outputs.
3. ``CompiledController.step`` (autopilot/control/compiled_controller.py) on the same inputs,
   warm, ``--repeats`` replays: the median of the per-replay medians [us]; its outputs are
   checked against the recorded ones (bit for bit: mismatches must be 0).
4. ``warm()``: cold compile (fresh interpreter, NUMBA_CACHE_DIR an empty temporary folder) and
   warm cache load (a second interpreter on that cache), wall and CPU seconds, plus the
   import of numba itself.
5. The in-process scenario: ``run_strategy`` over the full 30 s (target <= 3 s wall).

Prints JSON.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import struct
import sys
import textwrap
import time
from pathlib import Path

import numpy as np

from autopilot.control.compiled_controller import CompiledController, warm
from autopilot.control.vehicle_controller import Measurement, NeighbourState, initial_state, vehicle_step
from autopilot.vehicle_setup import build_vehicle, scenario_graph
from contracts.mission import mission_time_s
from contracts.mission_file import load_mission
from contracts.scenario import load_scenario
from simulator.plant_factory import FleetSimulation
import fleet.in_process as ip

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "bench"))
import numba_cache_timing  # noqa: E402
SCENARIO = ROOT / "missions" / "scenarios" / "paper_scenario.yaml"


FLIGHT = ROOT / "missions" / "scenarios" / "flight_helix.yaml"


def record_inputs(path: Path, ticks: int, strategy: str = "relative") -> tuple[list, dict[int, list]]:
    """Fly the scenario closed loop with the reference for ``ticks`` physics steps; returns
    (configs, {instance: [(meas, ref, neighbours, output)]})."""
    sc = load_scenario(path)
    mission = load_mission(sc.mission_path)
    graph = scenario_graph(sc)
    n = sc.fleet.n_vehicles
    cfgs = [build_vehicle(sc, mission, i, strategy, None, graph) for i in range(n)]
    k_steps = sc.fleet.exchange_steps
    sim = FleetSimulation(sc.fleet, np.random.default_rng(sc.fleet.seed))
    states = [initial_state() for _ in range(n)]
    published: list = [None] * n
    rec: dict[int, list] = {i: [] for i in range(n)}
    for x in range(ticks // k_steps):
        true = sim.true_state()
        noisy = sim.noise.apply(true)
        rows = np.concatenate([noisy.pos_w_m, noisy.vel_w_mps, noisy.euler_rad, noisy.omega_b_rps],
                              axis=1).astype(np.float32).tolist()
        ref = mission.sample(mission_time_s(true.time_us))
        inbox = list(published)
        acts = []
        for i in range(n):
            r = rows[i]
            meas = Measurement((r[0], r[1], r[2]), (r[3], r[4], r[5]), (r[6], r[7], r[8]), (r[9], r[10], r[11]))
            nbrs = [inbox[m] for m in cfgs[i].in_neighbours]
            out, states[i] = vehicle_step(cfgs[i], states[i], meas, ref, nbrs)
            rec[i].append((meas, ref, nbrs, out))
            acts.append(out.actuators)
            published[i] = NeighbourState(i + 1, x + 1, true.time_us, out.att_error_rad, meas.euler_rad)
        act = np.array(acts, dtype=np.float32).astype(np.float64)
        for _ in range(k_steps):
            sim.step(act)
    return cfgs, rec


def _bits(v) -> bytes:
    """An output's exact bits (floats by their IEEE bytes, bools as such)."""
    if isinstance(v, tuple):
        return b"(" + b"".join(_bits(x) for x in v) + b")"
    if type(v) is float:
        return struct.pack("<d", v)
    return repr(v).encode()


def time_vehicle(cfg, inputs: list) -> dict:
    clock = time.perf_counter_ns
    st = initial_state()
    dts = []
    append = dts.append
    mismatches = 0
    for meas, ref, nbrs, want in inputs:
        t0 = clock()
        out, st = vehicle_step(cfg, st, meas, ref, nbrs)
        append(clock() - t0)
        if out != want:
            mismatches += 1
    dts.sort()
    n = len(dts)
    return {"instance": cfg.instance, "in_neighbours": len(cfg.in_neighbours),
            "median_us": round(statistics.median(dts) / 1e3, 2),
            "p10_us": round(dts[n // 10] / 1e3, 2), "p90_us": round(dts[9 * n // 10] / 1e3, 2),
            "replay_mismatches": mismatches}


def time_compiled(cfg, inputs: list, repeats: int) -> dict:
    """CompiledController.step on the inputs, ``repeats`` replays from reset (warm kernel)."""
    clock = time.perf_counter_ns
    ctl = CompiledController(cfg)
    step = ctl.step
    medians = []
    p10 = []
    p90 = []
    mismatches = 0
    for rep in range(repeats):
        ctl.reset()
        dts = []
        append = dts.append
        outs = []
        keep = outs.append
        for meas, ref, nbrs, _ in inputs:
            t0 = clock()
            out = step(meas, ref, nbrs)
            append(clock() - t0)
            keep(out)
        if rep == 0:
            mismatches = sum(_bits(o) != _bits(w[3]) for o, w in zip(outs, inputs))
        dts.sort()
        n = len(dts)
        medians.append(statistics.median(dts) / 1e3)
        p10.append(dts[n // 10] / 1e3)
        p90.append(dts[9 * n // 10] / 1e3)
    return {"instance": cfg.instance, "median_us": round(statistics.median(medians), 2),
            "p10_us": round(statistics.median(p10), 2), "p90_us": round(statistics.median(p90), 2),
            "bit_mismatches": mismatches}


def controller_figures(path: Path, ticks: int, repeats: int) -> dict:
    cfgs, rec = record_inputs(path, ticks)
    ref = [time_vehicle(c, rec[c.instance]) for c in cfgs]
    comp = [time_compiled(c, rec[c.instance], repeats) for c in cfgs]
    mean = lambda rows: round(sum(v["median_us"] for v in rows) / len(rows), 2)  # noqa: E731
    return {"scenario": path.name, "mode": cfgs[0].mode, "calls_per_vehicle": len(rec[0]),
            "vehicle_step": ref, "compiled": comp,
            "vehicle_step_median_us_mean": mean(ref), "compiled_median_us_mean": mean(comp),
            "speedup": round(mean(ref) / mean(comp), 1)}


_WARM_CHILD = textwrap.dedent("""
    import json, time
    w0, c0 = time.perf_counter(), time.process_time()
    import numba
    w1, c1 = time.perf_counter(), time.process_time()
    from autopilot.control import compiled_kernel as K
    from autopilot.control.compiled_controller import warm
    w2, c2 = time.perf_counter(), time.process_time()
    warm()
    w3, c3 = time.perf_counter(), time.process_time()
    s = K.step_kernel.stats
    print(json.dumps({"numba_import_wall_s": round(w1 - w0, 3), "warm_wall_s": round(w3 - w2, 3),
                      "warm_cpu_s": round(c3 - c2, 3), "cache_hits": sum(s.cache_hits.values()),
                      "cache_misses": sum(s.cache_misses.values())}))
""")


def compile_figures() -> dict:
    """warm() cold (empty NUMBA_CACHE_DIR) and from that cache, each in a fresh interpreter."""
    return numba_cache_timing.compile_figures(_WARM_CHILD, ROOT)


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
    p.add_argument("--ticks", type=int, default=30000, help="physics steps recorded per scenario")
    p.add_argument("--repeats", type=int, default=5, help="replays of the compiled controller")
    p.add_argument("--no-scenario", action="store_true")
    p.add_argument("--no-compile", action="store_true", help="skip the cold/warm compile figures")
    a = p.parse_args()
    res: dict = {"bench": "controller", "cpu_count": os.cpu_count(), "ticks": a.ticks,
                 "load_avg_1min": os.getloadavg()[0]}
    if not a.no_compile:
        res["warm"] = compile_figures()  # first: the fresh interpreters find an idle machine
    warm()
    res["paper"] = controller_figures(SCENARIO, a.ticks, a.repeats)
    res["flight"] = controller_figures(FLIGHT, a.ticks, a.repeats)
    if not a.no_scenario:
        res["in_process"] = scenario_wall()
    print(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
