"""SITL test harness: real processes (launcher, simulator, autopilots, router) on free ports,
/proc-based process inspection, bounded waits, terminate -> kill teardown.

Nothing here sleeps unboundedly: every wait is a predicate with a wall-clock bound.
"""
from __future__ import annotations

import copy
import json
import math
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import yaml

from fleet.ports import free_base_port

REPO = Path(__file__).resolve().parents[2]
PAPER_SCENARIO = REPO / "missions" / "scenarios" / "paper_scenario.yaml"
PY = sys.executable

_handed_out: set[int] = set()  # ports given to earlier tests of this session (TIME_WAIT, late exits)


def free_port_block(n: int) -> int:
    """First port of ``n`` consecutive loopback TCP ports that are bindable now and were not
    handed out before in this session (``fleet.ports.free_base_port``)."""
    return free_base_port(n, start=21000, stop=59000, taken=_handed_out)


@dataclass(frozen=True)
class Ports:
    """base: lockstep base port (vehicle i on base + i); router: Zenoh router endpoint."""

    base: int
    router_port: int

    @property
    def router(self) -> str:
        return f"tcp/127.0.0.1:{self.router_port}"


def wait_for(pred: Callable[[], bool], timeout_s: float, what: str, poll_s: float = 0.02) -> float:
    """Poll ``pred`` until true; returns the wall seconds it took; AssertionError after the bound."""
    t0 = time.monotonic()
    while not pred():
        if time.monotonic() - t0 > timeout_s:
            raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")
        time.sleep(poll_s)
    return time.monotonic() - t0


# ---------------------------------------------------------------- /proc inspection (Linux)

def _stat_fields(pid: int) -> list[str] | None:
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return text[text.rindex(")") + 2:].split()  # after "pid (comm) ": state, ppid, ...


def pid_running(pid: int) -> bool:
    """True while ``pid`` exists and is not a zombie (a zombie has exited already)."""
    f = _stat_fields(pid)
    return f is not None and f[0] not in ("Z", "X")


def children_of(pid: int) -> list[int]:
    """Live child pids of ``pid`` (scan of /proc/*/stat ppid fields)."""
    out = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            f = _stat_fields(int(entry))
            if f is not None and int(f[1]) == pid and f[0] not in ("Z", "X"):
                out.append(int(entry))
    return sorted(out)


def cmdline(pid: int) -> list[str]:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="replace").split("\0")[:-1]
    except OSError:
        return []


def role_of(pid: int) -> str:
    """'router', 'simulator', 'autopilot-<sysid>' or 'other' from a child's command line."""
    argv = cmdline(pid)
    if "fleet.zenoh_router" in argv:
        return "router"
    if "simulator.cli" in argv:
        return "simulator"
    if "autopilot.cli" in argv and "--instance" in argv:
        return f"autopilot-{int(argv[argv.index('--instance') + 1]) + 1}"
    return "other"


def roles(pid: int) -> dict[str, int]:
    """role -> pid of ``pid``'s children; 'other' (e.g. a fork not yet exec'd) is left out."""
    out = {role_of(c): c for c in children_of(pid)}
    out.pop("other", None)
    return out


def processes_naming(text: str) -> list[int]:
    """Live pids (other than this one) whose command line contains ``text`` (a run folder or a
    port: unique per test)."""
    out = []
    for e in os.listdir("/proc"):
        if e.isdigit() and int(e) != os.getpid() and pid_running(int(e)):
            if any(text in a for a in cmdline(int(e))):
                out.append(int(e))
    return out


def kill_leftovers(pids) -> None:
    """SIGKILL any of ``pids`` still running (test teardown: they are this test's processes)."""
    for p in pids:
        if pid_running(p):
            try:
                os.kill(p, signal.SIGKILL)
            except ProcessLookupError:
                pass


# ---------------------------------------------------------------- scenarios

def scenario_dict(path: Path = PAPER_SCENARIO) -> dict:
    data = yaml.safe_load(path.read_text())
    data["mission"] = str((path.parent / data["mission"]).resolve())  # absolute: file moves to tmp
    return data


