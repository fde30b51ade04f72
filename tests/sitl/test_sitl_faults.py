"""The fleet launcher under faults and signals: a SIGKILLed autopilot
is named by sysid, pid, signal and last log line within 5 s and everything else stops; SIGTERM/SIGINT stop everything with
exit 130; a SIGKILLed launcher leaves no orphan (PR_SET_PDEATHSIG). Process ids come from
/proc (children of the launcher); "the run is under way" is read in sim time from the fleet
bus (SimClockProbe), never guessed with a sleep.
"""
from __future__ import annotations

import os
import signal
import time

import pytest

from sitl_harness import processes_naming, start_fleet, stop_fleets, wait_for


@pytest.fixture
def fleet_run(tmp_path, ports):
    """start() -> a FleetRun whose six children exist and whose sim time passed 0.2 s.
    Teardown: probe closed, launcher terminated then killed, any child left SIGKILLed."""
    runs: list[FleetRun] = []
    yield lambda duration_s=60.0: start_fleet(tmp_path, ports(4), runs, duration_s)
    stop_fleets(runs)


def test_autopilots_run_under_sched_batch_and_the_simulator_does_not(shared_fleet):
    """hexa-autopilot --sched batch (the default): every thread of every autopilot, zenoh's
    included, is SCHED_BATCH, so a woken autopilot never pre-empts the simulator mid-burst;
    the simulator and the router keep the normal policy. (Reads the shared fleet only.)"""
    run = shared_fleet.get()
    for role, pid in run.pids.items():
        tids = [int(t) for t in os.listdir(f"/proc/{pid}/task")]
        policies = {os.sched_getscheduler(t) for t in tids}
        if role.startswith("autopilot"):
            assert len(tids) > 1, (role, tids)  # zenoh's threads are among those checked
        expected = os.SCHED_BATCH if role.startswith("autopilot") else os.SCHED_OTHER
        assert policies == {expected}, (role, policies)


def test_kill9_autopilot_is_named_and_everything_stops(shared_fleet):
    """SIGKILL of UAV2 (in the shared fleet, which this test ends): the launcher names it by sysid
    and pid with its signal and its log's last line within 5 s, exits 1, and nothing of the run
    is left (no child, no process naming its run folder or router port)."""
    run = shared_fleet.get()
    assert (run.run_dir / "fork-server.log").exists()     # the autopilots were forked by the fork server
    victim = run.pids["autopilot-2"]
    os.kill(victim, signal.SIGKILL)
    took = wait_for(lambda: "autopilot sysid 2" in run.launcher.text, 5.0, "the launcher naming sysid 2")
    assert took < 5.0
    assert run.launcher.wait(20) == 1
    line = [ln for ln in run.launcher.text.splitlines() if "autopilot sysid 2" in ln][0]
    last = (run.run_dir / "autopilot-2.log").read_text().strip().splitlines()[-1]
    assert f"autopilot sysid 2 (pid {victim}) died: killed by SIGKILL: {last}" in line, line
    wait_for(lambda: not run.running(), 5.0, f"every child gone, still running: {run.running()}")
    for name in ("router.log", "sim.log", *(f"autopilot-{i}.log" for i in range(1, 5))):
        assert (run.run_dir / name).stat().st_size > 0, name  # the run folder keeps every log
    assert "flying" in (run.run_dir / "autopilot-2.log").read_text()
    wait_for(lambda: not processes_naming(str(run.run_dir)) and not processes_naming(run.router.rsplit(":", 1)[1]),
             8.0, "no process naming the run folder or the router port")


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

