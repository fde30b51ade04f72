"""hexa-gcs CLI: user errors are one line with exit 2; an absent vehicle is one line naming it
with exit 1 within the retry budget."""
from __future__ import annotations

import socket
import time

import pytest

from gcs import cli
from gcs.command_client import COMMAND_TIMEOUT_S, MAX_RETRIES


def _run(capsys, argv):
    code = cli.main(argv)
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.mark.parametrize("argv, needle", [
    (["frobnicate"], "invalid choice"),
    (["--vehicles", "1,x", "arm"], "--vehicles"),
    (["--vehicles", "1,1", "arm"], "distinct"),
    (["--all", "0", "arm"], "--all"),
    (["params", "get"], "params get: expected 1 argument"),
    (["params", "set", "KP", "fast"], "is not a number"),
    (["params", "get", "A_NAME_LONGER_THAN_16"], "longer than 16"),
    (["upload", "/nonexistent/m.yaml"], "/nonexistent/m.yaml"),
    (["download", "--out", "plan.txt"], "--out plan.txt"),
    (["log"], "--out"),
])
def test_user_errors_are_one_line_exit_2(capsys, argv, needle):
    code, out, err = _run(capsys, argv)
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("hexa-gcs: ") and needle in err, err


def _silent_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_absent_vehicles_time_out_one_line_each(capsys):
    base = _silent_port()
    t0 = time.monotonic()
    code, out, err = _run(capsys, ["--gcs-port-base", str(base), "--vehicles", "2,3", "land"])
    took = time.monotonic() - t0
    assert code == 1
    assert err.splitlines() == [
        f"hexa-gcs: vehicle {s}: land timed out: no COMMAND_ACK for command 21 after {MAX_RETRIES} retries"
        for s in (2, 3)]
    budget = (MAX_RETRIES + 1) * COMMAND_TIMEOUT_S
    assert budget <= took < budget + 1.0               # both vehicles waited on concurrently


def test_vehicle_selection():
    p = cli.parser()
    assert cli._vehicles(p.parse_args(["--all", "4", "arm"])) == [1, 2, 3, 4]
    assert cli._vehicles(p.parse_args(["--vehicles", "3,1", "arm"])) == [3, 1]
    assert cli._vehicles(p.parse_args(["arm"])) == [1]
