"""MAVProxy 1.8.70 as a test client: on a vehicle's GCS port, driven through its stdin (chosen
modules only, no GUI, no state files, its own HOME); ``close`` asks it to exit, then terminates,
then kills. Shared by the signing and third-party client tests."""
from __future__ import annotations

import os
import queue
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

PY = sys.executable


class MavProxy:
    def __init__(self, tmp: Path, port: int, modules: str, commands: tuple[str, ...] = ()) -> None:
        """``modules``: --default-modules (e.g. "signing,param"); ``commands``: --cmd lines run at start."""
        home = tmp / "mavproxy-home"
        home.mkdir(exist_ok=True)
        argv = [PY, "-m", "MAVProxy.mavproxy", f"--master=udpout:127.0.0.1:{port}", "--mav20", "--no-state",
                f"--default-modules={modules}", "--source-system=255", "--source-component=230"]
        if commands:
            argv.append("--cmd=" + "; ".join(commands))
        self.p = subprocess.Popen(argv, cwd=tmp, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                  stderr=subprocess.STDOUT, text=True,
                                  env={**os.environ, "HOME": str(home), "MAVLINK20": "1", "PYTHONUNBUFFERED": "1"})
        self.lines: list[str] = []
        self._q: queue.Queue = queue.Queue()
        self._t = threading.Thread(target=self._read, daemon=True)
        self._t.start()

    def _read(self) -> None:
        for line in self.p.stdout:
            self._q.put(line)

    def send(self, *commands: str) -> None:
        self.p.stdin.write("".join(c + "\n" for c in commands))
        self.p.stdin.flush()

    def expect(self, pattern: str, timeout_s: float) -> re.Match:
        """The first line matching the regular expression ``pattern`` within ``timeout_s``."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            try:
                line = self._q.get(timeout=0.05)
            except queue.Empty:
                assert self.p.poll() is None, "MAVProxy exited:\n" + "".join(self.lines)
                continue
            self.lines.append(line)
            m = re.search(pattern, line)
            if m:
                return m
        raise AssertionError(f"MAVProxy printed no /{pattern}/ within {timeout_s} s:\n" + "".join(self.lines[-30:]))

    def close(self) -> None:
        if self.p.poll() is None:
            try:
                self.send("exit")
                self.p.stdin.close()
            except OSError:
                pass
            try:
                self.p.wait(5)
            except subprocess.TimeoutExpired:
                self.p.terminate()
                try:
                    self.p.wait(5)
                except subprocess.TimeoutExpired:
                    self.p.kill()
                    self.p.wait(5)
        self._t.join(2)
