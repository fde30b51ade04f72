"""The SITL fleet launcher: a Zenoh router, the simulator and N autopilots, started in that
order, watched, and stopped in reverse order (autopilots, simulator, router).

Autopilots (Linux): forked from one fork server per launch (``autopilot/fork_server.py``), which
imports the autopilot stack and loads its compiled code once instead of once per vehicle.
The launcher makes itself a child subreaper while the server forks, so every vehicle is the
launcher's own child (its own pid, waited for, signalled and reported as if started here),
and the server exits once the fleet is forked. Elsewhere, or with
``LaunchConfig.fork_server=False``, each autopilot is its own ``python -m autopilot.cli``.

Run folder: every process's log (``router.log``, ``sim.log``, ``autopilot-<sysid>.log``) and
run records (``sim.npz``, ``autopilot-<sysid>.npz``) from which the report is built. If any
child dies before the simulator ends the run, the launcher names it and its exit status,
stops the rest and fails. Ctrl-C and SIGTERM stop everything the same way.

Fleet bus: ``LaunchConfig.bus_mode`` (default: the scenario's ``sitl.bus_mode``). In peer mode
the launcher gives each autopilot its own free loopback listen port (``--bus-listen``) and the
vehicles exchange over direct links (the router only introduces them); in client mode every
message crosses the router process.
"""
from __future__ import annotations

import ctypes
import json
import os
import re
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from autopilot.fork_server import TITLE_ROOM, wait_line
from contracts.config_error import ConfigError
from contracts.scenario import Scenario
from fleet.processes import Child, _die_with_parent, child_env, exit_description, wait_until

START_TIMEOUT_S = 30.0
#: the fork server's import and warm-up (compiling on a cold numba cache is slow on a loaded machine)
FORK_SERVER_TIMEOUT_S = 120.0
#: each autopilot's start-up bound (--connect-timeout: in-neighbours on the bus, the simulator, its
#: tick 0): the launcher watches every process, so a slow start (a simulator compiling on a cold
#: numba cache, a loaded machine) is waited for; a dead process still ends the launch at once
AUTOPILOT_START_TIMEOUT_S = 120.0


class FleetFailure(RuntimeError):
    """A child died or a start-up bound passed; one line naming the process."""


@dataclass(frozen=True)
class LaunchConfig:
    scenario_path: str
    run_dir: Path
    base_port: int
    router_endpoint: str
    duration_s: float | None            # None: until stopped (hexa-fleet up)
    strategy: str | None = None
    overrides: tuple[str, ...] = ()  # NAME=VALUE for every autopilot
    on_silent: str = "exit"
    silent_timeout_s: float = 5.0
    speed: float | None = None
    python: str = sys.executable
    autopilot_args: tuple[str, ...] = ()  # appended to every hexa-autopilot argv, e.g. ("--ground", ...)
    bus_mode: str | None = None   # "peer" | "client"; None: the scenario's sitl.bus_mode
    fork_server: bool = True      # autopilots forked from a warm fork server (Linux); False: one exec each
    until_landed: bool = False    # the simulator also ends once every vehicle has flown and disarmed


_PR_SET_CHILD_SUBREAPER = 36
_PR_GET_CHILD_SUBREAPER = 37


def _subreaper(on: int | None) -> int | None:
    """Set this process's child-subreaper flag; returns the previous value (None: unsupported)."""
    if sys.platform != "linux":
        return None
    try:
        prctl = ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None
    was = ctypes.c_int(0)
    if prctl(_PR_GET_CHILD_SUBREAPER, ctypes.byref(was), 0, 0, 0) != 0:
        return None
    if on is not None and prctl(_PR_SET_CHILD_SUBREAPER, int(on), 0, 0, 0) != 0:
        return None
    return was.value


