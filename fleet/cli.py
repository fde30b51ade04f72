"""hexa-fleet: fly a scenario.

    hexa-fleet run SCENARIO.yaml [--in-process] [--strategy fixed|switching|relative|all]
                   [--duration S] [--json OUT] [--markdown OUT] [--plots DIR] [--set NAME=VALUE]
    hexa-fleet up SCENARIO.yaml [--run-dir DIR] [--speed X|max]      hexa-fleet down [RUN_DIR]
    hexa-fleet sweep SWEEP.yaml --out DIR [--workers N | --scheduler ADDRESS]

Without ``--in-process`` the scenario flies through real processes (router, hexa-sim, one
hexa-autopilot per vehicle); ``up``/``down`` keep a SITL fleet up for ground stations;
``sweep`` flies every point of a sweep file.
Exit codes (contracts/cli_main.py): 0 ok; 1 the run failed (a run diverged, a process died, a
bound passed); 2 a user error (bad files, unknown keys or parameters, impossible envelopes: one
line); 130 interrupted.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from autopilot.params.vehicle_params import parse_overrides
from contracts.cli_main import ArgumentParser, run_main
from contracts.config_error import ConfigError

STRATEGIES = ("fixed", "switching", "relative")

EPILOG = """examples:
  .venv/bin/hexa-fleet run missions/scenarios/paper_scenario.yaml --in-process --strategy all --plots plots/
  .venv/bin/hexa-fleet run missions/scenarios/paper_scenario.yaml --in-process --set TRIG_LAMBDA=0.5
  .venv/bin/hexa-fleet run missions/scenarios/paper_scenario.yaml --json runs/sitl.json
  .venv/bin/hexa-fleet up missions/scenarios/fleet_flight.yaml --run-dir runs/demo --speed max
  .venv/bin/hexa-fleet down runs/demo
  .venv/bin/hexa-fleet sweep missions/sweeps/paper_seeds_strategies.yaml --out runs/sweep

exit codes: 0 ok, 1 the run failed, 2 a user error, 130 interrupted (docs/cli.md)"""


def json_safe(obj):
    """JSON has no NaN/Infinity: write them as null."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    return obj


def _summary_lines(report: dict, in_neighbours: list[tuple[int, ...]] | None = None) -> list[str]:
    """Per strategy and vehicle, in words; ``in_neighbours[i]``: vehicle i's in-neighbours
    (0-based; from the scenario's graph), so that a vehicle without any says so instead of
    'received 0'. The JSON report's keys are what the lines read, unchanged."""
    lines = []
    for run in report["runs"]:
        div = f", DIVERGED at t = {run['diverged_at_s']:.3f} s" if run["diverged_at_s"] is not None else ""
        lines.append(f"{run['strategy']}: wall {run['wall_s']:.2f} s{div}")
        for k, v in enumerate(run["vehicles"]):
            if "lost" in v:
                lines.append(f"  UAV{v['sysid']}: LOST ({v['lost']})")
                continue
            ev = v["events"]
            viol = sum(v["envelope_violations"].values())
            mm = min(v["min_normalised_margin"].values())
            nb = v["neighbour_messages"]
            none_in = in_neighbours is not None and k < len(in_neighbours) and not in_neighbours[k]
            rx = "— (no in-neighbours)" if none_in else str(nb["received"])
            lines.append(f"  UAV{v['sysid']}: actuator events roll {ev['roll']}, pitch {ev['pitch']}, yaw {ev['yaw']} "
                         f"of {v['samples']} samples; samples outside the envelope {viol}; min normalised margin "
                         f"{mm:.3f}; neighbour messages sent {nb['sent']}, received {rx}")
        for e in run.get("estimator") or ():
            p, v, a = e["position_m"], e["velocity_mps"], e["attitude_rad"]
            if p["rms"] is None:
                lines.append(f"  UAV{e['sysid']}: estimator never aligned")
                continue
            lines.append(f"  UAV{e['sysid']}: estimator error against the truth: position RMS {p['rms']:.3f} m "
                         f"(max {p['max']:.3f}), velocity RMS {v['rms']:.3f} m/s (max {v['max']:.3f}), attitude "
                         f"RMS {a['rms']:.4f} rad (max {a['max']:.4f})")
    if report["runs"]:
        lines.append("  (normalised margin: 1 on the reference, 0 on the envelope's edge, < 0 outside)")
    return lines


