"""The simulator's CPU per lockstep exchange: ``hexa-sim`` on a scenario's fleet (rigid plant,
wind, noise, battery) against N trivial clients (bench/trivial_client.py, one process each).

    .venv/bin/python bench/bench_sim_exchange.py [--scenarios S ...] [--exchanges 3000] [--repeats 3]
                                                 [--trees DIR_A DIR_B] [--compute-only]

Per run: the ``hexa-sim`` process's CPU (user + sys, from /proc/PID/stat) from the moment it
prints ``hexa-sim: flying`` (every vehicle answered tick 0: imports, numba cache loads and the
clients' start-up are behind it) to its exit (os.wait4), divided by the exchanges after tick 0.
That is the whole exchange as the lockstep runs it: bundle encode, sockets, barrier, answer
decode, noise, battery and K physics steps. A first short run per tree and scenario fills the
numba cache and is not counted. Beside each run, ``compute_us_per_exchange``: the exchange's
compute alone in a loop without sockets (truth, noise, bundle encode, answer decode and
classification, K physics steps; median over the exchanges after 200), far less noisy than the
whole exchange on a loaded machine. ``--trees`` runs the same measurement on the code of
other source trees (each a checkout root, used as PYTHONPATH with this interpreter), the trees
alternating run by run; the JSON gives every run, the medians per tree and scenario, and the
ratios to the first tree. Default scenarios: fleet_flight.yaml (N = 4) and fleet16_flight.yaml
(N = 16), both with a 2 ms exchange of two 1 ms physics steps.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ["missions/scenarios/fleet_flight.yaml", "missions/scenarios/fleet16_flight.yaml"]
CLOCK_TICK_S = 1.0 / os.sysconf("SC_CLK_TCK")


def _cpu_s(pid: int) -> float:
    """utime + stime of a live process [s] (/proc/PID/stat fields 14 and 15)."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) * CLOCK_TICK_S


def _free_base_port(tree: Path, n: int) -> int:
    sys.path.insert(0, str(tree))
    try:
        from fleet.ports import free_base_port
        return free_base_port(n)
    finally:
        sys.path.pop(0)


def run_once(tree: Path, scenario: str, n: int, exchanges: int, exchange_s: float) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree))
    base = _free_base_port(tree, n)
    sim = subprocess.Popen([sys.executable, "-m", "simulator.cli", "--scenario", str(tree / scenario),
                            "--base-port", str(base), "--duration", f"{exchanges * exchange_s:.6f}"],
                           env=env, cwd=tree, stderr=subprocess.PIPE, text=True)
    clients = []
    try:
        for line in sim.stderr:  # the ports listen once "ready" is printed
            if "hexa-sim: ready" in line:
                break
        clients = [subprocess.Popen([sys.executable, str(tree / "bench" / "trivial_client.py"), "--instance",
                                     str(i), "--base-port", str(base)], env=env, cwd=tree) for i in range(n)]
        cpu_flying = None
        for line in sim.stderr:
            if "hexa-sim: flying" in line:
                cpu_flying = _cpu_s(sim.pid)
                break
        rest = sim.stderr.read()
        _, status, ru = os.wait4(sim.pid, 0)
        sim.returncode = os.waitstatus_to_exitcode(status)
    finally:
        for c in clients:
            try:
                c.wait(timeout=30)
            except subprocess.TimeoutExpired:
                c.kill()
                c.wait()
    if sim.returncode != 0 or cpu_flying is None:
        raise RuntimeError(f"hexa-sim in {tree} failed ({sim.returncode}): {rest.strip()[-500:]}")
    cpu_end = ru.ru_utime + ru.ru_stime
    done = next((ln for ln in rest.splitlines() if "hexa-sim: done" in ln), "")
    return {"tree": str(tree), "scenario": scenario, "n_vehicles": n,
            "us_per_exchange": round(1e6 * (cpu_end - cpu_flying) / (exchanges - 1), 1),
            "rtf": float(done.split("real-time factor ")[1].split()[0]) if "real-time factor " in done else None}


