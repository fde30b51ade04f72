"""A vehicle killed under ``--on-silent drop`` (issue 4 acceptance 8).

The processes are started one by one (router, hexa-sim --on-silent drop, 4 autopilots), not
through hexa-fleet: the launcher fails the run on any autopilot death whatever the policy.
UAV2 is SIGKILLed at sim time >= 1 s. Graph (paper): leader -> 1 -> 2 -> 3, 1 -> 4 <- 3, so
UAV3's only in-neighbour is UAV2: it must report the loss, and with no path to the leader
left it flies its own reference (sitl_vehicle.py module rule, controller-spec §9 item 5).
"""
from __future__ import annotations

import os
import re
import signal

import pytest

from sitl_harness import (PAPER_SCENARIO, PY, Proc, Ports, SimClockProbe, free_port_block, kill_leftovers,
                          pid_running, wait_for)

DURATION_S = 4.0
TICKS = 4000


@pytest.fixture(scope="module")
def dropped_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("drop")
    base = free_port_block(5)
    p = Ports(base, base + 4)
    procs: list[Proc] = []
    probe = None
    try:
        router = Proc([PY, "-m", "simulator.fleet.zenoh_router", "--listen", p.router], d / "router.log")
        procs.append(router)
        wait_for(lambda: "listening" in router.text or router.proc.poll() is not None, 30, "router ready")
        sim = Proc([PY, "-m", "simulator.cli", "--scenario", str(PAPER_SCENARIO), "--base-port", str(p.base),
                    "--duration", repr(DURATION_S), "--on-silent", "drop", "--silent-timeout", "2"], d / "sim.log")
        procs.append(sim)
        wait_for(lambda: "ready" in sim.text or sim.proc.poll() is not None, 30, "hexa-sim ready line")
        aps = []
        for i in range(4):
            aps.append(Proc([PY, "-m", "autopilot.cli", "--instance", str(i), "--scenario", str(PAPER_SCENARIO),
                             "--base-port", str(p.base), "--router", p.router], d / f"autopilot-{i + 1}.log"))
        procs += aps
        probe = SimClockProbe(p.router)
        wait_for(lambda: probe.sim_time_s(2) >= 1.0 or sim.proc.poll() is not None, 40, "sim time 1 s")
        killed_at_s = probe.sim_time_s(2)
        os.kill(aps[1].pid, signal.SIGKILL)
        sim_code = sim.wait(60)
        for a in aps:
            wait_for(lambda: a.proc.poll() is not None, 15, f"{a.log.name} to exit")
        yield {"sim": sim.text, "sim_code": sim_code, "killed_at_s": killed_at_s,
               "codes": [a.proc.returncode for a in aps], "logs": [a.text for a in aps]}
    finally:
        if probe is not None:
            probe.close()
        for proc in reversed(procs):
            proc.close()
        kill_leftovers(proc.pid for proc in procs)
        assert not any(pid_running(proc.pid) for proc in procs)


def _dropped(sim_text: str) -> set[int]:
    m = re.search(r"dropped sysids: ([0-9,]+|none)", sim_text)
    assert m, sim_text
    return set() if m.group(1) == "none" else {int(x) for x in m.group(1).split(",")}


def test_neighbour_reports_the_loss_and_the_run_reaches_its_end(dropped_run):
    r = dropped_run
    assert 1.0 <= r["killed_at_s"] < DURATION_S
    assert r["sim_code"] == 0, r["sim"]
    assert f"done: {TICKS} ticks" in r["sim"], r["sim"]
    assert "vehicle sysid 2 closed the connection" in r["sim"] and "DROPPED" in r["sim"]
    assert 2 in _dropped(r["sim"])
    assert r["codes"][1] == -signal.SIGKILL
    log3 = r["logs"][2]
    assert re.search(r"sysid 2 lost|lost.*\b2\b", log3), log3
    for i in (0, 3):  # UAV1 (leader-fed) and UAV4 (still hears UAV1) fly to the end
        assert r["codes"][i] == 0, r["logs"][i]
        assert f"ended the run after {TICKS} ticks" in r["logs"][i], r["logs"][i]


def test_vehicle_left_without_a_path_to_the_leader_flies_its_own_reference(dropped_run):
    r = dropped_run
    log3 = r["logs"][2]
    assert "Traceback" not in log3, log3
    assert "no path to the leader left" in log3, log3
    assert r["codes"][2] == 0 and f"ended the run after {TICKS} ticks" in log3, log3
    assert _dropped(r["sim"]) == {2}, r["sim"]
