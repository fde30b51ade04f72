"""``hexa-fleet run SCENARIO`` through real processes: one launch per strategy, then the
report from the run records (the same JSON schema as ``--in-process``)."""
from __future__ import annotations

import sys
import time
from pathlib import Path

from autopilot.vehicle_setup import build_vehicle, scenario_graph
from contracts.mission_file import load_mission
from contracts.scenario import Scenario
from fleet.history import RunHistory
from fleet.in_process import flight_duration_s
from fleet.launcher import FleetLauncher, LaunchConfig, check_ports
from fleet.sitl_report import sitl_run_report


def run_sitl(scenario: Scenario, scenario_path: str, strategies: list[str], duration_s: float | None,
             sets: list[str], base_port: int | None, router: str | None, run_dir: str | None,
             on_silent: str = "exit") -> tuple[dict, dict[str, RunHistory]]:
    mission = load_mission(scenario.mission_path)
    graph = scenario_graph(scenario)
    n = scenario.fleet.n_vehicles
    for i in range(n):  # validate every vehicle's configuration here, before any process starts
        build_vehicle(scenario, mission, i, strategies[0], None, graph)
    duration = flight_duration_s(scenario, mission, duration_s)
    base = base_port if base_port is not None else scenario.sitl.base_port
    check_ports(base, n)
    endpoint = router or scenario.sitl.router_endpoint
    root = Path(run_dir) if run_dir else Path("runs") / f"{scenario.name}-{time.strftime('%Y%m%d-%H%M%S')}"
    u_limits = [tuple(a.u_n for a in build_vehicle(scenario, mission, i, strategies[0], None, graph).params.attitude)
                for i in range(n)]
    runs, hists = [], {}
    t0 = time.perf_counter()
    for s in strategies:
        d = root / s if len(strategies) > 1 else root
        cfg = LaunchConfig(scenario_path=str(Path(scenario_path).resolve()), run_dir=d, base_port=base,
                           router_endpoint=endpoint, duration_s=duration, strategy=s, overrides=tuple(sets),
                           on_silent=on_silent, until_landed=scenario.flight is not None)
        print(f"hexa-fleet: {s}: router {endpoint}, simulator ports {base}..{base + n - 1}, logs in {d}",
              file=sys.stderr, flush=True)
        w0 = time.perf_counter()
        launcher = FleetLauncher(scenario, cfg)
        launcher.run()
        report, h = sitl_run_report(d, scenario, mission, n, s, u_limits, time.perf_counter() - w0, launcher.lost)
        runs.append(report)
        hists[s] = h
    return ({"scenario": scenario.path, "mode": scenario.mode, "runner": "sitl", "duration_s": duration,
             "dt_s": scenario.fleet.dt_s, "seed": scenario.fleet.seed, "noise": scenario.fleet.noise.__dict__,
             "overrides": sets, "wall_s": time.perf_counter() - t0, "runs": runs}, hists)
