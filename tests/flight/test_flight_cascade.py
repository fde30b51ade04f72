"""Flight mode: the cascade on the rigid hexa_2kg with wind and noise.

Envelopes are re-derived here from the paper's formulas (docs/controller.md §14.1) plus each
vehicle's offset, and checked on the plant's true positions at every 1 ms sample; the
actuator limits are re-derived from the airframe's rotor table with numpy. Actuator events are
recounted from the held commands (an event is the only thing that changes ϑ, docs/controller.md §6.1).
"""
import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from autopilot.params.vehicle_params import load_params
from contracts.mission_file import load_mission
from contracts.scenario import load_scenario
from fleet.in_process import run_strategy

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "missions" / "scenarios" / "flight_helix.yaml"
PAPER_EULER = ((0.1, 0.2, 0.2), (0.2, 0.1, 0.2), (0.3, 0.4, 0.1), (0.5, 0.1, 0.5))  # docs/controller.md §13.3
DURATION_S = 30.0  # the acceptance duration (events over the first 8 s alone reach 10.3 % with the start-up)
EVENT_TARGET = 0.10   # events <= 10 % of the 1 ms samples per channel (docs/flight_tuning.md "Events: which denominator")


def _fly(seed: int, eulers=None, duration_s: float = DURATION_S):
    sc = load_scenario(SCENARIO)
    fleet = dataclasses.replace(sc.fleet, seed=seed)
    if eulers is not None:
        fleet = dataclasses.replace(fleet, spawns=tuple(dataclasses.replace(s, euler_rad=e)
                                                        for s, e in zip(fleet.spawns, eulers)))
    sc = dataclasses.replace(sc, fleet=fleet)
    mission = load_mission(sc.mission_path)
    report, hist = run_strategy(sc, mission, "relative", duration_s)
    return sc, mission, report, hist


def _paper_envelope_holds(hist, offsets) -> np.ndarray:
    """(T, N) bool: inside the open envelope of §14.1 (about each offset) on all three axes."""
    t = hist.t_s[:, None]
    off = np.asarray(offsets)[None, :, :]
    x, y, z = (hist.pos_w_m[:, :, n] - off[:, :, n] for n in range(3))
    return ((0.4 * np.sin(t) - 0.5 < x) & (x < 0.6 + 0.1 * np.cos(t))
            & (0.4 * np.cos(t) - 0.5 < y) & (y < 0.6 + 0.1 * np.sin(t))
            & (0.5 * t - 0.8 < z) & (z < 0.5 * t + 0.8))


# seeds 2 and 6 diverge at 6.7 s and 4.7 s with strong coupling (b = 1/3/3/3, a = 1): the 30 s
# flights fail if the coupling regresses (docs/flight_tuning.md "Consensus weights")
@pytest.mark.parametrize("seed", [2, 6])
def test_cascade_flight_holds_the_paper_envelope_with_wind_and_noise(seed):
    sc, mission, report, hist = _fly(seed)
    assert sc.fleet.noise.enabled and sc.fleet.wind.gust_std_mps > 0.0  # the disturbances are on
    assert report["diverged_at_s"] is None
    assert hist.n_ticks == int(DURATION_S / sc.fleet.dt_s)
    inside = _paper_envelope_holds(hist, mission.offsets_m)
    assert inside.all(), f"first violation at t = {hist.t_s[np.argmin(inside.all(axis=1))]:.3f} s"
    for v in report["vehicles"]:
        assert v["envelope_violations"] == {"x": 0, "y": 0, "z": 0}
    # it really flies the helix: after the start-up, the horizontal distance from each offset
    # is the helix radius 0.5 m, and the climb follows z = 0.5 t
    late = hist.t_s > 3.0
    for i, off in enumerate(mission.offsets_m):
        r = np.hypot(hist.pos_w_m[late, i, 0] - off[0], hist.pos_w_m[late, i, 1] - off[1])
        assert abs(r.mean() - 0.5) < 0.03, (i, r.mean())
        dz = hist.pos_w_m[late, i, 2] - off[2] - 0.5 * hist.t_s[late]
        assert np.abs(dz).max() < 0.3, (i, np.abs(dz).max())
        # the other vehicles' helices are 2.5 m away: no two vehicles come within 1.5 m
        for j in range(i + 1, len(mission.offsets_m)):
            d = np.linalg.norm(hist.pos_w_m[:, i] - hist.pos_w_m[:, j], axis=1)
            assert d.min() > 1.5
    _check_events(report, hist, load_params("flight", 0).rates.inner_divisor)


