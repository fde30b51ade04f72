"""Envelopes that tighten without a cliff (docs/envelope_mechanism.md).

In process, missions/scenarios/flight_helix.yaml (4 rigid hexa_2kg in cascade, flight preset). Envelopes
are re-derived here from the paper's formulas (docs/controller.md §14.1) scaled about the reference
(bound' = y_d + s (bound - y_d)) or as constant margins, and checked on the plant's true
positions at every 1 ms sample.
"""
import dataclasses
from pathlib import Path

import numpy as np
import pytest
import yaml

from contracts.mission_file import load_mission
from contracts.scenario import NoiseConfig, WindConfig, load_scenario
from fleet.envelope_scale import scale_envelope
from fleet.in_process import run_strategy

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "missions" / "scenarios" / "flight_helix.yaml"
PAPER_PRESET_ISSUE15 = {"POS_R1_X": 0.1, "POS_R1_Y": 0.1, "POS_R1_Z": 0.1, "POS_XI_BOUND": 0}


def _scenario(calm: bool, seed: int = 1):
    sc = load_scenario(SCENARIO)
    fleet = dataclasses.replace(sc.fleet, seed=seed)
    if calm:
        fleet = dataclasses.replace(fleet, wind=WindConfig(), noise=NoiseConfig())
    return dataclasses.replace(sc, fleet=fleet)


def _errors(hist, offsets):
    """(T, N, 3) position minus the helix reference (x = 0.5 sin t, y = 0.5 cos t, z = 0.5 t)."""
    t = hist.t_s[:, None]
    ref = np.stack([0.5 * np.sin(t), 0.5 * np.cos(t), 0.5 * t], axis=-1) + np.asarray(offsets)[None]
    return hist.pos_w_m - ref


def _inside_scaled_paper(hist, offsets, scale: float) -> np.ndarray:
    """(T, N) bool: inside the paper's envelope with every margin scaled by ``scale``."""
    t = hist.t_s[:, None]
    s1 = _errors(hist, offsets)
    ka = (0.1 * np.sin(t) + 0.5, 0.1 * np.cos(t) + 0.5, 0.8 + 0.0 * t)   # y_d - lower bound
    kb = (0.6 + 0.1 * np.cos(t) - 0.5 * np.sin(t), 0.6 + 0.1 * np.sin(t) - 0.5 * np.cos(t), 0.8 + 0.0 * t)
    ok = np.ones(s1.shape[:2], dtype=bool)
    for n in range(3):
        ok &= (-scale * ka[n] < s1[..., n]) & (s1[..., n] < scale * kb[n])
    return ok


def _fly(sc, mission, duration_s: float, overrides=None):
    report, hist = run_strategy(sc, mission, "relative", duration_s, extra_overrides=overrides)
    return report, hist


def test_the_step1_relay_is_what_throws_a_tight_envelope():
    """0.75x the paper's margins, no wind, no noise: with the paper's step-1 adaptation (r1 0.1)
    the fleet leaves the envelope within 3 s (Θ̂1's relay, docs/envelope_mechanism.md); with
    r1 = 0 and nothing else changed (the barrier gain unbounded as in the paper) it holds."""
    sc = _scenario(calm=True)
    mission = scale_envelope(load_mission(sc.mission_path), 0.75)
    _, hist = _fly(sc, mission, 3.0, PAPER_PRESET_ISSUE15)
    assert not _inside_scaled_paper(hist, mission.offsets_m, 0.75).all()
    _, hist = _fly(sc, mission, 6.0, {**PAPER_PRESET_ISSUE15, "POS_R1_X": 0.0, "POS_R1_Y": 0.0, "POS_R1_Z": 0.0})
    assert _inside_scaled_paper(hist, mission.offsets_m, 0.75).all()


