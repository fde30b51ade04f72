"""Flight-mode acceptance study (issue 6): the cascade on the rigid hexa_2kg, JSON out.

    python bench/flight_study.py [--scenario missions/flight_helix.yaml] [--seeds 10]
        [--duration 30] [--long 120] [--scales 1.0,1.5,2,3] [--set NAME=VALUE ...]
        [--only acceptance,long,attitude,scale] [--strategy relative|switching|fixed] [--jobs 1]
        --json OUT

Runs, all in process (fleet.in_process.run_strategy; trigger strategy: ``--strategy``,
default the scenario's ``controller.strategy``; ``--jobs`` runs that many flights in parallel
processes — each is deterministic in its seed, so the figures do not depend on ``--jobs``):
  * acceptance: seeds 1..N x ``--duration`` s with the scenario's wind and noise; per seed and
    vehicle: envelope violations (every 1 ms sample, true state), worst normalised margin,
    RMS position error after 5 s, actuator events per channel as two fractions: events / 1 ms
    physics ticks (the report's ``event_fraction``; the paper's 30000 samples in 30 s) and
    events / attitude-loop samples (= the first × RATE_INNER_DIV: the trigger is checked only
    on the inner loop's samples, spec §2.8), and the saturated fraction;
  * long: one ``--long`` s run (seed 1): diverged or not, violations, worst margin;
  * attitude: the paper's initial attitude errors (controller-spec §5.1, UAV1..4) on the
    spawns, seed 1: recovered (no divergence), violations, worst margin, max attitude error
    after 5 s;
  * scale (only if the acceptance set has a violation or a divergence): the envelope margins
    scaled uniformly about each reference, k_a, k_b -> s k_a, s k_b, for each s of ``--scales``
    in increasing order over all seeds; the first s with zero violations is the tightest
    uniform scale that holds.
Costs ~5 s of wall time per 30 s 4-vehicle run on one core. Every part is also a sweep, with the
same figures: `missions/sweeps/flight_acceptance.yaml` (a test compares two seeds with
docs/flight_study.json), `missions/sweeps/flight_long_and_tilted.yaml` (the 120 s run, level and
tilted: worst margins 0.8147 and 0.8110 as in docs/flight_study.json) and an `envelope_scale`
axis for the scale search; this script stays for the JSON layout of docs/flight_study.json.
"""
from __future__ import annotations

import argparse
import concurrent.futures
import dataclasses
import json
import sys
import time
from pathlib import Path


ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from autopilot.core.params import load_params  # noqa: E402
from autopilot.core.trigger import STRATEGIES  # noqa: E402
from contracts.mission import Mission  # noqa: E402
from contracts.mission_file import load_mission  # noqa: E402
from contracts.scenario import Scenario, load_scenario  # noqa: E402
from fleet.cli import json_safe  # noqa: E402
from fleet.envelope_scale import scale_envelope  # noqa: E402
from fleet.in_process import run_strategy  # noqa: E402

#: the paper's initial attitudes (controller-spec §5.1), UAV1..4 [rad]
PAPER_INITIAL_EULER = ((0.1, 0.2, 0.2), (0.2, 0.1, 0.2), (0.3, 0.4, 0.1), (0.5, 0.1, 0.5))


def with_seed(scenario: Scenario, seed: int) -> Scenario:
    return dataclasses.replace(scenario, fleet=dataclasses.replace(scenario.fleet, seed=seed))


def with_spawn_attitudes(scenario: Scenario, eulers) -> Scenario:
    spawns = tuple(dataclasses.replace(s, euler_rad=tuple(e)) for s, e in zip(scenario.fleet.spawns, eulers))
    return dataclasses.replace(scenario, fleet=dataclasses.replace(scenario.fleet, spawns=spawns))


