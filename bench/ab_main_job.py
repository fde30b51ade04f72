"""Interleaved A/B of the README's main job (missions/fly_paper_mission.sh) on two commits.

    .venv/bin/python bench/ab_main_job.py BASE [NEW] [--scenario missions/scenarios/fleet_flight.yaml]
        [--mission missions/plans/paper_helix_fleet.yaml] [--repeats 3] [--json OUT] [--keep] [--netns]

BASE gets a temporary git worktree; NEW (default: the working tree as it is, uncommitted and
untracked non-ignored files included) a worktree or a copy of ``git ls-files -co --exclude-standard``.
Each side gets its own venv (``python3 -m venv`` + ``pip install -q -e '.[plot]'``, timed once)
and a warm-up (``hexa-fleet run`` in process, then 1 s through SITL on free ports: numba compiles
and caches its kernels, which under load made a cold first main job time out), then runs the main job exactly as the README
does, BASE, NEW, BASE, NEW, ...:
``PATH=<venv>/bin:$PATH RUN=<run dir> bash missions/fly_paper_mission.sh SCENARIO MISSION`` from
its checkout. The script's ports are fixed (lockstep base port of the scenario, Zenoh 7447, GCS
UDP 14550 / 18570+i, MAVSDK 14540+i), so runs are strictly sequential; before each, no process of
the previous run may be left (``pgrep -af PATTERN``, up to --wait-free s) and the fixed ports must
be free (another engineer's fleet may hold them: up to --wait-ports s), else it fails clearly;
with --netns each run has a network namespace of its own instead (same loopback, no collision).
Per run: the median over vehicles of the ``.tlog`` real-time factor (``RUN/report.json``, the
report's ``rtf`` column), the script's wall time, whether every vehicle had 0 envelope
violations (the report's ``viol x/y/z``), the load and how many other main-job processes ran. Prints JSON:
per side every run, the medians, the install time; the median ratios NEW / BASE. Exit 1 if any
run failed (its last log lines on stderr). The worktree is removed at the end, always; --keep
keeps the temporary folder (run folders, logs, the NEW copy) and prints its path.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
#: the main job's processes (launcher, router, simulator, autopilots, hexa-* commands)
PATTERN = r"hexa-|fleet.up_down|fleet.zenoh_router|simulator.cli|autopilot.cli"
RUN_TIMEOUT_S = 600.0      # one main job (~70 s on a quiet machine)
INSTALL_TIMEOUT_S = 600.0  # venv + pip install -e (~30 s with a warm pip cache)


def log(msg: str) -> None:
    print(f"ab_main_job: {msg}", file=sys.stderr, flush=True)


def _git(*args: str, timeout: float = 60.0) -> str:
    return subprocess.run(["git", "-C", str(REPO), *args], check=True, capture_output=True, text=True,
                          timeout=timeout).stdout


def _kill_group(p: subprocess.Popen) -> None:
    """SIGTERM, then SIGKILL, the process group of ``p`` (started with start_new_session)."""
    for sig, grace in ((signal.SIGTERM, 10.0), (signal.SIGKILL, 5.0)):
        try:
            os.killpg(p.pid, sig)
        except ProcessLookupError:
            pass
        try:
            p.wait(grace)
            return
        except subprocess.TimeoutExpired:
            continue


def _run_logged(cmd: list[str], cwd: Path, env: dict[str, str], out: Path, timeout: float) -> int | None:
    """Run ``cmd`` in its own process group, output to ``out``; the exit code, None on time-out.
    On time-out or interruption the whole group is killed (no orphans)."""
    with open(out, "ab") as f:
        p = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=f, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                             start_new_session=True)
        try:
            return p.wait(timeout)
        except subprocess.TimeoutExpired:
            f.write(f"\nab_main_job: timed out after {timeout:g} s; killing the process group\n".encode())
            f.flush()
            _kill_group(p)
            return None
        except BaseException:
            _kill_group(p)
            raise


def hexa_processes() -> list[str]:
    """``pgrep -af PATTERN``: the command lines of every main-job process on the machine."""
    r = subprocess.run(["pgrep", "-af", PATTERN], capture_output=True, text=True, timeout=10)
    return [ln for ln in r.stdout.splitlines() if ln.split(" ", 1)[0] != str(os.getpid())]


def fixed_ports(tree: Path, scenario: str) -> list[tuple[str, int]]:
    """The ports the main job binds with its defaults: lockstep base_port + i and the Zenoh router
    (TCP), the logger's 14550, the GCS links 18570 + i and the API links 14580 + i (UDP)."""
    import yaml
    data = yaml.safe_load((tree / scenario).read_text())
    n = len(data["vehicles"])
    sitl = data.get("sitl") or {}
    router = int(str(sitl.get("router_endpoint", "tcp/127.0.0.1:7447")).rsplit(":", 1)[1])
    base = int(sitl.get("base_port", 4560))
    return ([("tcp", base + i) for i in range(n)] + [("tcp", router), ("udp", 14550)]
            + [("udp", 18570 + i) for i in range(n)] + [("udp", 14580 + i) for i in range(n)])


