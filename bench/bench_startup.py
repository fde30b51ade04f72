"""Fleet start-up: wall seconds from ``hexa-fleet run SCENARIO --duration 1`` to every vehicle
answering tick 0, warm and cold numba caches, and the autopilots' memory while flying.

    .venv/bin/python bench/bench_startup.py [--scenarios missions/scenarios/fleet_flight.yaml,missions/scenarios/fleet16_flight.yaml]
                                            [--caches warm,cold] [--repeats 3] [--repo PATH] [--json OUT]

Each launch is the real command (``python -m fleet.cli run SCENARIO --duration 1`` on free
ports, in a temporary run folder), run from ``--repo`` (default: this checkout; another work
tree, e.g. ``git worktree add BASE_DIR HEAD``, measures that commit with this venv). Runs are
interleaved (scenario x cache per round). Figures per (scenario, cache), medians over repeats:
  startup_s:    wall seconds from the bench's spawn of the command to the launcher's
                ``hexa-fleet: flying`` line (every vehicle answered tick 0)
  launcher_s:   the launcher's own figure in that line (from its start, after its imports)
  uss_mib, rss_mib: median over the autopilot processes of their private memory (USS:
                Private_Clean + Private_Dirty of /proc/PID/smaps_rollup) and RSS, each process's
                largest sample while flying (sampled every 0.1 s from the flying line on)
warm: numba's caches as they are (one uncounted warm-up launch first fills them);
cold: NUMBA_CACHE_DIR pointed at a new empty temporary folder for that launch (nothing cached).
A launch that fails (e.g. a start-up bound passed) is listed under ``failed`` with its last
lines, and the medians are over the launches that flew. Prints JSON.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from contracts.scenario import load_scenario  # noqa: E402
from fleet.ports import free_base_port  # noqa: E402

FLYING = re.compile(r"hexa-fleet: flying: .*?([0-9.]+) s after launch")


def _stat(pid: int) -> list[str] | None:
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return text[text.rindex(")") + 2:].split()


def descendants(root: int) -> list[int]:
    kids: dict[int, list[int]] = {}
    for e in os.listdir("/proc"):
        if e.isdigit():
            f = _stat(int(e))
            if f is not None and f[0] not in ("Z", "X"):
                kids.setdefault(int(f[1]), []).append(int(e))
    out, todo = [], [root]
    while todo:
        for c in kids.get(todo.pop(), []):
            out.append(c)
            todo.append(c)
    return out


def autopilot_pids(root: int) -> list[int]:
    out = []
    for p in descendants(root):
        try:
            argv = Path(f"/proc/{p}/cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if b"autopilot.cli" in argv and b"--instance" in argv:
            out.append(p)
    return out


def memory_mib(pid: int) -> tuple[float, float] | None:
    """(USS, RSS) of ``pid`` [MiB] from /proc/PID/smaps_rollup."""
    try:
        text = Path(f"/proc/{pid}/smaps_rollup").read_text()
    except OSError:
        return None
    kb = {}
    for line in text.splitlines()[1:]:
        parts = line.split()
        if len(parts) >= 2 and parts[1].isdigit():
            kb[parts[0].rstrip(":")] = int(parts[1])
    if "Rss" not in kb:
        return None
    return (kb.get("Private_Clean", 0) + kb.get("Private_Dirty", 0)) / 1024, kb["Rss"] / 1024


def one_launch(repo: Path, scenario: Path, tmp: Path, cold: bool) -> dict:
    n = load_scenario(scenario).fleet.n_vehicles
    base = free_base_port(n + 1)
    run_dir = tmp / f"run-{base}-{time.monotonic_ns()}"
    env = {**os.environ, "PYTHONPATH": str(repo), "PYTHONUNBUFFERED": "1"}
    cache = None
    if cold:
        cache = tempfile.TemporaryDirectory(prefix="numba-cold-", dir=tmp)
        env["NUMBA_CACHE_DIR"] = cache.name
    argv = [sys.executable, "-m", "fleet.cli", "run", str(scenario), "--duration", "1", "--base-port", str(base),
            "--router", f"tcp/127.0.0.1:{base + n}", "--run-dir", str(run_dir)]
    lines: list[str] = []
    flying = threading.Event()
    t_fly = [float("nan")]
    t0 = time.monotonic()
    proc = subprocess.Popen(argv, cwd=repo, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)

    def read() -> None:
        for line in proc.stderr:
            lines.append(line.rstrip("\n"))
            if not flying.is_set() and FLYING.search(line):
                t_fly[0] = time.monotonic() - t0
                flying.set()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    samples: dict[int, tuple[float, float]] = {}
    try:
        while not flying.wait(0.05):
            if proc.poll() is not None:
                break
        while flying.is_set() and proc.poll() is None:
            for p in autopilot_pids(proc.pid):
                m = memory_mib(p)
                if m is not None:
                    old = samples.get(p, (0.0, 0.0))
                    samples[p] = (max(old[0], m[0]), max(old[1], m[1]))
            time.sleep(0.1)
        code = proc.wait(300)
    finally:
        if proc.poll() is None:
            for p in descendants(proc.pid):
                try:
                    os.kill(p, signal.SIGKILL)
                except ProcessLookupError:
                    pass
            proc.kill()
            proc.wait()
        reader.join(5)
        if cache is not None:
            cache.cleanup()
    if code != 0 or not flying.is_set():
        return {"n": n, "failed": f"exit {code}: " + " | ".join(x for x in lines[-2:])}
    m = FLYING.search(next(x for x in lines if FLYING.search(x)))
    return {"n": n, "startup_s": t_fly[0], "launcher_s": float(m.group(1)), "samples": len(samples),
            "uss_mib": [u for u, _ in samples.values()], "rss_mib": [r for _, r in samples.values()]}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenarios", default="missions/scenarios/fleet_flight.yaml,missions/scenarios/fleet16_flight.yaml")
    ap.add_argument("--caches", default="warm,cold")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--repo", default=str(REPO), help="work tree to launch from (default: this one)")
    ap.add_argument("--json", help="also write the JSON here")
    a = ap.parse_args()
    repo = Path(a.repo).resolve()
    scenarios = [repo / s for s in a.scenarios.split(",")]
    caches = a.caches.split(",")
    keys = [(s, c) for s in scenarios for c in caches]
    runs: dict = {k: [] for k in keys}
    with tempfile.TemporaryDirectory(prefix="bench_startup-") as tmp:
        for _ in range(3):  # warm-up: fills the numba caches (a cold launch may fail: try again)
            if "failed" not in one_launch(repo, scenarios[0], Path(tmp), cold=False):
                break
        for _ in range(a.repeats):
            for s, c in keys:
                r = one_launch(repo, s, Path(tmp), cold=c == "cold")
                runs[(s, c)].append(r)
                if "failed" in r:
                    print(f"{s.name} {c}: FAILED: {r['failed']}", file=sys.stderr, flush=True)
                    continue
                print(f"{s.name} {c}: {r['startup_s']:.2f} s to tick 0 (launcher {r['launcher_s']:.2f} s), "
                      f"USS {statistics.median(r['uss_mib']) if r['uss_mib'] else float('nan'):.1f} MiB "
                      f"({r['samples']} autopilots sampled)", file=sys.stderr, flush=True)
    rows = []
    for (s, c), every in runs.items():
        rs = [r for r in every if "failed" not in r]
        failed = [r["failed"] for r in every if "failed" in r]
        if not rs:
            rows.append({"scenario": str(s.relative_to(repo)), "n_vehicles": every[0]["n"], "cache": c,
                         "repeats": len(every), "failed": failed})
            continue
        uss = [statistics.median(r["uss_mib"]) for r in rs if r["uss_mib"]]
        rss = [statistics.median(r["rss_mib"]) for r in rs if r["rss_mib"]]
        rows.append({"scenario": str(s.relative_to(repo)), "n_vehicles": rs[0]["n"], "cache": c,
                     "repeats": len(every),
                     "startup_s": round(statistics.median(r["startup_s"] for r in rs), 2),
                     "startup_s_all": [round(r["startup_s"], 2) for r in rs],
                     "launcher_s": round(statistics.median(r["launcher_s"] for r in rs), 2),
                     "uss_mib": round(statistics.median(uss), 1) if uss else None,
                     "rss_mib": round(statistics.median(rss), 1) if rss else None,
                     "autopilots_sampled": [r["samples"] for r in rs], "failed": failed})
    out = json.dumps({"repo": str(repo), "runs": rows}, indent=1)
    print(out)
    if a.json:
        Path(a.json).write_text(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
