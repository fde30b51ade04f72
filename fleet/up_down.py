"""``hexa-fleet up`` / ``down``: a SITL fleet that stays up for ground stations.

``up SCENARIO`` starts a detached launcher (its own session, so it outlives the shell command)
that runs the Zenoh router, the simulator (until stopped) and N autopilots with their MAVLink
ground links, waiting disarmed for a ground station. It returns once every vehicle's ground
link is up and has the vehicle's first state (so it can be armed at once), after writing ``RUN_DIR/fleet.json`` (pid, ports, scenario) and pointing
``runs/current`` at the run folder. ``down [RUN_DIR]`` sends SIGTERM to that launcher, which
stops the autopilots, the simulator and the router in that order, and waits for it to exit.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from contracts.config_error import ConfigError
from contracts.scenario import load_scenario
from fleet.launcher import FleetFailure, FleetLauncher, LaunchConfig, check_ports

UP_TIMEOUT_S = 60.0
DOWN_TIMEOUT_S = 20.0
CURRENT = Path("runs") / "current"


def ground_args(gcs_port: int, gcs_remote: int, api_port: int, api_remote: int,
                signing_key: str | None = None) -> tuple[str, ...]:
    key = ("--signing-key", signing_key) if signing_key else ()
    return ("--ground", "--gcs-port", str(gcs_port), "--gcs-remote-port", str(gcs_remote),
            "--api-port", str(api_port), "--api-remote-port", str(api_remote), *key)


def serve(args: dict) -> int:
    """The detached launcher's body (``python -m fleet.up_down SPEC.json``)."""
    scenario = load_scenario(args["scenario"])
    cfg = LaunchConfig(scenario_path=args["scenario"], run_dir=Path(args["run_dir"]), base_port=args["base_port"],
                       router_endpoint=args["router"], duration_s=None, speed=args.get("speed"),
                       autopilot_args=tuple(args["ground"]))
    launcher = FleetLauncher(scenario, cfg)
    try:
        launcher.run()
    except FleetFailure as err:
        print(f"hexa-fleet: {err}", file=sys.stderr, flush=True)
        return 1
    except KeyboardInterrupt:  # SIGTERM from `down`: the normal way to stop
        print("hexa-fleet: stopped", file=sys.stderr, flush=True)
        return 0
    return 0


def up(scenario_path: str, run_dir: str | None, base_port: int | None, router: str | None, gcs_port: int,
       gcs_remote: int, api_port: int, api_remote: int, speed: float | None = 1.0,
       signing_key: str | None = None) -> int:
    """``speed``: sim time paced to this many times wall time (None: as fast as possible);
    ``signing_key``: a passphrase file for every vehicle (default: the scenario's
    sitl.signing_key_file); checked here so that a bad file fails before anything starts."""
    scenario = load_scenario(scenario_path)
    key_file = signing_key or scenario.sitl.signing_key_file
    if key_file:
        from contracts.ground.signing import read_key_file
        read_key_file(key_file)
        key_file = str(Path(key_file).resolve())
    n = scenario.fleet.n_vehicles
    base = base_port if base_port is not None else scenario.sitl.base_port
    check_ports(base, n)
    d = Path(run_dir) if run_dir else Path("runs") / f"{scenario.name}-up-{time.strftime('%Y%m%d-%H%M%S')}"
    d.mkdir(parents=True, exist_ok=True)
    spec = {"scenario": str(Path(scenario_path).resolve()), "run_dir": str(d.resolve()), "base_port": base,
            "router": router or scenario.sitl.router_endpoint, "speed": speed, "n_vehicles": n,
            "ground": list(ground_args(gcs_port, gcs_remote, api_port, api_remote, key_file)),
            "gcs_ports": [gcs_port + i for i in range(n)], "api_ports": [api_port + i for i in range(n)]}
    (d / "spec.json").write_text(json.dumps(spec, indent=1))
    (d / "autopilots.json").unlink(missing_ok=True)   # the launcher writes it once every autopilot has started
    log = open(d / "launcher.log", "wb")
    proc = subprocess.Popen([sys.executable, "-m", "fleet.up_down", str(d / "spec.json")],
                            stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, start_new_session=True)
    deadline = time.monotonic() + UP_TIMEOUT_S
    logs = [d / f"autopilot-{i + 1}.log" for i in range(n)]
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            tail = (d / "launcher.log").read_text(errors="replace").strip().splitlines()[-1:] or ["no output"]
            raise FleetFailure(f"the fleet did not come up: {tail[0]} (logs in {d})")
        # ready = every autopilot started (autopilots.json: the fork server gone) and every vehicle's
        # ground link has its first state from the simulator (it can be armed)
        if (d / "autopilots.json").exists() and \
                all(p.exists() and "ground link ready" in p.read_text(errors="replace") for p in logs):
            break
        time.sleep(0.05)
    else:
        os.kill(proc.pid, signal.SIGTERM)
        raise FleetFailure(f"the fleet did not come up within {UP_TIMEOUT_S} s (logs in {d})")
    spec["pid"] = proc.pid
    (d / "fleet.json").write_text(json.dumps(spec, indent=1))
    CURRENT.parent.mkdir(parents=True, exist_ok=True)
    CURRENT.write_text(str(d.resolve()) + "\n")
    signed = f", signed with the key of {key_file}" if key_file else ""
    pace = f"{speed:g}x real time" if speed else "as fast as possible"
    print(f"hexa-fleet: up: {n} vehicles (launcher pid {proc.pid}, {pace}{signed}); ground links on UDP "
          f"{spec['gcs_ports'][0]}..{spec['gcs_ports'][-1]} (GCS, telemetry to {gcs_remote}) and "
          f"{spec['api_ports'][0]}..{spec['api_ports'][-1]} (API, to {api_remote}+i); logs in {d}")
    return 0


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:  # a zombie (exited, not yet reaped) is not alive
        return Path(f"/proc/{pid}/stat").read_text().split(") ", 1)[1][0] != "Z"
    except (OSError, IndexError):
        return True


def down(run_dir: str | None) -> int:
    if run_dir is None:
        if not CURRENT.exists():
            raise ConfigError(f"no fleet is up ({CURRENT} does not exist); give its run folder")
        run_dir = CURRENT.read_text().strip()
    f = Path(run_dir) / "fleet.json"
    try:
        spec = json.loads(f.read_text())
    except OSError:
        raise ConfigError(f"{f}: no fleet record here (was the fleet started with hexa-fleet up?)") from None
    pid = int(spec["pid"])
    if not _alive(pid):
        print(f"hexa-fleet: down: the fleet in {run_dir} is not running (launcher pid {pid} gone)")
        return 0
    os.kill(pid, signal.SIGTERM)
    deadline = time.monotonic() + DOWN_TIMEOUT_S
    while _alive(pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    if _alive(pid):
        os.kill(pid, signal.SIGKILL)  # its children die with it (PR_SET_PDEATHSIG)
        print(f"hexa-fleet: down: launcher pid {pid} did not stop within {DOWN_TIMEOUT_S} s; killed", file=sys.stderr)
        return 1
    if CURRENT.exists() and CURRENT.read_text().strip() == str(Path(run_dir).resolve()):
        CURRENT.unlink()
    print(f"hexa-fleet: down: fleet stopped (logs in {run_dir})")
    return 0


if __name__ == "__main__":
    sys.exit(serve(json.loads(Path(sys.argv[1]).read_text())))
