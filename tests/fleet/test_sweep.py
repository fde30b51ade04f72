"""hexa-fleet sweep: sweep files checked up front, points flown in process
on a real Dask LocalCluster (two workers), each row equal to the in-process run of the same
settings, results stored as they finish and never recomputed, a diverging point a result."""
from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pyarrow.parquet as pq
import pytest
import yaml

from contracts.config_error import ConfigError
from contracts.mission_file import load_mission
from contracts.scenario import load_scenario, parse_scenario
from fleet.in_process import run_strategy
from fleet.sweep import run_sweep
from fleet.sweep_file import load_sweep

MISSIONS = Path(__file__).resolve().parents[2] / "missions"


@pytest.fixture(scope="module")
def client():
    from distributed import Client, LocalCluster
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                           host="127.0.0.1")
    c = Client(cluster)
    try:
        yield c
    finally:
        c.close()
        cluster.close()


def _sweep(tmp_path: Path, body: dict) -> Path:
    p = tmp_path / "sweep.yaml"
    p.write_text(yaml.safe_dump({"scenario": str(MISSIONS / "scenarios" / "paper_scenario_noise.yaml"), **body}))
    return p


@pytest.mark.parametrize("body, message", [
    ({"axes": {"sede": [1]}}, r"axes.sede: no such axis: .*\(did you mean seed\?\)"),
    ({"axes": {"stratgy": ["fixed"]}}, r"axes.stratgy: no such axis: .*\(did you mean strategy\?\)"),
    ({"axes": {"noise.position_std": [0.1]}}, r"axes.noise.position_std: .*did you mean noise.position_std_m"),
    ({"axes": {"seed": [1.5]}}, "axes.seed: expected non-negative integers"),
    ({"axes": {"strategy": ["fastest"]}}, "axes.strategy: 'fastest' is not one of"),
    ({"axes": {"params.NO_SUCH": [1]}}, "axes.params.NO_SUCH: no controller parameter named 'NO_SUCH'"),
    ({"axes": {"params.TRIG_LAMDA": [1]}}, r"named 'TRIG_LAMDA' \(did you mean TRIG_LAMBDA"),
    ({"axes": {"strategy": ["relativ"]}}, r"'relativ' is not one of .*\(did you mean relative\?\)"),
    ({"axes": {"params.TRIG_LAMBDA": [7.0]}}, "TRIG_LAMBDA"),
    ({"axes": {"wind.mean_w_mps": [[1, 2]]}}, "wind.mean_w_mps: expected a list of 3 numbers"),
    ({"axes": {}}, "axes: expected a mapping"),
    ({"axes": {"seed": [1]}, "bogus": 1}, "unknown key 'bogus'"),
    ({"set": [1], "axes": {"seed": [1]}}, "set: expected a mapping of scenario keys"),
    ({"set": {"noise.position_std": 0.1}, "axes": {"seed": [1]}}, r"sweep.yaml: set: .*position_std"),
])
def test_a_bad_sweep_file_is_one_line_before_anything_runs(tmp_path, body, message):
    with pytest.raises(ConfigError, match=message) as info:
        load_sweep(_sweep(tmp_path, body))
    assert "\n" not in str(info.value)


