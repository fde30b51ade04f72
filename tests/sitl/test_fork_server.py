"""Autopilots forked from the fork server (autopilot/fork_server.py): one process per vehicle,
each a child of the launcher with its own pid, command line and log (a SIGKILLed one named by
the launcher with nothing left behind: tests/sitl/test_sitl_faults.py, on the same fleet); a finished run leaves no process and no
zombie, with or without the fork server."""
from __future__ import annotations

import os
import re
import sys
import types
from pathlib import Path

import pytest

from sitl_harness import PAPER_SCENARIO, PY, cmdline, pid_running, processes_naming, wait_for

AUTOPILOTS = [f"autopilot-{i}" for i in range(1, 5)]


def test_forked_fleet_is_one_child_per_vehicle(shared_fleet):
    """The shared running fleet (tests/sitl/conftest.py; read only here): four autopilots forked by
    the fork server, each the launcher's own child with its own pid, command line and log, and
    the server gone once the fleet is up. That a SIGKILLed one is named (pid, signal, its log's
    last line) and nothing is left behind is test_sitl_faults.py's kill test, on this same fleet."""
    run = shared_fleet.get()
    launcher, run_dir = run.launcher, run.run_dir
    wait_for(lambda: "hexa-fleet: flying" in launcher.text or launcher.proc.poll() is not None, 60,
             "the launcher's flying line")
    assert launcher.proc.poll() is None, launcher.text
    seen = run.snapshot()
    pids = [seen[r] for r in AUTOPILOTS]
    assert len(set(pids)) == 4 and launcher.pid not in pids, seen
    server_log = (run_dir / "fork-server.log").read_text()
    server_pid = int(re.search(r"fork server: pid (\d+):", server_log).group(1))
    for i, pid in enumerate(pids):
        # forked by the server (not exec'd by the launcher), yet the launcher's own child
        assert f"forked pid {pid}: --instance {i}" in server_log, server_log
        argv = [a for a in cmdline(pid) if a]
        assert argv[:5] == [PY, "-m", "autopilot.cli", "--instance", str(i)], argv
        assert f"hexa-autopilot {i + 1}: flying" in (run_dir / f"autopilot-{i + 1}.log").read_text()
    assert not pid_running(server_pid), "the fork server outlived the fleet's start"


def _children_with_zombies(pid: int) -> list[int]:
    out = []
    for e in os.listdir("/proc"):
        if e.isdigit():
            try:
                text = Path(f"/proc/{e}/stat").read_text()
            except OSError:
                continue
            if int(text[text.rindex(")") + 2:].split()[1]) == pid:
                out.append(int(e))
    return out


@pytest.mark.parametrize("fork_server", [True, False], ids=["fork-server", "exec-each"])
def test_a_finished_run_leaves_no_process_and_no_zombie(tmp_path, ports, fork_server):
    from contracts.scenario import load_scenario
    from fleet.launcher import FleetLauncher, LaunchConfig, _subreaper

    p = ports(4)
    before = set(_children_with_zombies(os.getpid()))
    was = _subreaper(None)
    cfg = LaunchConfig(scenario_path=str(PAPER_SCENARIO), run_dir=tmp_path / "run", base_port=p.base,
                       router_endpoint=p.router, duration_s=0.3, python=PY, fork_server=fork_server)
    launcher = FleetLauncher(load_scenario(PAPER_SCENARIO), cfg)
    try:
        launcher.run()
        pids = [a.pid for a in launcher.autopilots]
        assert len(set(pids)) == 4 and all(a.poll() == 0 for a in launcher.autopilots)
        assert (tmp_path / "run" / "fork-server.log").exists() == fork_server
        assert set(_children_with_zombies(os.getpid())) <= before   # every child waited for
        assert not processes_naming(str(tmp_path / "run"))
        assert _subreaper(None) == was                               # the flag is back as it was
    finally:
        launcher.stop()


def test_warm_up_calls_each_module_entry_point_once(monkeypatch):
    from autopilot import fork_server

    calls = []
    mod = types.ModuleType("autopilot._test_warm")
    mod.warm_up = lambda: calls.append("module")
    other = types.ModuleType("autopilot._test_other")
    other.prepare = lambda: calls.append("listed")
    monkeypatch.setitem(sys.modules, mod.__name__, mod)
    monkeypatch.setitem(sys.modules, other.__name__, other)
    monkeypatch.setattr(fork_server, "WARM_UP", ("autopilot._test_other:prepare",))
    done = fork_server.warm_up([mod.__name__, other.__name__])
    assert calls == ["module", "listed"]
    assert done[:2] == ["autopilot._test_warm:warm_up", "autopilot._test_other:prepare"]