class ForkedProc:
    """Popen-like handle of a vehicle the fork server forked. It is a child of this process
    (re-parented here while this process was a child subreaper), so ``waitpid`` gives its exit
    status and its pid cannot be reused before it is waited for: signalling it is as safe as a
    Popen's. ``returncode`` follows Popen: the exit status, or -N when killed by signal N."""

    def __init__(self, pid: int, args: list[str]) -> None:
        self.pid = pid
        self.args = args
        self.returncode: int | None = None

    def poll(self) -> int | None:
        if self.returncode is None:
            try:
                pid, status = os.waitpid(self.pid, os.WNOHANG)
            except ChildProcessError:  # waited for elsewhere: the status is lost
                self.returncode = 255
                return self.returncode
            if pid:
                self.returncode = os.waitstatus_to_exitcode(status)
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        deadline = None if timeout is None else time.monotonic() + timeout
        while self.poll() is None:
            if deadline is not None and time.monotonic() >= deadline:
                raise subprocess.TimeoutExpired(self.args, timeout)
            time.sleep(0.005)
        return self.returncode

    def send_signal(self, sig: int) -> None:
        if self.poll() is None:
            os.kill(self.pid, sig)

    def terminate(self) -> None:
        self.send_signal(signal.SIGTERM)

    def kill(self) -> None:
        self.send_signal(signal.SIGKILL)


class ForkServer(Child):
    """The fork server process: requests on its stdin, replies on its stdout, log on stderr."""

    def start(self, env: dict[str, str] | None = None) -> "ForkServer":
        self._log = open(self.log_path, "wb")
        self.proc = subprocess.Popen(self.argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._log,
                                     preexec_fn=_die_with_parent, env=env)
        self._buf = bytearray()
        return self

    def _failure(self, what: str) -> FleetFailure:
        code = self.poll()
        if code is not None:
            return FleetFailure(f"{self.name} (pid {self.pid}) died: {exit_description(code)}: {self.log_tail()}")
        return FleetFailure(f"{self.name} (pid {self.pid}) {what}: {self.log_tail()}")

    def wait_ready(self, timeout_s: float) -> dict:
        msg = wait_line(self.proc.stdout.fileno(), self._buf, timeout_s)
        if not msg or not msg.get("ready"):
            raise self._failure(f"not ready within {timeout_s} s")
        return msg

    def spawn(self, child: Child, timeout_s: float) -> ForkedProc:
        """Fork ``child`` (argv ``python -m autopilot.cli ARGS``) from the server."""
        req = {"argv": child.argv[3:], "title": child.argv, "log": str(child.log_path), "parent": os.getpid()}
        try:
            self.proc.stdin.write((json.dumps(req) + "\n").encode())
            self.proc.stdin.flush()
        except OSError:
            raise self._failure("does not take requests") from None
        msg = wait_line(self.proc.stdout.fileno(), self._buf, timeout_s)
        if not msg or "pid" not in msg:
            raise self._failure(f"did not fork {child.name}: {(msg or {}).get('error', f'no answer in {timeout_s} s')}")
        return ForkedProc(int(msg["pid"]), child.argv)

    def finish(self, timeout_s: float = 5.0) -> None:
        """End of requests: the server exits; wait for it (then terminate -> kill)."""
        if self.proc is None:
            return
        try:
            self.proc.stdin.close()
        except OSError:
            pass
        try:
            self.proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            pass
        self.stop(1.0)
        self.proc.stdout.close()


