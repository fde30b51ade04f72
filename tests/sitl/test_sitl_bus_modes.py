"""Fleet-bus session modes through the launcher: peer (direct links between autopilots, the
router only introduces them) and client (all data through the router) both fly exactly the
in-process run; the launcher gives each peer its own listen port; the scenario key is checked.

The in-process runner (fleet/in_process.py) is the independent implementation (no
sockets, no Zenoh): agreement of every report field shows the bus mode changes no value.
"""
from __future__ import annotations

import json
import socket
from pathlib import Path

import pytest
import yaml

from sitl_harness import Ports, differences, free_port_block, run_launcher, scenario_dict, write_scenario
from contracts.config_error import ConfigError
from contracts.scenario import load_scenario, parse_scenario
from fleet.in_process import run_scenario
from fleet.launcher import FleetLauncher, LaunchConfig, free_listen_ports

DURATION_S = 0.5


@pytest.mark.parametrize("bus_mode", ["peer", "client"])
def test_sitl_in_each_bus_mode_equals_in_process(tmp_path, sitl_runs, bus_mode):
    if bus_mode == "client":
        # the SITL equivalence's "plain" variant is this flight (the paper scenario with
        # sitl.bus_mode client, 3 s): flown once per session, read here
        run, want = sitl_runs.sitl("plain"), sitl_runs.in_process("plain")["runs"][0]["vehicles"]
        assert yaml.safe_load(run.scenario.read_text())["sitl"] == {"bus_mode": "client"}
        got, run_dir = run.report["runs"][0]["vehicles"], run.run_dir
    else:
        scen = write_scenario(tmp_path, f"bus-{bus_mode}", sitl={"bus_mode": bus_mode})
        base = free_port_block(5)
        out = tmp_path / "report.json"
        run_dir = tmp_path / "run"
        run_launcher(scen, Ports(base, base + 4), run_dir, DURATION_S, out, timeout_s=60)
        got = json.loads(out.read_text())["runs"][0]["vehicles"]
        want = run_scenario(load_scenario(scen), ["relative"], DURATION_S)[0]["runs"][0]["vehicles"]
    diffs = differences(got, want, "vehicles", tol=1e-9)
    assert not diffs, "\n".join(diffs[:20])
    assert got[3]["neighbour_messages"]["received"] > 0  # UAV4 hears UAV1 and UAV3 over the bus
    for sysid in range(1, 5):  # each autopilot says which session mode it flew
        assert f"bus {bus_mode})" in (run_dir / f"autopilot-{sysid}.log").read_text()


def _argv_of(tmp_path: Path, bus_mode: str | None, sitl: dict | None = None) -> list[list[str]]:
    data = scenario_dict()
    if sitl is not None:
        data["sitl"] = sitl
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    cfg = LaunchConfig(scenario_path=str(path), run_dir=tmp_path / "run", base_port=31000,
                       router_endpoint="tcp/127.0.0.1:31004", duration_s=1.0, bus_mode=bus_mode)
    return [a.argv for a in FleetLauncher(load_scenario(path), cfg).autopilots]


def _opt(argv: list[str], name: str) -> list[str]:
    return [argv[k + 1] for k, a in enumerate(argv) if a == name]


def test_launcher_gives_each_peer_its_own_listen_port(tmp_path):
    argvs = _argv_of(tmp_path, "peer")
    listens = [_opt(a, "--bus-listen") for a in argvs]
    assert all(len(x) == 1 and x[0].startswith("tcp/127.0.0.1:") for x in listens)
    ports = {int(x[0].rsplit(":", 1)[1]) for x in listens}
    assert len(ports) == 4 and not ports & {31000, 31001, 31002, 31003, 31004}
    assert all(_opt(a, "--bus-mode") == ["peer"] for a in argvs)


def test_launcher_client_mode_and_scenario_default(tmp_path):
    for argv in _argv_of(tmp_path, "client"):
        assert _opt(argv, "--bus-mode") == ["client"] and not _opt(argv, "--bus-listen")
    # no LaunchConfig.bus_mode: the scenario's sitl.bus_mode decides
    for argv in _argv_of(tmp_path, None, {"bus_mode": "client"}):
        assert _opt(argv, "--bus-mode") == ["client"]
    for argv in _argv_of(tmp_path, None, {"bus_mode": "peer"}):
        assert _opt(argv, "--bus-mode") == ["peer"] and len(_opt(argv, "--bus-listen")) == 1


def test_free_listen_ports_are_distinct_bindable_and_avoid_taken():
    first = free_listen_ports(3, set())
    ports = free_listen_ports(5, set(first))
    assert len(set(ports)) == 5 and not set(ports) & set(first)
    socks = []
    try:
        for p in ports:  # free now: each can be bound
            s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            socks.append(s)
            s.bind(("127.0.0.1", p))
    finally:
        for s in socks:
            s.close()


def test_scenario_bus_mode_is_checked():
    data = scenario_dict()
    data["sitl"] = {"bus_mode": "mesh"}
    with pytest.raises(ConfigError, match=r"sitl\.bus_mode: expected 'peer' or 'client', got 'mesh'"):
        parse_scenario(data, "x.yaml")
    data["sitl"] = {"bus_mode": "peer"}
    assert parse_scenario(data, "x.yaml").sitl.bus_mode == "peer"


def test_autopilot_refuses_a_listen_endpoint_in_client_mode():
    import subprocess

    from sitl_harness import PAPER_SCENARIO, PY, REPO

    r = subprocess.run([PY, "-m", "autopilot.cli", "--instance", "0", "--scenario", str(PAPER_SCENARIO),
                        "--bus-mode", "client", "--bus-listen", "tcp/127.0.0.1:0"], cwd=REPO,
                       capture_output=True, text=True, timeout=30, stdin=subprocess.DEVNULL)
    assert r.returncode == 2, r.stderr
    assert r.stderr.strip() == ("hexa-autopilot: --bus-listen: needs bus mode 'peer' "
                                "(a client only connects to the router)")