def _check_events(report, hist, inner_div: int) -> None:
    """Events recounted from the held commands ϑ: the first sample, then every tick where ϑ
    changes; only on attitude-loop ticks; <= EVENT_TARGET of the 1 ms ticks per channel."""
    held = hist.held_cmd
    changed = np.zeros(held.shape, dtype=bool)
    changed[0] = True
    changed[1:] = held[1:] != held[:-1]
    np.testing.assert_array_equal(changed, hist.events)
    ticks = np.nonzero(changed.any(axis=(1, 2)))[0]
    assert (ticks % inner_div == 0).all()           # the trigger is only checked on inner-loop samples
    frac = changed.sum(axis=0) / hist.n_ticks        # (N, 3) events / 1 ms tick
    for i, v in enumerate(report["vehicles"]):
        assert list(v["events"].values()) == changed[:, i].sum(axis=0).tolist()
        assert v["samples"] == hist.n_ticks
    assert frac.max() <= EVENT_TARGET, frac
    # <= 10 % of the attitude-loop samples too (the trigger is checked only there)
    assert (frac * inner_div).max() <= EVENT_TARGET, frac * inner_div
    assert frac.min() > 0.002                        # it still updates (not a frozen command)


def test_paper_initial_attitude_errors_are_recovered():
    sc, mission, report, hist = _fly(1, eulers=PAPER_EULER)
    np.testing.assert_allclose(hist.euler_rad[0], np.array(PAPER_EULER), atol=1e-6)  # spawned tilted
    assert report["diverged_at_s"] is None
    err = hist.euler_rad - hist.att_ref_rad
    err[..., 2] = (err[..., 2] + math.pi) % (2 * math.pi) - math.pi
    late = hist.t_s > 3.0
    # roll/pitch back on their references: spawned 0.1-0.5 rad off, after 3 s the RMS error is that of
    # a level start (0.03-0.05 rad, mostly the 50 Hz reference's noise steps, which also give single
    # samples of ~0.2 rad in a level start; measured)
    assert np.sqrt((err[late, :, :2] ** 2).mean(axis=0)).max() < 0.06
    assert np.abs(err[late, :, :2]).max() < 0.3
    # the tilted start does not leave the envelope at all
    inside = _paper_envelope_holds(hist, mission.offsets_m)
    assert inside.all(), f"first violation at t = {hist.t_s[np.argmin(inside.all(axis=1))]:.3f} s"
    _check_events(report, hist, load_params("flight", 0).rates.inner_divisor)


def test_flight_preset_matches_the_airframe_limits():
    """VEH_* equal hexa_2kg's mass and inertia; u_N per channel <= the torque the rotors can
    add about hover (docs/controller.md §10.3), re-derived from the rotor table."""
    af = yaml.safe_load((ROOT / "contracts" / "airframes" / "hexa_2kg.yaml").read_text())
    m, J = af["mass_kg"], af["inertia_kgm2"]
    b, ups = af["lift_constant_n_per_radps2"], af["drag_torque_constant_nm_per_radps2"]
    beta = np.radians([r["azimuth_deg"] for r in af["rotors"]])
    arm = np.array([r["arm_m"] for r in af["rotors"]])
    w_hover = m * 9.81 / (6 * b)
    dw = min(w_hover - af["rotor_speed_min_radps"] ** 2, af["rotor_speed_max_radps"] ** 2 - w_hover)
    # +-dw per rotor with zero net change of thrust (3 up, 3 down on each axis of this hexa)
    max_torque = (b * dw * np.abs(arm * np.sin(beta)).sum(), b * dw * np.abs(arm * np.cos(beta)).sum(), ups * dw * 6)
    for i in range(4):
        p = load_params("flight", i)
        assert p.vehicle.mass_kg == m and p.vehicle.inertia_kgm2 == tuple(J)
        for q in range(3):
            assert p.attitude[q].u_n <= max_torque[q] / J[q], (q, p.attitude[q].u_n, max_torque[q] / J[q])
        assert p.limits.thrust_max_n < 6 * b * af["rotor_speed_max_radps"] ** 2  # headroom for torque
        assert 0.0 < p.limits.tilt_max_rad < 1.0
