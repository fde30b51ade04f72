"""Sweep engine speed: a 16-point sweep flown serially in this process and on a two-worker
LocalCluster (`hexa-fleet sweep`'s engine), the same points, fresh stores.

    .venv/bin/python bench/bench_sweep.py [--duration 3] [--workers 2] [--json OUT]

Points: missions/paper_scenario_noise.yaml, seeds 1-8 x strategies fixed, relative, DURATION s
each. Prints JSON: serial wall (one pre-warmed process), the wall of the same engine on a
one-worker and on a WORKERS-worker LocalCluster (start-up and each worker's warm-up included),
the ratios, and the fixed overhead per point = (cluster wall - cluster start - serial / workers) / points.
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from fleet.sweep import run_sweep  # noqa: E402
from fleet.sweep_file import load_sweep  # noqa: E402
from fleet.sweep_point import run_point  # noqa: E402


def _on_cluster(sweep, out: Path, workers: int) -> tuple[float, float, list[dict]]:
    """(wall with start-up, start-up, rows) of the sweep on a fresh LocalCluster of ``workers``."""
    from distributed import Client, LocalCluster

    t0 = time.perf_counter()
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                           host="127.0.0.1")
    client = Client(cluster)
    start_s = time.perf_counter() - t0
    try:
        with open("/dev/null", "w") as quiet:
            rows, _ = run_sweep(sweep, out, client=client, stream=quiet)
    finally:
        client.close()
        cluster.close()
    return time.perf_counter() - t0, start_s, rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=3.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench_sweep-") as tmp:
        d = Path(tmp)
        path = d / "sweep.yaml"
        path.write_text(yaml.safe_dump({"name": "bench", "scenario": str(REPO / "missions/paper_scenario_noise.yaml"),
                                        "duration_s": a.duration,
                                        "axes": {"seed": list(range(1, 9)), "strategy": ["fixed", "relative"]}}))
        sweep = load_sweep(path)
        run_point(sweep.points[0])  # warm this process (imports, numba caches) like a started worker
        t0 = time.perf_counter()
        serial = [run_point(p) for p in sweep.points]
        serial_s = time.perf_counter() - t0
        one_s, _, _ = _on_cluster(sweep, d / "out1", 1)
        cluster_s, start_s, rows = _on_cluster(sweep, d / "out2", a.workers)
    same = [r["events_roll"] for r in rows] == [r["events_roll"] for r in serial]
    n = len(sweep.points)
    out = {"bench": "bench_sweep", "points": n, "point_duration_s": a.duration, "workers": a.workers,
           "serial_wall_s": round(serial_s, 2), "cluster_wall_s": round(cluster_s, 2),
           "cluster_start_s": round(start_s, 2), "ratio_cluster_over_serial": round(cluster_s / serial_s, 3),
           "overhead_per_point_s": round((cluster_s - start_s - serial_s / a.workers) / n, 3),
           "one_worker_wall_s": round(one_s, 2), "ratio_cluster_over_one_worker": round(cluster_s / one_s, 3),
           "rows_equal_serial": same}
    text = json.dumps(out, indent=1)
    print(text)
    if a.json:
        Path(a.json).write_text(text)
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
