"""A long fuzz campaign against a keyed vehicle's MAVLink ground link (real processes, real UDP).

    .venv/bin/python bench/fuzz_ground_link.py [--datagrams 200000] [--seed 1] [--rate 1500]
                                               [--ground-share 0.5] [--helix-s 6.5] [--flights 50]
                                               [--keep DIR] [--json OUT]

The campaign of tests/gcs/test_fuzz_live.py (``run_campaign``: the same vehicle, generator
tests/gcs/fuzz_datagrams.py and checks), longer: one rigid six-rotor of missions/scenarios/flight_full.yaml
(hexa-sim --speed 2 + hexa-autopilot --ground --signing-key) with a signed ground station.
``--ground-share`` of the datagrams go while it rests disarmed, the rest while it flies: missions
(take-off, a ``--helix-s`` helix, landing) back to back, up to ``--flights``, while the blast lasts;
the last flight is followed to its landing. ``--rate``: datagrams per second over both ports
(keep it below the link's 2000/s budget, autopilot/ground/link.py MAX_DATAGRAMS_PER_S, so that
they are parsed, not dropped unread).

Prints one JSON object: datagrams sent per kind and per phase, wall time, heartbeats seen and the
longest heartbeat gap during a blast, SIG_DROP growth (and the floor of frames certain to be
refused), SYS_STATUS errors_comm growth (uint16: saturates at 65535), kernel drops on the
vehicle's sockets (/proc/net/udp), datagrams the vehicle sent to the hostile senders (must be 0),
VIOL_X/Y/Z, whether the held state (parameters, mission, fence, armed, mode) was unchanged, the
flights, the failures and ``pass``. Exit 0 on pass, 1 on fail.
"""
from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "tests" / "gcs"))

from test_fuzz_live import run_campaign


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--datagrams", type=int, default=200_000, help="hostile datagrams in all (default 200000)")
    ap.add_argument("--seed", type=int, default=1, help="the generator's seed (numpy default_rng)")
    ap.add_argument("--rate", type=float, default=1500.0, help="datagrams per second over both ports")
    ap.add_argument("--ground-share", type=float, default=0.5, help="share sent on the ground, disarmed")
    ap.add_argument("--helix-s", type=float, default=6.5, help="helix duration of each flight [s sim]")
    ap.add_argument("--flights", type=int, default=50, help="most flights during the flight blast")
    ap.add_argument("--keep", help="run in this directory and keep it (logs); default: a temp dir, removed")
    ap.add_argument("--json", help="also write the JSON here")
    a = ap.parse_args(argv)
    if a.datagrams < 2 or not 0.0 < a.ground_share < 1.0 or a.rate <= 0 or a.flights < 1:
        ap.error("need --datagrams >= 2, 0 < --ground-share < 1, --rate > 0, --flights >= 1")
    ground = round(a.datagrams * a.ground_share)
    flight = a.datagrams - ground
    tmp = Path(a.keep) if a.keep else Path(tempfile.mkdtemp(prefix="fuzz-ground-link-"))
    tmp.mkdir(parents=True, exist_ok=True)
    try:
        r = run_campaign(tmp, seed=a.seed, ground_datagrams=ground, flight_datagrams=flight, rate=a.rate,
                         helix_s=a.helix_s, flights=a.flights, flight_limit_s=max(90.0, 10 * a.helix_s))
    finally:
        if not a.keep:
            shutil.rmtree(tmp, ignore_errors=True)
    r["pass"] = r.pop("ok")
    r["sig_drop_floor"] = sum(p["refused_floor"] for p in r["phases"])
    r["sent_to_fuzzer"] = sum(p["sent_to_fuzzer"] for p in r["phases"])
    r["flights"] = sum(len(p.get("flights", ())) for p in r["phases"])
    out = json.dumps(r, indent=1, sort_keys=False)
    print(out)
    if a.json:
        Path(a.json).write_text(out + "\n")
    return 0 if r["pass"] else 1


if __name__ == "__main__":
    sys.exit(main())
