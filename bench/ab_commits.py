"""Interleaved A/B of two commits on one SITL scenario: real-time factor after tick 0.

    .venv/bin/python bench/ab_commits.py BASE [NEW] [--scenario missions/scenarios/fleet_flight.yaml]
                                         [--duration 4] [--repeats 5] [--json OUT]

Each commit is checked out into a temporary git worktree; ``hexa-fleet run SCENARIO --duration D``
runs from that tree (PYTHONPATH and working directory point at it, the interpreter is this one),
the two alternating run by run on free ports, so machine drift hits both alike. NEW defaults to
the working tree as it is (uncommitted changes included). Prints JSON: per side the hexa-sim
real-time factor of every run and the median, and the median ratio NEW / BASE.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from fleet.ports import free_base_port  # noqa: E402


def _worktree(rev: str, d: Path) -> Path:
    path = d / rev.replace("/", "_")
    subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", str(path), rev], check=True,
                   capture_output=True)
    return path


def _run(tree: Path, scenario: str, duration: float, d: Path, k: int) -> float:
    n = len(__import__("yaml").safe_load((tree / scenario).read_text())["vehicles"])
    base = free_base_port(n + 1)
    run_dir = d / f"run-{k}"
    env = {**os.environ, "PYTHONPATH": str(tree)}
    # hexa-fleet's module: fleet.cli, or simulator.fleet.cli in commits older than the layer split
    cli = "fleet.cli" if (tree / "fleet" / "cli.py").exists() else "simulator.fleet.cli"
    r = subprocess.run([sys.executable, "-m", cli, "run", str(tree / scenario), "--duration", repr(duration),
                        "--base-port", str(base), "--router", f"tcp/127.0.0.1:{base + n}", "--run-dir", str(run_dir)],
                       cwd=tree, env=env, capture_output=True, text=True, timeout=600)
    if r.returncode != 0:
        raise RuntimeError(f"{tree}: hexa-fleet run exit {r.returncode}: {r.stderr[-500:]}")
    m = re.search(r"real-time factor ([0-9.]+)", (run_dir / "sim.log").read_text())
    return float(m.group(1))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("base")
    ap.add_argument("new", nargs="?", help="a revision (default: the working tree)")
    ap.add_argument("--scenario", default="missions/scenarios/fleet_flight.yaml")
    ap.add_argument("--duration", type=float, default=4.0)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--json")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="ab_commits-") as tmp:
        d = Path(tmp)
        trees = {"base": _worktree(a.base, d), "new": _worktree(a.new, d) if a.new else REPO}
        try:
            rtf: dict[str, list[float]] = {"base": [], "new": []}
            _run(trees["new"], a.scenario, 1.0, d, -1)  # warm-up: numba caches of both trees
            _run(trees["base"], a.scenario, 1.0, d, -2)
            for k in range(a.repeats):
                for side in ("base", "new") if k % 2 == 0 else ("new", "base"):
                    rtf[side].append(_run(trees[side], a.scenario, a.duration, d, 2 * k + (side == "new")))
                    print(f"{side}: rtf {rtf[side][-1]:.2f}", file=sys.stderr, flush=True)
        finally:
            for side, tree in trees.items():
                if tree != REPO:
                    subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(tree)],
                                   capture_output=True)
    out = {"scenario": a.scenario, "duration_s": a.duration, "base": a.base, "new": a.new or "working tree",
           "rtf": {s: {"all": v, "median": statistics.median(v)} for s, v in rtf.items()},
           "ratio_new_over_base": round(statistics.median(rtf["new"]) / statistics.median(rtf["base"]), 3)}
    text = json.dumps(out, indent=1)
    print(text)
    if a.json:
        Path(a.json).write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
