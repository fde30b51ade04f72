"""How fast the rotor-loss detector names a cut rotor, and how quiet it stays in a healthy
hover (docs/rotor_failure.md §4).

    .venv/bin/python bench/rotor_loss_detection.py [--scenario missions/scenarios/fleet_flight.yaml]
        [--seeds 1,2,3] [--failure-s 2.0] [--healthy-s 20] [--recovery-s 12] [--layouts PNPNPN,PPNNPN]
        [--helix-scenario missions/scenarios/flight_helix.yaml] [--helix-s 30] [--json OUT]

In process (fleet/rotor_failure_hover.py): vehicle 0 of the scenario hovers under its wind
and noise (a raw-feed scenario on the state feed with the flight noise, fleet/state_feed.py); per seed and rotor (1..6) the rotor is cut (OFF) at ``--failure-s`` and the time to
the detector's latch is recorded; per seed a healthy hover of ``--healthy-s`` gives the largest
filtered residual and whether anything was flagged. Prints JSON: per rotor the detection
delays [s] over the seeds, which rotor was named and the largest roll/pitch up to the latch
(the vehicle is still flown by the healthy mixer), per seed the healthy figures. With
``--recovery-s`` > 0, per spin layout and rotor a hover of that length (seed of the scenario)
in which the detection switches the allocation to the remaining rotors
(autopilot/control/failed_rotor_allocation.py): the largest tilt and distance from the hover
point, the yaw rate at the end and whether the vehicle was lost; and one run per layout
without the switch. With ``--helix-s`` > 0, the helix scenario's vehicle 0 flies its helix
from the start for that long, healthy (largest residual, alarms) and with each rotor cut at
half of it and reallocated (delay, tracking error, lost).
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
from fleet.state_feed import load_on_state_feed  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default=str(ROOT / "missions" / "scenarios" / "fleet_flight.yaml"))
    ap.add_argument("--seeds", default="1,2,3", help="comma-separated seeds (wind gusts and noise)")
    ap.add_argument("--failure-s", type=float, default=2.0, help="when the rotor is cut [s]")
    ap.add_argument("--healthy-s", type=float, default=20.0, help="length of the healthy hover [s]")
    ap.add_argument("--recovery-s", type=float, default=12.0, help="length of the reallocation hovers [s] (0: none)")
    ap.add_argument("--layouts", default="PNPNPN,PPNNPN", help="spin layouts of the reallocation hovers")
    ap.add_argument("--helix-scenario", default=str(ROOT / "missions" / "scenarios" / "flight_helix.yaml"))
    ap.add_argument("--helix-s", type=float, default=30.0, help="length of the helix runs [s] (0: none)")
    ap.add_argument("--json", type=Path, default=None, help="also write the JSON here")
    args = ap.parse_args(argv)
    try:
        scenario = load_scenario(args.scenario)
        if scenario.fleet.sensors.raw:   # the harness sends the state plus noise
            scenario = load_on_state_feed(args.scenario)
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
                        "max_residual_radps2": round(r.max_residual_radps2, 3), "lost": r.lost_s is not None})
    recovery = {}
    for layout in ([x for x in args.layouts.split(",") if x] if args.recovery_s > 0 else []):
        rows = {}
        for rotor in [*range(6), None]:
            r = fly_hover(scenario, args.recovery_s, failure=(args.failure_s, 0 if rotor is None else rotor, "off"),
                          spin_layout=layout, reallocate=rotor is not None, stop_at_detection=False)
            rows["1, no reallocation" if rotor is None else str(rotor + 1)] = {
                "named": None if r.detected_rotor is None else r.detected_rotor + 1,
                "max_tilt_deg": round(math.degrees(r.max_tilt_rad), 1), "max_error_m": round(r.max_error_m, 2),
                "final_yaw_rate_rps": round(r.final_yaw_rate_rps, 2),
                "lost_s": None if r.lost_s is None else round(r.lost_s, 2)}
        recovery[layout] = rows
    helix = {}
    if args.helix_s > 0:
        try:
            hs = load_scenario(args.helix_scenario)
        except ConfigError as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
        r = fly_hover(hs, args.helix_s, failure=None, follow_helix=True)
        helix["healthy"] = {"false_alarm": r.detected_rotor is not None, "lost": r.lost_s is not None,
                            "max_residual_radps2": round(r.max_residual_radps2, 3),
                            "max_error_m": round(r.max_error_m, 3)}
        for rotor in range(6):
            cut = 0.5 * args.helix_s
            r = fly_hover(hs, args.helix_s, failure=(cut, rotor, "off"), follow_helix=True, reallocate=True,
                          stop_at_detection=False)
            helix[str(rotor + 1)] = {"named": None if r.detected_rotor is None else r.detected_rotor + 1,
                                     "delay_s": None if r.detected_s is None else round(r.detected_s - cut, 4),
                                     "max_error_m": round(r.max_error_m, 3),
                                     "lost_s": None if r.lost_s is None else round(r.lost_s, 2)}
    result = {"scenario": scenario.path, "failure_s": args.failure_s, "rotors": rotors,
              "healthy_hover_s": args.healthy_s, "healthy": healthy,
              "recovery_s": args.recovery_s, "recovery": recovery,
              "helix_scenario": args.helix_scenario if args.helix_s > 0 else None, "helix_s": args.helix_s,
              "helix": helix}
    text = json.dumps(result, indent=1)
    print(text)
    if args.json:
        args.json.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
