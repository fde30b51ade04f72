"""Scenario files: the paper scenario loads; bad files give one-line errors naming the key."""
from pathlib import Path

import pytest

from contracts.config_error import ConfigError
from contracts.scenario import load_scenario

MISSIONS = Path(__file__).resolve().parents[2] / "missions"
GOOD = (MISSIONS / "scenarios" / "paper_scenario.yaml").read_text()


def test_paper_scenario_loads():
    s = load_scenario(MISSIONS / "scenarios" / "paper_scenario.yaml")
    assert s.mode == "decoupled" and s.fleet.plant.kind == "paper"
    assert s.fleet.n_vehicles == 4 and s.fleet.actuator_mode == "channel"
    assert s.fleet.spawns[2].euler_rad == (0.3, 0.4, 0.1)
    assert s.graph.adjacency[3] == (1.0, 0.0, 1.0, 0.0)
    assert Path(s.mission_path).name == "paper_helix.yaml"


@pytest.mark.parametrize("old,new,msg", [
    ("mode: decoupled", "mode: sideways", "mode: expected 'decoupled' or 'cascade'"),
    ("seed: 1", "seed: -3", "seed: expected a non-negative integer"),
    ("dt_s: 0.001", "dt_s: 0", "dt_s: must be > 0"),
    ("kind: paper", "kind: paper\n  colour: red", "plant: unknown key 'colour'"),
    ("leader_gains: [1, 0, 0, 0]", "leader_gains: [1, 0, 0]", "graph.leader_gains: expected 4 numbers"),
    ("euler_rad: [0.1, 0.2, 0.2]}", "euler_rad: [0.1, 1.7, 0.2]}", r"vehicles\[0\].euler_rad: \|roll\| and \|pitch\|"),
    ("kind: paper", "kind: rigid", "mode 'decoupled' needs plant.kind 'paper'"),
])
def test_bad_values_are_named(tmp_path, old, new, msg):
    p = tmp_path / "s.yaml"
    p.write_text(GOOD.replace(old, new, 1))
    with pytest.raises(ConfigError, match=msg):
        load_scenario(p)


def test_missing_file_is_one_line(tmp_path):
    with pytest.raises(ConfigError, match="cannot read"):
        load_scenario(tmp_path / "nope.yaml")
