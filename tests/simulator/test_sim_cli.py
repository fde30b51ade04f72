"""hexa-sim user errors: one line naming the file/key/port, exit code 2, no traceback."""
from __future__ import annotations

import socket
import subprocess
import sys

from lockstep_harness import REPO

from fleet.ports import free_base_port


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "simulator.cli", *args], cwd=REPO, capture_output=True,
                          text=True, timeout=30)


def one_line_exit_2(r: subprocess.CompletedProcess) -> str:
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    return lines[0]


def test_bad_yaml(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("name: [unclosed\n")
    line = one_line_exit_2(run_cli("--scenario", str(p)))
    assert str(p) in line and "invalid YAML" in line


def test_unknown_key(tmp_path):
    src = (REPO / "missions" / "scenarios" / "paper_scenario.yaml").read_text()
    p = tmp_path / "typo.yaml"
    p.write_text(src.replace("seed: 1", "seed: 1\nsede: 2").replace("mission: ../plans/paper_helix.yaml",
                                                                   f"mission: {REPO / 'missions/plans/paper_helix.yaml'}"))
    line = one_line_exit_2(run_cli("--scenario", str(p)))
    assert str(p) in line and "unknown key 'sede'" in line


def test_non_physical_value_and_bad_flag():
    assert "--dt" in one_line_exit_2(run_cli("--vehicles", "1", "--dt", "-0.001"))
    assert "--spawn" in one_line_exit_2(run_cli("--vehicles", "2", "--spawn", "0,0,0"))
    assert "--speed" in one_line_exit_2(run_cli("--vehicles", "1", "--speed", "0"))


def test_port_in_use():
    base = free_base_port(2)
    blocker = socket.socket()
    blocker.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    blocker.bind(("127.0.0.1", base + 1))
    blocker.listen(1)
    try:
        line = one_line_exit_2(run_cli("--vehicles", "2", "--base-port", str(base), "--connect-timeout", "1"))
    finally:
        blocker.close()
    assert f"127.0.0.1:{base + 1}" in line and "sysid 2" in line


def test_connect_timeout_is_one_line_exit_1():
    base = free_base_port(1)
    r = run_cli("--vehicles", "1", "--base-port", str(base), "--connect-timeout", "0.3")
    assert r.returncode == 1
    assert r.stderr.strip().splitlines()[-1] == (f"hexa-sim: vehicles sysid 1 did not connect within 0.3 s "
                                                 f"(ports {base} on 127.0.0.1)")
