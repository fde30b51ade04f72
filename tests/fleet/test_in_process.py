"""The in-process runner on the paper's scenario (its report, docs/reproduction.md) and its rules."""
import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from contracts.mission_file import load_mission
from contracts.scenario import NoiseConfig, load_scenario
from fleet.in_process import run_scenario, run_strategy
from fleet.report import PAPER_TABLE_1, table1_markdown

MISSIONS = Path(__file__).resolve().parents[2] / "missions"


@pytest.fixture(scope="module")
def paper_runs():
    """The paper's scenario, 30 s at 1 ms, all three strategies (noiseless)."""
    report, hists = run_scenario(load_scenario(MISSIONS / "scenarios" / "paper_scenario.yaml"), ["fixed", "switching", "relative"])
    return {r["strategy"]: r for r in report["runs"]}, hists


def test_paper_envelope_holds_at_every_sample(paper_runs):
    runs, hists = paper_runs
    for s, run in runs.items():
        assert run["diverged_at_s"] is None
        for v in run["vehicles"]:
            assert v["samples"] == 30000
            assert v["envelope_violations"] == {"x": 0, "y": 0, "z": 0}, (s, v["sysid"])
            assert min(v["min_normalised_margin"].values()) > 0.5
    # independent check from the raw history: the paper's absolute envelopes (docs/controller.md §14.1)
    h = hists["relative"]
    t = h.t_s
    x, y, z = h.pos_w_m[:, :, 0], h.pos_w_m[:, :, 1], h.pos_w_m[:, :, 2]
    assert np.all((0.4 * np.sin(t) - 0.5)[:, None] < x) and np.all(x < (0.6 + 0.1 * np.cos(t))[:, None])
    assert np.all((0.4 * np.cos(t) - 0.5)[:, None] < y) and np.all(y < (0.6 + 0.1 * np.sin(t))[:, None])
    assert np.all((0.5 * t - 0.8)[:, None] < z) and np.all(z < (0.5 * t + 0.8)[:, None])


def test_event_ordering_of_table_1(paper_runs):
    runs, _ = paper_runs
    for i in range(4):
        fixed, sw, rel = (runs[s]["vehicles"][i]["events"]["roll"] for s in ("fixed", "switching", "relative"))
        assert fixed > sw >= rel, (i + 1, fixed, sw, rel)
        for q in ("roll", "pitch", "yaw"):
            assert runs["relative"]["vehicles"][i]["events"][q] <= 3000  # <= 10 % of 30000 samples
    # every strategy's count is far below time-triggered control (30000 samples), as in the paper
    for s in ("fixed", "switching", "relative"):
        for v in runs[s]["vehicles"]:
            assert max(v["events"].values()) < 0.1 * v["samples"], (s, v["sysid"], v["events"])
    # the Markdown table puts each measured roll count beside Table 1's figure
    md = table1_markdown(list(runs.values()))
    for s in ("fixed", "switching", "relative"):
        row = next(line for line in md.splitlines() if line.startswith(f"| {s} |"))
        cells = [c.strip() for c in row.strip("|").split("|")][1:]
        for i, c in enumerate(cells):
            assert c == f"{runs[s]['vehicles'][i]['events']['roll']} ({PAPER_TABLE_1[s][i]})", (s, c)


def test_tracking_after_transient_is_centimetric(paper_runs):
    runs, _ = paper_runs
    for v in runs["relative"]["vehicles"]:
        assert max(v["rms_error_m_after_5s"].values()) < 0.02


def test_event_flags_match_held_command_changes(paper_runs):
    """An event is exactly a sample where the held command takes a new value (or the first)."""
    _, hists = paper_runs
    h = hists["switching"]
    changed = np.zeros_like(h.events)
    changed[0] = True
    changed[1:] = h.held_cmd[1:] != h.held_cmd[:-1]
    # a refresh may by chance reproduce the held value bit-for-bit; never the other way round
    assert np.all(changed <= h.events)
    assert (h.events.sum() - changed.sum()) <= 3


