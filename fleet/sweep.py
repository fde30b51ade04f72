"""``hexa-fleet sweep``: every point of a sweep file flown in process on Dask distributed (a
``LocalCluster`` of worker processes by default, or the scheduler the user names), each result
stored as it finishes, then ``results.parquet`` and ``summary.md``.

Store: ``DIR/points/<key>.json``, one file per finished point, written atomically. The key is
the SHA-256 of the point's fully resolved scenario, mission file, strategy, overrides, envelope
scale, duration and the code version (a hash of the project's sources and data files), so a
re-run recomputes nothing it holds, and a sweep killed half-way resumes where it was.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import sys
import time
from pathlib import Path
from typing import Any, TextIO

from contracts.config_error import ConfigError
from contracts.scenario import parse_scenario
from fleet.sweep_file import Sweep, SweepPoint
from fleet.sweep_point import run_point

_ROOT = Path(__file__).resolve().parents[1]
#: what a point's row depends on: the packages below the fleet layer, and the fleet modules
#: that fly a point and make its row (not the sweep's storage, summary or plots)
_CODE_DIRS = ("contracts", "simulator", "autopilot")
_CODE_FILES = ("fleet/in_process.py", "fleet/in_process_flight.py", "fleet/history.py", "fleet/report.py",
               "fleet/envelope_scale.py", "fleet/sweep_file.py", "fleet/sweep_point.py")


def code_version() -> str:
    """SHA-256 over the .py and .yaml files a point's result depends on."""
    h = hashlib.sha256()
    files = [p for d in _CODE_DIRS for p in sorted((_ROOT / d).rglob("*"))
             if p.suffix in (".py", ".yaml") and "__pycache__" not in p.parts]
    for p in files + [_ROOT / f for f in _CODE_FILES]:
        h.update(str(p.relative_to(_ROOT)).encode())
        h.update(p.read_bytes())
    return h.hexdigest()


def point_key(point: SweepPoint, code: str) -> str:
    mission = parse_scenario(point.scenario_data, point.scenario_path).mission_path
    spec = {"scenario": point.scenario_data, "scenario_dir": str(Path(point.scenario_path).parent),
            "mission": Path(mission).read_text(), "strategy": point.strategy, "overrides": point.overrides,
            "envelope_scale": point.envelope_scale, "duration_s": point.duration_s, "code": code}
    return hashlib.sha256(json.dumps(spec, sort_keys=True, default=str).encode()).hexdigest()[:32]


def _write_json(path: Path, data: Any) -> None:
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(data, default=_json_value))
    os.replace(tmp, path)


def _json_value(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if hasattr(v, "item"):
        return v.item()
    raise TypeError(f"not JSON: {type(v).__name__}")


class Progress:
    """One status line on a terminal stream: done, failed, left, ETA."""

    def __init__(self, total: int, stored: int, stream: TextIO) -> None:
        self.total, self.done, self.failed, self.stream = total, stored, 0, stream
        self.t0, self.computed = time.monotonic(), 0

    def add(self, row: dict) -> None:
        self.done += 1
        self.computed += 1
        self.failed += row["status"] != "ok"
        left = self.total - self.done
        rate = (time.monotonic() - self.t0) / self.computed
        self.stream.write(f"\rsweep: {self.done}/{self.total} done, {self.failed} not ok, {left} left, "
                          f"ETA {left * rate:.0f} s   ")
        self.stream.flush()


#: how long a sweep tries to reach a --scheduler before saying it cannot [s]
SCHEDULER_CONNECT_TIMEOUT_S = 10.0


def _client(workers: int | None, scheduler: str | None):
    from distributed import Client, LocalCluster  # here: only a sweep needs Dask

    if scheduler:
        try:
            return Client(scheduler, timeout=SCHEDULER_CONNECT_TIMEOUT_S), None
        except (OSError, TimeoutError) as err:
            raise ConfigError(f"--scheduler {scheduler}: cannot reach the Dask scheduler ({err})") from None
    cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                           dashboard_address=None, host="127.0.0.1")
    return Client(cluster), cluster