def inner_divisor(scenario: Scenario, strategy: str, overrides: dict[str, float]) -> int:
    """RATE_INNER_DIV of vehicle 1 under the scenario's and the study's overrides [ticks]."""
    ov = {**dict(scenario.controller.overrides), "TRIG_STRATEGY": float(STRATEGIES.index(strategy)), **overrides}
    return load_params(scenario.controller.preset, 0, ov).rates.inner_divisor


def summarise(report: dict, inner_div: int = 1) -> dict:
    """The figures of one run (worst over vehicles, and per vehicle); ``inner_div``: attitude-loop
    period [ticks], the factor from events / tick to events / attitude-loop sample."""
    vs = report["vehicles"]
    per = [{"sysid": v["sysid"],
            "violations": sum(v["envelope_violations"].values()),
            "first_violation_s": v["first_violation_s"],
            "min_normalised_margin": min(v["min_normalised_margin"].values()),
            "rms_error_m_after_5s": v["rms_error_m_after_5s"],
            "event_fraction": v["event_fraction"],
            "events_per_inner_sample": {q: f * inner_div for q, f in v["event_fraction"].items()},
            "saturated_fraction": v["saturated_fraction"],
            "attitude_error_max_after_5s_rad": v["attitude_error_rad"]["max_after_5s"]} for v in vs]
    return {"diverged_at_s": report["diverged_at_s"], "wall_s": report["wall_s"],
            "violations": sum(p["violations"] for p in per),
            "worst_margin": min(p["min_normalised_margin"] for p in per),
            "inner_div": inner_div,
            "max_event_fraction": max(max(p["event_fraction"].values()) for p in per),
            "min_event_fraction": min(min(p["event_fraction"].values()) for p in per),
            "max_events_per_inner_sample": max(max(p["events_per_inner_sample"].values()) for p in per),
            "max_rms_error_m_after_5s": max(max(p["rms_error_m_after_5s"].values()) for p in per),
            "vehicles": per}


def fly(scenario: Scenario, mission: Mission, duration_s: float, overrides: dict[str, float],
        strategy: str = "relative") -> dict:
    report, _ = run_strategy(scenario, mission, strategy, duration_s, extra_overrides=overrides)
    return summarise(report, inner_divisor(scenario, strategy, overrides))


def fly_all(jobs: int, tasks: list[tuple]) -> list[dict]:
    """``fly(*task)`` for each task, in order; in ``jobs`` worker processes when jobs > 1."""
    if jobs <= 1:
        return [fly(*t) for t in tasks]
    with concurrent.futures.ProcessPoolExecutor(max_workers=jobs) as pool:
        return list(pool.map(fly, *zip(*tasks)))


