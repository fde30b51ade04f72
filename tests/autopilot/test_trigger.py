"""Event-triggered actuator update (docs/controller.md §6, §7) and the neighbour-broadcast trigger."""
import numpy as np
import pytest

from autopilot.control.broadcast_trigger import BroadcastTriggerParams, broadcast_due
from autopilot.control.trigger import TriggerParams, TriggerState, threshold, trigger_step, trigger_tick
from contracts.config_error import ConfigError

LAM, MU = 0.8, 0.05


def independent_threshold(strategy, held):
    """Table 1 / docs/controller.md §6 with the §6.2 defaults m_fix = μ, D = 1, m_sw = λD + μ."""
    if strategy == "fixed":
        return MU
    if strategy == "relative" or abs(held) < 1.0:
        return LAM * abs(held) + MU
    return LAM * 1.0 + MU


def test_defaults_and_hand_thresholds():
    p = TriggerParams("switching", LAM, MU)
    assert p.m_fix == MU and p.switch_level == 1.0 and p.m_sw == pytest.approx(0.85)
    assert threshold(TriggerParams("relative", LAM, MU), -2.0) == pytest.approx(1.65)
    assert threshold(p, 2.0) == pytest.approx(0.85)
    assert threshold(p, 0.5) == pytest.approx(0.45)
    assert threshold(TriggerParams("fixed", LAM, MU), 7.0) == pytest.approx(0.05)


def test_first_sample_fires_and_boundary_is_inclusive():
    p = TriggerParams("relative", LAM, MU)
    assert trigger_step(p, 123.0, 0.2, True) == (0.2, True)
    # binary-exact values: λ = 0.75, μ = 0.125, held 1 → threshold 0.875; |e| = 0.875 fires
    # (docs/controller.md §6.1 writes ≥: the boundary of the open set in eq. 13), 0.874 holds
    q = TriggerParams("relative", 0.75, 0.125)
    assert trigger_step(q, 1.0, 1.875, False) == (1.875, True)
    assert trigger_step(q, 1.0, 1.874, False) == (1.0, False)
    assert trigger_step(q, 1.0, 0.125, False) == (0.125, True)
    assert trigger_step(q, -1.0, -0.126, False) == (-1.0, False)


@pytest.mark.parametrize("strategy", ["fixed", "switching", "relative"])
def test_invariant_between_events_along_a_random_walk(strategy):
    rng = np.random.default_rng(42)
    p = TriggerParams(strategy, LAM, MU)
    omega = np.cumsum(rng.normal(0.0, 0.05, size=20000)) + 3.0 * np.sin(np.arange(20000) * 1e-3)
    state = TriggerState()
    prev_held = None
    fires = 0
    for k, w in enumerate(omega):
        held, fired, state = trigger_tick(p, state, float(w))
        fires += fired
        if k == 0:
            assert fired and held == w
        elif fired:
            assert held == w
            assert abs(w - prev_held) >= independent_threshold(strategy, prev_held)
        else:
            assert held == prev_held
            assert abs(w - held) < independent_threshold(strategy, held)
            if strategy == "relative":   # eq. (14): ϑ = (ω − k2 μ)/(1 + k1 λ), |k1|, |k2| ≤ 1
                assert abs(w - held) <= LAM * abs(held) + MU
        prev_held = held
    assert state.events == fires
    assert 1 < fires < omega.size


def test_strategy_ordering_of_event_counts():
    # thresholds are ordered pointwise: fixed ≤ switching ≤ relative → fewer events (docs/controller.md §6, Table 1)
    rng = np.random.default_rng(5)
    omega = 5.0 * np.sin(np.arange(30000) * 1e-3) + np.cumsum(rng.normal(0.0, 0.01, size=30000))
    counts = {}
    for s in ("fixed", "switching", "relative"):
        p, state = TriggerParams(s, LAM, MU), TriggerState()
        for w in omega:
            _, _, state = trigger_tick(p, state, float(w))
        counts[s] = state.events
    assert counts["fixed"] > counts["switching"] > counts["relative"] > 1


def test_parameter_validation():
    with pytest.raises(ConfigError, match="strategy"):
        TriggerParams("periodic", LAM, MU)
    with pytest.raises(ConfigError, match="lam"):
        TriggerParams("relative", 1.0, MU)
    with pytest.raises(ConfigError, match="mu"):
        TriggerParams("relative", LAM, 0.0)


def test_broadcast_every_tick_and_first():
    p = BroadcastTriggerParams("every_tick")
    assert broadcast_due(p, (0.1, 0.2, 0.3), (0.1, 0.2, 0.3), 0)
    assert broadcast_due(BroadcastTriggerParams("relative"), None, (0.0, 0.0, 0.0), 0)


def test_broadcast_relative_by_hand():
    p = BroadcastTriggerParams("relative", lam=0.5, mu=0.01)
    sent = (0.3, 0.4, 0.0)                     # ‖sent‖ = 0.5 → threshold 0.26
    assert not broadcast_due(p, sent, (0.3, 0.4, 0.25), 5)    # ‖Δ‖ = 0.25
    assert broadcast_due(p, sent, (0.3, 0.4, 0.26), 5)        # ‖Δ‖ = 0.26
    assert broadcast_due(p, sent, (0.3 - 0.156, 0.4 - 0.208, 0.0), 5)   # ‖Δ‖ = 0.26 along −sent
    keep = BroadcastTriggerParams("relative", lam=0.5, mu=0.01, max_silence_ticks=100)
    assert not broadcast_due(keep, sent, sent, 99)
    assert broadcast_due(keep, sent, sent, 100)
    with pytest.raises(ValueError):
        broadcast_due(p, sent, (0.0, 0.0), 1)
    with pytest.raises(ConfigError):
        BroadcastTriggerParams("sometimes")