_COMPUTE = r"""
import json, statistics, sys, time
import numpy as np
from contracts.lockstep_codec import actuator_frame, decode_answer, ned_wire_values
from contracts.scenario import load_scenario
from simulator.battery_status import BatteryStatusFrames
from simulator.bundle_encoder import BundleEncoder
from simulator.lockstep_answers import AnswerTracker
from simulator.plant_factory import FleetSimulation
fleet = load_scenario(sys.argv[1]).fleet
n, k, reps = fleet.n_vehicles, fleet.exchange_steps, int(sys.argv[2])
sim = FleetSimulation(fleet, np.random.default_rng(1))
enc, frames = BundleEncoder(n), BatteryStatusFrames(sim.battery)
trackers = [AnswerTracker(t0_us=0, t0_sent=1) for _ in range(n)]
actuators, armed = np.full((n, 6), 0.7), np.ones(n, dtype=bool)
exchange = getattr(sim, "step_exchange", None)
per = []
for r in range(reps):
    t0 = time.perf_counter()
    truth = sim.true_state()
    state = sim.noise.apply(truth)
    out, lens = enc.encode(state, ned_wire_values(state), None, frames.at_exchange(truth.time_us))
    sent = [out[i, :lens[i]].tobytes() for i in range(n)]
    t1 = time.perf_counter()
    answers = [actuator_frame(truth.time_us, (0.7,) * 6, r, i + 1) for i in range(n)]  # the clients' part
    t2 = time.perf_counter()
    for i, data in enumerate(answers):
        answer = decode_answer(data)[3]
        trackers[i].classify(answer, truth.time_us)
        actuators[i] = answer.controls
        armed[i] = answer.armed
    if exchange is not None:
        exchange(actuators.copy(), armed.copy(), k)
    else:
        a, b = actuators.copy(), armed.copy()
        for _ in range(k):
            sim.step(a, b)
    t3 = time.perf_counter()
    if r >= 200:
        per.append((t1 - t0) + (t3 - t2))
print(json.dumps(1e6 * statistics.median(per)))
"""


def compute_once(tree: Path, scenario: str, exchanges: int) -> float:
    """The exchange's compute alone, without sockets (a model of the server's loop: truth, noise,
    bundle encode, answer decode and classification, physics): median us per exchange."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    res = subprocess.run([sys.executable, "-c", _COMPUTE, str(tree / scenario), str(exchanges)], env=env, cwd=tree,
                         capture_output=True, text=True, check=True)
    return round(json.loads(res.stdout), 1)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenarios", nargs="+", default=SCENARIOS)
    p.add_argument("--exchanges", type=int, default=3000, help="exchanges per run")
    p.add_argument("--repeats", type=int, default=3, help="runs per tree and scenario")
    p.add_argument("--trees", nargs="+", type=Path, default=[ROOT], help="source trees to compare (default: this one)")
    p.add_argument("--compute-only", action="store_true", help="only the compute figure (no hexa-sim runs)")
    a = p.parse_args()
    sys.path.insert(0, str(ROOT))
    from contracts.scenario import load_scenario
    fleets = {s: load_scenario(ROOT / s).fleet for s in a.scenarios}
    trees = [t.resolve() for t in a.trees]
    t0 = time.monotonic()
    for s in [] if a.compute_only else a.scenarios:  # fill each tree's numba cache first (a cold compile outlasts the clients' patience)
        for tree in trees:
            for _ in range(2):
                try:
                    run_once(tree, s, fleets[s].n_vehicles, 50, fleets[s].exchange_dt_s)
                    break
                except RuntimeError as err:
                    print(f"warm-up: {err}", file=sys.stderr, flush=True)
    runs = []
    for _ in range(a.repeats):
        for s in a.scenarios:
            for tree in trees:  # the trees alternate run by run
                run = ({"tree": str(tree), "scenario": s, "n_vehicles": fleets[s].n_vehicles} if a.compute_only else
                       run_once(tree, s, fleets[s].n_vehicles, a.exchanges, fleets[s].exchange_dt_s))
                run["compute_us_per_exchange"] = compute_once(tree, s, a.exchanges)
                runs.append(run)
                print(json.dumps(runs[-1]), file=sys.stderr, flush=True)
    result: dict = {"bench": "sim_exchange", "exchanges_per_run": a.exchanges, "repeats": a.repeats,
                    "load_avg_1min": os.getloadavg()[0]}
    for key in ("compute_us_per_exchange",) if a.compute_only else ("us_per_exchange", "compute_us_per_exchange"):
        medians: dict = {}
        for s in a.scenarios:
            for tree in trees:
                vals = [r[key] for r in runs if r["scenario"] == s and r["tree"] == str(tree)]
                medians.setdefault(s, {})[str(tree)] = statistics.median(vals)
        result[f"median_{key}"] = medians
        result[f"ratio_{key}"] = {s: {t: round(v / m[str(trees[0])], 3) for t, v in m.items()} for s, m in medians.items()}
    result.update(wall_s=round(time.monotonic() - t0, 1), runs=runs)
    print(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
