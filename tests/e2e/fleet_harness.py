"""Harness of the fleet-level end-to-end tests: free port blocks, the hexa-* commands of this
venv, a fleet of the scenario's size on free ports (``make_fleet``, ``up``), process checks."""
from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
from pathlib import Path

import yaml

from fleet.ports import free_base_port

REPO = Path(__file__).resolve().parents[2]
_handed: set[int] = set()


def free(n: int, kind: int) -> int:
    """First of n consecutive ports free for ``kind`` (SOCK_STREAM / SOCK_DGRAM) on loopback,
    none handed out before in this process."""
    return free_base_port(n, kind=kind, taken=_handed)


def bin_path(name: str) -> str:
    return str(Path(sys.executable).parent / name)


def run(*argv, timeout=60, check=True) -> subprocess.CompletedProcess:
    p = subprocess.run([*argv], capture_output=True, text=True, timeout=timeout, cwd=REPO)
    if check:
        assert p.returncode == 0, f"{argv}: exit {p.returncode}\n{p.stdout}\n{p.stderr}"
    return p


def pid_alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(") ", 1)[1][0] != "Z"
    except (OSError, IndexError):
        return False


def descendants(pid: int) -> list[int]:
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        for t in Path(f"/proc/{p}/task").glob("*"):
            try:
                kids = (t / "children").read_text().split()
            except OSError:
                continue
            for k in kids:
                out.append(int(k))
                todo.append(int(k))
    return out


def make_fleet(tmp_path, scenario: str, mission_file: str, helix_s: float, n: int = 4, edit=None):
    """Files and free ports of an n-vehicle fleet of ``missions/scenarios/<scenario>`` flying
    ``missions/plans/<mission_file>`` with a ``helix_s`` helix; ``edit(scenario_dict)`` may change the scenario."""
    lock = free(n + 1, socket.SOCK_STREAM)
    gcs, api, api_remote = (free(n, socket.SOCK_DGRAM) for _ in range(3))
    listen = free(1, socket.SOCK_DGRAM)
    mission = yaml.safe_load((REPO / "missions" / "plans" / mission_file).read_text())
    mission["helix"]["duration_s"] = helix_s
    (tmp_path / "mission.yaml").write_text(yaml.safe_dump(mission))
    scen = yaml.safe_load((REPO / "missions" / "scenarios" / scenario).read_text())
    scen["mission"] = str(tmp_path / "mission.yaml")
    if edit is not None:
        edit(scen)
    (tmp_path / "scenario.yaml").write_text(yaml.safe_dump(scen))
    f = {"n": n, "dir": tmp_path, "run": tmp_path / "fleet", "tlog": tmp_path / "tlog", "lock": lock,
         "router": f"tcp/127.0.0.1:{lock + n}", "gcs": gcs, "api": api, "api_remote": api_remote, "listen": listen,
         "mission": str(tmp_path / "mission.yaml"), "scenario": str(tmp_path / "scenario.yaml")}
    f["gcs_args"] = ["--all", str(n), "--gcs-port-base", str(gcs)]
    return f


def up(f, *extra: str, speed: str | None = "max") -> int:
    """``hexa-fleet up`` of fleet ``f`` on its ports (``speed`` None: the default pacing); the
    launcher's pid."""
    pace = ("--speed", speed) if speed is not None else ()
    run(bin_path("hexa-fleet"), "up", f["scenario"], "--run-dir", str(f["run"]), "--base-port", str(f["lock"]),
        "--router", f["router"], "--gcs-port-base", str(f["gcs"]), "--gcs-remote-port", str(f["listen"]),
        "--api-port-base", str(f["api"]), "--api-remote-port", str(f["api_remote"]), *pace, *extra,
        timeout=90)
    return int(json.loads((f["run"] / "fleet.json").read_text())["pid"])
