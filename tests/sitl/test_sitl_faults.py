"""The fleet launcher under faults and signals: a SIGKILLed autopilot
is named by sysid within 5 s and everything else stops; SIGTERM/SIGINT stop everything with
exit 130; a SIGKILLed launcher leaves no orphan (PR_SET_PDEATHSIG). Process ids come from
/proc (children of the launcher); "the run is under way" is read in sim time from the fleet
bus (SimClockProbe), never guessed with a sleep.
"""
from __future__ import annotations

import os
import signal
import time
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from sitl_harness import (PAPER_SCENARIO, Ports, Proc, SimClockProbe, free_port_block, kill_leftovers,
                          launcher_argv, pid_running, roles, router_ready, wait_for)

ROLES = ("router", "simulator", "autopilot-1", "autopilot-2", "autopilot-3", "autopilot-4")


@dataclass
class FleetRun:
    launcher: Proc
    run_dir: Path
    probe: SimClockProbe | None = None
    pids: dict[str, int] = field(default_factory=dict)  # every child seen, kept after it dies

    def snapshot(self) -> dict[str, int]:
        self.pids.update(roles(self.launcher.pid))
        return self.pids

    def running(self) -> list[str]:
        return [r for r, p in self.pids.items() if pid_running(p)]


def _start(tmp_dir: Path, p, runs: list[FleetRun], duration_s: float = 60.0) -> FleetRun:
    """A FleetRun whose six children exist and whose sim time passed 0.2 s (appended to ``runs``
    before any wait, so the caller's teardown stops it even when a wait fails)."""
    run_dir = tmp_dir / f"run{len(runs)}"
    launcher = Proc(launcher_argv(PAPER_SCENARIO, p, run_dir, duration_s), tmp_dir / f"launcher{len(runs)}.log")
    run = FleetRun(launcher, run_dir)
    runs.append(run)
    wait_for(lambda: router_ready(run_dir) or launcher.proc.poll() is not None, 30, "the router's ready line")
    assert launcher.proc.poll() is None, launcher.text
    run.probe = SimClockProbe(p.router)
    wait_for(lambda: set(run.snapshot()) >= set(ROLES) or launcher.proc.poll() is not None, 30,
             "router, simulator and 4 autopilots as children of the launcher")
    # UAV4 publishes each tick (every_tick broadcast): its stamp is the fleet's sim time
    wait_for(lambda: run.probe.sim_time_s(4) >= 0.2 or launcher.proc.poll() is not None, 30,
             "sim time 0.2 s on the fleet bus")
    assert launcher.proc.poll() is None, launcher.text
    assert set(run.snapshot()) == set(ROLES), run.pids
    return run


def _stop(runs: list[FleetRun]) -> None:
    for run in runs:
        if run.probe is not None:
            run.probe.close()
        run.launcher.close()
        kill_leftovers(run.pids.values())


@pytest.fixture
def fleet_run(tmp_path, ports):
    """start() -> a FleetRun whose six children exist and whose sim time passed 0.2 s.
    Teardown: probe closed, launcher terminated then killed, any child left SIGKILLed."""
    runs: list[FleetRun] = []
    yield lambda duration_s=60.0: _start(tmp_path, ports(4), runs, duration_s)
    _stop(runs)


@pytest.fixture(scope="module")
def shared_run(tmp_path_factory):
    """One running fleet for the module's tests that only look at it (scheduling policies) and
    then the one test that ends it (a SIGKILLed autopilot); started on first use, torn down
    like ``fleet_run``. A test that ends it must be its last user (file order)."""
    runs: list[FleetRun] = []
    started: list[FleetRun] = []

    def get() -> FleetRun:
        if not started:
            base = free_port_block(5)
            started.append(_start(tmp_path_factory.mktemp("shared"), Ports(base, base + 4), runs))
        run = started[0]
        assert run.launcher.proc.poll() is None, "the shared fleet was ended by an earlier test"
        return run

    yield get
    _stop(runs)


def test_autopilots_run_under_sched_batch_and_the_simulator_does_not(shared_run):
    """hexa-autopilot --sched batch (the default): every thread of every autopilot, zenoh's
    included, is SCHED_BATCH, so a woken autopilot never pre-empts the simulator mid-burst;
    the simulator and the router keep the normal policy. (Reads the shared fleet only.)"""
    run = shared_run()
    for role, pid in run.pids.items():
        tids = [int(t) for t in os.listdir(f"/proc/{pid}/task")]
        policies = {os.sched_getscheduler(t) for t in tids}
        if role.startswith("autopilot"):
            assert len(tids) > 1, (role, tids)  # zenoh's threads are among those checked
        expected = os.SCHED_BATCH if role.startswith("autopilot") else os.SCHED_OTHER
        assert policies == {expected}, (role, policies)


def test_kill9_autopilot_is_named_and_everything_stops(shared_run):
    run = shared_run()         # the shared fleet's last user: it ends it
    victim = run.pids["autopilot-2"]
    os.kill(victim, signal.SIGKILL)
    took = wait_for(lambda: "autopilot sysid 2" in run.launcher.text, 5.0, "the launcher naming sysid 2")
    assert took < 5.0
    assert run.launcher.wait(20) == 1
    line = [ln for ln in run.launcher.text.splitlines() if "autopilot sysid 2" in ln][0]
    assert f"pid {victim}" in line and "killed by SIGKILL" in line, line
    wait_for(lambda: not run.running(), 5.0, f"every child gone, still running: {run.running()}")
    for name in ("router.log", "sim.log", *(f"autopilot-{i}.log" for i in range(1, 5))):
        assert (run.run_dir / name).stat().st_size > 0, name  # the run folder keeps every log
    assert "flying" in (run.run_dir / "autopilot-2.log").read_text()


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_signal_to_launcher_stops_everything(fleet_run, sig):
    run = fleet_run()
    t0 = time.monotonic()
    run.launcher.proc.send_signal(sig)
    assert run.launcher.wait(20) == 130
    assert "interrupted" in run.launcher.text
    wait_for(lambda: not run.running(), 5.0, f"every child gone, still running: {run.running()}")
    assert time.monotonic() - t0 < 15.0


def test_sigkill_of_launcher_leaves_no_orphan(fleet_run):
    run = fleet_run()
    run.launcher.proc.kill()
    assert run.launcher.wait(5) == -signal.SIGKILL
    # the children got SIGTERM from the kernel (PR_SET_PDEATHSIG) and stop on their own
    wait_for(lambda: not run.running(), 8.0, f"every child gone, still running: {run.running()}")