def write_scenario(tmp_path: Path, name: str, **top: object) -> Path:
    """The paper scenario with top-level keys replaced (e.g. noise=..., broadcast=...)."""
    data = scenario_dict()
    data.update(top)
    out = tmp_path / f"{name}.yaml"
    out.write_text(yaml.safe_dump(data, sort_keys=False))
    return out


# ---------------------------------------------------------------- processes

class Proc:
    """A subprocess with stdout+stderr in ``log``; ``close()`` terminates, then kills."""

    def __init__(self, argv: list[str], log: Path, **popen) -> None:
        self.log = log
        self._fh = open(log, "wb")
        self.proc = subprocess.Popen(argv, cwd=REPO, stdin=subprocess.DEVNULL, stdout=self._fh,
                                     stderr=subprocess.STDOUT, env={**os.environ, "PYTHONUNBUFFERED": "1"},
                                     **popen)

    @property
    def pid(self) -> int:
        return self.proc.pid

    @property
    def text(self) -> str:
        try:
            return self.log.read_text(errors="replace")
        except OSError:
            return ""

    def wait(self, timeout_s: float) -> int:
        return self.proc.wait(timeout=timeout_s)

    def close(self, grace_s: float = 5.0) -> int | None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(grace_s)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5.0)
        self._fh.close()
        return self.proc.returncode


def launcher_argv(scenario: Path, ports: Ports, run_dir: Path, duration_s: float,
                  json_out: Path | None = None, *extra: str) -> list[str]:
    argv = [PY, "-m", "fleet.cli", "run", str(scenario), "--duration", repr(duration_s),
            "--base-port", str(ports.base), "--router", ports.router, "--run-dir", str(run_dir)]
    if json_out is not None:
        argv += ["--json", str(json_out)]
    return argv + list(extra)


def run_launcher(scenario: Path, ports: Ports, run_dir: Path, duration_s: float, json_out: Path,
                 *extra: str, timeout_s: float = 60.0) -> subprocess.CompletedProcess:
    """hexa-fleet run through real processes to the end (bounded); raises on a non-zero exit."""
    r = subprocess.run(launcher_argv(scenario, ports, run_dir, duration_s, json_out, *extra), cwd=REPO,
                       capture_output=True, text=True, timeout=timeout_s, stdin=subprocess.DEVNULL)
    assert r.returncode == 0, f"hexa-fleet exit {r.returncode}: {r.stderr[-2000:]}"
    return r


# ---------------------------------------------------------------- report comparison

