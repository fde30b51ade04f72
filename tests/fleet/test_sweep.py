"""hexa-fleet sweep (issue 13, first part): sweep files checked up front, points flown in process
on a real Dask LocalCluster (two workers), each row equal to the in-process run of the same
settings, results stored as they finish and never recomputed, a diverging point a result."""
from __future__ import annotations

import json
from pathlib import Path

import pyarrow.parquet as pq
import pytest
import yaml

from contracts.config_error import ConfigError
from contracts.mission_file import load_mission
from contracts.scenario import load_scenario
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
    p.write_text(yaml.safe_dump({"scenario": str(MISSIONS / "paper_scenario_noise.yaml"), **body}))
    return p


@pytest.mark.parametrize("body, message", [
    ({"axes": {"sede": [1]}}, "point .*unknown key 'sede'"),
    ({"axes": {"seed": [1.5]}}, "axes.seed: expected non-negative integers"),
    ({"axes": {"strategy": ["fastest"]}}, "axes.strategy: 'fastest' is not one of"),
    ({"axes": {"params.NO_SUCH": [1]}}, "axes.params.NO_SUCH: no controller parameter named 'NO_SUCH'"),
    ({"axes": {"params.TRIG_LAMBDA": [7.0]}}, "TRIG_LAMBDA"),
    ({"axes": {"wind.mean_w_mps": [[1, 2]]}}, "wind.mean_w_mps: expected a list of 3 numbers"),
    ({"axes": {}}, "axes: expected a mapping"),
    ({"axes": {"seed": [1]}, "bogus": 1}, "unknown key 'bogus'"),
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
    sc = load_scenario(MISSIONS / "paper_scenario_noise.yaml")
    sc = sc.__class__(**{**sc.__dict__, "fleet": sc.fleet.__class__(**{**sc.fleet.__dict__, "seed": 2})})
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
    path.write_text(yaml.safe_dump({"scenario": str(MISSIONS / "paper_cascade.yaml"), "duration_s": 1.5,
                                    "axes": {"envelope_scale": [1.0, 2.0]}}))
    rows, _ = run_sweep(load_sweep(path), tmp_path / "out", client=client)
    assert [r["status"] for r in rows] == ["diverged", "diverged"]
    assert all(0.0 < r["diverged_at_s"] < 1.5 for r in rows)


def test_an_unreachable_scheduler_is_one_line(tmp_path):
    from fleet.ports import free_base_port
    port = free_base_port(1)
    sweep = load_sweep(_sweep(tmp_path, {"duration_s": 0.1, "axes": {"seed": [1]}}))
    with pytest.raises(ConfigError, match=f"--scheduler tcp://127.0.0.1:{port}: cannot reach"):
        run_sweep(sweep, tmp_path / "out", scheduler=f"tcp://127.0.0.1:{port}")
