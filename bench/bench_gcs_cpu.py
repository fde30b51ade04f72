"""CPU cost of the ground station's long-running processes against a flying 16-vehicle fleet.

    .venv/bin/python bench/bench_gcs_cpu.py [--scenario missions/scenarios/fleet16_flight.yaml]
        [--mission missions/plans/paper_helix_fleet16.yaml] [--window 30] [--settle 3] [--repeats 1] [--json OUT]
        [--gcs-path DIR | --compare DIR]

Each repeat brings a fleet up on free ports (``hexa-fleet up --speed max``, as the main job,
missions/fly_paper_mission.sh), starts ``hexa-gcs log``, uploads the mission, arms, starts, then
runs ``hexa-gcs --all N wait``. After ``--settle`` wall seconds it reads both processes' CPU time
(utime + stime from /proc/PID/stat) and again ``--window`` wall seconds later (or when ``wait``
exits, if sooner): cores = CPU seconds / wall seconds of the window. Sim seconds flown in the
window come from ``wait``'s progress lines; ``*_cpu_per_sim_s`` is CPU seconds per sim second
flown; ``*_us_per_frame`` is CPU per frame logged (the frames both processes receive) and
``frames_per_s`` the fleet's telemetry rate in the window (the vehicles stream on the wall
clock; a loaded machine sends fewer). ``--gcs-path DIR`` runs the ground station from a copy of
the ``gcs`` package in DIR (``git archive HEAD gcs | tar -x -C DIR``); ``--compare DIR`` runs
this tree's (or ``--gcs-path``'s) and DIR's alternately, run by run (a shared machine drifts),
and reports both. A step (upload, arm, start) that a vehicle misses is retried for the vehicles
that failed. The fleet is always torn down (``hexa-fleet down``; the launcher terminated, then
killed, if that fails).

Prints one JSON object: medians over the repeats (``log_cores``, ``wait_cores``, ``sum_cores``,
``log_cpu_per_sim_s``, ``wait_cpu_per_sim_s``, ``log_us_per_frame``, ``wait_us_per_frame``,
``frames_per_s``, ``sim_s``, ``wall_s``) and every run (with the 1-minute load average).
"""
from __future__ import annotations

import argparse
import json
import os
import re
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import yaml

from fleet.ports import free_base_port

REPO = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
TICKS = os.sysconf("SC_CLK_TCK")
_SIM = re.compile(r"^sim\s+([0-9.]+) s")
_FAILED = re.compile(r"vehicle (\d+): ")


