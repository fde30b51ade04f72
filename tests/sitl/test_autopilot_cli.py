"""hexa-autopilot as a process: a plant of the wrong actuator mode, or a simulator of another sensor feed, is
refused at connect time; user errors are one line with exit 2; an unreachable simulator is one
line with exit 1 within the connect timeout; so is an in-neighbour that never joins the bus, and
then the vehicle never connects to the simulator (the bus comes first). Vehicle 1 of the paper
scenario has out-neighbours only: it opens its bus (a router is up) and waits for no one."""
from __future__ import annotations

import socket
import subprocess
import time
from contextlib import contextmanager

import yaml

from sitl_harness import PAPER_SCENARIO, PY, REPO, Proc, scenario_dict, wait_for


def autopilot(*args: str, timeout_s: float = 30.0) -> subprocess.CompletedProcess:
    return subprocess.run([PY, "-m", "autopilot.cli", *args], cwd=REPO, capture_output=True, text=True,
                          timeout=timeout_s, stdin=subprocess.DEVNULL)


def one_line(r: subprocess.CompletedProcess, code: int) -> str:
    assert r.returncode == code, (r.returncode, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    return lines[0]


@contextmanager
def router(tmp_path, endpoint: str):
    r = Proc([PY, "-m", "fleet.zenoh_router", "--listen", endpoint], tmp_path / "router.log")
    try:
        wait_for(lambda: "listening" in r.text or r.proc.poll() is not None, 30, "the router's ready line")
        assert r.proc.poll() is None, r.text
        yield r
    finally:
        r.close()


def test_channel_autopilot_refuses_a_rotor_plant(tmp_path, ports):
    p = ports(1)
    with router(tmp_path, p.router):
        _refuses_a_rotor_plant(tmp_path, p)


def _refuses_a_rotor_plant(tmp_path, p):
    sim = Proc([PY, "-m", "simulator.cli", "--vehicles", "1", "--plant", "rigid", "--base-port", str(p.base),
                "--connect-timeout", "20"], tmp_path / "sim.log")
    try:
        wait_for(lambda: "ready" in sim.text or sim.proc.poll() is not None, 30, "hexa-sim ready line")
        # the paper scenario is decoupled: it needs the paper plant's channel actuators
        r = autopilot("--instance", "0", "--scenario", str(PAPER_SCENARIO), "--base-port", str(p.base),
                      "--router", p.router, "--connect-timeout", "10")
        line = one_line(r, 2)
        assert "rotor" in line and "channel" in line and "refusing to fly" in line, line
        # the simulator sees the vehicle leave before answering tick 0 and names it
        assert sim.wait(15) == 1
        assert "vehicle sysid 1 closed the connection at tick 0" in sim.text, sim.text
    finally:
        sim.close()


def test_unreachable_simulator_is_one_line_exit_1_within_the_timeout(tmp_path, ports):
    p = ports(1)  # no simulator listens there
    with router(tmp_path, p.router):
        t0 = time.monotonic()
        r = autopilot("--instance", "0", "--scenario", str(PAPER_SCENARIO), "--base-port", str(p.base),
                      "--router", p.router, "--connect-timeout", "1.5")
        took = time.monotonic() - t0
    line = one_line(r, 1)
    assert f"127.0.0.1:{p.base}" in line and "1.5 s" in line, line
    assert 1.5 <= took < 1.5 + 8.0  # it retried for the timeout, then gave up (+ interpreter start)


def test_missing_in_neighbour_is_one_line_exit_1_and_the_simulator_is_never_reached(tmp_path, ports):
    p = ports(4)
    with router(tmp_path, p.router), socket.socket() as sim_port:
        sim_port.bind(("127.0.0.1", p.base + 3))  # vehicle 4's lockstep port: a connect would be queued
        sim_port.listen(1)
        sim_port.setblocking(False)
        t0 = time.monotonic()
        # UAV4 receives from UAV1 and UAV3 (docs/controller.md §11); neither is up
        r = autopilot("--instance", "3", "--scenario", str(PAPER_SCENARIO), "--base-port", str(p.base),
                      "--router", p.router, "--connect-timeout", "1.5")
        took = time.monotonic() - t0
        line = one_line(r, 1)
        assert "in-neighbour(s) sysid 1, 3 not on the bus within 1.5 s" in line, line
        assert 1.5 <= took < 1.5 + 10.0
        try:
            sim_port.accept()
            connected = True
        except BlockingIOError:
            connected = False
        assert not connected, "the autopilot connected to the simulator before its in-neighbours were up"


def test_bad_scenario_is_one_line_exit_2(tmp_path):
    data = scenario_dict()
    data["controller"]["stratgey"] = "fixed"
    bad = tmp_path / "typo.yaml"
    bad.write_text(yaml.safe_dump(data))
    line = one_line(autopilot("--instance", "0", "--scenario", str(bad)), 2)
    assert str(bad) in line and "stratgey" in line, line
    missing = tmp_path / "nope.yaml"
    line = one_line(autopilot("--instance", "0", "--scenario", str(missing)), 2)
    assert str(missing) in line, line


def test_instance_out_of_range_is_exit_2():
    for bad in ("4", "-1"):
        line = one_line(autopilot("--instance", bad, "--scenario", str(PAPER_SCENARIO)), 2)
        assert f"--instance {bad}" in line and "0..3" in line, line
    line = one_line(autopilot("--instance", "x", "--scenario", str(PAPER_SCENARIO)), 2)
    assert "--instance" in line, line


def test_an_autopilot_refuses_a_simulator_of_another_sensor_feed(tmp_path, ports):
    p = ports(1)
    d = yaml.safe_load((REPO / "missions" / "scenarios" / "fleet_flight.yaml").read_text())   # a ground start:
    d["mission"] = str(REPO / "missions" / "plans" / "paper_helix_fleet.yaml")                # the raw feed's
    d["vehicles"] = d["vehicles"][:1]
    d["graph"] = {"leader_gains": [1], "adjacency": [[0]]}       # no bus: no router needed
    files = {}
    for feed in ("state", "raw"):
        files[feed] = tmp_path / f"{feed}.yaml"
        files[feed].write_text(yaml.safe_dump({**d, "sensors": {"feed": feed}}, sort_keys=False))
    sim = Proc([PY, "-m", "simulator.cli", "--scenario", str(files["raw"]), "--base-port", str(p.base),
                "--connect-timeout", "20"], tmp_path / "sim.log")
    try:
        wait_for(lambda: "ready" in sim.text or sim.proc.poll() is not None, 30, "hexa-sim ready line")
        assert "raw sensor feed" in sim.text, sim.text
        r = autopilot("--instance", "0", "--scenario", str(files["state"]), "--base-port", str(p.base),
                      "--connect-timeout", "10")
        line = one_line(r, 2)
        assert line.endswith("the simulator sends the raw sensor feed, the scenario's sensors.feed is state: "
                             "refusing to fly"), line
        assert sim.wait(15) == 1
    finally:
        sim.close()