def test_points_equal_the_in_process_run_and_are_never_recomputed(tmp_path, client):
    path = _sweep(tmp_path, {"duration_s": 1.0, "axes": {"seed": [1, 2], "strategy": ["fixed", "relative"],
                                                         "params.TRIG_LAMBDA": [0.3]}})
    sweep = load_sweep(path)
    out = tmp_path / "out"
    rows, computed = run_sweep(sweep, out, client=client)
    assert computed == 4 and [r["status"] for r in rows] == ["ok"] * 4
    table = pq.read_table(out / "results.parquet").to_pylist()
    assert [(r["seed"], r["strategy"]) for r in table] == [(1, "fixed"), (1, "relative"), (2, "fixed"), (2, "relative")]
    # one point against hexa-fleet run --in-process with the same settings, figure for figure
    sc = load_scenario(MISSIONS / "scenarios" / "paper_scenario_noise.yaml")
    sc = dataclasses.replace(sc, fleet=dataclasses.replace(sc.fleet, seed=2))
    report, _ = run_strategy(sc, load_mission(sc.mission_path), "fixed", 1.0, extra_overrides={"TRIG_LAMBDA": 0.3})
    row = table[2]
    vs = report["vehicles"]
    assert row["events_roll"] == sum(v["events"]["roll"] for v in vs) > 0
    assert row["worst_margin"] == min(min(v["min_normalised_margin"].values()) for v in vs)
    assert row["vehicle_violations"] == [sum(v["envelope_violations"].values()) for v in vs]
    assert row["neighbour_sent"] == sum(v["neighbour_messages"]["sent"] for v in vs)
    assert "summary.md" in {p.name for p in out.iterdir()}
    # a second run flies nothing; a lost result file is flown again, alone
    rows2, computed2 = run_sweep(sweep, out, client=client)
    assert computed2 == 0 and [r["events_roll"] for r in rows2] == [r["events_roll"] for r in rows]
    victim = sorted((out / "points").glob("*.json"))[0]
    victim.unlink()
    rows3, computed3 = run_sweep(sweep, out, client=client)
    assert computed3 == 1 and json.loads(victim.read_text())["events_roll"] in [r["events_roll"] for r in rows]


def test_a_diverging_point_is_a_result(tmp_path, client):
    """The cascade with the paper's gains diverges at ~0.8 s (README): a row, not a crash."""
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump({"scenario": str(MISSIONS / "scenarios" / "paper_cascade.yaml"), "duration_s": 1.5,
                                    "axes": {"envelope_scale": [1.0, 2.0]}}))
    rows, _ = run_sweep(load_sweep(path), tmp_path / "out", client=client)
    assert [r["status"] for r in rows] == ["diverged", "diverged"]
    assert all(0.0 < r["diverged_at_s"] < 1.5 for r in rows)


def test_an_unreachable_scheduler_is_one_line(tmp_path, monkeypatch):
    import fleet.sweep
    from fleet.ports import free_base_port
    monkeypatch.setattr(fleet.sweep, "SCHEDULER_CONNECT_TIMEOUT_S", 1.0)   # the bound, not its length, is tested
    port = free_base_port(1)
    sweep = load_sweep(_sweep(tmp_path, {"duration_s": 0.1, "axes": {"seed": [1]}}))
    with pytest.raises(ConfigError, match=f"--scheduler tcp://127.0.0.1:{port}: cannot reach"):
        run_sweep(sweep, tmp_path / "out", scheduler=f"tcp://127.0.0.1:{port}")


