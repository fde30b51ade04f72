"""fleet/state_feed.py: a raw-feed scenario flown on the state feed differs from it in the feed
and the noise only, and the noise is flight_helix.yaml's."""
from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

from contracts.scenario import load_scenario
from fleet.state_feed import load_on_state_feed

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "missions" / "scenarios"


def test_the_state_feed_of_fleet_flight_changes_the_feed_and_the_noise_only(tmp_path):
    raw = load_scenario(SCENARIOS / "fleet_flight.yaml")
    state = load_on_state_feed(SCENARIOS / "fleet_flight.yaml")
    assert raw.fleet.sensors.raw and not raw.fleet.noise.enabled
    assert not state.fleet.sensors.raw and state.fleet.noise.enabled
    assert state.fleet.noise == load_scenario(SCENARIOS / "flight_helix.yaml").fleet.noise
    same = dataclasses.replace(state, fleet=dataclasses.replace(state.fleet, sensors=raw.fleet.sensors,
                                                                noise=raw.fleet.noise))
    assert same == raw
    out = tmp_path / "elsewhere" / "s.yaml"
    out.parent.mkdir()
    r = subprocess.run([sys.executable, "-m", "fleet.state_feed", str(SCENARIOS / "fleet_flight.yaml"), str(out)],
                       cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    written = load_scenario(out)
    assert written.fleet == state.fleet and written.mission_path == state.mission_path