class FleetLauncher:
    def __init__(self, scenario: Scenario, cfg: LaunchConfig) -> None:
        self.scenario = scenario
        self.cfg = cfg
        self.n = scenario.fleet.n_vehicles
        cfg.run_dir.mkdir(parents=True, exist_ok=True)
        d, py = cfg.run_dir, cfg.python
        self.router = Child("zenoh router", [py, "-m", "fleet.zenoh_router", "--listen",
                                             cfg.router_endpoint], d / "router.log")
        sim_argv = [py, "-m", "simulator.cli", "--scenario", cfg.scenario_path, "--base-port", str(cfg.base_port),
                    "--host", scenario.sitl.sim_host, "--on-silent", cfg.on_silent,
                    "--silent-timeout", repr(cfg.silent_timeout_s)]
        if cfg.duration_s is not None:
            sim_argv += ["--duration", repr(cfg.duration_s), "--record", str(d / "sim.npz")]
            if cfg.until_landed:
                sim_argv += ["--until-landed"]
        else:
            sim_argv += ["--forever"]
        if cfg.speed:
            sim_argv += ["--speed", repr(cfg.speed)]
        self.sim = Child("simulator", sim_argv, d / "sim.log")
        self.bus_mode = cfg.bus_mode or scenario.sitl.bus_mode
        if self.bus_mode not in ("peer", "client"):
            raise ConfigError(f"bus mode {self.bus_mode!r}: expected 'peer' or 'client'")
        taken = set(range(cfg.base_port, cfg.base_port + self.n)) | {_endpoint_port(cfg.router_endpoint)}
        listen = free_listen_ports(self.n, taken) if self.bus_mode == "peer" else []
        self.autopilots = []
        for i in range(self.n):
            argv = [py, "-m", "autopilot.cli", "--instance", str(i), "--scenario", cfg.scenario_path,
                    "--base-port", str(cfg.base_port), "--sim-host", scenario.sitl.sim_host,
                    "--router", cfg.router_endpoint, "--bus-mode", self.bus_mode,
                    "--connect-timeout", repr(AUTOPILOT_START_TIMEOUT_S)]
            if listen:
                argv += ["--bus-listen", f"tcp/127.0.0.1:{listen[i]}"]
            if cfg.duration_s is not None:
                argv += ["--record", str(d / f"autopilot-{i + 1}.npz")]
            if cfg.strategy:
                argv += ["--strategy", cfg.strategy]
            for ov in cfg.overrides:
                argv += ["--set", ov]
            argv += list(cfg.autopilot_args)
            self.autopilots.append(Child(f"autopilot sysid {i + 1}", argv, d / f"autopilot-{i + 1}.log"))
        self.fork_server = ForkServer("autopilot fork server", [py, "-m", "autopilot.fork_server",
                                                                 "title-room=" + "." * TITLE_ROOM],
                                      d / "fork-server.log") if cfg.fork_server else None
        self._stopping = False
        self.launched_at = 0.0
        #: wall seconds from launch until every vehicle answered tick 0 (None until then)
        self.startup_s: float | None = None
        # --on-silent drop: autopilots that died while the simulator flew on without them
        self.lost: dict[int, str] = {}  # sysid -> what happened, one line

    def _children(self) -> list[Child]:
        return [self.router, self.sim, *self.autopilots]

    def _check_alive(self, children: list[Child]) -> None:
        for c in children:
            code = c.poll()
            if code is not None:
                raise FleetFailure(f"{c.name} (pid {c.pid}) died: {exit_description(code)}: {c.log_tail()}")

    def start(self) -> None:
        """Router first (the autopilots' fleet bus needs it), then the simulator and every
        autopilot at once: the autopilots retry their lockstep connection while the simulator
        starts (bounded), so the start-ups overlap."""
        self.launched_at = time.monotonic()
        env = child_env()
        self.router.start(env)
        if not wait_until(lambda: self.router.log_has("zenoh router listening") or self.router.poll() is not None,
                          START_TIMEOUT_S):
            raise FleetFailure(f"zenoh router did not start within {START_TIMEOUT_S} s")
        self._check_alive([self.router])
        self.sim.start(env)
        self._start_autopilots(env)
        # every autopilot is this process's own child now (a fork server has exited and been reaped)
        (self.cfg.run_dir / "autopilots.json").write_text(json.dumps({"pids": [a.pid for a in self.autopilots]}))
        if not wait_until(lambda: self.sim.log_has("hexa-sim: ready") or self.sim.poll() is not None,
                          START_TIMEOUT_S):
            raise FleetFailure(f"simulator did not start within {START_TIMEOUT_S} s")
        self._check_alive([self.router, self.sim])

    def _start_autopilots(self, env: dict[str, str]) -> None:
        """Through the fork server when it can be used (Linux: this process can be a child
        subreaper), else one process each; a fork server that fails is a FleetFailure."""
        previous = _subreaper(None) if self.fork_server is not None else None
        if previous is None:
            for a in self.autopilots:
                a.start(env)
            return
        server = self.fork_server
        server.start(env)
        try:
            server.wait_ready(FORK_SERVER_TIMEOUT_S)
            _subreaper(1)
            try:
                for a in self.autopilots:
                    a.proc = server.spawn(a, START_TIMEOUT_S)
            finally:
                _subreaper(previous)
        finally:
            server.finish()

    def watch(self, progress=None) -> None:
        """Until the simulator ends the run: any child death first is a FleetFailure naming it."""
        while True:
            code = self.sim.poll()
            # an autopilot that died is the cause even if the simulator noticed it first
            for i, a in enumerate(self.autopilots):
                ac = a.poll()
                if ac is not None and ac != 0 and i + 1 not in self.lost:
                    what = f"{a.name} (pid {a.pid}) died: {exit_description(ac)}: {a.log_tail()}"
                    if self.cfg.on_silent != "drop":
                        raise FleetFailure(what)
                    self.lost[i + 1] = what
                    print(f"hexa-fleet: {what}; --on-silent drop: the simulator holds its last command "
                          f"and the rest of the fleet flies on", file=sys.stderr, flush=True)
            if code is not None:
                if code != 0:
                    raise FleetFailure(f"simulator (pid {self.sim.pid}) failed: {exit_description(code)}: "
                                       f"{self.sim.log_tail()}")
                break
            self._check_alive([self.router])
            if self.startup_s is None and self.sim.log_has("hexa-sim: flying"):
                self.startup_s = time.monotonic() - self.launched_at
                print(f"hexa-fleet: flying: every vehicle answered tick 0, {self.startup_s:.2f} s after launch",
                      file=sys.stderr, flush=True)
            if progress is not None:
                progress()
            time.sleep(0.02)
        # the simulator ended the run: every autopilot sees the link close and exits 0
        if not wait_until(lambda: all(a.poll() is not None for a in self.autopilots), 15.0):
            slow = [a.name for a in self.autopilots if a.poll() is None]
            raise FleetFailure(f"{', '.join(slow)} did not exit after the simulator ended the run")
        if self.lost:  # every death excused by --on-silent drop must be one the simulator dropped
            m = re.search(r"dropped sysids: ([0-9,]+|none)", self.sim.log_tail(1))
            dropped = set() if not m or m.group(1) == "none" else {int(x) for x in m.group(1).split(",")}
            undropped = sorted(set(self.lost) - dropped)
            if undropped:
                raise FleetFailure(f"{self.lost[undropped[0]]} (the simulator did not drop it: it died after the run)")
        for i, a in enumerate(self.autopilots):
            if a.poll() != 0 and i + 1 not in self.lost:
                raise FleetFailure(f"{a.name} (pid {a.pid}) failed: {exit_description(a.poll())}: {a.log_tail()}")

    def stop(self, grace_s: float = 3.0) -> None:
        """Autopilots, then the simulator, then the router: terminate -> wait -> kill. The
        autopilots are terminated together and share one grace period (not one each), so a
        fleet whose vehicles are all slow to stop still stops within a few seconds."""
        for a in self.autopilots:
            if a.proc is not None and a.proc.poll() is None:
                a.proc.terminate()
        deadline = time.monotonic() + grace_s
        for a in self.autopilots:
            a.stop(max(0.0, deadline - time.monotonic()))
        if self.fork_server is not None:
            self.fork_server.stop(grace_s)
        self.sim.stop(grace_s)
        self.router.stop(grace_s)

    def run(self, progress=None) -> None:
        # SIGTERM and SIGINT both stop the fleet, SIGINT even when the launcher was started with
        # it ignored (a background job of a non-interactive shell inherits SIGINT ignored)
        previous = {s: signal.signal(s, _raise_interrupt) for s in (signal.SIGTERM, signal.SIGINT)}
        try:
            self.start()
            self.watch(progress)
        finally:
            self.stop()
            for s, handler in previous.items():
                signal.signal(s, handler)


def _raise_interrupt(signum, frame) -> None:
    raise KeyboardInterrupt


def check_ports(base_port: int, n: int) -> None:
    if not 1 <= base_port <= 65535 - n:
        raise ConfigError(f"--base-port {base_port}: no room for {n} vehicles below 65536")


def _endpoint_port(endpoint: str) -> int | None:
    tail = endpoint.rsplit(":", 1)[-1]
    return int(tail) if tail.isdigit() else None


def free_listen_ports(n: int, taken: set[int | None], host: str = "127.0.0.1") -> list[int]:
    """n distinct loopback TCP ports free now (ephemeral ports the OS hands out, none in
    ``taken``: the simulator's and the router's ports, not bound yet when this runs)."""
    socks: list[socket.socket] = []
    ports: list[int] = []
    try:
        while len(ports) < n:
            s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            socks.append(s)
            s.bind((host, 0))
            port = s.getsockname()[1]
            if port not in taken:
                ports.append(port)
            if len(socks) > n + 64:
                raise ConfigError(f"no {n} free loopback TCP ports for the fleet bus")
    finally:
        for s in socks:
            s.close()
    return ports
