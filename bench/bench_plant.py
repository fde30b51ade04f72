"""Plant throughput: steps per second and µs per step for N = 1, 4, 16 vehicles, both plants.

Usage: ``python bench/bench_plant.py [--steps 5000] [--repeats 5]``. Prints one JSON object;
each figure is the median over the repeats, after a warm-up that triggers the numba JIT.
Wall-clock timing lives here, in the bench, never in the core.
"""
from __future__ import annotations

import argparse
import json
import platform
import statistics
import time

import numpy as np

from contracts.airframe import load_airframe
from contracts.scenario import Spawn
from simulator.paper_plant import PaperFleetPlant
from simulator.rigid_plant import RigidFleetPlant


def _time_plant(plant, actuators: np.ndarray, wind: np.ndarray, steps: int) -> float:
    t0 = time.perf_counter()
    for _ in range(steps):
        plant.step(actuators, wind)
    return (time.perf_counter() - t0) / steps


def bench(steps: int, repeats: int) -> dict:
    rigid_af, paper_af = load_airframe("hexa_2kg"), load_airframe("paper")
    out: dict = {"steps_per_repeat": steps, "repeats": repeats, "python": platform.python_version(),
                 "results": []}
    for kind in ("rigid", "paper"):
        for n in (1, 4, 16):
            spawns = [Spawn((float(i), 0.0, 5.0), (0.05, -0.05, 0.1)) for i in range(n)]
            rng = np.random.default_rng(0)
            wind = rng.normal(0.0, 1.0, (n, 3))
            if kind == "rigid":
                make = lambda: RigidFleetPlant(rigid_af, spawns, 0.001)  # noqa: E731
                act = np.full((n, 6), rigid_af.hover_command()) + rng.uniform(-0.01, 0.01, (n, 6))
            else:
                make = lambda: PaperFleetPlant(paper_af, spawns, 0.001, True, 0.1)  # noqa: E731
                act = rng.uniform(-5.0, 5.0, (n, 6))
            _time_plant(make(), act, wind, 50)                          # JIT warm-up
            per_step = [_time_plant(make(), act, wind, steps) for _ in range(repeats)]
            med = statistics.median(per_step)
            out["results"].append({"plant": kind, "n_vehicles": n, "us_per_step": round(med * 1e6, 3),
                                   "steps_per_s": round(1.0 / med),
                                   "vehicle_steps_per_s": round(n / med)})
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args()
    print(json.dumps(bench(a.steps, a.repeats), indent=2))


if __name__ == "__main__":
    main()