def busy(ports: list[tuple[str, int]]) -> list[str]:
    out = []
    for proto, port in ports:
        s = socket.socket(socket.AF_INET, socket.SOCK_STREAM if proto == "tcp" else socket.SOCK_DGRAM)
        try:
            if proto == "tcp":
                s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # TIME_WAIT is not busy
            s.bind(("127.0.0.1", port))
        except OSError:
            out.append(f"{proto}/{port}")
        finally:
            s.close()
    return out


def wait_machine_free(tmp: Path, ports: list[tuple[str, int]], wait_own_s: float, wait_ports_s: float) -> int:
    """Before a run: no process of our previous run is left (``wait_own_s``), and the fixed ports
    are free (``wait_ports_s``: another engineer's fleet may hold them). RuntimeError otherwise.
    Returns how many other main-job processes are running (other engineers', on other ports)."""
    t0 = time.monotonic()
    while (own := [ln for ln in hexa_processes() if str(tmp) in ln]) and time.monotonic() - t0 < wait_own_s:
        time.sleep(0.5)
    if own:
        raise RuntimeError(f"processes of the previous run still running after {wait_own_s:g} s:\n  " + "\n  ".join(own))
    t0, said = time.monotonic(), False
    while (held := busy(ports)) and time.monotonic() - t0 < wait_ports_s:
        if not said:
            log(f"waiting up to {wait_ports_s:g} s for the main job's fixed ports ({', '.join(held)} busy)")
            said = True
        time.sleep(2.0)
    if held:
        raise RuntimeError(f"the main job's fixed ports {', '.join(held)} are still busy after {wait_ports_s:g} s; "
                           "main-job processes running:\n  " + "\n  ".join(hexa_processes() or ["(none)"]))
    return len(hexa_processes())


def copy_working_tree(dst: Path) -> None:
    """Tracked and untracked non-ignored files of REPO as they are on disk (deleted ones skipped)."""
    names = _git("ls-files", "-co", "--exclude-standard", "-z").split("\0")
    for name in filter(None, names):
        src = REPO / name
        if not os.path.lexists(src) or src.is_dir() and not src.is_symlink():
            continue
        (dst / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src, dst / name, follow_symlinks=False)


def make_venv(tree: Path, logs: Path) -> tuple[Path, float]:
    venv = tree / ".venv"
    t0 = time.monotonic()
    env = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "PYTHONPATH", "PYTHONHOME")}
    # python3 from a PATH without this script's venv (README: python3 -m venv .venv)
    env["PATH"] = os.pathsep.join(p for p in env.get("PATH", "").split(os.pathsep)
                                  if Path(p).resolve() != Path(sys.prefix, "bin").resolve())
    for cmd in (["python3", "-m", "venv", str(venv)], [str(venv / "bin" / "pip"), "install", "-q", "-e", ".[plot]"]):
        rc = _run_logged(cmd, tree, env, logs, INSTALL_TIMEOUT_S)
        if rc != 0:
            raise RuntimeError(f"{' '.join(cmd)} in {tree}: {'timed out' if rc is None else f'exit {rc}'}\n"
                               + tail(logs))
    return venv, time.monotonic() - t0


def _free_tcp_block(n: int) -> int:
    """A base port with ``n`` consecutive free TCP ports on 127.0.0.1 (for the warm-up)."""
    for _ in range(200):
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            base = s.getsockname()[1]
        if base + n < 65536 and not busy([("tcp", base + i) for i in range(n)]):
            return base
    raise RuntimeError(f"no block of {n} free TCP ports")


