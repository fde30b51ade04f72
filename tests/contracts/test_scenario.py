"""Scenario files: the paper scenario loads; bad files give one-line errors naming the key."""
from pathlib import Path

import pytest
import yaml

from contracts.config_error import ConfigError
from contracts.scenario import load_scenario, parse_scenario
from contracts.sensor_models import SensorConfig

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


def _fleet_flight_without_noise() -> dict:
    d = yaml.safe_load((MISSIONS / "scenarios" / "fleet_flight.yaml").read_text())
    d["mission"] = str(MISSIONS / "plans" / "paper_helix_fleet.yaml")
    d.pop("noise", None)
    return d


def test_the_sensor_feed_lands_on_the_fleet_and_defaults_to_state():
    assert load_scenario(MISSIONS / "scenarios" / "paper_scenario.yaml").fleet.sensors == SensorConfig()
    d = _fleet_flight_without_noise()
    d["sensors"] = {"feed": "raw", "gps": {"delay_s": 0.1}}
    fleet = parse_scenario(d, "f.yaml").fleet
    assert fleet.sensors.raw and fleet.sensors.gps.delay_s == 0.1 and fleet.sensors.baro.rate_hz == 50.0


def test_the_raw_feed_needs_the_rigid_plant_and_takes_no_state_noise():
    d = yaml.safe_load(GOOD)
    d["sensors"] = {"feed": "raw"}
    with pytest.raises(ConfigError, match="^p.yaml: sensors.feed: the raw feed needs plant.kind 'rigid'"):
        parse_scenario(d, "p.yaml")
    d = yaml.safe_load((MISSIONS / "scenarios" / "flight_helix.yaml").read_text())
    d["sensors"] = {"feed": "raw"}
    with pytest.raises(ConfigError, match="^f.yaml: noise: applies to the state feed only"):
        parse_scenario(d, "f.yaml")
    d = _fleet_flight_without_noise()
    d["sensors"] = {"feed": "sideways"}
    with pytest.raises(ConfigError, match="^f.yaml: sensors.feed: expected 'state' or 'raw'"):
        parse_scenario(d, "f.yaml")

