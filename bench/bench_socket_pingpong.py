"""Round trip of a 250-byte message and a 60-byte answer between two processes over TCP
loopback (TCP_NODELAY) and over a Unix stream socket: what a cheaper local carrier for the
lockstep link could save per exchange.

    .venv/bin/python bench/bench_socket_pingpong.py [--round-trips 20000] [--repeats 3]

Prints JSON: µs per round trip per carrier and repeat, and the medians.
"""
from __future__ import annotations

import argparse
import json
import os
import socket
import statistics
import sys
import tempfile
import time
from pathlib import Path


def _echo(family: int, addr) -> None:
    c = socket.socket(family, socket.SOCK_STREAM)
    c.connect(addr)
    if family == socket.AF_INET:
        c.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    while (data := c.recv(4096)):
        c.send(data[:60])
    os._exit(0)


def round_trip_us(family: int, addr, n: int) -> float:
    srv = socket.socket(family, socket.SOCK_STREAM)
    srv.bind(addr)
    srv.listen(1)
    addr = srv.getsockname()
    pid = os.fork()
    if pid == 0:
        _echo(family, addr)
    conn, _ = srv.accept()
    if family == socket.AF_INET:
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    msg = b"x" * 250
    for _ in range(500):  # warm-up
        conn.send(msg)
        conn.recv(4096)
    t0 = time.perf_counter()
    for _ in range(n):
        conn.send(msg)
        conn.recv(4096)
    us = (time.perf_counter() - t0) / n * 1e6
    conn.close()
    srv.close()
    os.waitpid(pid, 0)
    return us


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--round-trips", type=int, default=20000)
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    out: dict[str, list[float]] = {"tcp_loopback": [], "unix_stream": []}
    with tempfile.TemporaryDirectory() as d:
        for k in range(a.repeats):
            out["tcp_loopback"].append(round(round_trip_us(socket.AF_INET, ("127.0.0.1", 0), a.round_trips), 1))
            out["unix_stream"].append(round(round_trip_us(socket.AF_UNIX, str(Path(d) / f"s{k}"), a.round_trips), 1))
    print(json.dumps({"bench": "bench_socket_pingpong", "us_per_round_trip": out,
                      "median": {k: statistics.median(v) for k, v in out.items()},
                      "load_avg_1min": os.getloadavg()[0]}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
