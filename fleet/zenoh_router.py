"""The fleet's Zenoh router: a zenoh-python session in router mode (no zenohd binary), and
``RouterProcess``, which runs it as a subprocess for tests, benches and the fleet launcher.

Command line (thin shell)::

    python -m fleet.zenoh_router --listen tcp/127.0.0.1:7447 [--listen ...]

Behaviour:
  * config: mode "router", exactly the given listen endpoints, no connect endpoints, multicast
    scouting off (tests and the default launcher never touch the LAN), gossip on (the default:
    it only tells peer-mode sessions where to reach each other; client-mode vehicles ignore it);
  * when listening, prints one line to stdout, ``zenoh router listening on <endpoints>``, and
    flushes it;
  * stays up until SIGTERM or SIGINT, then closes the session and exits 0;
  * a bad argument, an endpoint zenoh cannot parse, or one it cannot bind (port in use) prints
    one line ``zenoh_router: ...`` to stderr and exits 2.

SIGTERM/SIGINT are blocked in every thread before zenoh starts its runtime threads and then
collected with ``sigwait`` by the main thread, so a signal can neither kill a zenoh thread's
process half-way nor be lost.
"""
from __future__ import annotations

import argparse
import os
import re
import selectors
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import TracebackType
from typing import IO, Sequence

from contracts.config_error import ConfigError

READY_PREFIX = "zenoh router listening on "
EXIT_USAGE = 2
_ENDPOINT = re.compile(r"^[a-z][a-z0-9-]*/\S+$")
_RUST_LOCATION = re.compile(r"\s+at \S+\.rs:\d+\.?")
_STOP_SIGNALS = {signal.SIGTERM, signal.SIGINT}
_REPO = Path(__file__).resolve().parents[2]


def _json_list(items: Sequence[str]) -> str:
    return "[" + ", ".join('"' + s.replace('"', "") + '"' for s in items) + "]"


def _one_line(err: BaseException) -> str:
    """A zenoh error without its Rust source locations, on one line."""
    return " ".join(_RUST_LOCATION.sub("", str(err)).split())


def check_endpoints(endpoints: Sequence[str], where: str) -> tuple[str, ...]:
    """Endpoints of the form ``proto/address`` (e.g. ``tcp/127.0.0.1:7447``); ConfigError otherwise."""
    out = tuple(endpoints)
    for ep in out:
        if not _ENDPOINT.match(ep):
            raise ConfigError(f"{where}: endpoint {ep!r} is not of the form proto/address "
                              "(e.g. tcp/127.0.0.1:7447)")
    return out


def serve(listen_endpoints: Sequence[str], out: IO[str]) -> int:
    """Run the router until SIGTERM/SIGINT; returns the exit code (0). Raises ConfigError if
    the endpoints are malformed or cannot be bound."""
    endpoints = check_endpoints(listen_endpoints, "--listen")
    if not endpoints:
        raise ConfigError("--listen: at least one endpoint is required (e.g. tcp/127.0.0.1:7447)")
    signal.pthread_sigmask(signal.SIG_BLOCK, _STOP_SIGNALS)  # before zenoh spawns its threads
    import zenoh  # the router is a simulator-side shell; the autopilot's only zenoh user is fleet_bus

    conf = zenoh.Config()
    conf.insert_json5("mode", '"router"')
    conf.insert_json5("listen/endpoints", _json_list(endpoints))
    conf.insert_json5("connect/endpoints", "[]")
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("scouting/delay", "0")
    try:
        session = zenoh.open(conf)
    except zenoh.ZError as err:
        raise ConfigError(f"cannot listen on {', '.join(endpoints)}: {_one_line(err)}") from None
    try:
        print(READY_PREFIX + " ".join(endpoints), file=out, flush=True)
        signal.sigwait(_STOP_SIGNALS)
    finally:
        session.close()
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m fleet.zenoh_router",
                                     description="hexafleet Zenoh router (zenoh-python, router mode)")
    parser.add_argument("--listen", action="append", default=[], metavar="ENDPOINT",
                        help="endpoint to listen on, e.g. tcp/127.0.0.1:7447 (repeatable)")
    args = parser.parse_args(argv)
    try:
        return serve(args.listen, sys.stdout)
    except ConfigError as err:
        print(f"zenoh_router: {err}", file=sys.stderr)
        return EXIT_USAGE


