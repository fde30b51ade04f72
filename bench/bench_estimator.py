"""The onboard estimator (autopilot/estimation/): cost per exchange, compile time, consistency.

    .venv/bin/python bench/bench_estimator.py [--repeats 3] [--runs 30] [--no-compile] [--no-study]

1. Cost: a 30 s synthetic helix flight (tests/estimation/synthetic_flight.py: IMU, baro and
   magnetometer every 2 ms exchange, GPS at 5 Hz 120 ms late) replayed through a warm
   ``ErrorStateEkf``; every call timed with perf_counter_ns, both ``step_input`` (the prepared
   input row: the kernel call and its argument passing) and ``step`` (the Python API with
   tuples, what a vehicle tick calls). Median, p90, p99 and max [us]; the median of the
   exchanges that rebuilt the output predictor from a corrected horizon (a fusion: about one
   exchange in ten here) and of those that did not.
2. ``warm()``: cold compile (fresh interpreter, NUMBA_CACHE_DIR an empty temporary folder) and
   the load from that cache (a second fresh interpreter), wall seconds.
3. Study: ``--runs`` seeded helix flights (seeds 0..runs-1, not the tests' seeds), each filter
   started from an error drawn from its initial covariance: NEES of position, velocity and
   attitude at the fusion horizon averaged over the runs, from 5 s on (its time mean and the
   fraction of instants inside the two-sided 95 % chi-square band for 3 x runs dof), the worst
   bias errors after 25 s, and the output position / velocity RMS of the delayed-horizon
   filter against the same filter fusing the delayed GPS as current.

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

import numpy as np
from scipy.stats import chi2

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests" / "estimation"))
sys.path.insert(0, str(ROOT / "bench"))
import numba_cache_timing  # noqa: E402

from autopilot.estimation import ekf_kernel as K  # noqa: E402
from autopilot.estimation.error_state_ekf import ErrorStateEkf, GpsSample, warm  # noqa: E402
from autopilot.estimation.estimator_params import EstimatorParams  # noqa: E402
from filter_replay import nees, replay  # noqa: E402
from synthetic_flight import Helix, SensorModel, fly, initial_error_state  # noqa: E402

_WARM_CHILD = """
import json, time
w0 = time.perf_counter()
from autopilot.estimation import error_state_ekf as E
w1 = time.perf_counter()
E.warm()
w2 = time.perf_counter()
print(json.dumps({"import_wall_s": round(w1 - w0, 3), "warm_wall_s": round(w2 - w1, 3)}))
"""


def compile_figures() -> dict:
    """warm() cold (empty NUMBA_CACHE_DIR) and from that cache, each in a fresh interpreter."""
    return numba_cache_timing.compile_figures(_WARM_CHILD, ROOT)


def _stats(ns: list[int]) -> dict:
    us = np.array(ns) / 1000.0
    return {"median_us": round(float(np.median(us)), 3), "p90_us": round(float(np.percentile(us, 90)), 3),
            "p99_us": round(float(np.percentile(us, 99)), 3), "max_us": round(float(us.max()), 3)}


def step_cost(repeats: int) -> dict:
    warm()
    flight = fly(Helix(), 30.0, np.random.default_rng(0))
    rows = flight.inputs
    # the same exchanges as Python arguments, for step()
    calls = []
    for r in rows:
        gps = None
        if r[K.IN_GPS_NEW]:
            gps = GpsSample(tuple(r[K.IN_GPS_POS:K.IN_GPS_POS + 3]), tuple(r[K.IN_GPS_VEL:K.IN_GPS_VEL + 3]),
                            float(r[K.IN_GPS_EPH]), float(r[K.IN_GPS_EPV]), float(r[K.IN_GPS_SACC]))
        calls.append((float(r[K.IN_T]), float(r[K.IN_DT]), tuple(r[K.IN_GYRO:K.IN_GYRO + 3]),
                      tuple(r[K.IN_ACC:K.IN_ACC + 3]), gps, float(r[K.IN_BARO_HGT]),
                      tuple(r[K.IN_MAG:K.IN_MAG + 3])))
    ekf = ErrorStateEkf()
    clock = time.perf_counter_ns
    med_input, med_step, all_input, all_step, replay_ns, plain_ns = [], [], [], [], [], []
    for _ in range(repeats):
        ekf.reset(0.0, flight.p[0], flight.v[0], flight.quat(0))
        ns = []
        for r in rows:
            t0 = clock()
            ret = ekf.step_input(r)
            t1 = clock()
            ns.append(t1 - t0)
            (replay_ns if ret & K.RET_CORRECTED else plain_ns).append(t1 - t0)
        med_input.append(statistics.median(ns))
        all_input += ns
        ekf.reset(0.0, flight.p[0], flight.v[0], flight.quat(0))
        ns = []
        for c in calls:
            t0 = clock()
            ekf.step(*c)
            ns.append(clock() - t0)
        med_step.append(statistics.median(ns))
        all_step += ns
    return {"exchanges": len(rows), "repeats": repeats,
            "step_input": {**_stats(all_input), "median_of_medians_us": round(statistics.median(med_input) / 1000, 3)},
            "step": {**_stats(all_step), "median_of_medians_us": round(statistics.median(med_step) / 1000, 3)},
            "step_input_with_output_replay": {**_stats(replay_ns), "share": round(len(replay_ns) / len(all_input), 3)},
            "step_input_without_replay": _stats(plain_ns)}


def study(runs: int) -> dict:
    sensors = SensorModel()
    params = EstimatorParams(init_pos_sd_m=0.5, init_vel_sd_mps=0.3, init_tilt_sd_rad=0.02, init_yaw_sd_rad=0.05,
                             init_gyro_bias_sd_radps=sensors.gyro_turn_on_sd,
                             init_accel_bias_sd_mps2=sensors.accel_turn_on_sd)
    recs, delay = [], []
    for seed in range(runs):
        rng = np.random.default_rng(seed)
        flight = fly(Helix(), 30.0, rng, sensors)
        p0, v0, q0, _, _ = initial_error_state(flight, rng, np.sqrt(params.init_variances()))
        ekf = ErrorStateEkf(params)
        ekf.reset(0.0, p0, v0, q0)
        recs.append(replay(ekf, flight, every=250))
        rms = []
        for p in (EstimatorParams(), EstimatorParams(gps_delay_s=0.0)):
            e = ErrorStateEkf(p)
            e.reset(0.0, flight.p[0], flight.v[0], flight.quat(0))
            r = replay(e, flight, every=10)
            late = r.t_out >= 5.0
            rms.append([float(np.sqrt(np.mean(np.sum(r.pos_err_out[late] ** 2, axis=1)))),
                        float(np.sqrt(np.mean(np.sum(r.vel_err_out[late] ** 2, axis=1))))])
        delay.append(rms)
    t = recs[0].t_hor
    lo, hi = chi2.ppf(0.025, 3 * runs) / runs, chi2.ppf(0.975, 3 * runs) / runs
    out = {"runs": runs, "band": [round(lo, 3), round(hi, 3)]}
    for name, first in (("position", 0), ("velocity", 3), ("attitude", 6)):
        avg = np.mean([nees(r, first) for r in recs], axis=0)[t >= 5.0]
        out[f"nees_{name}_mean"] = round(float(avg.mean()), 3)
        out[f"nees_{name}_fraction_in_band"] = round(float(np.mean((avg >= lo) & (avg <= hi))), 3)
    late = t >= 25.0
    out["gyro_bias_worst_after_25s_radps"] = float(max(np.abs(r.bias_err[late, 0:3]).max() for r in recs))
    out["accel_bias_worst_after_25s_mps2"] = float(max(np.abs(r.bias_err[late, 3:6]).max() for r in recs))
    d = np.array(delay)
    out["delay_position_rms_m"] = {"horizon": round(float(d[:, 0, 0].mean()), 3),
                                   "as_current": round(float(d[:, 1, 0].mean()), 3),
                                   "ratio_mean": round(float(np.mean(d[:, 0, 0] / d[:, 1, 0])), 3)}
    out["delay_velocity_rms_mps"] = {"horizon": round(float(d[:, 0, 1].mean()), 3),
                                     "as_current": round(float(d[:, 1, 1].mean()), 3),
                                     "ratio_mean": round(float(np.mean(d[:, 0, 1] / d[:, 1, 1])), 3)}
    return out


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--repeats", type=int, default=3, help="replays of the 30 s flight for the timing")
    p.add_argument("--runs", type=int, default=30, help="seeded flights of the consistency study")
    p.add_argument("--no-compile", action="store_true")
    p.add_argument("--no-study", action="store_true")
    a = p.parse_args()
    res: dict = {"bench": "estimator", "cpu_count": os.cpu_count(), "load_avg_1min": os.getloadavg()[0]}
    if not a.no_compile:
        res["warm"] = compile_figures()
    res["cost"] = step_cost(a.repeats)
    if not a.no_study:
        res["study"] = study(a.runs)
    print(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