def warm_up(tree: Path, venv: Path, scenario: str, run_dir: Path) -> float:
    """0.2 s in process, then 1 s of SITL flight (``hexa-fleet run``, free ports), so the numba
    kernels of this checkout are compiled and cached before the first timed main job."""
    import yaml
    n = len(yaml.safe_load((tree / scenario).read_text())["vehicles"])
    base = _free_tcp_block(n + 1)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env.update(PATH=f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '')}", VIRTUAL_ENV=str(venv))
    out = run_dir.with_suffix(".log")
    t0 = time.monotonic()
    fleet = str(venv / "bin" / "hexa-fleet")
    # in one process first: no lockstep time-outs while numba compiles (a loaded machine took > 10 s)
    # (its report may fail on so short a flight: not fatal, the kernels are compiled by then)
    rc = _run_logged([fleet, "run", scenario, "--in-process", "--duration", "0.2"], tree, env, out, 600)
    if rc != 0:
        log(f"warm-up in-process run in {tree}: {'timed out' if rc is None else f'exit {rc}'} (continuing)")
    rc = _run_logged([fleet, "run", scenario, "--duration", "1", "--base-port", str(base),
                      "--router", f"tcp/127.0.0.1:{base + n}", "--run-dir", str(run_dir)], tree, env, out, 300)
    if rc != 0:  # not fatal: the kernels it missed compile in the first main job
        log(f"warm-up SITL run in {tree}: {'timed out' if rc is None else f'exit {rc}'} (continuing)")
    return time.monotonic() - t0


def tail(path: Path, n: int = 30) -> str:
    try:
        return "\n".join(path.read_text(errors="replace").splitlines()[-n:])
    except OSError:
        return f"({path}: no log)"


def read_report(path: Path) -> dict:
    """Median over vehicles of ``real_time_factor``; every vehicle at 0 envelope violations (the
    report's ``viol x/y/z``: flown-window samples, else the autopilot's telemetry counters)."""
    vehicles = json.loads(path.read_text())
    rtfs = [v["real_time_factor"] for v in vehicles]
    viol = [v["envelope"]["violation_samples"] if v.get("envelope") else v["envelope_telemetry"]["violations"]
            for v in vehicles]
    ok = bool(vehicles) and all(x is not None and all(c is not None and c == 0 for c in x) for x in viol)
    good = [r for r in rtfs if r is not None]
    return {"rtf": statistics.median(good) if good else None, "rtf_vehicles": rtfs, "violations": viol,
            "violations_ok": ok}


def run_main_job(tree: Path, venv: Path, scenario: str, mission: str, run_dir: Path, others: int,
                 netns: bool) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env.update(PATH=f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '')}", VIRTUAL_ENV=str(venv), RUN=str(run_dir))
    out = run_dir.with_suffix(".log")
    load = os.getloadavg()[0]
    t0 = time.monotonic()
    try:
        cmd = ["bash", "missions/fly_paper_mission.sh", scenario, mission]
        if netns:  # a fresh network namespace with its own loopback: the fixed ports are ours alone
            cmd = ["unshare", "--net", "sh", "-c", 'ip link set lo up && exec "$@"', "sh", *cmd]
        rc = _run_logged(cmd, tree, env, out, RUN_TIMEOUT_S)
    finally:
        wall = time.monotonic() - t0
        if (run_dir / "fleet" / "fleet.json").exists():  # the script downs it; again after a kill
            _run_logged([str(venv / "bin" / "hexa-fleet"), "down", str(run_dir / "fleet")], tree, env, out, 60)
    res = {"rc": rc, "wall_s": round(wall, 2), "load1": load, "other_hexa_processes": others, "log": str(out),
           "rtf": None, "violations_ok": False}
    if rc == 0:
        try:
            res.update(read_report(run_dir / "report.json"))
        except (OSError, ValueError, KeyError, TypeError) as err:
            res["error"] = f"report.json: {err!r}"
        if res["rtf"] is None:
            res.setdefault("error", "no real-time factor in report.json")
    else:
        res["error"] = "timed out" if rc is None else f"exit {rc}"
    return res


def _median(xs: list) -> float | None:
    xs = [x for x in xs if x is not None]
    return statistics.median(xs) if xs else None