def differences(a, b, path: str = "", tol: float = 1e-9) -> list[str]:
    """Every leaf where two JSON-like trees differ (floats to ``tol`` absolute, NaN == NaN and
    NaN == None, since the JSON writer turns NaN into null)."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = [f"{path}: keys {sorted(set(a) ^ set(b))}"] if set(a) != set(b) else []
        for k in sorted(set(a) & set(b), key=str):
            out += differences(a[k], b[k], f"{path}.{k}", tol)
        return out
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{path}: lengths {len(a)} != {len(b)}"]
        return [d for k, (x, y) in enumerate(zip(a, b)) for d in differences(x, y, f"{path}[{k}]", tol)]

    def nan_like(v) -> bool:
        return v is None or (isinstance(v, float) and math.isnan(v))

    if nan_like(a) and nan_like(b):
        return []
    if isinstance(a, bool) or isinstance(b, bool) or not all(isinstance(v, (int, float)) for v in (a, b)):
        return [] if a == b else [f"{path}: {a!r} != {b!r}"]
    if isinstance(a, int) and isinstance(b, int):
        return [] if a == b else [f"{path}: {a} != {b}"]
    return [] if abs(a - b) <= tol else [f"{path}: {a!r} != {b!r}"]


# ---------------------------------------------------------------- sim-time progress over the bus

class SimClockProbe:
    """Listens on the fleet bus (a zenoh client of the run's router, publishing nothing and
    holding no liveliness token, so no vehicle sees it) and keeps the newest ``time_us`` each
    vehicle stamped on its neighbour state: sim time as the vehicles lived it, a direct
    predicate for "the run is under way" without reading a wall clock in the processes."""

    def __init__(self, router: str, fleet_name: str = "hexafleet") -> None:
        import threading

        import zenoh

        from autopilot.bus.fleet_bus import NAMESPACE
        from autopilot.bus.neighbour_message import decode

        self._lock = threading.Lock()
        self.newest_us: dict[int, int] = {}
        conf = zenoh.Config()
        conf.insert_json5("mode", '"client"')
        conf.insert_json5("connect/endpoints", f'["{router}"]')
        conf.insert_json5("scouting/multicast/enabled", "false")
        self._session = zenoh.open(conf)

        def on_sample(sample) -> None:
            st = decode(sample.payload.to_bytes())
            with self._lock:
                self.newest_us[st.sysid] = max(self.newest_us.get(st.sysid, 0), st.time_us)

        self._sub = self._session.declare_subscriber(f"{NAMESPACE}/{fleet_name}/*/state", on_sample)

    def sim_time_s(self, sysid: int) -> float:
        with self._lock:
            return self.newest_us.get(sysid, -1) / 1e6

    def close(self) -> None:
        self._sub.undeclare()
        self._session.close()


def router_ready(run_dir: Path) -> bool:
    try:
        return "listening" in (run_dir / "router.log").read_text(errors="replace")
    except OSError:
        return False


# ---------------------------------------------------------------- shared SITL runs

#: the SITL equivalence variants: the paper scenario with these top-level keys replaced
SITL_VARIANTS = {
    # the scenario default (client: all bus data through the router), spelled out: the bus-mode
    # test (test_sitl_bus_modes.py) takes this run as its client-mode flight
    "plain": {"sitl": {"bus_mode": "client"}},
    # seeded white noise on every measured quantity (simulator/disturbances.py)
    "noise": {"noise": {"position_std_m": 0.001, "velocity_std_mps": 0.002, "angle_std_rad": 0.001,
                        "rate_std_rps": 0.01}},
    # neighbour-broadcast trigger: publish on a relative change of e_i, keep-alive every 250 ticks
    "broadcast": {"broadcast": {"mode": "relative", "lam": 0.1, "mu": 0.001, "max_silence_ticks": 250}},
    # the lockstep at the controller's rate: both loops every 2 ms, one exchange per 2 physics
    # steps (the plant integrates two 1 ms steps with the answer held), noise on
    "exchange2": {"exchange_dt_s": 0.002,
                  "controller": {"preset": "paper", "strategy": "relative",
                                 "overrides": {"RATE_INNER_DIV": 2, "RATE_OUTER_DIV": 2}},
                  "noise": {"position_std_m": 0.001, "velocity_std_mps": 0.002, "angle_std_rad": 0.001,
                            "rate_std_rps": 0.01}},
}
SITL_VARIANT_DURATION_S = 3.0


@dataclass(frozen=True)
class SitlRun:
    """One finished ``hexa-fleet run``: its scenario file, its JSON report, its run folder."""

    scenario: Path
    report: dict
    run_dir: Path


class SitlRuns:
    """Each variant flown once per session through real processes, and its in-process run once:
    the tests only read the results, and every caller gets its own deep copy of a report."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self._sitl: dict[str, SitlRun] = {}
        self._in_process: dict[str, dict] = {}

    def scenario(self, variant: str) -> Path:
        path = self.root / "scenarios" / f"{variant}.yaml"
        if not path.exists():
            path.parent.mkdir(parents=True, exist_ok=True)
            write_scenario(path.parent, variant, **SITL_VARIANTS[variant])
        return path

    def sitl(self, variant: str, tag: str = "a") -> SitlRun:
        """``tag`` names a repeat: the same scenario file flown again into its own run folder."""
        key = f"{variant}-{tag}"
        if key not in self._sitl:
            scen = self.scenario(variant)
            d = self.root / key
            d.mkdir(parents=True)
            base = free_port_block(5)
            out = d / "report.json"
            run_launcher(scen, Ports(base, base + 4), d / "run", SITL_VARIANT_DURATION_S, out, timeout_s=60)
            self._sitl[key] = SitlRun(scen, json.loads(out.read_text()), d / "run")
        run = self._sitl[key]
        return SitlRun(run.scenario, copy.deepcopy(run.report), run.run_dir)

    def in_process(self, variant: str) -> dict:
        """The in-process runner's report of the same scenario and duration (fleet/in_process.py)."""
        if variant not in self._in_process:
            from contracts.scenario import load_scenario
            from fleet.in_process import run_scenario
            self._in_process[variant] = run_scenario(load_scenario(self.scenario(variant)), ["relative"],
                                                     SITL_VARIANT_DURATION_S)[0]
        return copy.deepcopy(self._in_process[variant])


