"""A FleetBus in its own process, driven line by line on stdin (test helper).

    python bus_peer.py FLEET SYSID NEIGHBOURS(comma list or -) ENDPOINT
stdin commands (one per line), each answered by one JSON line on stdout:
    pub SEQ TIME_US v1 .. v6    publish (values as float.hex)       -> {"ok": true}
    burst N                     publish seqs last+1 .. last+N, values from the seq -> {"ok": true}
    wait SYSID SEQ TIMEOUT_S    wait_for one message                -> {"state": [...hex...]} | {"error": "..."}
    counters                                                        -> {"published": .., ...}
    quit                        close the bus and exit 0
It prints {"ready": true} once the bus is open.
"""
from __future__ import annotations

import json
import sys

from autopilot.control.vehicle_controller import NeighbourState
from autopilot.bus.fleet_bus import FleetBus, NeighbourTimeout


def burst_values(seq: int) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """Deterministic values of burst message ``seq`` (the test recomputes them)."""
    return (seq * 1e-3, -seq / 7.0, 1.0 / (seq + 1)), (seq * 0.5, 2.0**-seq, -3.25)


def main() -> int:
    fleet, sysid, neigh, endpoint = sys.argv[1:5]
    neighbours = [] if neigh == "-" else [int(s) for s in neigh.split(",")]
    me = int(sysid)
    with FleetBus(fleet, me, neighbours, [endpoint]) as bus:
        print(json.dumps({"ready": True}), flush=True)
        for line in sys.stdin:
            cmd, *args = line.split()
            if cmd == "pub":
                v = [float.fromhex(a) for a in args[2:8]]
                bus.publish(NeighbourState(me, int(args[0]), int(args[1]), tuple(v[:3]), tuple(v[3:])))
                out: dict = {"ok": True}
            elif cmd == "burst":
                for _ in range(int(args[0])):
                    seq = bus.last_published_seq + 1
                    e, a = burst_values(seq)
                    bus.publish(NeighbourState(me, seq, seq * 1000, e, a))
                out = {"ok": True}
            elif cmd == "wait":
                try:
                    st = bus.wait_for({int(args[0]): int(args[1])}, float(args[2]))[int(args[0])]
                    out = {"state": [st.sysid, st.seq, st.time_us,
                                     [float.hex(x) for x in (*st.error_rad, *st.angle_rad)]]}
                except NeighbourTimeout as err:
                    out = {"error": str(err)}
            elif cmd == "counters":
                c = bus.counters()
                out = {"published": c.published, "received": {str(k): v for k, v in c.received.items()}}
            elif cmd == "quit":
                break
            else:
                out = {"error": f"unknown command {cmd}"}
            print(json.dumps(out), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
