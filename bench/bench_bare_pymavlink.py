"""The floor the SITL real-time factors are measured against: a bare pymavlink lockstep round trip.

    .venv/bin/python bench/bench_bare_pymavlink.py [--sizes 1,4,16] [--ticks 3000]

One server process, N client processes over loopback TCP, no physics, no control, no bus: per
tick the server sends every client one HIL_SENSOR (pymavlink's encoder) and waits until each
answered with a HIL_ACTUATOR_CONTROLS stamped with that tick (pymavlink's parser on both sides,
blocking sockets in order, TCP_NODELAY). This is the cost of a bare pymavlink lockstep round trip for N
vehicles, measured on this machine rather than quoted; the clients run once under
the default policy and once under SCHED_BATCH (as hexa-autopilot does). Independent of the
project's code (only pymavlink). Prints JSON: ticks/s after 100 warm-up ticks (1000 ticks/s
is 1x real time at the paper's 1 ms step) and the server's CPU µs per tick.
"""
from __future__ import annotations

import argparse
import json
import os
import socket
import subprocess
import sys
import time

from pymavlink.dialects.v20 import common as mav

WARMUP = 100


def client(port: int, sysid: int) -> None:
    s = socket.create_connection(("127.0.0.1", port))
    s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    m = mav.MAVLink(None, srcSystem=sysid, srcComponent=1)
    controls = [0.0] * 16
    while True:
        data = s.recv(4096)
        if not data:
            return
        for msg in m.parse_buffer(data) or []:
            if msg.get_type() == "HIL_SENSOR":
                s.sendall(m.hil_actuator_controls_encode(msg.time_usec, controls, 0, 1).pack(m))


def _batch() -> None:
    os.sched_setscheduler(0, os.SCHED_BATCH, os.sched_param(0))


def server(n: int, ticks: int, batch: bool) -> dict:
    listeners = []
    for _ in range(n):
        lis = socket.socket()
        lis.bind(("127.0.0.1", 0))
        lis.listen(1)
        listeners.append(lis)
    procs = [subprocess.Popen([sys.executable, __file__, "--client", str(lis.getsockname()[1]), str(i + 1)],
                              preexec_fn=_batch if batch else None) for i, lis in enumerate(listeners)]
    try:
        socks = []
        for lis in listeners:
            c, _ = lis.accept()
            c.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            socks.append(c)
        links = [mav.MAVLink(None, srcSystem=200, srcComponent=1) for _ in range(n)]
        for k in range(ticks):
            if k == WARMUP:
                t0, c0 = time.perf_counter(), time.process_time()
            t_us = k * 1000
            for s, m in zip(socks, links):
                s.sendall(m.hil_sensor_encode(t_us, 0, 0, -9.81, 0, 0, 0, 0.2, 0, 0.4, 1013, 0, 0, 0, 0).pack(m))
            for s, m in zip(socks, links):
                answered = False
                while not answered:
                    for msg in m.parse_buffer(s.recv(4096)) or []:
                        answered |= msg.get_type() == "HIL_ACTUATOR_CONTROLS" and msg.time_usec == t_us
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        for s in socks:
            s.close()
    finally:
        for p in procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        for lis in listeners:
            lis.close()
    timed = ticks - WARMUP
    return {"n_vehicles": n, "client_sched": "batch" if batch else "normal", "ticks": timed,
            "ticks_per_s": round(timed / wall, 1), "real_time_factor_at_1ms": round(timed / wall / 1000.0, 2),
            "server_cpu_us_per_tick": round(1e6 * cpu / timed, 1)}


def main() -> int:
    if len(sys.argv) == 4 and sys.argv[1] == "--client":
        client(int(sys.argv[2]), int(sys.argv[3]))
        return 0
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", default="1,4,16")
    ap.add_argument("--ticks", type=int, default=3000)
    a = ap.parse_args()
    results = [server(n, a.ticks, batch) for n in (int(x) for x in a.sizes.split(",")) for batch in (False, True)]
    print(json.dumps({"bench": "bench_bare_pymavlink", "cpu_count": os.cpu_count(),
                      "load_avg_1min": os.getloadavg()[0], "results": results}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
