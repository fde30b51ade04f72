"""FleetSimulation.step_exchange: K physics steps in one call are K calls of step, bit for bit."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from contracts.scenario import load_scenario
from simulator.plant_factory import FleetSimulation

ROOT = Path(__file__).resolve().parents[2]
FIELDS = ("pos_w_m", "vel_w_mps", "euler_rad", "quat_wb", "omega_b_rps", "euler_rate_rps", "on_ground")


def _fleet(name: str, exchange_steps: int):
    return dataclasses.replace(load_scenario(ROOT / "missions" / "scenarios" / name).fleet,
                               exchange_steps=exchange_steps)


def _same(a, b) -> bool:
    return a.time_us == b.time_us and all(np.array_equal(getattr(a, f), getattr(b, f)) for f in FIELDS)


def _commands(r: np.random.Generator, x: int, n: int, rigid: bool) -> np.ndarray:
    if not rigid:
        return r.uniform(-1.0, 1.0, (n, 6))
    # take-offs and touch-downs, with commands outside [0, 1] now and then (clipped)
    act = 0.75 + 0.3 * np.sin(x / 40.0) + r.uniform(-0.05, 0.05, (n, 6))
    return act + r.uniform(-2.0, 2.0, (n, 6)) if x % 7 == 0 else act


@pytest.mark.parametrize("name", ["fleet_flight.yaml", "paper_scenario.yaml"])
def test_step_exchange_is_k_steps_bit_for_bit(name):
    fleet = _fleet(name, 3)  # wind gusts, noise, and (rigid) the battery
    n, rigid = fleet.n_vehicles, fleet.plant.kind == "rigid"
    per_step, exchange = (FleetSimulation(fleet, np.random.default_rng(7)) for _ in range(2))
    r = np.random.default_rng(0)
    for x in range(400):
        act = _commands(r, x, n, rigid)
        armed = None if x % 3 else r.uniform(size=n) > 0.3
        expected = []
        for j in range(3):
            if j:
                expected.append(per_step.true_state())
            per_step.step(act, armed)
        seen = []
        taken = exchange.step_exchange(act, armed, 3, stop=(lambda j, t: seen.append(t) or False) if x % 2 else None)
        assert taken == 3
        if x % 2:
            assert len(seen) == 2 and all(_same(a, b) for a, b in zip(expected, seen))
    assert _same(per_step.true_state(), exchange.true_state())
    assert np.array_equal(per_step.wind.gust_w_mps, exchange.wind.gust_w_mps)
    assert per_step.wind._rng.bit_generator.state == exchange.wind._rng.bit_generator.state
    if rigid:
        assert per_step.true_state().pos_w_m[:, 2].max() > 0.1  # it flew
        for prop in ("soc", "energy_j", "current_a", "voltage_v", "min_voltage_v", "power_limited_steps"):
            assert np.array_equal(getattr(per_step.battery, prop), getattr(exchange.battery, prop))


def test_a_stop_leaves_the_fleet_before_that_step():
    fleet = _fleet("fleet_flight.yaml", 4)
    act = np.full((fleet.n_vehicles, 6), 0.8)
    per_step, exchange = (FleetSimulation(fleet, np.random.default_rng(3)) for _ in range(2))
    for _ in range(30):
        per_step.step_exchange(act, None, 4)
        exchange.step_exchange(act, None, 4)
    per_step.step(act)
    per_step.step(act)
    assert exchange.step_exchange(act, None, 4, stop=lambda j, truth: j == 2) == 2
    assert _same(per_step.true_state(), exchange.true_state())
    assert np.array_equal(per_step.wind.gust_w_mps, exchange.wind.gust_w_mps)
    assert np.array_equal(per_step.battery.energy_j, exchange.battery.energy_j)


def test_non_finite_or_misshaped_commands_are_refused():
    fleet = _fleet("fleet_flight.yaml", 2)
    sim = FleetSimulation(fleet, np.random.default_rng(0))
    before = sim.true_state()
    act = np.full((fleet.n_vehicles, 6), 0.5)
    act[1, 2] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        sim.step_exchange(act, None, 2)
    with pytest.raises(ValueError, match="shape"):
        sim.step_exchange(np.zeros((fleet.n_vehicles, 5)), None, 2)
    assert _same(before, sim.true_state())
