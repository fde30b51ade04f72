"""Interleaved A/B of the in-process runner: wall seconds of ``hexa-fleet run SCENARIO --in-process``
from a given commit and from the working tree, run by run, and whether their reports agree.

    .venv/bin/python bench/ab_in_process.py BASE [--scenario missions/scenarios/paper_scenario.yaml ...]
                                            [--strategy all] [--repeats 3] [--json OUT]

BASE is checked out into a temporary git worktree (removed at the end); both sides run with this
interpreter, PYTHONPATH pointing at their tree, each alternating with the other so that machine
drift hits both alike. Each side is warmed once per scenario first (numba compiles or loads its
caches; not timed). Prints one JSON object: per scenario the wall seconds of every run per side,
the medians, the ratio BASE / NEW (how many times faster the working tree is) and whether the two
reports are identical apart from wall-clock fields (bench/compare_reports.py's rule).
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "bench"))

from compare_reports import diff  # noqa: E402


def _run(tree: Path, scenario: str, strategy: str | None, out: Path) -> float:
    argv = [sys.executable, "-m", "fleet.cli", "run", str(tree / scenario), "--in-process", "--json", str(out)]
    if strategy:
        argv += ["--strategy", strategy]
    t0 = time.perf_counter()
    r = subprocess.run(argv, cwd=tree, env={**os.environ, "PYTHONPATH": str(tree)}, capture_output=True, text=True,
                       timeout=3600)
    wall = time.perf_counter() - t0
    if r.returncode not in (0, 1):   # 1: a run diverged (reported, still a result)
        raise RuntimeError(f"{tree}: hexa-fleet run exit {r.returncode}: {r.stderr[-800:]}")
    return wall


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("base")
    ap.add_argument("--scenario", action="append", help="repeatable (default: the paper's and fleet_flight.yaml)")
    ap.add_argument("--strategy", help="--strategy of hexa-fleet run (e.g. all)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json")
    a = ap.parse_args()
    scenarios = a.scenario or ["missions/scenarios/paper_scenario.yaml", "missions/scenarios/fleet_flight.yaml"]
    result = {"base": a.base, "strategy": a.strategy, "repeats": a.repeats, "scenarios": {}}
    with tempfile.TemporaryDirectory(prefix="ab_in_process-") as tmp:
        d = Path(tmp)
        base = d / "base"
        subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", str(base), a.base], check=True,
                       capture_output=True)
        try:
            for scen in scenarios:
                sides = {"base": base, "new": REPO}
                for name, tree in sides.items():   # warm-up: numba compiles or loads its caches
                    _run(tree, scen, "relative", d / f"warm-{name}.json")
                walls: dict[str, list[float]] = {"base": [], "new": []}
                identical = True
                for k in range(a.repeats):
                    for name, tree in sides.items():
                        walls[name].append(_run(tree, scen, a.strategy, d / f"{name}.json"))
                    reports = [json.loads((d / f"{n}.json").read_text()) for n in sides]
                    identical &= not diff(reports[0]["runs"], reports[1]["runs"])
                med = {n: statistics.median(w) for n, w in walls.items()}
                result["scenarios"][scen] = {"wall_s": walls, "median_s": med,
                                             "speed_up": med["base"] / med["new"], "reports_identical": identical}
        finally:
            subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(base)], capture_output=True)
    text = json.dumps(result, indent=1)
    print(text)
    if a.json:
        Path(a.json).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