def _in_neighbours(scenario) -> list[tuple[int, ...]] | None:
    try:
        from autopilot.vehicle_setup import scenario_graph
        g = scenario_graph(scenario)
        return [g.in_neighbours(i) for i in range(scenario.fleet.n_vehicles)]
    except ConfigError:
        return None


def _cmd_run(args: argparse.Namespace) -> int:
    from contracts.scenario import load_scenario

    overrides = parse_overrides(args.set)      # names and bounds checked before anything starts
    scenario = load_scenario(args.scenario)
    from fleet.report import table1_markdown

    strategies = list(STRATEGIES) if args.strategy == "all" else [args.strategy or scenario.controller.strategy]
    if args.in_process:
        from fleet.in_process import run_scenario

        report, hists = run_scenario(scenario, strategies, args.duration, overrides=overrides)
    else:
        from fleet.sitl_run import run_sitl

        report, hists = run_sitl(scenario, args.scenario, strategies, args.duration, args.set, args.base_port,
                                 args.router, args.run_dir, on_silent=args.on_silent)
    md = table1_markdown(report["runs"])
    report["table1_markdown"] = md
    for line in _summary_lines(report, _in_neighbours(scenario)):
        print(line)
    print()
    print(md, end="")
    if args.json:
        out = Path(args.json)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(json_safe(report), indent=1) + "\n")
        print(f"report: {out}")
    if args.markdown:
        Path(args.markdown).parent.mkdir(parents=True, exist_ok=True)
        Path(args.markdown).write_text(md)
    if args.plots:
        try:
            from fleet.plots import write_plots
        except ImportError as err:
            print(f"hexa-fleet: --plots needs matplotlib (pip install '.[plot]'): {err}", file=sys.stderr)
            return 2
        from contracts.mission_file import load_mission

        paths = write_plots(hists, load_mission(scenario.mission_path), Path(args.plots))
        print(f"plots: {len(paths)} PNG files in {args.plots}")
    diverged = any(r["diverged_at_s"] is not None for r in report["runs"])
    return 1 if diverged else 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from fleet.sweep import run_sweep
    from fleet.sweep_file import load_sweep

    if args.workers is not None and args.workers < 1:
        raise ConfigError(f"--workers: expected at least 1, got {args.workers}")
    if args.workers is not None and args.scheduler:
        raise ConfigError("--workers: the scheduler's own workers run the points; give --workers or --scheduler")
    sweep = load_sweep(args.sweep)
    out = Path(args.out)
    rows, computed = run_sweep(sweep, out, args.workers, args.scheduler)
    bad = sum(r["status"] != "ok" for r in rows)
    print(f"hexa-fleet: sweep {sweep.name}: {len(rows)} points ({computed} flown now, {len(rows) - computed} "
          f"stored), {bad} not ok; {out / 'results.parquet'}, {out / 'summary.md'}")
    return 0


def _speed(text: str) -> float | None:
    """``--speed`` of ``up``: a positive factor, or 'max' (None: unpaced)."""
    if text.strip().lower() == "max":
        return None
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive number or 'max', got {text!r}") from None
    if not (v > 0.0 and math.isfinite(v)):
        raise argparse.ArgumentTypeError(f"expected a positive number or 'max', got {text!r}")
    return v


