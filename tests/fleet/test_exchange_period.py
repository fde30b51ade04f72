"""The lockstep exchange period (scenario ``exchange_dt_s``): the controllers run once per K
physics steps and the plant integrates K steps with the command held.

Independent check: a vehicle whose loops all run every K steps computes nothing between two
of its samples, so when it depends on nothing sampled between them (no neighbours, no noise)
a run exchanging every K steps must equal, bit for bit at every physics step, the run that
exchanges every step. Neighbours and noise are what K changes (the SITL equivalence test
checks that SITL and in-process agree on those)."""
from pathlib import Path

import numpy as np
import pytest
import yaml

from contracts.config_error import ConfigError
from contracts.mission_file import load_mission
from contracts.scenario import load_scenario, parse_scenario
from fleet.in_process import run_strategy

MISSIONS = Path(__file__).resolve().parents[2] / "missions"


def _scenario(tmp_path: Path, name: str, exchange_dt_s: float, rates: int, noise: dict | None = None):
    d = yaml.safe_load((MISSIONS / "scenarios" / name).read_text())
    d["mission"] = str(MISSIONS / "scenarios" / d["mission"])
    n = len(d["vehicles"])
    d["graph"] = {"leader_gains": [1.0] * n, "adjacency": [[0.0] * n for _ in range(n)]}  # no neighbours
    d["exchange_dt_s"] = exchange_dt_s
    ctl = d.setdefault("controller", {})
    ctl["overrides"] = {**ctl.get("overrides", {}), "RATE_INNER_DIV": rates, "RATE_OUTER_DIV": 10 * rates}
    d.pop("noise", None)
    if noise:
        d["noise"] = noise
    path = tmp_path / f"{name}-{exchange_dt_s}.yaml"
    path.write_text(yaml.safe_dump(d))
    return load_scenario(path)


@pytest.mark.parametrize("name, k", [("paper_scenario.yaml", 2), ("flight_helix.yaml", 2), ("paper_scenario.yaml", 4)])
def test_exchanging_every_k_steps_equals_every_step_when_nothing_is_sampled_between(tmp_path, name, k):
    every = _scenario(tmp_path, name, 0.001, k)
    per_k = _scenario(tmp_path, name, 0.001 * k, k)
    assert (every.fleet.exchange_steps, per_k.fleet.exchange_steps) == (1, k)
    mission = load_mission(every.mission_path)
    r1, h1 = run_strategy(every, mission, "relative", 3.0)
    rk, hk = run_strategy(per_k, mission, "relative", 3.0)
    assert r1["diverged_at_s"] is None and rk["diverged_at_s"] is None
    assert h1.n_ticks == hk.n_ticks == 3000                      # the truth at every 1 ms step
    np.testing.assert_array_equal(hk.pos_w_m, h1.pos_w_m)
    np.testing.assert_array_equal(hk.euler_rad, h1.euler_rad)
    np.testing.assert_array_equal(hk.actuators, h1.actuators)
    np.testing.assert_array_equal(hk.held_cmd, h1.held_cmd)
    np.testing.assert_array_equal(hk.events, h1.events)
    for j in range(1, k):                                      # events only at exchanges
        assert not hk.events[j::k].any()
    assert hk.events.sum() > 0
    # the actuators change only at exchanges: held over each exchange's K steps
    a = hk.actuators.reshape(-1, k, *hk.actuators.shape[1:])
    assert (a == a[:, :1]).all()


def test_noise_is_drawn_once_per_exchange(tmp_path):
    """With noise, K changes the run (one draw per exchange instead of per step), and the
    controllers then see one draw per exchange: the runs differ, and both hold."""
    noise = yaml.safe_load((MISSIONS / "scenarios" / "paper_scenario_noise.yaml").read_text())["noise"]
    runs = []
    for dt_x in (0.001, 0.002):
        s = _scenario(tmp_path, "paper_scenario.yaml", dt_x, 2, noise=noise)
        assert s.fleet.noise.enabled
        runs.append(run_strategy(s, load_mission(s.mission_path), "relative", 2.0))
    (r1, h1), (r2, h2) = runs
    assert not np.array_equal(h1.euler_rad, h2.euler_rad)  # the noise is on the angles and rates
    assert r1["diverged_at_s"] is None and r2["diverged_at_s"] is None


@pytest.mark.parametrize("value, message", [
    (0.0015, "not a whole multiple of dt_s"), (0.0, "must be > 0"), (0.5, "max 0.1 s"), ("x", "exchange_dt_s")])
def test_a_bad_exchange_period_is_one_line(value, message):
    d = yaml.safe_load((MISSIONS / "scenarios" / "paper_scenario.yaml").read_text())
    d["exchange_dt_s"] = value
    with pytest.raises(ConfigError, match=message):
        parse_scenario(d, str(MISSIONS / "scenarios" / "paper_scenario.yaml"))


def test_loops_that_are_not_multiples_of_the_exchange_are_refused(tmp_path):
    from autopilot.vehicle_setup import build_vehicle
    s = _scenario(tmp_path, "paper_scenario.yaml", 0.002, 1)   # loops every step, exchange every 2
    with pytest.raises(ConfigError, match="RATE_INNER_DIV 1, RATE_OUTER_DIV 10.*whole multiple"):
        build_vehicle(s, load_mission(s.mission_path), 0)