def test_the_cli_writes_results_summary_and_plots_and_refuses_bad_input(tmp_path):
    import subprocess
    import sys
    path = _sweep(tmp_path, {"name": "cli", "duration_s": 0.2, "axes": {"seed": [1, 2]}})
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "fleet.cli", "sweep", str(path), "--out", str(out), "--workers", "1"],
                       capture_output=True, text=True, timeout=180)
    assert r.returncode == 0, r.stderr
    assert "2 points (2 flown now, 0 stored), 0 not ok" in r.stdout
    assert len(pq.read_table(out / "results.parquet")) == 2
    assert "| 1 |" in (out / "summary.md").read_text()
    assert {p.name for p in (out / "plots").iterdir()} >= {"worst_margin_by_seed.png", "violations_by_seed.png"}
    bad = _sweep(tmp_path, {"axes": {"params.NOPE": [1]}})
    r = subprocess.run([sys.executable, "-m", "fleet.cli", "sweep", str(bad), "--out", str(tmp_path / "o2")],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "no controller parameter named 'NOPE'" in r.stderr
    assert not (tmp_path / "o2").exists()                      # nothing started


def test_a_sweep_on_a_scheduler_and_worker_started_as_dask_processes(tmp_path):
    """`dask scheduler` and `dask worker` as separate processes on a free loopback port (as on
    other machines); the sweep connects to the scheduler's address. Always torn down."""
    import subprocess
    import sys

    from distributed import Client

    from fleet.ports import free_base_port
    port = free_base_port(1)
    addr = f"tcp://127.0.0.1:{port}"
    dask = str(Path(sys.executable).parent / "dask")
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        procs.append(subprocess.Popen([dask, "worker", addr, "--nworkers", "1", "--nthreads", "1", "--no-dashboard",
                                       "--host", "127.0.0.1"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        with Client(addr, timeout=30) as c:
            c.wait_for_workers(1, timeout=60)
        sweep = load_sweep(_sweep(tmp_path, {"duration_s": 0.2, "axes": {"seed": [1, 2], "strategy": ["fixed"]}}))
        rows, computed = run_sweep(sweep, tmp_path / "out", scheduler=addr)
        assert computed == 2 and [r["status"] for r in rows] == ["ok", "ok"]
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in reversed(procs):
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(5)


def test_a_sweep_killed_half_way_resumes_where_it_was(tmp_path):
    """SIGKILL of the sweep client after some points are stored: the re-run flies only the
    rest, and the killed run's workers go away on their own (no orphans)."""
    import os
    import signal
    import subprocess
    import sys
    import time

    path = _sweep(tmp_path, {"duration_s": 1.5, "axes": {"seed": [1, 2, 3, 4, 5, 6]}})
    out = tmp_path / "out"
    argv = [sys.executable, "-m", "fleet.cli", "sweep", str(path), "--out", str(out), "--workers", "1"]
    p = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while len(list((out / "points").glob("*.json"))) < 2 and time.monotonic() < deadline and p.poll() is None:
            time.sleep(0.05)
        os.kill(p.pid, signal.SIGKILL)
        p.wait(10)
    finally:
        if p.poll() is None:
            p.kill()
    stored = len(list((out / "points").glob("*.json")))
    assert 2 <= stored < 6
    # every process of the killed run's session (its LocalCluster's nanny and worker) goes away
    deadline = time.monotonic() + 30
    def session_alive() -> list[int]:
        out_pids = []
        for d in Path("/proc").iterdir():
            if d.name.isdigit():
                try:
                    if os.getsid(int(d.name)) == p.pid and (d / "stat").read_text().split(") ", 1)[1][0] != "Z":
                        out_pids.append(int(d.name))
                except (OSError, IndexError):
                    pass
        return out_pids
    while session_alive() and time.monotonic() < deadline:
        time.sleep(0.2)
    left = session_alive()
    for pid in left:
        os.kill(pid, signal.SIGKILL)
    assert not left, f"processes of the killed sweep still running: {left}"
    r = subprocess.run(argv, capture_output=True, text=True, timeout=180)
    assert r.returncode == 0, r.stderr
    assert f"6 points ({6 - stored} flown now, {stored} stored)" in r.stdout


def test_the_flight_acceptance_sweep_reproduces_the_committed_study(tmp_path, client):
    """missions/sweeps/flight_acceptance.yaml, seeds 1 and 2, with the paper's position laws as
    params axes (step-1 adaptation r1 0.1, unbounded barrier gain, trigger lambda 0.5 / mu 1 on
    every channel, reference-rate feed-forward on): the rows equal docs/flight_study.json (the
    study's figures from an independent implementation of the same flights) figure for figure."""
    data = yaml.safe_load((MISSIONS / "sweeps" / "flight_acceptance.yaml").read_text())
    data["scenario"] = str(MISSIONS / "scenarios" / "flight_helix.yaml")
    data["axes"]["seed"] = [1, 2]
    data["axes"].update({f"params.POS_R1_{n}": [0.1] for n in "XYZ"})
    data["axes"].update({"params.POS_XI_BOUND": [0], "params.TRIG_LAMBDA": [0.5], "params.TRIG_MU": [1.0],
                         "params.ATT_FF_EN": [1]})
    path = tmp_path / "acc.yaml"
    path.write_text(yaml.safe_dump(data))
    rows, _ = run_sweep(load_sweep(path), tmp_path / "out", client=client)
    study = json.loads((MISSIONS.parent / "docs" / "flight_study.json").read_text())["acceptance"]["runs"]
    for row, ref in zip(rows, study[:2]):
        assert row["seed"] == ref["seed"] and row["status"] == "ok"
        assert sum(row["vehicle_violations"]) == ref["violations"] == 0
        assert row["worst_margin"] == pytest.approx(ref["worst_margin"], abs=1e-12)
        assert max(row[f"max_event_fraction_{c}"] for c in ("roll", "pitch", "yaw")) == ref["max_event_fraction"]


def test_set_gives_every_point_scenario_keys_before_its_axes(tmp_path):
    path = _sweep(tmp_path, {"scenario": str(MISSIONS / "scenarios" / "fleet_flight.yaml"),
                             "set": {"sensors": {"feed": "state"}, "noise": {"position_std_m": 0.01},
                                     "wind.mean_w_mps": [0, 0, 0]},
                             "axes": {"noise.position_std_m": [0.02, 0.03]}})
    points = load_sweep(path).points
    for p, std in zip(points, (0.02, 0.03)):
        sc = parse_scenario(p.scenario_data, p.scenario_path)
        assert not sc.fleet.sensors.raw and sc.fleet.noise.position_std_m == std   # the axis over the set
        assert sc.fleet.wind.mean_w_mps == (0.0, 0.0, 0.0) and sc.fleet.wind.gust_std_mps == 0.4


@pytest.mark.parametrize("name", ["tight_envelopes.yaml", "tight_envelopes_before.yaml", "tight_envelopes_below.yaml"])
def test_the_committed_whole_flight_studies_fly_the_state_feed_with_the_flight_noise(name):
    """docs/envelope_mechanism.md's maps were flown on the state feed: the sweeps keep it, with
    missions/scenarios/flight_helix.yaml's noise, over the main job's (raw-feed) fleet."""
    want = load_scenario(MISSIONS / "scenarios" / "flight_helix.yaml").fleet.noise
    sweep = load_sweep(MISSIONS / "sweeps" / name)
    assert Path(sweep.scenario_path).name == "fleet_flight.yaml"
    assert load_scenario(sweep.scenario_path).fleet.sensors.raw
    for p in sweep.points:
        fleet = parse_scenario(p.scenario_data, p.scenario_path).fleet
        assert not fleet.sensors.raw and fleet.noise == want and fleet.noise.enabled


def test_a_point_key_follows_the_code_the_scenario_and_the_mission_file(tmp_path):
    from fleet.sweep import code_version, point_key
    scen = yaml.safe_load((MISSIONS / "scenarios" / "paper_scenario.yaml").read_text())
    (tmp_path / "helix.yaml").write_text((MISSIONS / "plans" / "paper_helix.yaml").read_text())
    scen["mission"] = "helix.yaml"
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(scen))
    sweep = load_sweep(_sweep(tmp_path, {"scenario": str(tmp_path / "s.yaml"), "axes": {"seed": [1, 2]}}))
    a, b = sweep.points
    code = code_version()
    assert len(code) == 64 and code == code_version()
    k = point_key(a, code)
    assert k == point_key(a, code) and k != point_key(b, code) and k != point_key(a, "other code")
    (tmp_path / "helix.yaml").write_text((MISSIONS / "plans" / "paper_helix.yaml").read_text().replace("radius_m: 0.5",
                                                                                            "radius_m: 0.6"))
    assert point_key(a, code) != k                                    # the mission file's content counts
