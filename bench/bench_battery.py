"""What the battery costs the simulator: µs per physics step of ``FleetBattery.step`` alone and
of ``FleetSimulation.step`` with and without it (rigid hexa_2kg, 1 ms steps, N = 1, 4, 16).

Usage: ``python bench/bench_battery.py [--steps 20000] [--repeats 7]``. Prints one JSON
object; each figure is the median over the repeats (the with/without runs interleaved), after
a warm-up that triggers the numba JIT. Wall-clock timing lives here, in the bench, never in
the core.
"""
from __future__ import annotations

import argparse
import json
import platform
import statistics
import time

import numpy as np

from contracts.scenario import FleetConfig, PlantConfig, Spawn
from simulator.plant_factory import FleetSimulation


def _sim(n: int, battery: bool) -> FleetSimulation:
    fleet = FleetConfig(plant=PlantConfig(kind="rigid", airframe="hexa_2kg"),
                        spawns=tuple(Spawn((2.0 * i, 0.0, 5.0)) for i in range(n)), dt_s=0.001)
    sim = FleetSimulation(fleet, np.random.default_rng(1))
    if not battery:
        sim.battery = None  # the same plant, wind and noise; no pack drawn
    return sim


def _per_step(fn, steps: int) -> float:
    t0 = time.perf_counter()
    for _ in range(steps):
        fn()
    return (time.perf_counter() - t0) / steps * 1e6


def bench(steps: int, repeats: int) -> dict:
    out: dict = {"steps_per_repeat": steps, "repeats": repeats, "python": platform.python_version(), "results": []}
    for n in (1, 4, 16):
        act = np.full((n, 6), 0.5)
        armed = np.ones(n, dtype=bool)
        with_b, without_b = _sim(n, True), _sim(n, False)
        speeds = with_b.plant.rotor_speeds_view_radps()
        for s in (with_b, without_b):
            s.step(act, armed)
        rows = {"battery_step_us": [], "sim_step_with_us": [], "sim_step_without_us": []}
        for _ in range(repeats):
            rows["battery_step_us"].append(_per_step(lambda: with_b.battery.step(speeds, armed), steps))
            rows["sim_step_with_us"].append(_per_step(lambda: with_b.step(act, armed), steps))
            rows["sim_step_without_us"].append(_per_step(lambda: without_b.step(act, armed), steps))
        med = {k: round(statistics.median(v), 3) for k, v in rows.items()}
        med["difference_us"] = round(med["sim_step_with_us"] - med["sim_step_without_us"], 3)
        out["results"].append({"n_vehicles": n, **med})
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=20000)
    p.add_argument("--repeats", type=int, default=7)
    a = p.parse_args()
    print(json.dumps(bench(a.steps, a.repeats), indent=1))


if __name__ == "__main__":
    main()