def cpu_s(pid: int) -> float:
    """utime + stime [s] of process ``pid``."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICKS


def records(tlog_dir: Path) -> int:
    """Records logged so far: every record has one 8-byte wall stamp in its ``.wall`` side file."""
    return sum(p.stat().st_size // 8 for p in tlog_dir.glob("*.tlog.wall"))


def stop(proc: subprocess.Popen | None, timeout_s: float = 10.0) -> None:
    """SIGTERM, then SIGKILL if it does not exit in time."""
    if proc is None or proc.poll() is not None:
        return
    proc.terminate()
    try:
        proc.wait(timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(5)


def teardown_fleet(run_dir: Path, cwd: Path) -> None:
    subprocess.run([str(BIN / "hexa-fleet"), "down", str(run_dir)], cwd=cwd, capture_output=True, timeout=60)
    rec = run_dir / "fleet.json"
    if not rec.exists():
        return
    pid = int(json.loads(rec.read_text())["pid"])
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.kill(pid, sig)
        except ProcessLookupError:
            return
        for _ in range(100):
            try:
                os.kill(pid, 0)
            except ProcessLookupError:
                return
            time.sleep(0.1)


def run(argv: list[str], cwd: Path, env: dict[str, str] | None = None) -> None:
    p = subprocess.run(argv, cwd=cwd, capture_output=True, text=True, timeout=120, env=env)
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)}: exit {p.returncode}\n{p.stdout}{p.stderr}")


def one_run(d: Path, scenario: Path, mission: Path, settle_s: float, window_s: float,
            gcs_env: dict[str, str]) -> dict:
    n = len(yaml.safe_load(scenario.read_text())["vehicles"])
    taken: set[int] = set()
    lock = free_base_port(n + 1, kind=socket.SOCK_STREAM, taken=taken)
    gcs, api, api_remote = (free_base_port(n, kind=socket.SOCK_DGRAM, taken=taken) for _ in range(3))
    listen = free_base_port(1, kind=socket.SOCK_DGRAM, taken=taken)
    run_dir = d / "fleet"
    gcs_args = [str(BIN / "hexa-gcs"), "--all", str(n), "--gcs-port-base", str(gcs)]
    log = wait = None
    lines: list[tuple[float, float]] = []          # (wall [s], sim [s]) of wait's progress lines
    try:
        run([str(BIN / "hexa-fleet"), "up", str(scenario), "--run-dir", str(run_dir), "--speed", "max",
             "--base-port", str(lock), "--router", f"tcp/127.0.0.1:{lock + n}",
             "--gcs-port-base", str(gcs), "--gcs-remote-port", str(listen),
             "--api-port-base", str(api), "--api-remote-port", str(api_remote)], d)
        log = subprocess.Popen([str(BIN / "hexa-gcs"), "log", "--out", str(d / "tlog"), "--listen-port", str(listen)],
                               cwd=d, stderr=open(d / "logger.log", "w"), env=gcs_env)
        for step in (["upload", str(mission)], ["arm"], ["start"]):
            todo = list(range(1, n + 1))
            for attempt in range(8):      # a loaded machine: a vehicle may miss the protocol's retries
                p = subprocess.run([str(BIN / "hexa-gcs"), "--vehicles", ",".join(map(str, todo)),
                                    "--gcs-port-base", str(gcs), *step], cwd=d, capture_output=True, text=True,
                                   timeout=120, env=gcs_env)
                if p.returncode == 0:
                    break
                todo = sorted({int(v) for v in _FAILED.findall(p.stderr)}) or todo      # again, those only
            else:
                raise RuntimeError(f"hexa-gcs {step[0]}: {p.stderr.strip()}")
        wait = subprocess.Popen(gcs_args + ["wait"], cwd=d, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                                text=True, env=gcs_env)

        def read() -> None:
            for line in wait.stdout:
                m = _SIM.match(line.strip())
                if m:
                    lines.append((time.monotonic(), float(m.group(1))))

        threading.Thread(target=read, daemon=True).start()
        time.sleep(settle_s)
        t0, log0, wait0, rec0 = time.monotonic(), cpu_s(log.pid), cpu_s(wait.pid), records(d / "tlog")
        sim0 = lines[-1][1] if lines else float("nan")
        end = t0 + window_s
        t1, log1, wait1, rec1 = t0, log0, wait0, rec0
        while time.monotonic() < end and wait.poll() is None:
            time.sleep(0.1)
            # read both before the window closes, while wait is alive
            if wait.poll() is None:
                t1, log1, wait1, rec1 = time.monotonic(), cpu_s(log.pid), cpu_s(wait.pid), records(d / "tlog")
        sim1 = lines[-1][1] if lines else float("nan")
        wall, sim = t1 - t0, sim1 - sim0
        sim = sim if sim > 0 else float("nan")
        return {"log_cores": round((log1 - log0) / wall, 4), "wait_cores": round((wait1 - wait0) / wall, 4),
                "sum_cores": round((log1 - log0 + wait1 - wait0) / wall, 4),
                "log_cpu_per_sim_s": round((log1 - log0) / sim, 4), "wait_cpu_per_sim_s": round((wait1 - wait0) / sim, 4),
                "log_us_per_frame": round((log1 - log0) / max(1, rec1 - rec0) * 1e6, 2),
                "wait_us_per_frame": round((wait1 - wait0) / max(1, rec1 - rec0) * 1e6, 2),
                "frames_per_s": round((rec1 - rec0) / wall, 1),
                "sim_s": round(sim, 2), "wall_s": round(wall, 2), "load_1min": os.getloadavg()[0]}
    finally:
        stop(wait)
        stop(log)
        teardown_fleet(run_dir, d)


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default=str(REPO / "missions" / "scenarios" / "fleet16_flight.yaml"))
    ap.add_argument("--mission", default=str(REPO / "missions" / "plans" / "paper_helix_fleet16.yaml"))
    ap.add_argument("--settle", type=float, default=3.0, help="wall seconds after wait starts before measuring")
    ap.add_argument("--window", type=float, default=30.0, help="wall seconds measured")
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--json", help="also write the JSON here")
    ap.add_argument("--gcs-path", help="directory holding the gcs package to measure (default: this tree's)")
    ap.add_argument("--compare", metavar="DIR", help="alternate runs of this tree's gcs and DIR's")
    ap.add_argument("--attempts", type=int, default=3, help="tries per run when the fleet does not come up")
    a = ap.parse_args()
    signal.signal(signal.SIGTERM, _interrupt)     # SIGTERM tears the fleet down too (the finally blocks)
    variants = {"tree": a.gcs_path}
    if a.compare:
        variants = {"tree": a.gcs_path, "compare": a.compare}
    runs: dict[str, list[dict]] = {name: [] for name in variants}
    for _ in range(a.repeats):
        for name, path in variants.items():
            env = dict(os.environ)
            if path:
                env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(Path(path).resolve()), env.get("PYTHONPATH")]))
            for attempt in range(a.attempts):
                with tempfile.TemporaryDirectory(prefix="bench_gcs_cpu-") as tmp:
                    try:
                        runs[name].append(one_run(Path(tmp), Path(a.scenario).resolve(), Path(a.mission).resolve(),
                                                  a.settle, a.window, env))
                        print(f"bench_gcs_cpu: {name}: {json.dumps(runs[name][-1])}", file=sys.stderr, flush=True)
                        break
                    except RuntimeError as err:      # a loaded machine: the fleet did not come up in time
                        print(f"bench_gcs_cpu: attempt {attempt + 1}: {str(err).splitlines()[-1]}", file=sys.stderr)
            else:
                raise SystemExit("bench_gcs_cpu: the fleet did not come up")
    keys = ("log_cores", "wait_cores", "sum_cores", "log_cpu_per_sim_s", "wait_cpu_per_sim_s", "log_us_per_frame",
            "wait_us_per_frame", "frames_per_s", "sim_s", "wall_s")

    def medians(rs: list[dict]) -> dict:
        return {k: statistics.median(r[k] for r in rs) for k in keys} | {"runs": rs}

    if a.compare:
        out = {name: medians(rs) for name, rs in runs.items()}
        out["gcs_paths"] = {"tree": str(Path(a.gcs_path).resolve() if a.gcs_path else REPO),
                            "compare": str(Path(a.compare).resolve())}
    else:
        out = medians(runs["tree"])
    text = json.dumps(out)
    print(text)
    if a.json:
        Path(a.json).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
