"""What the raw feed costs per exchange against the state feed, both sides, no sockets:

* simulator: the sensor models' sample (``SensorSuite.sample``) and the raw bundles of the
  fleet (``RawBundleEncoder.encode``), each alone, against the state feed's
  ``ned_wire_values`` + ``BundleEncoder.encode`` (compiled), N = 1, 4, 16; and the in-process
  runner's twin of the decode (``sensors_as_received``) of one sample;
* autopilot: one vehicle's bundle decoded, ``decode_raw_bundle`` (into ``VehicleSensors``)
  against ``decode_vehicle_bundle``, with and without a HIL_GPS in the bundle.

Usage: ``python bench/bench_raw_feed.py [--exchanges 2000] [--repeats 5]``. Prints one JSON
object of medians over the repeats [us]. Wall-clock timing lives here, in the bench.
"""
from __future__ import annotations

import argparse
import json
import platform
import statistics
import time

import numpy as np

from contracts.geodesy import GeoHome
from contracts.lockstep_codec import decode_vehicle_bundle, ned_wire_values
from contracts.raw_bundle import decode_raw_bundle, sensors_as_received
from contracts.scenario import FleetConfig, PlantConfig, Spawn
from contracts.sensor_models import SensorConfig
from simulator.bundle_encoder import BundleEncoder
from simulator.plant_factory import FleetSimulation
from simulator.raw_bundle_encoder import RawBundleEncoder


def _sim(n: int) -> FleetSimulation:
    fleet = FleetConfig(plant=PlantConfig(kind="rigid", airframe="hexa_2kg"),
                        spawns=tuple(Spawn((2.0 * i, 0.0, 5.0)) for i in range(n)), dt_s=0.001,
                        exchange_steps=2, sensors=SensorConfig(feed="raw"))
    return FleetSimulation(fleet, np.random.default_rng(1))


def _median_us(fn, count: int, repeats: int) -> float:
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(count):
            fn()
        runs.append((time.perf_counter() - t0) / count * 1e6)
    return statistics.median(runs)


def bench(exchanges: int, repeats: int) -> dict:
    out: dict = {"exchanges_per_repeat": exchanges, "repeats": repeats, "python": platform.python_version(),
                 "simulator_us_per_exchange": [], "autopilot_us_per_bundle": {}}
    for n in (1, 4, 16):
        sim = _sim(n)
        truth = sim.true_state()
        state_enc, raw_enc = BundleEncoder(n), RawBundleEncoder(n, GeoHome())
        state_enc.encode(truth, ned_wire_values(truth))          # compile / load the kernel
        suite = sim.sensors

        imu, fixes = suite.sample(truth)
        out["simulator_us_per_exchange"].append({
            "n_vehicles": n,
            "state": _median_us(lambda: state_enc.encode(truth, ned_wire_values(truth)), exchanges, repeats),
            "raw_sample": _median_us(lambda: suite.sample(truth), exchanges, repeats),
            "raw_encode": _median_us(lambda: raw_enc.encode(truth, imu, fixes, suite.specific_force_frd_mps2),
                                     exchanges, repeats),
            "raw_twin": _median_us(lambda: sensors_as_received(imu, fixes), exchanges, repeats)})
    sim = _sim(1)
    truth = sim.true_state()
    state_bundle = BundleEncoder(1).encode(truth, ned_wire_values(truth))
    state_bytes = state_bundle[0][0, :state_bundle[1][0]].tobytes()
    suite, enc = sim.sensors, RawBundleEncoder(1, GeoHome())
    bundles = {}
    while len(bundles) < 2:   # one bundle without and one with a HIL_GPS (the suite's clock moves on)
        imu, fixes = suite.sample(truth)
        bundles.setdefault("raw_with_gps" if fixes else "raw", enc.encode(truth, imu, fixes,
                                                                          suite.specific_force_frd_mps2)[0])
        truth = type(truth)(**{**truth.__dict__, "time_us": truth.time_us + 2000})
    a = out["autopilot_us_per_bundle"]
    a["state"] = _median_us(lambda: decode_vehicle_bundle(state_bytes), exchanges, repeats)
    for name, data in bundles.items():
        assert decode_raw_bundle(data, 0) is not None
        a[name] = _median_us(lambda d=data: decode_raw_bundle(d, 0), exchanges, repeats)
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--exchanges", type=int, default=2000)
    p.add_argument("--repeats", type=int, default=5)
    a = p.parse_args()
    print(json.dumps(bench(a.exchanges, a.repeats), indent=1))


if __name__ == "__main__":
    main()
