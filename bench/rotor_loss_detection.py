"""How fast the rotor-loss detector names a cut rotor, and how quiet it stays in a healthy
hover (docs/rotor_failure.md §4).

    .venv/bin/python bench/rotor_loss_detection.py [--scenario missions/scenarios/fleet_flight.yaml]
        [--seeds 1,2,3] [--failure-s 2.0] [--healthy-s 20] [--json OUT]

In process (fleet/rotor_failure_hover.py): vehicle 0 of the scenario hovers under its wind
and noise; per seed and rotor (1..6) the rotor is cut (OFF) at ``--failure-s`` and the time to
the detector's latch is recorded; per seed a healthy hover of ``--healthy-s`` gives the largest
filtered residual and whether anything was flagged. Prints JSON: per rotor the detection
delays [s] over the seeds, which rotor was named and the largest roll/pitch up to the latch
(the vehicle is still flown by the healthy mixer), per seed the healthy figures.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from contracts.config_error import ConfigError  # noqa: E402
from contracts.scenario import load_scenario  # noqa: E402
from fleet.rotor_failure_hover import fly_hover  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default=str(ROOT / "missions" / "scenarios" / "fleet_flight.yaml"))
    ap.add_argument("--seeds", default="1,2,3", help="comma-separated seeds (wind gusts and noise)")
    ap.add_argument("--failure-s", type=float, default=2.0, help="when the rotor is cut [s]")
    ap.add_argument("--healthy-s", type=float, default=20.0, help="length of the healthy hover [s]")
    ap.add_argument("--json", type=Path, default=None, help="also write the JSON here")
    args = ap.parse_args(argv)
    try:
        scenario = load_scenario(args.scenario)
        seeds = [int(s) for s in args.seeds.split(",")]
    except (ConfigError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    rotors = {}
    for rotor in range(6):
        rows = []
        for seed in seeds:
            r = fly_hover(scenario, args.failure_s + 1.0, failure=(args.failure_s, rotor, "off"), seed=seed)
            rows.append({"seed": seed, "named": None if r.detected_rotor is None else r.detected_rotor + 1,
                         "delay_s": None if r.detected_s is None else round(r.detected_s - r.failure_s, 4),
                         "tilt_at_detection_deg": round(math.degrees(r.max_tilt_rad), 2)})
        delays = [x["delay_s"] for x in rows if x["delay_s"] is not None]
        rotors[str(rotor + 1)] = {"runs": rows, "all_named_right": all(x["named"] == rotor + 1 for x in rows),
                                  "max_delay_s": max(delays) if delays else None}
    healthy = []
    for seed in seeds:
        r = fly_hover(scenario, args.healthy_s, failure=None, seed=seed)
        healthy.append({"seed": seed, "false_alarm": r.detected_rotor is not None,
                        "max_residual_radps2": round(r.max_residual_radps2, 3), "crashed": r.crashed_s is not None})
    result = {"scenario": scenario.path, "failure_s": args.failure_s, "rotors": rotors,
              "healthy_hover_s": args.healthy_s, "healthy": healthy}
    text = json.dumps(result, indent=1)
    print(text)
    if args.json:
        args.json.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
