"""Fleet-bus latency and throughput: two FleetBus vehicles in separate processes through a
router subprocess (client mode, loopback TCP, 72-byte neighbour-message payloads), or with
``--peer`` over a direct link between them (peer mode; the router only introduces them).

    .venv/bin/python bench/bench_bus.py [--rtt 5000] [--burst 50000] [--peer]

Round trip: vehicle 1 publishes seq k and blocks in wait_for until vehicle 2 (which waits for
seq k, then publishes its own seq k) answers — the full path the autopilot uses: encode, zenoh
put, router, callback, decode, lock/condition wake-up, twice. Throughput: vehicle 1 publishes
``--burst`` messages back to back; vehicle 2 acknowledges the last one and reports how many it
stored (loss and gap check). Prints JSON (latencies in us).
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

from autopilot.control.vehicle_controller import NeighbourState
from autopilot.bus.fleet_bus import FleetBus
from autopilot.bus.neighbour_message import SIZE_BYTES
from fleet.zenoh_router import RouterProcess

FLEET = "bench"
VALUES = ((0.01, -0.02, 0.03), (0.1, 0.2, 0.3))


def _bus(sysid: int, endpoint: str, peer: bool) -> FleetBus:
    if peer:
        return FleetBus(FLEET, sysid, [3 - sysid], [endpoint], ["tcp/127.0.0.1:0"], mode="peer")
    return FleetBus(FLEET, sysid, [3 - sysid], [endpoint])


def echo(endpoint: str, n_rtt: int, n_burst: int, peer: bool = False) -> int:
    """Vehicle 2: answer each of the n_rtt messages, then acknowledge the end of the burst."""
    with _bus(2, endpoint, peer) as bus:
        for k in range(1, n_rtt + 1):
            st = bus.wait_for({1: k}, 10.0)[1]
            bus.publish(NeighbourState(2, k, st.time_us, *VALUES))
        last = n_rtt + n_burst
        bus.wait_for({1: last}, 60.0)
        c = bus.counters()
        # the ack carries (stored count, gaps + out_of_order + duplicates + malformed) in time_us / angles
        anomalies = c.gaps + c.out_of_order + c.duplicates + c.malformed
        bus.publish(NeighbourState(2, n_rtt + 1, c.received[1], (0.0, 0.0, 0.0), (float(anomalies), 0.0, 0.0)))
        bus.wait_for({1: last + 1}, 10.0)  # vehicle 1's goodbye: do not close before it has the ack
    return 0


def percentile(sorted_us: list[float], q: float) -> float:
    return sorted_us[min(len(sorted_us) - 1, int(q * len(sorted_us)))]


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--rtt", type=int, default=5000, help="round trips measured (after 200 warm-up)")
    p.add_argument("--burst", type=int, default=50000, help="one-way messages for throughput")
    p.add_argument("--peer", action="store_true", help="peer mode: a direct link between the two vehicles")
    p.add_argument("--echo", nargs=3, metavar=("ENDPOINT", "N_RTT", "N_BURST"), help=argparse.SUPPRESS)
    a = p.parse_args()
    if a.echo:
        return echo(a.echo[0], int(a.echo[1]), int(a.echo[2]), a.peer)
    warm = 200
    n_rtt = a.rtt + warm
    with RouterProcess() as router:
        child = subprocess.Popen([sys.executable, str(Path(__file__).resolve()), "--echo", router.endpoint,
                                  str(n_rtt), str(a.burst), *(["--peer"] if a.peer else [])])
        try:
            with _bus(1, router.endpoint, a.peer) as bus:
                deadline = time.monotonic() + 20
                while 2 not in bus.alive_neighbours():
                    if time.monotonic() > deadline or child.poll() is not None:
                        raise RuntimeError("echo vehicle did not come up")
                    time.sleep(0.01)
                rtt_us = []
                for k in range(1, n_rtt + 1):
                    t0 = time.perf_counter()
                    bus.publish(NeighbourState(1, k, k, *VALUES))
                    bus.wait_for({2: k}, 10.0)
                    rtt_us.append((time.perf_counter() - t0) * 1e6)
                rtt_us = sorted(rtt_us[warm:])
                t0 = time.perf_counter()
                for k in range(n_rtt + 1, n_rtt + a.burst + 1):
                    bus.publish(NeighbourState(1, k, k, *VALUES))
                t_pub = time.perf_counter() - t0
                ack = bus.wait_for({2: n_rtt + 1}, 60.0)[2]
                t_all = time.perf_counter() - t0
                bus.publish(NeighbourState(1, n_rtt + a.burst + 1, 0, *VALUES))
                rc = child.wait(20)  # keep the session open until the echo has the goodbye
        finally:
            if child.poll() is None:
                child.kill()
                child.wait()
    result = {
        "bench": "bus", "cpu_count": os.cpu_count(), "payload_bytes": SIZE_BYTES, "mode": "peer (direct link)" if a.peer else "client via router",
        "round_trip_us": {"n": len(rtt_us), "median": round(statistics.median(rtt_us), 1),
                          "p99": round(percentile(rtt_us, 0.99), 1), "min": round(rtt_us[0], 1),
                          "max": round(rtt_us[-1], 1)},
        "one_way": {"messages": a.burst, "publish_msgs_per_s": round(a.burst / t_pub),
                    "delivered_msgs_per_s": round(a.burst / t_all),
                    "stored_by_receiver": ack.time_us - n_rtt, "anomalies": int(ack.angle_rad[0])},
        "echo_exit": rc,
    }
    print(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