def _ok(run: dict) -> bool:
    return run["diverged_at_s"] is None and run["violations"] == 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default=str(ROOT / "missions" / "flight_helix.yaml"))
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--long", type=float, default=120.0)
    ap.add_argument("--scales", default="1.1,1.25,1.5,2.0,3.0")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    ap.add_argument("--only", default="acceptance,long,attitude,scale")
    ap.add_argument("--strategy", choices=STRATEGIES, default=None,
                    help="trigger strategy (default: the scenario's controller.strategy)")
    ap.add_argument("--jobs", type=int, default=1, help="flights run in parallel processes")
    ap.add_argument("--json", required=True)
    a = ap.parse_args(argv)
    overrides = {k: float(v) for k, _, v in (s.partition("=") for s in a.set)}
    parts = set(a.only.split(","))
    scenario = load_scenario(a.scenario)
    mission = load_mission(scenario.mission_path)
    seeds = list(range(1, a.seeds + 1))
    strategy = a.strategy or scenario.controller.strategy
    out: dict = {"scenario": a.scenario, "preset": scenario.controller.preset, "overrides": overrides,
                 "strategy": strategy, "inner_div": inner_divisor(scenario, strategy, overrides),
                 "duration_s": a.duration, "seeds": seeds, "noise": dataclasses.asdict(scenario.fleet.noise),
                 "wind": dataclasses.asdict(scenario.fleet.wind)}
    t0 = time.perf_counter()
    tasks: list[tuple] = []
    if "acceptance" in parts:
        tasks += [(with_seed(scenario, s), mission, a.duration, overrides, strategy) for s in seeds]
    if "long" in parts and a.long > 0:
        tasks.append((with_seed(scenario, 1), mission, a.long, overrides, strategy))
    if "attitude" in parts:
        tasks.append((with_spawn_attitudes(with_seed(scenario, 1), PAPER_INITIAL_EULER), mission, a.duration,
                      overrides, strategy))
    results = iter(fly_all(a.jobs, tasks))
    if "acceptance" in parts:
        runs = []
        for s in seeds:
            r = next(results)
            runs.append({"seed": s, **r})
            print(f"seed {s}: diverged {r['diverged_at_s']}, violations {r['violations']}, worst margin "
                  f"{r['worst_margin']:.3f}, event fraction {r['min_event_fraction']:.3f}-{r['max_event_fraction']:.3f} "
                  f"of ticks ({r['max_events_per_inner_sample']:.3f} of inner samples), max RMS after 5 s "
                  f"{1000 * r['max_rms_error_m_after_5s']:.1f} mm", flush=True)
        out["acceptance"] = {"runs": runs, "all_hold": all(_ok(r) for r in runs),
                             "violations": sum(r["violations"] for r in runs),
                             "worst_margin": min(r["worst_margin"] for r in runs),
                             "max_event_fraction": max(r["max_event_fraction"] for r in runs),
                             "min_event_fraction": min(r["min_event_fraction"] for r in runs),
                             "max_events_per_inner_sample": max(r["max_events_per_inner_sample"] for r in runs),
                             "max_rms_error_m_after_5s": max(r["max_rms_error_m_after_5s"] for r in runs)}
    if "long" in parts and a.long > 0:
        r = next(results)
        out["long"] = {"duration_s": a.long, **r}
        print(f"long {a.long:g} s: diverged {r['diverged_at_s']}, violations {r['violations']}, "
              f"worst margin {r['worst_margin']:.3f}, max event fraction {r['max_event_fraction']:.3f}", flush=True)
    if "attitude" in parts:
        r = next(results)
        out["initial_attitude_error"] = {"euler_rad": PAPER_INITIAL_EULER, **r}
        print(f"initial attitude errors: diverged {r['diverged_at_s']}, violations {r['violations']}, "
              f"worst margin {r['worst_margin']:.3f}, max event fraction {r['max_event_fraction']:.3f}", flush=True)
    acc = out.get("acceptance")
    if "scale" in parts and acc is not None and not acc["all_hold"]:
        search = []
        for scale in sorted(float(x) for x in a.scales.split(",")):
            m = scale_envelope(mission, scale)
            flown = fly_all(a.jobs, [(with_seed(scenario, s), m, a.duration, overrides, strategy) for s in seeds])
            runs = [{"seed": s, **r} for s, r in zip(seeds, flown)]
            holds = all(_ok(r) for r in runs)
            search.append({"scale": scale, "holds": holds, "violations": sum(r["violations"] for r in runs),
                           "worst_margin": min(r["worst_margin"] for r in runs),
                           "failed_seeds": [r["seed"] for r in runs if not _ok(r)]})
            print(f"scale {scale:g}: holds {holds}, failed seeds {search[-1]['failed_seeds']}", flush=True)
            if holds:
                break
        out["scale_search"] = {"steps": search,
                               "tightest_holding_scale": next((s["scale"] for s in search if s["holds"]), None)}
    out["wall_s"] = time.perf_counter() - t0
    Path(a.json).parent.mkdir(parents=True, exist_ok=True)
    Path(a.json).write_text(json.dumps(json_safe(out), indent=1) + "\n")
    print(f"report: {a.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
