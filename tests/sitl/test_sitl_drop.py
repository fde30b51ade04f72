"""A vehicle killed under ``hexa-fleet run --on-silent drop``.

The real launcher starts router, hexa-sim --on-silent drop and 4 autopilots; UAV2 is
SIGKILLed at sim time >= 1 s. The launcher names it once, the simulator drops it and holds its
last command, the rest fly to the end, the run exits 0 and its JSON report marks UAV2 lost
with everybody else's figures intact. Graph (paper): leader -> 1 -> 2 -> 3, 1 -> 4 <- 3, so
UAV3's only in-neighbour is UAV2: it must report the loss, and with no path to the leader
left it flies its own reference (sitl_vehicle.py module rule, docs/controller.md §11).
"""
from __future__ import annotations

import json
import os
import re
import signal

import pytest

from sitl_harness import (PAPER_SCENARIO, Ports, Proc, SimClockProbe, free_port_block, kill_leftovers, launcher_argv, pid_running,
                          roles, router_ready, wait_for)

DURATION_S = 4.0
TICKS = 4000
ROLES = {"router", "simulator", "autopilot-1", "autopilot-2", "autopilot-3", "autopilot-4"}


@pytest.fixture(scope="module")
def dropped_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("drop")
    base = free_port_block(5)
    p = Ports(base=base, router_port=base + 4)
    run_dir = d / "run"
    launcher = Proc(launcher_argv(PAPER_SCENARIO, p, run_dir, DURATION_S, d / "report.json",
                                  "--on-silent", "drop", "--strategy", "relative"), d / "launcher.log")
    pids: dict[str, int] = {}
    probe = None
    try:
        wait_for(lambda: router_ready(run_dir) or launcher.proc.poll() is not None, 30, "the router's ready line")
        probe = SimClockProbe(p.router)
        wait_for(lambda: set(pids.update(roles(launcher.pid)) or pids) >= ROLES or launcher.proc.poll() is not None,
                 30, "router, simulator and 4 autopilots")
        wait_for(lambda: probe.sim_time_s(2) >= 1.0 or launcher.proc.poll() is not None, 40, "sim time 1 s")
        assert launcher.proc.poll() is None, launcher.text
        killed_at_s = probe.sim_time_s(2)
        os.kill(pids["autopilot-2"], signal.SIGKILL)
        code = launcher.wait(90)
        yield {"code": code, "launcher": launcher.text, "killed_at_s": killed_at_s, "pids": pids,
               "sim": (run_dir / "sim.log").read_text(),
               "logs": [(run_dir / f"autopilot-{i}.log").read_text() for i in range(1, 5)],
               "report": json.loads((d / "report.json").read_text()) if (d / "report.json").exists() else None}
    finally:
        if probe is not None:
            probe.close()
        launcher.close()
        kill_leftovers(pids.values())


def _dropped(sim_text: str) -> set[int]:
    m = re.search(r"dropped sysids: ([0-9,]+|none)", sim_text)
    assert m, sim_text
    return set() if m.group(1) == "none" else {int(x) for x in m.group(1).split(",")}


def test_launcher_names_the_loss_once_and_the_run_reaches_its_end(dropped_run):
    r = dropped_run
    assert 1.0 <= r["killed_at_s"] < DURATION_S
    assert r["code"] == 0, r["launcher"]
    named = [ln for ln in r["launcher"].splitlines() if "autopilot sysid 2" in ln and "flies on" in ln]
    assert len(named) == 1 and "died: killed by SIGKILL" in named[0], r["launcher"]  # said once, live
    assert f"pid {r['pids']['autopilot-2']}" in named[0]
    assert f"done: {TICKS} ticks" in r["sim"] and "DROPPED" in r["sim"], r["sim"]
    assert _dropped(r["sim"]) == {2}
    assert "UAV2: LOST" in r["launcher"]
    for i in (0, 3):  # UAV1 (leader-fed) and UAV4 (still hears UAV1) fly to the end
        assert f"ended the run after {TICKS} ticks" in r["logs"][i], r["logs"][i]
    assert not any(pid_running(pid) for pid in r["pids"].values())


def test_report_marks_the_lost_vehicle_and_keeps_the_others(dropped_run):
    report = dropped_run["report"]
    assert report is not None, dropped_run["launcher"]
    (run,) = report["runs"]
    assert run["lost_vehicles"] == [2]
    lost = run["vehicles"][1]
    assert lost["sysid"] == 2 and "killed by SIGKILL" in lost["lost"] and "events" not in lost
    for v in (run["vehicles"][0], run["vehicles"][2], run["vehicles"][3]):
        assert v["samples"] == TICKS and sum(v["envelope_violations"].values()) == 0, v
        assert v["events"]["roll"] > 0


def test_vehicle_left_without_a_path_to_the_leader_flies_its_own_reference(dropped_run):
    log3 = dropped_run["logs"][2]
    assert "Traceback" not in log3, log3
    assert re.search(r"sysid 2 lost|lost.*\b2\b", log3), log3
    assert "no path to the leader left" in log3, log3
    assert f"ended the run after {TICKS} ticks" in log3, log3
