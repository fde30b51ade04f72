"""The router CLI and RouterProcess: ready line, clean exit on SIGTERM/SIGINT, one-line errors
with exit 2, and the wall-clock bound on the ready line."""
from __future__ import annotations

import signal
import socket
import subprocess
import sys
import time

import pytest

from bus_harness import REPO
from fleet.ports import free_base_port
from fleet.zenoh_router import READY_PREFIX, RouterProcess, RouterStartError


def run_router(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "fleet.zenoh_router", *args], cwd=REPO,
                          capture_output=True, text=True, timeout=20)


def one_line_exit_2(r: subprocess.CompletedProcess) -> str:
    assert r.returncode == 2, (r.returncode, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert r.stdout == ""  # no ready line on failure
    return lines[0]


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_ready_line_then_clean_exit_on_signal(sig):
    port = free_base_port(1)
    p = subprocess.Popen([sys.executable, "-m", "fleet.zenoh_router", "--listen",
                          f"tcp/127.0.0.1:{port}"], cwd=REPO, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    try:
        assert p.stdout.readline() == f"{READY_PREFIX}tcp/127.0.0.1:{port}\n"
        # it really listens: a plain TCP connect succeeds
        with socket.create_connection(("127.0.0.1", port), timeout=2):
            pass
        p.send_signal(sig)
        assert p.wait(10) == 0, p.stderr.read()
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
        p.stdout.close()
        p.stderr.close()
    # the port is released after exit
    s = socket.socket()
    s.bind(("127.0.0.1", port))
    s.close()


def test_port_in_use_is_one_line_exit_2():
    blocker = socket.socket()
    blocker.bind(("127.0.0.1", 0))
    blocker.listen()
    port = blocker.getsockname()[1]
    try:
        line = one_line_exit_2(run_router("--listen", f"tcp/127.0.0.1:{port}"))
    finally:
        blocker.close()
    assert line.startswith("zenoh_router: cannot listen on tcp/127.0.0.1:") and "in use" in line
    assert ".rs:" not in line  # no Rust source locations in a user message


@pytest.mark.parametrize("args, needle", [
    ((), "at least one endpoint is required"),
    (("--listen", "localhost:7447"), "'localhost:7447' is not of the form proto/address"),
    (("--listen", "tcp/127.0.0.1:99999"), "cannot listen on tcp/127.0.0.1:99999"),
])
def test_bad_arguments_are_one_line_exit_2(args, needle):
    assert needle in one_line_exit_2(run_router(*args))


def test_router_process_context_manager_starts_and_stops_cleanly():
    with RouterProcess() as r:
        host, port = r.endpoint.removeprefix("tcp/").rsplit(":", 1)
        with socket.create_connection((host, int(port)), timeout=2):
            pass
        pid = r.pid
    assert r.returncode == 0
    with pytest.raises(ProcessLookupError):
        import os
        os.kill(pid, 0)


def test_router_process_reports_a_port_in_use(tmp_path):
    blocker = socket.socket()
    blocker.bind(("127.0.0.1", 0))
    blocker.listen()
    try:
        with pytest.raises(RouterStartError, match="exited with code 2: zenoh_router: cannot listen"):
            RouterProcess(f"tcp/127.0.0.1:{blocker.getsockname()[1]}").start()
    finally:
        blocker.close()


def test_router_process_ready_timeout_is_bounded_and_kills_a_silent_child(tmp_path):
    fake = tmp_path / "silent-python"
    fake.write_text("#!/bin/sh\nexec sleep 30\n")
    fake.chmod(0o755)
    r = RouterProcess("tcp/127.0.0.1:1", ready_timeout_s=0.5, stop_timeout_s=1.0, python=str(fake))
    t0 = time.monotonic()
    with pytest.raises(RouterStartError, match="no ready line within 0.5 s"):
        r.start()
    assert time.monotonic() - t0 < 3.0
    assert r.returncode == -signal.SIGTERM  # terminated, not left behind
