"""A scenario flown on the state feed, spelled out: ``sensors: {feed: state}`` and the flight noise
(the ``noise:`` section of missions/scenarios/flight_helix.yaml: RTK/EKF-class position and velocity,
AHRS, gyro, white per sample on the state sent to the controllers).

The flying scenarios (missions/scenarios/fleet_flight.yaml, fleet16_flight.yaml) fly on raw sensors;
a study, bench or test whose claim is the controller's on the state it is sent (the paper's figures,
a noise level, truth-level telemetry, a committed study computed on the state feed) starts from one
of them and flies it on the state feed with this.
"""
from __future__ import annotations

import copy
from pathlib import Path

from contracts.config_values import load_yaml_mapping
from contracts.scenario import Scenario, parse_scenario

FLIGHT_HELIX = Path(__file__).resolve().parents[1] / "missions" / "scenarios" / "flight_helix.yaml"


def flight_noise() -> dict:
    """The flight noise: flight_helix.yaml's ``noise:`` section."""
    return copy.deepcopy(load_yaml_mapping(FLIGHT_HELIX)["noise"])


def state_feed(data: dict) -> dict:
    """``data`` (a scenario mapping, changed in place and returned) on the state feed with the flight noise."""
    data["sensors"] = {"feed": "state"}
    data["noise"] = flight_noise()
    return data


def load_on_state_feed(path: str | Path) -> Scenario:
    """The scenario file at ``path`` flown on the state feed with the flight noise."""
    return parse_scenario(state_feed(load_yaml_mapping(Path(path))), str(path))