def parser() -> argparse.ArgumentParser:
    ap = ArgumentParser(prog="hexa-fleet", description=__doc__.split("\n\n")[0], epilog=EPILOG,
                        formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True, metavar="COMMAND", parser_class=ArgumentParser)
    run = sub.add_parser("run", help="fly a scenario file")
    run.add_argument("scenario", help="scenario YAML (see missions/scenarios/paper_scenario.yaml)")
    run.add_argument("--in-process", action="store_true", help="plant and controllers in one process, no sockets")
    run.add_argument("--strategy", choices=[*STRATEGIES, "all"], help="actuator triggering (default: the scenario's)")
    run.add_argument("--duration", type=float, help="mission seconds to fly (default: the scenario's)")
    run.add_argument("--json", help="write the JSON report here")
    run.add_argument("--markdown", help="write the Table-1 comparison here")
    run.add_argument("--plots", help="write PNG plots mirroring the paper's figures into this folder")
    run.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                     help="override a controller parameter for every vehicle (repeatable), e.g. POS_DIFF=1")
    run.add_argument("--base-port", type=int, help="SITL: lockstep base port (default: the scenario's sitl.base_port)")
    run.add_argument("--router", help="SITL: Zenoh router endpoint to start (default: the scenario's)")
    run.add_argument("--run-dir", help="SITL: folder for logs and run records (default: runs/<name>-<time>)")
    run.add_argument("--on-silent", choices=("exit", "drop"), default="exit",
                     help="SITL: a vehicle that stops answering or dies ends the run (default) or is dropped "
                          "and the rest fly on (contracts/LOCKSTEP.md)")
    upp = sub.add_parser("up", help="start a SITL fleet that waits for ground stations (returns when up)")
    upp.add_argument("scenario", help="scenario YAML (fleet, graph, controller)")
    upp.add_argument("--run-dir", help="folder for logs (default: runs/<name>-up-<time>)")
    upp.add_argument("--base-port", type=int, help="lockstep base port (default: the scenario's)")
    upp.add_argument("--router", help="Zenoh router endpoint to start (default: the scenario's)")
    upp.add_argument("--gcs-port-base", type=int, default=18570, help="vehicle i's GCS link binds BASE + i")
    upp.add_argument("--gcs-remote-port", type=int, default=14550, help="where GCS-link telemetry goes")
    upp.add_argument("--api-port-base", type=int, default=14580, help="vehicle i's API link binds BASE + i")
    upp.add_argument("--api-remote-port", type=int, default=14540, help="API link telemetry goes to BASE + i")
    upp.add_argument("--speed", type=_speed, default=1.0, metavar="X|max",
                     help="pace sim time to X times wall time (default 1: real time, as PX4 SITL; a person at a "
                          "ground station sees real motion and an idle fleet leaves the cores free); "
                          "'max': as fast as possible (the main job and the tests)")
    upp.add_argument("--signing-key", metavar="FILE",
                     help="MAVLink 2 signing on every ground link: FILE holds the passphrase (key = its SHA-256, "
                          "as MAVProxy's signing module); default: the scenario's sitl.signing_key_file")
    sw = sub.add_parser("sweep", help="fly every point of a sweep file in process on Dask distributed")
    sw.add_argument("sweep", help="sweep YAML (fleet/sweep_file.py; e.g. missions/sweeps/*.yaml)")
    sw.add_argument("--out", required=True, help="folder for points/, results.parquet and summary.md")
    sw.add_argument("--workers", type=int, help="LocalCluster worker processes (default: the machine's cores)")
    sw.add_argument("--scheduler", help="a running Dask scheduler's address instead of a LocalCluster")
    dn = sub.add_parser("down", help="stop the fleet started by `up`")
    dn.add_argument("run_dir", nargs="?", help="its run folder (default: runs/current)")
    return ap


def run(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    if args.cmd == "run":
        if args.duration is not None and not (args.duration > 0 and math.isfinite(args.duration)):
            raise ConfigError(f"--duration: expected a positive number of seconds, got {args.duration}")
        return _cmd_run(args)
    if args.cmd == "sweep":
        return _cmd_sweep(args)
    from fleet.up_down import down, up

    if args.cmd == "up":
        return up(args.scenario, args.run_dir, args.base_port, args.router, args.gcs_port_base,
                  args.gcs_remote_port, args.api_port_base, args.api_remote_port, args.speed, args.signing_key)
    return down(args.run_dir)


def main(argv: list[str] | None = None) -> int:
    """Exit codes: contracts/cli_main.py; a RuntimeError (FleetFailure, RecordError: a process
    died or a bound passed) is a run failure, 1."""
    return run_main("hexa-fleet", run, argv, failures=(RuntimeError,), sigterm=False)


if __name__ == "__main__":
    sys.exit(main())
