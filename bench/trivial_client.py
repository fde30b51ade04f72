"""A trivial lockstep autopilot for benches: answers every tick at once with fixed controls.

    python bench/trivial_client.py --instance I --base-port P [--decode]

--decode decodes the full state (LockstepClient.recv_state) instead of only time_usec.
Exits 0 when the simulator closes the link after its duration.
"""
from __future__ import annotations

import argparse
import sys

from autopilot.lockstep_client import LockstepClient, LockstepClientError


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--instance", type=int, required=True)
    p.add_argument("--base-port", type=int, required=True)
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--decode", action="store_true")
    p.add_argument("--command", type=float, default=0.0, help="value of all 6 controls")
    a = p.parse_args()
    client = LockstepClient(a.instance, host=a.host, base_port=a.base_port, connect_timeout_s=30.0)
    client.connect()
    controls = (a.command,) * 6
    ticks = 0
    try:
        while True:
            t = client.recv_state().time_us if a.decode else client.recv_time()
            client.send_actuators(t, controls)
            ticks += 1
    except LockstepClientError as err:
        if "closed" not in str(err):
            print(f"trivial_client {a.instance}: {err} after {ticks} ticks", file=sys.stderr)
            return 1
    finally:
        client.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
