"""Bit-identity check of the in-process runner: SHA-256 of every per-tick history array.

    .venv/bin/python bench/run_digest.py [--duration 10] [SCENARIO ...] > digest.json

Prints JSON {scenario: {strategy: {array: sha256}}}. Run it before and after a change that
must not alter any result (a speed-up) and diff the two outputs: any last-bit difference in a
position, attitude, command or event changes a hash.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

import numpy as np

from contracts.mission_file import load_mission
from contracts.scenario import load_scenario
from fleet.in_process import run_strategy

ROOT = Path(__file__).resolve().parent.parent
DEFAULT = ["missions/scenarios/paper_scenario.yaml", "missions/scenarios/paper_scenario_noise.yaml", "missions/scenarios/paper_cascade.yaml"]
FIELDS = ("t_s", "pos_w_m", "ref_w_m", "euler_rad", "att_ref_rad", "held_cmd", "events", "actuators", "barrier")


def digest(path: str, strategy: str, duration_s: float) -> dict[str, str]:
    sc = load_scenario(ROOT / path)
    report, hist = run_strategy(sc, load_mission(sc.mission_path), strategy, duration_s)
    out = {f: hashlib.sha256(np.ascontiguousarray(getattr(hist, f)).tobytes()).hexdigest()[:16] for f in FIELDS}
    report.pop("wall_s")
    out["report"] = hashlib.sha256(json.dumps(report, sort_keys=True).encode()).hexdigest()[:16]
    return out


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("scenarios", nargs="*", default=DEFAULT)
    p.add_argument("--duration", type=float, default=10.0)
    p.add_argument("--strategies", nargs="+", default=["relative", "fixed"])
    a = p.parse_args()
    res = {s: {st: digest(s, st, a.duration) for st in a.strategies} for s in a.scenarios}
    print(json.dumps(res, indent=1, sort_keys=True))
    return 0


if __name__ == "__main__":
    sys.exit(main())