def _ratio(a: float | None, b: float | None) -> float | None:
    return round(a / b, 3) if a is not None and b else None


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("base", help="a revision")
    ap.add_argument("new", nargs="?", help="a revision (default: the working tree, uncommitted changes included)")
    ap.add_argument("--scenario", default="missions/scenarios/fleet_flight.yaml")
    ap.add_argument("--mission", default="missions/plans/paper_helix_fleet.yaml")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", help="also write the JSON here")
    ap.add_argument("--keep", action="store_true", help="keep the temporary folder (run folders, logs)")
    ap.add_argument("--wait-free", type=float, default=15.0, metavar="S",
                    help="before each run, wait up to S seconds for the previous run's processes to go (default 15)")
    ap.add_argument("--wait-ports", type=float, default=300.0, metavar="S",
                    help="and up to S seconds for the fixed ports, if another fleet holds them (default 300)")
    ap.add_argument("--netns", action="store_true",
                    help="run each main job in a fresh network namespace (unshare --net, root): another "
                         "fleet on the fixed ports cannot collide with it")
    a = ap.parse_args()
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))  # run the finally blocks (teardown) on SIGTERM
    revs = {"base": a.base, "new": a.new}
    try:
        commits = {s: _git("rev-parse", "--verify", f"{r}^{{commit}}").strip() for s, r in revs.items() if r}
    except subprocess.CalledProcessError as err:
        log(f"not a commit: {err.stderr.strip()}")
        return 2
    if a.new is None:
        dirty = len(_git("status", "--porcelain").splitlines())
        commits["new"] = f"{_git('rev-parse', 'HEAD').strip()} + {dirty} changed/untracked paths"
    tmp = Path(tempfile.mkdtemp(prefix="ab_main_job-"))
    (tmp / "runs").mkdir()
    worktrees: list[Path] = []
    sides = {s: {"rev": revs[s] or "working tree", "commit": commits[s], "install_s": None, "runs": []}
             for s in ("base", "new")}
    failed: list[dict] = []
    try:
        trees: dict[str, Path] = {}
        for s in ("base", "new"):
            trees[s] = tmp / s
            if revs[s]:
                _git("worktree", "add", "--detach", str(trees[s]), commits[s], timeout=300)
                worktrees.append(trees[s])
            else:
                copy_working_tree(trees[s])
        venvs = {}
        for s in ("base", "new"):
            log(f"{s}: venv + pip install -e '.[plot]' in {trees[s]}")
            venvs[s], dt = make_venv(trees[s], tmp / f"install-{s}.log")
            sides[s]["install_s"] = round(dt, 1)
            log(f"{s}: installed in {dt:.1f} s")
            sides[s]["warmup_s"] = round(warm_up(trees[s], venvs[s], a.scenario, tmp / f"warmup-{s}"), 1)
            log(f"{s}: warm-up (numba caches) {sides[s]['warmup_s']} s")
        for k in range(a.repeats):
            for s in ("base", "new"):
                run_dir = tmp / "runs" / f"{k}-{s}"
                ports = [] if a.netns else fixed_ports(trees[s], a.scenario)
                others = wait_machine_free(tmp, ports, a.wait_free, a.wait_ports)
                res = run_main_job(trees[s], venvs[s], a.scenario, a.mission, run_dir, others, a.netns)
                sides[s]["runs"].append(res)
                if "error" in res:
                    failed.append({"side": s, "repeat": k, **res})
                    log(f"{s} run {k}: FAILED ({res['error']}), wall {res['wall_s']} s; last lines of {res['log']}:\n"
                        + tail(Path(res["log"])))
                else:
                    log(f"{s} run {k}: rtf {res['rtf']:.3f}, wall {res['wall_s']:.1f} s, "
                        f"violations {'none' if res['violations_ok'] else res['violations']}, load {res['load1']:.1f}")
    except (RuntimeError, subprocess.SubprocessError, OSError) as err:
        failed.append({"error": str(err)})
        log(f"FAILED: {err}")
    finally:
        for w in worktrees:  # a minute or more on a loaded machine (the venv's files)
            try:
                subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(w)],
                               capture_output=True, timeout=900)
            except subprocess.TimeoutExpired:
                shutil.rmtree(w, ignore_errors=True)  # then pruned below
        subprocess.run(["git", "-C", str(REPO), "worktree", "prune"], capture_output=True, timeout=60)
        if a.keep:
            log(f"kept {tmp}")
        else:
            shutil.rmtree(tmp, ignore_errors=True)
    out: dict = {"scenario": a.scenario, "mission": a.mission, "repeats": a.repeats, "netns": a.netns,
                 "order": "base, new, base, new, ..."}
    for s, d in sides.items():
        runs = d["runs"]
        out[s] = {"rev": d["rev"], "commit": d["commit"], "install_s": d["install_s"], "warmup_s": d.get("warmup_s"),
                  "rtf": [r["rtf"] for r in runs], "wall_s": [r["wall_s"] for r in runs],
                  "violations_ok": [r["violations_ok"] for r in runs], "load1": [r["load1"] for r in runs],
                  "other_hexa_processes": [r["other_hexa_processes"] for r in runs],
                  "rtf_median": _median([r["rtf"] for r in runs]),
                  "wall_s_median": _median([r["wall_s"] for r in runs if "error" not in r])}
    out["ratio_new_over_base"] = {"rtf": _ratio(out["new"]["rtf_median"], out["base"]["rtf_median"]),
                                  "wall_s": _ratio(out["new"]["wall_s_median"], out["base"]["wall_s_median"])}
    out["failed"] = [{k: v for k, v in f.items() if k in ("side", "repeat", "error", "log")} for f in failed]
    text = json.dumps(out, indent=1)
    print(text)
    if a.json:
        Path(a.json).write_text(text + "\n")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
