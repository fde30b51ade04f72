"""Sweep engine speed: a 16-point sweep flown serially in this process and on LocalClusters
(`hexa-fleet sweep`'s engine), the same points, fresh stores, interleaved repeats.

    .venv/bin/python bench/bench_sweep.py [--duration 10] [--workers 2] [--repeats 3] [--json OUT]

Points: missions/scenarios/paper_scenario_noise.yaml, seeds 1-8 x strategies fixed, relative, DURATION s
each. Each repeat runs, in this order: serial (one pre-warmed process, no Dask), a one-worker
and a WORKERS-worker LocalCluster (cluster start-up, each worker's warm-up, the result store,
parquet, summary and plots included). Prints JSON with the medians over the repeats: the walls,
the ratios within each repeat, and the fixed overhead per point =
(cluster wall - cluster start - serial / workers) / points.
"""
from __future__ import annotations

import argparse
import json
import statistics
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
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json")
    a = ap.parse_args()
    runs: list[dict] = []
    same = True
    with tempfile.TemporaryDirectory(prefix="bench_sweep-") as tmp:
        d = Path(tmp)
        path = d / "sweep.yaml"
        path.write_text(yaml.safe_dump({"name": "bench", "scenario": str(REPO / "missions/scenarios/paper_scenario_noise.yaml"),
                                        "duration_s": a.duration,
                                        "axes": {"seed": list(range(1, 9)), "strategy": ["fixed", "relative"]}}))
        sweep = load_sweep(path)
        n = len(sweep.points)
        run_point(sweep.points[0])  # warm this process (imports, numba caches) like a started worker
        for rep in range(a.repeats):
            t0 = time.perf_counter()
            serial = [run_point(p) for p in sweep.points]
            serial_s = time.perf_counter() - t0
            one_s, _, _ = _on_cluster(sweep, d / f"one{rep}", 1)
            cluster_s, start_s, rows = _on_cluster(sweep, d / f"many{rep}", a.workers)
            same = same and [r["events_roll"] for r in rows] == [r["events_roll"] for r in serial]
            runs.append({"serial_wall_s": serial_s, "one_worker_wall_s": one_s, "cluster_wall_s": cluster_s,
                         "cluster_start_s": start_s, "ratio_cluster_over_serial": cluster_s / serial_s,
                         "ratio_cluster_over_one_worker": cluster_s / one_s,
                         "overhead_per_point_s": (cluster_s - start_s - serial_s / a.workers) / n})
    out: dict = {"bench": "bench_sweep", "points": n, "point_duration_s": a.duration, "workers": a.workers,
                 "repeats": a.repeats}
    for k in runs[0]:
        out[f"median_{k}"] = round(statistics.median(r[k] for r in runs), 3)
    out["ratio_cluster_over_serial_each"] = [round(r["ratio_cluster_over_serial"], 3) for r in runs]
    out["rows_equal_serial"] = same
    text = json.dumps(out, indent=1)
    print(text)
    if a.json:
        Path(a.json).write_text(text)
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