def _short(path, **noise):
    s = load_scenario(MISSIONS / "scenarios" / path)
    if noise:
        s = replace(s, fleet=replace(s.fleet, noise=NoiseConfig(**noise)))
    return s


def test_same_seed_same_report_and_noise_changes_it():
    s = _short("paper_scenario.yaml", angle_std_rad=1e-3, rate_std_rps=1e-2)
    a, _ = run_scenario(s, ["relative"], 1.0)
    b, _ = run_scenario(s, ["relative"], 1.0)
    for r in (a, b):
        r.pop("wall_s")
        r["runs"][0].pop("wall_s")
    assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)
    c, _ = run_scenario(replace(s, fleet=replace(s.fleet, seed=2)), ["relative"], 1.0)
    assert c["runs"][0]["vehicles"][2]["events"] != a["runs"][0]["vehicles"][2]["events"]
    q, _ = run_scenario(_short("paper_scenario.yaml"), ["relative"], 1.0)
    # noise makes the command rougher: more events than the noiseless run
    assert sum(a["runs"][0]["vehicles"][2]["events"].values()) > sum(q["runs"][0]["vehicles"][2]["events"].values())


def test_outer_loop_runs_at_its_divisor():
    s = _short("paper_scenario.yaml")
    m = load_mission(s.mission_path)
    _, h = run_strategy(s, m, "relative", 0.02, extra_overrides={"RATE_OUTER_DIV": 4.0, "RATE_INNER_DIV": 2.0})
    ref = h.att_ref_rad[:, 0, 0]
    for k in range(0, 20, 4):
        assert np.all(ref[k:k + 4] == ref[k])
    assert ref[4] != ref[0]
    cmd = h.held_cmd[:, 1, 0]
    assert np.all(cmd[1::2] == cmd[0::2])
    assert not np.any(h.events[1::2])


def test_cascade_with_the_papers_gains_diverges_and_says_when():
    s = load_scenario(MISSIONS / "scenarios" / "paper_cascade.yaml")
    report, _ = run_scenario(s, ["relative"], 4.0)
    run = report["runs"][0]
    assert run["diverged_at_s"] is not None and 0.1 < run["diverged_at_s"] < 3.0
    v = run["vehicles"][0]
    assert sum(v["envelope_violations"].values()) > 0
    assert min(t for t in v["first_violation_s"].values() if t is not None) < run["diverged_at_s"]


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "fleet.cli", *args], capture_output=True, text=True,
                          timeout=120)


def test_cli_writes_json_and_rejects_bad_input(tmp_path):
    out = tmp_path / "r.json"
    p = _cli("run", str(MISSIONS / "scenarios" / "paper_scenario.yaml"), "--in-process", "--duration", "0.5", "--json", str(out))
    assert p.returncode == 0, p.stderr
    r = json.loads(out.read_text())
    assert r["runs"][0]["vehicles"][0]["samples"] == 500 and "UAV1 measured (paper)" in r["table1_markdown"]
    bad = tmp_path / "bad.yaml"
    bad.write_text((MISSIONS / "scenarios" / "paper_scenario.yaml").read_text().replace("seed: 1", "seed: 1\nsede: 2"))
    p = _cli("run", str(bad), "--in-process")
    assert p.returncode == 2 and p.stderr.strip().count("\n") == 0 and "unknown key 'sede'" in p.stderr
    p = _cli("run", str(MISSIONS / "scenarios" / "paper_scenario.yaml"), "--in-process", "--set", "ATT_C1_Q=3")
    assert p.returncode == 2 and "--set ATT_C1_Q=3: unknown parameter ATT_C1_Q (did you mean ATT_C1_" in p.stderr and "Traceback" not in p.stderr
    p = _cli("run", str(MISSIONS / "scenarios" / "paper_cascade.yaml"), "--in-process", "--duration", "3")
    assert p.returncode == 1 and "DIVERGED" in p.stdout