def _constant_margin_mission(tmp_path: Path, k_m: float):
    data = yaml.safe_load((ROOT / "missions" / "plans" / "flight_helix_mission.yaml").read_text())
    for axis, phase in (("x", 0.0), ("y", np.pi / 2)):
        sine = [{"amplitude_m": 0.5, "angular_rate_rps": 1.0, "phase_rad": float(phase)}]
        data["envelope"][axis] = {"lower": {"constant_m": -k_m, "sines": sine},
                                  "upper": {"constant_m": k_m, "sines": sine}}
    path = tmp_path / "constant.yaml"
    path.write_text(yaml.safe_dump(data))
    return load_mission(path)


def test_the_bounded_barrier_gain_holds_a_constant_margin_the_paper_law_cannot(tmp_path):
    """A constant 0.12 m x/y margin freezes ξ at 1/k² = 69 on the reference: total stiffness
    (c2 + ½)(c1 + c̄) + ξ = 77 above the loop's K_crit ≈ 50, so the unbounded law (r1 = 0 already)
    oscillates out of the envelope; bounded (POS_XI_BOUND 1, the flight preset) it holds."""
    sc = _scenario(calm=True)
    mission = _constant_margin_mission(tmp_path, 0.12)
    _, hist = _fly(sc, mission, 3.0, {"POS_XI_BOUND": 0})
    err = np.abs(_errors(hist, mission.offsets_m)[..., :2])
    assert (err >= 0.12).any()
    _, hist = _fly(sc, mission, 6.0)
    err = np.abs(_errors(hist, mission.offsets_m)[..., :2])
    late = hist.t_s > 0.5  # the start at rest on a moving reference (0.5 m/s) is a transient
    assert err[late].max() < 0.12                      # inside the margin after the start
    assert err[hist.t_s > 2.0].max() < 0.12 / 2        # and settled well inside it


@pytest.mark.parametrize("seed", [2])
def test_the_flight_preset_holds_half_the_paper_margins_with_wind_and_noise(seed):
    """Half the paper's margins (x/y down to 45 mm), the scenario's wind, gusts and noise,
    30 s: no divergence and no violation at any 1 ms sample on any vehicle."""
    sc = _scenario(calm=False, seed=seed)
    assert sc.fleet.noise.enabled and sc.fleet.wind.gust_std_mps > 0.0
    mission = scale_envelope(load_mission(sc.mission_path), 0.5)
    report, hist = _fly(sc, mission, 30.0)
    assert report["diverged_at_s"] is None
    inside = _inside_scaled_paper(hist, mission.offsets_m, 0.5)
    assert inside.all(), f"first violation at t = {hist.t_s[np.argmin(inside.all(axis=1))]:.3f} s"


def test_a_vehicle_started_outside_its_envelope_returns_and_stays_inside(tmp_path):
    """No runaway outside the envelope: spawned 1 m off its helix start on x (a 0.2 m constant
    margin, so 0.8 m outside), at rest, no wind. With the flight preset (bounded barrier gain and
    its spring cap) every vehicle is back inside within 1 s, never further out than where it
    started, and inside for good after 2 s. With the paper's barrier (POS_XI_BOUND 0) the guard's
    clamped ξ saturates the tilt and the vehicles swing out to metres."""
    sc = _scenario(calm=True)
    fleet = dataclasses.replace(sc.fleet, spawns=tuple(
        dataclasses.replace(s, position_m=(s.position_m[0] + 1.0, s.position_m[1], s.position_m[2]))
        for s in sc.fleet.spawns))
    sc = dataclasses.replace(sc, fleet=fleet)
    mission = _constant_margin_mission(tmp_path, 0.2)
    report, hist = _fly(sc, mission, 5.0)
    ex = np.abs(_errors(hist, mission.offsets_m)[..., 0])
    assert report["diverged_at_s"] is None
    assert ex[0].min() > 0.99 and ex.max() <= ex[0].max() + 1e-9
    back = np.argmax(ex < 0.2, axis=0) * sc.fleet.dt_s
    assert (back < 1.0).all(), back
    assert (ex[hist.t_s > 2.0] < 0.2).all()
    _, hist = _fly(sc, mission, 5.0, {"POS_XI_BOUND": 0})
    assert np.abs(_errors(hist, mission.offsets_m)[..., 0]).max() > 1.5
