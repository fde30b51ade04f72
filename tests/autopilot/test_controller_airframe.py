"""The autopilot's vehicle model comes from the airframe file it reads itself
(``controller.airframe``), not from the simulator: by default the plant's airframe, and set
apart it changes the controller's mixer while the plant keeps its own truth."""
from pathlib import Path

import numpy as np
import pytest
import yaml

from autopilot.vehicle_setup import build_vehicle
from contracts.config_error import ConfigError
from contracts.mission_file import load_mission
from contracts.scenario import parse_scenario
from simulator.plant_factory import make_fleet_plant

REPO = Path(__file__).resolve().parents[2]
AIRFRAME = REPO / "contracts" / "airframes" / "hexa_2kg.yaml"


def _scenario(tmp_path: Path, controller_airframe: str | None):
    d = yaml.safe_load((REPO / "missions" / "scenarios" / "fleet_flight.yaml").read_text())
    d["mission"] = str(REPO / "missions" / "scenarios" / d["mission"])
    d.pop("flight", None)
    if controller_airframe is not None:
        d.setdefault("controller", {})["airframe"] = controller_airframe
    path = tmp_path / "scenario.yaml"
    path.write_text(yaml.safe_dump(d))
    return parse_scenario(d, str(path))


def _max_thrust_n(airframe_yaml: dict) -> float:
    """Six rotors at full speed: 6 b Ω_max² (docs/controller.md §10.1), from the file itself."""
    return 6 * airframe_yaml["lift_constant_n_per_radps2"] * airframe_yaml["rotor_speed_max_radps"] ** 2


def test_controller_model_defaults_to_the_plant_airframe(tmp_path):
    sc = _scenario(tmp_path, None)
    assert sc.controller.airframe == sc.fleet.plant.airframe
    cfg = build_vehicle(sc, load_mission(sc.mission_path), 0)
    truth = yaml.safe_load(AIRFRAME.read_text())
    assert cfg.mixer.thrust_max_n == pytest.approx(_max_thrust_n(truth), rel=1e-12)


def test_a_mismatched_controller_airframe_changes_the_mixer_not_the_plant(tmp_path):
    model = yaml.safe_load(AIRFRAME.read_text())
    model["lift_constant_n_per_radps2"] *= 1.2           # the autopilot believes stronger rotors
    (tmp_path / "believed.yaml").write_text(yaml.safe_dump(model))
    sc = _scenario(tmp_path, "believed.yaml")            # relative to the scenario file
    assert sc.controller.airframe == str((tmp_path / "believed.yaml").resolve())
    cfg = build_vehicle(sc, load_mission(sc.mission_path), 1)
    assert cfg.mixer.thrust_max_n == pytest.approx(_max_thrust_n(model), rel=1e-12)
    truth = yaml.safe_load(AIRFRAME.read_text())
    plant = make_fleet_plant(sc.fleet, np.random.default_rng(0))[0]
    assert plant.airframe.lift_constant_n_per_radps2 == truth["lift_constant_n_per_radps2"]


def test_a_bad_controller_airframe_is_one_line(tmp_path):
    with pytest.raises(ConfigError, match="controller.airframe"):
        _scenario(tmp_path, 42)
    sc = _scenario(tmp_path, "no_such_frame")
    with pytest.raises(ConfigError, match="unknown built-in airframe"):
        build_vehicle(sc, load_mission(sc.mission_path), 0)
