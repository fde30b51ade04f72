"""Test harness: hexa-sim as a subprocess with its stderr captured, and scripted clients in
threads. Waits are predicates with wall-clock bounds; teardown terminates, then kills."""
from __future__ import annotations

import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Callable

from autopilot.lockstep_client import LockstepClient, LockstepClientError
from fleet.ports import free_base_port

REPO = Path(__file__).resolve().parents[2]


def wait_for(pred: Callable[[], bool], timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not pred():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")
        time.sleep(0.005)


class SimProcess:
    """hexa-sim (python -m simulator.cli) on a free base port; ``stderr`` is its text so far."""

    def __init__(self, tmp_path: Path, n: int, *args: str, use_vehicles: bool = True) -> None:
        self.base = free_base_port(n)
        self.log = tmp_path / f"sim-{self.base}.err"
        cmd = [sys.executable, "-m", "simulator.cli", "--base-port", str(self.base), *args]
        if use_vehicles:
            cmd += ["--vehicles", str(n)]
        self._fh = open(self.log, "w")
        self.proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.DEVNULL, stderr=self._fh)
        wait_for(lambda: "ready" in self.stderr or self.proc.poll() is not None, 30, "hexa-sim ready line")

    @property
    def stderr(self) -> str:
        return self.log.read_text()

    def wait(self, timeout_s: float) -> int:
        return self.proc.wait(timeout=timeout_s)

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._fh.close()


class ScriptedClient(threading.Thread):
    """Runs ``script(client, tick_index, tick_state) -> bool`` per received tick (False stops
    the loop but keeps the socket open until ``release``); records every tick state."""

    def __init__(self, instance: int, base_port: int, script: Callable, decode: bool = True) -> None:
        super().__init__(daemon=True)
        self.client = LockstepClient(instance, base_port=base_port, connect_timeout_s=20.0, recv_timeout_s=20.0)
        self.script = script
        self.decode = decode
        self.ticks: list = []
        self.recv_wall: list[float] = []
        self.error: str | None = None
        self.stopped = threading.Event()
        self.released = threading.Event()

    def run(self) -> None:
        try:
            self.client.connect()
            while True:
                ts = self.client.recv_state()
                self.recv_wall.append(time.monotonic())
                self.ticks.append(ts)
                if not self.script(self.client, len(self.ticks) - 1, ts):
                    self.stopped.set()
                    self.released.wait(30)
                    break
        except LockstepClientError as err:
            self.error = str(err)
        finally:
            self.stopped.set()
            self.client.close()

    def release(self) -> None:
        self.released.set()
        self.join(10)


def answer(value: float = 0.0) -> Callable:
    def script(client: LockstepClient, k: int, ts) -> bool:
        client.send_actuators(ts.time_us, (value,) * 6)
        return True
    return script
