"""SITL throughput of the flying fleets against the lockstep exchange period.

    .venv/bin/python bench/bench_flight_sitl.py [--scenarios missions/scenarios/fleet_flight.yaml,missions/scenarios/fleet16_flight.yaml]
                                                [--exchanges 0.001,0.002] [--duration 4] [--repeats 3] [--json OUT]

Each scenario is flown through real processes (the launcher: Zenoh router, hexa-sim, N
hexa-autopilots) for ``--duration`` sim seconds from the ground (spin-up and take-off), once per
exchange period, the periods interleaved run by run (a shared machine drifts; compare within a
round). Per (scenario, exchange period), medians over the repeats:
  rtf_sim:    hexa-sim's real-time factor after every vehicle answered tick 0 (the throughput)
  startup_s:  wall seconds from hexa-sim's first send until every vehicle answered tick 0
  rtf_end2end, rss_autopilot_mib: as bench_sitl.py
Prints JSON.
"""
from __future__ import annotations

import argparse
import json
import re
import statistics
import sys
import tempfile
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "bench"))

from bench_sitl import one_run, write_wrapper  # noqa: E402


def write_variant(d: Path, scenario: Path, exchange_dt_s: float) -> Path:
    sc = yaml.safe_load(scenario.read_text())
    sc["mission"] = str((scenario.parent / sc["mission"]).resolve())
    sc["exchange_dt_s"] = exchange_dt_s
    sc["name"] = f"{sc.get('name', scenario.stem)}-x{round(exchange_dt_s * 1e6)}"
    out = d / f"{scenario.stem}-x{round(exchange_dt_s * 1e6)}.yaml"
    out.write_text(yaml.safe_dump(sc, sort_keys=False))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenarios", default="missions/scenarios/fleet_flight.yaml,missions/scenarios/fleet16_flight.yaml")
    ap.add_argument("--exchanges", default="0.001,0.002", help="exchange periods to compare [s]")
    ap.add_argument("--duration", type=float, default=4.0, help="sim seconds per run")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", help="also write the JSON here")
    a = ap.parse_args()
    scenarios = [REPO / s for s in a.scenarios.split(",")]
    exchanges = [float(x) for x in a.exchanges.split(",")]
    with tempfile.TemporaryDirectory(prefix="bench_flight_sitl-") as tmp:
        d = Path(tmp)
        python = write_wrapper(d)
        variants = {(s, x): write_variant(d, s, x) for s in scenarios for x in exchanges}
        runs: dict = {key: [] for key in variants}
        one_run(d, variants[(scenarios[0], exchanges[0])], 1.0, python)  # warm-up (numba caches)
        for _ in range(a.repeats):
            for key, path in variants.items():
                r = one_run(d, path, a.duration, python)
                m = re.search(r"\(([0-9.]+) s until every vehicle answered tick 0\)",
                              (r["run_dir"] / "sim.log").read_text())
                r["startup_s"] = float(m.group(1)) if m else float("nan")
                runs[key].append(r)
                print(f"{key[0].name} exchange {key[1] * 1e3:g} ms: rtf {r['rtf_sim']:.2f}, "
                      f"start-up {r['startup_s']:.2f} s", file=sys.stderr, flush=True)
    rows = []
    for (s, x), rs in runs.items():
        rss = [v for r in rs for v in r["rss_mib"]]
        rows.append({"scenario": str(s.relative_to(REPO)), "exchange_dt_s": x, "sim_s": a.duration,
                     "repeats": a.repeats, "rtf_sim": round(statistics.median(r["rtf_sim"] for r in rs), 3),
                     "rtf_sim_all": [round(r["rtf_sim"], 3) for r in rs],
                     "startup_s": round(statistics.median(r["startup_s"] for r in rs), 2),
                     "rtf_end2end": round(statistics.median(r["rtf_end2end"] for r in rs), 3),
                     "rss_autopilot_mib": {"median": round(statistics.median(rss), 1), "max": round(max(rss), 1)}})
    out = json.dumps({"runs": rows}, indent=1)
    print(out)
    if a.json:
        Path(a.json).write_text(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
