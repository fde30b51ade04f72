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


def main(argv: list[str] | None = None) -> int:
    """``python -m fleet.state_feed SCENARIO OUT``: write SCENARIO on the state feed with the flight
    noise to OUT (its mission path made absolute, so OUT may live anywhere)."""
    import argparse
    import sys

    import yaml

    from contracts.config_error import ConfigError

    ap = argparse.ArgumentParser(description=main.__doc__.split(":")[1].strip())
    ap.add_argument("scenario", type=Path)
    ap.add_argument("out", type=Path)
    args = ap.parse_args(argv)
    try:
        data = state_feed(load_yaml_mapping(args.scenario))
        data["mission"] = str((args.scenario.parent / data["mission"]).resolve())
        parse_scenario(copy.deepcopy(data), str(args.out))
    except (ConfigError, KeyError, TypeError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    args.out.write_text(yaml.safe_dump(data, sort_keys=False))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
