"""Fleet-bus test helpers: FleetBus peers in subprocesses (bus_peer.py) and bounded waits."""
from __future__ import annotations

import json
import selectors
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]


class Peer:
    """bus_peer.py in a subprocess; ``cmd`` sends one line and returns its JSON answer."""

    def __init__(self, fleet: str, sysid: int, neighbours: list[int], endpoint: str) -> None:
        self.proc = subprocess.Popen([sys.executable, str(HERE / "bus_peer.py"), fleet, str(sysid),
                                      ",".join(map(str, neighbours)) or "-", endpoint],
                                     cwd=REPO, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True)
        try:
            assert self.read(20.0) == {"ready": True}
        except BaseException:
            self.proc.kill()
            self.proc.wait()
            raise

    def read(self, timeout_s: float = 10.0) -> dict:
        with selectors.DefaultSelector() as sel:
            sel.register(self.proc.stdout, selectors.EVENT_READ)
            if not sel.select(timeout_s):
                raise AssertionError(f"peer silent for {timeout_s} s")
        line = self.proc.stdout.readline()
        if not line:
            raise AssertionError(f"peer exited {self.proc.wait()}: {self.proc.stderr.read()}")
        return json.loads(line)

    def cmd(self, line: str, timeout_s: float = 10.0) -> dict:
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()
        return self.read(timeout_s)

    def stop(self) -> int:
        if self.proc.poll() is None:
            try:
                self.proc.stdin.write("quit\n")
                self.proc.stdin.flush()
                self.proc.wait(5)
            except (BrokenPipeError, subprocess.TimeoutExpired):
                self.proc.kill()
                self.proc.wait()
        for f in (self.proc.stdin, self.proc.stdout, self.proc.stderr):
            try:
                f.close()
            except BrokenPipeError:
                pass
        return self.proc.returncode



def wait_until(pred, timeout_s: float, what: str) -> float:
    """Poll ``pred`` until true; returns the wall time it took [s]."""
    t0 = time.monotonic()
    while not pred():
        if time.monotonic() - t0 > timeout_s:
            raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")
        time.sleep(0.005)
    return time.monotonic() - t0