def run_sweep(sweep: Sweep, out_dir: Path, workers: int | None = None, scheduler: str | None = None,
              client=None, stream: TextIO = sys.stderr) -> tuple[list[dict], int]:
    """Fly every point not yet stored; returns (rows in point order, points computed now)."""
    store = out_dir / "points"
    store.mkdir(parents=True, exist_ok=True)
    code = code_version()
    keys = [point_key(p, code) for p in sweep.points]
    rows: dict[int, dict] = {}
    for p, k in zip(sweep.points, keys):
        f = store / f"{k}.json"
        if f.is_file():
            rows[p.index] = json.loads(f.read_text())
    todo = [p for p in sweep.points if p.index not in rows]
    progress = Progress(len(sweep.points), len(rows), stream)
    if todo:
        own = client is None
        cluster = None
        if own:
            client, cluster = _client(workers, scheduler)
        try:
            from distributed import as_completed

            futures = {client.submit(run_point, p, pure=False): p for p in todo}
            for fut in as_completed(futures):
                p = futures[fut]
                row = fut.result()
                _write_json(store / f"{keys[p.index]}.json", row)
                rows[p.index] = row
                progress.add(row)
        finally:
            if own:
                client.close()
                if cluster is not None:
                    cluster.close()
        stream.write("\n")
    ordered = [rows[p.index] for p in sweep.points]
    write_results(sweep, ordered, out_dir)
    return ordered, len(todo)


def write_results(sweep: Sweep, rows: list[dict], out_dir: Path) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    columns = sorted({k for r in rows for k in r}, key=lambda k: (k != "index", k))
    table = pa.Table.from_pylist([{c: r.get(c) for c in columns} for r in rows])
    tmp = out_dir / "results.parquet.tmp"
    pq.write_table(table, tmp)
    os.replace(tmp, out_dir / "results.parquet")
    (out_dir / "summary.md").write_text(summary_markdown(sweep, rows))
    try:
        import matplotlib  # noqa: F401  (the optional plot extra)
    except ImportError:
        print("hexa-fleet: sweep plots skipped: matplotlib is not installed (pip install -e '.[plot]')",
              file=sys.stderr)
        return
    from fleet.sweep_plots import write_plots

    write_plots(sweep, rows, out_dir / "plots")


#: figure -> (worst is the smallest?, label)
SUMMARY_FIGURES = {"worst_margin": (True, "worst normalised margin"),
                   "violations": (False, "envelope violations (samples, all axes)"),
                   "max_event_fraction": (False, "max events per sample (any channel)")}


def figure_value(row: dict, name: str) -> float | None:
    if row["status"] == "error":
        return None
    if name == "violations":
        return sum(row[f"violations_{a}"] for a in "xyz")
    if name == "max_event_fraction":
        return max(row[f"max_event_fraction_{c}"] for c in ("roll", "pitch", "yaw"))
    return row.get(name)


def summary_markdown(sweep: Sweep, rows: list[dict]) -> str:
    """Each figure grouped by each axis, the worst case of each group; worst group first."""
    ok = sum(r["status"] == "ok" for r in rows)
    lines = [f"# Sweep {sweep.name}", "",
             f"{len(rows)} points over {sweep.scenario_path}: {ok} ok, "
             f"{sum(r['status'] == 'diverged' for r in rows)} diverged, "
             f"{sum(r['status'] == 'error' for r in rows)} errors.", ""]
    for name, (smallest_worst, label) in SUMMARY_FIGURES.items():
        for axis, values in sweep.axes:
            groups = []
            for v in values:
                sel = [r for r in rows if r.get(axis) == v]
                vals = [x for x in (figure_value(r, name) for r in sel) if x is not None]
                worst = (min(vals) if smallest_worst else max(vals)) if vals else None
                bad = sum(r["status"] != "ok" for r in sel)
                groups.append((v, worst, bad, len(sel)))
            groups.sort(key=lambda g: (g[1] is None, (g[1] if smallest_worst else -g[1]) if g[1] is not None else 0))
            lines += [f"## {label} by {axis}", "", f"| {axis} | worst | points not ok |", "|---|---|---|"]
            lines += [f"| {v} | {'–' if w is None else f'{w:.4g}'} | {b} of {n} |" for v, w, b, n in groups]
            lines.append("")
    return "\n".join(lines)