class RouterStartError(RuntimeError):
    """The router subprocess exited or stayed silent instead of printing its ready line."""


class RouterProcess:
    """The router as a subprocess (context manager).

    ``RouterProcess(endpoint=None)`` picks a free loopback TCP port (retrying a couple of times
    if another process takes it first); ``start()`` waits at most ``ready_timeout_s`` wall
    seconds for the ready line; ``stop()`` sends SIGTERM, waits ``stop_timeout_s``, then kills.
    ``endpoint`` is what vehicles pass as their connect endpoint; ``returncode`` is set after
    stop.
    """

    def __init__(self, endpoint: str | None = None, ready_timeout_s: float = 10.0,
                 stop_timeout_s: float = 5.0, python: str = sys.executable) -> None:
        self._fixed = endpoint
        self.endpoint = endpoint or ""
        self.ready_timeout_s = ready_timeout_s
        self.stop_timeout_s = stop_timeout_s
        self._python = python
        self._proc: subprocess.Popen[str] | None = None
        self._stderr: IO[str] | None = None
        self.returncode: int | None = None

    @property
    def pid(self) -> int:
        if self._proc is None:
            raise RouterStartError("router not started")
        return self._proc.pid

    def start(self) -> "RouterProcess":
        from fleet.ports import free_base_port

        attempts = 1 if self._fixed else 3
        for attempt in range(attempts):
            self.endpoint = self._fixed or f"tcp/127.0.0.1:{free_base_port(1)}"
            try:
                self._launch()
                return self
            except RouterStartError as err:
                if attempt + 1 == attempts or "in use" not in str(err):
                    raise
        raise AssertionError("unreachable")

    def _launch(self) -> None:
        if self._stderr is not None:
            self._stderr.close()
        self._stderr = tempfile.TemporaryFile("w+")
        self._proc = subprocess.Popen([self._python, "-m", "fleet.zenoh_router", "--listen",
                                       self.endpoint], cwd=_REPO, stdin=subprocess.DEVNULL,
                                      stdout=subprocess.PIPE, stderr=self._stderr, text=True,
                                      env={**os.environ, "PYTHONUNBUFFERED": "1"})
        assert self._proc.stdout is not None
        deadline = time.monotonic() + self.ready_timeout_s
        with selectors.DefaultSelector() as sel:
            sel.register(self._proc.stdout, selectors.EVENT_READ)
            while True:
                left = deadline - time.monotonic()
                if left <= 0 or not sel.select(left):
                    self.stop()
                    raise RouterStartError(f"router on {self.endpoint}: no ready line within "
                                           f"{self.ready_timeout_s} s")
                line = self._proc.stdout.readline()
                if line.startswith(READY_PREFIX):
                    return
                if not line:  # EOF: the router exited
                    self.stop()
                    raise RouterStartError(f"router on {self.endpoint} exited with code "
                                           f"{self.returncode}: {self.stderr_text().strip()}")

    def stderr_text(self) -> str:
        """What the router wrote to stderr so far."""
        if self._stderr is None:
            return ""
        self._stderr.seek(0)
        text = self._stderr.read()
        self._stderr.seek(0, os.SEEK_END)
        return text

    def stop(self) -> int | None:
        """SIGTERM, wait, then SIGKILL; returns the exit code (None if never started)."""
        proc = self._proc
        if proc is None:
            return self.returncode
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(self.stop_timeout_s)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        self.returncode = proc.returncode
        if proc.stdout is not None:
            proc.stdout.close()
        return self.returncode

    def __enter__(self) -> "RouterProcess":
        return self.start()

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.stop()
        if self._stderr is not None:
            self._stderr.close()
            self._stderr = None


if __name__ == "__main__":
    sys.exit(main())
