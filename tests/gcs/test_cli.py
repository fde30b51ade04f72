"""hexa-gcs CLI: user errors are one line with exit 2; vehicles that send nothing at all are one
line saying where nothing answered, exit 1, after NO_ANSWER_S (not the whole retry budget)."""
from __future__ import annotations

import socket
import time

import pytest

from gcs import cli


def _run(capsys, argv):
    code = cli.main(argv)
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.mark.parametrize("argv, needle", [
    (["frobnicate"], "invalid choice"),
    (["--vehicles", "1,x", "arm"], "--vehicles"),
    (["--vehicles", "1,1", "arm"], "distinct"),
    (["--all", "0", "arm"], "--all"),
    (["params", "get"], "params get: the following arguments are required: NAME"),
    (["params", "frob"], "invalid choice: 'frob'"),
    (["params", "set", "KP"], "required: VALUE"),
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


@pytest.mark.parametrize("argv", [["land"], ["params", "get", "TRIG_LAMBDA"],
                                  ["upload", "missions/plans/paper_helix.yaml"], ["wait"],
                                  ["status", "--once", "--wait", "1"]])
def test_absent_vehicles_are_one_line_saying_nothing_answered(capsys, monkeypatch, argv):
    monkeypatch.chdir(cli.Path(__file__).resolve().parents[2])
    base = _silent_port()
    t0 = time.monotonic()
    code, out, err = _run(capsys, ["--gcs-port-base", str(base), "--vehicles", "2,3", *argv])
    took = time.monotonic() - t0
    assert code == 1
    where = f"udp:127.0.0.1:{base + 1}-{base + 2}"
    last = err.splitlines()[-1]
    assert where in last and "is a fleet up?" in last and "hexa-fleet up" in last, err
    if argv[0] != "status":            # status --once names each silent vehicle first (no data)
        assert err.splitlines() == [last] and f"no vehicle answered on {where} within 1.5 s" in last
        assert cli.NO_ANSWER_S <= took < cli.NO_ANSWER_S + 1.0   # both vehicles waited on concurrently


def test_a_silent_vehicle_among_answering_ones_is_named():
    lines = cli.silence_lines("127.0.0.1", {1: 18570, 2: 18571}, [2], [1, 2], 1.5)
    assert lines == ["hexa-gcs: vehicle 2: no answer on udp:127.0.0.1:18571 within 1.5 s "
                     "(the others answer: is vehicle 2 in this fleet?)"]
    assert cli._endpoints("h", [5, 7]) == "udp:h:5,7"


def test_vehicle_selection():
    p = cli.parser()
    assert cli._vehicles(p.parse_args(["--all", "4", "arm"])) == [1, 2, 3, 4]
    assert cli._vehicles(p.parse_args(["--vehicles", "3,1", "arm"])) == [3, 1]
    assert cli._vehicles(p.parse_args(["arm"])) == [1]


def test_the_live_view_says_once_that_nothing_answers_and_goes_on():
    import select
    import signal
    import subprocess
    import sys
    base = _silent_port()
    p = subprocess.Popen([sys.executable, "-m", "gcs.cli", "--gcs-port-base", str(base), "status"],
                         cwd=cli.Path(__file__).resolve().parents[2], stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 20
        err = ""
        while "no vehicle answered" not in err and time.monotonic() < deadline:
            if select.select([p.stderr], [], [], 0.2)[0]:
                err += p.stderr.readline()
        assert f"no vehicle answered on udp:127.0.0.1:{base} within 1.5 s (is a fleet up?" in err, err
        assert p.poll() is None                          # still watching: a fleet may come up
    finally:
        p.send_signal(signal.SIGTERM)
        rest = p.communicate(timeout=10)[1]
    assert p.returncode == 0 and "no vehicle answered" not in rest   # said once; SIGTERM ends the view