# ---------------------------------------------------------------- a running fleet

FLEET_ROLES = ("router", "simulator", "autopilot-1", "autopilot-2", "autopilot-3", "autopilot-4")


@dataclass
class FleetRun:
    launcher: Proc
    run_dir: Path
    router: str
    probe: SimClockProbe | None = None
    pids: dict[str, int] = field(default_factory=dict)  # every child seen, kept after it dies

    def snapshot(self) -> dict[str, int]:
        self.pids.update(roles(self.launcher.pid))
        return self.pids

    def running(self) -> list[str]:
        return [r for r, p in self.pids.items() if pid_running(p)]


def start_fleet(tmp_dir: Path, ports: Ports, runs: list[FleetRun], duration_s: float = 60.0) -> FleetRun:
    """``hexa-fleet run`` of the paper scenario: a FleetRun whose six children exist and whose sim
    time passed 0.2 s on the fleet bus. Appended to ``runs`` before any wait, so the caller's
    teardown (``stop_fleets``) stops it even when a wait fails."""
    run_dir = tmp_dir / f"run{len(runs)}"
    launcher = Proc(launcher_argv(PAPER_SCENARIO, ports, run_dir, duration_s), tmp_dir / f"launcher{len(runs)}.log")
    run = FleetRun(launcher, run_dir, ports.router)
    runs.append(run)
    wait_for(lambda: router_ready(run_dir) or launcher.proc.poll() is not None, 30, "the router's ready line")
    assert launcher.proc.poll() is None, launcher.text
    run.probe = SimClockProbe(ports.router)
    wait_for(lambda: set(run.snapshot()) >= set(FLEET_ROLES) or launcher.proc.poll() is not None, 30,
             "router, simulator and 4 autopilots as children of the launcher")
    # UAV4 publishes each tick (every_tick broadcast): its stamp is the fleet's sim time
    wait_for(lambda: run.probe.sim_time_s(4) >= 0.2 or launcher.proc.poll() is not None, 30,
             "sim time 0.2 s on the fleet bus")
    assert launcher.proc.poll() is None, launcher.text
    assert set(run.snapshot()) == set(FLEET_ROLES), run.pids
    return run


def stop_fleets(runs: list[FleetRun]) -> None:
    """Probe closed, launcher terminated then killed, any child left SIGKILLed."""
    for run in runs:
        if run.probe is not None:
            run.probe.close()
        run.launcher.close()
        kill_leftovers(run.pids.values())


class SharedFleet:
    """One running paper fleet (60 s of sim time) for the tests that only look at it, until a test
    ends it; ``get()`` starts a new one when there is none, the last one has ended, or it was
    started more than ``FRESH_S`` of wall time ago (at the fastest the fleet flies its 60 s in
    ~15 s, so an older one may be ending while a test reads it)."""

    FRESH_S = 8.0

    def __init__(self, root: Path) -> None:
        self.root = root
        self.runs: list[FleetRun] = []
        self._started = 0.0

    def get(self) -> FleetRun:
        if (not self.runs or self.runs[-1].launcher.proc.poll() is not None
                or time.monotonic() - self._started > self.FRESH_S):
            if self.runs:   # the stale one stopped (its probe closed once: close() skips it)
                stale = self.runs[-1]
                stop_fleets([stale])
                stale.probe = None
            base = free_port_block(5)
            start_fleet(self.root, Ports(base, base + 4), self.runs)
            self._started = time.monotonic()
        return self.runs[-1]

    def close(self) -> None:
        stop_fleets(self.runs)
