"""A whole flight in process (missions/scenarios/flight_full.yaml): four rigid hexa_2kg vehicles resting on
the ground take off, fly one helix revolution, land and disarm.

Truths: the paper's envelope re-derived here from its formulas (docs/controller.md §14.1) about each
offset, on the plant's true positions, over the helix (0 <= t < D); the transit envelope (0.5 m
about the reference) outside it; the ground plane z = 0 of the rigid plant.
"""
from pathlib import Path

import numpy as np
import pytest

from contracts.mission_file import load_mission
from contracts.scenario import load_scenario
from fleet.in_process import run_strategy

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "missions" / "scenarios" / "flight_full.yaml"


@pytest.fixture(scope="module")
def flown():
    sc = load_scenario(SCENARIO)
    mission = load_mission(sc.mission_path)
    report, hist = run_strategy(sc, mission, "relative", None)   # None: the whole flight
    return sc, mission, report, hist


def test_starts_resting_on_the_ground_and_t0_is_the_helix_start(flown):
    sc, mission, report, h = flown
    assert sc.fleet.noise.enabled and sc.fleet.wind.gust_std_mps > 0.0
    np.testing.assert_array_equal(h.pos_w_m[0, :, 2], 0.0)
    assert h.t_s[0] < -5.0                         # the take-off runs at negative mission time
    k0 = int(np.argmin(np.abs(h.t_s)))
    assert abs(h.t_s[k0]) < 1e-3
    off = np.asarray(mission.offsets_m)
    np.testing.assert_allclose(h.ref_w_m[k0], off + (0.0, 0.5, 0.0), atol=1e-3)  # y_d(0) = (0, r, 0)


def test_helix_holds_the_paper_envelope_and_really_flies_it(flown):
    sc, mission, report, h = flown
    D = mission.helix.duration_s
    on = (h.t_s >= 0.0) & (h.t_s < D)
    t = h.t_s[on][:, None]
    off = np.asarray(mission.offsets_m)[None]
    x, y, z = (h.pos_w_m[on][:, :, n] - off[:, :, n] for n in range(3))
    inside = ((0.4 * np.sin(t) - 0.5 < x) & (x < 0.6 + 0.1 * np.cos(t)) & (0.4 * np.cos(t) - 0.5 < y)
              & (y < 0.6 + 0.1 * np.sin(t)) & (0.5 * t - 0.8 < z) & (z < 0.5 * t + 0.8))
    assert inside.all()
    assert report["diverged_at_s"] is None
    for v in report["vehicles"]:
        assert v["samples"] == on.sum() and v["envelope_violations"] == {"x": 0, "y": 0, "z": 0}
    r = np.hypot(x, y)
    assert np.abs(r - 0.5).max() < 0.1
    assert z[-1] == pytest.approx(0.5 * D, abs=0.15)


def test_transit_envelope_holds_outside_the_helix(flown):
    sc, mission, report, h = flown
    D = mission.helix.duration_s
    armed = np.isfinite(h.ref_w_m[:, :, 0])
    out = ((h.t_s < 0.0) | (h.t_s >= D))[:, None] & armed
    err = np.abs(h.pos_w_m - h.ref_w_m)[out]
    assert err.max() < sc.flight.transit_margin_m     # the margin the controller flew outside the helix
    for v in report["flight"]["vehicles"]:
        assert v["plan_envelope_violations"] == {"x": 0, "y": 0, "z": 0}
        assert min(v["min_plan_margin"].values()) > 0.5


def test_ends_with_every_vehicle_resting_on_the_ground_disarmed(flown):
    sc, mission, report, h = flown
    f = report["flight"]
    assert f["all_landed"]
    for v in f["vehicles"]:
        assert v["landed"] and not v["armed_at_end"] and v["final_on_ground"]
        assert v["final_pos_w_m"][2] == 0.0 and v["final_speed_mps"] == 0.0
        assert v["reached"] == [0]                          # the helix item (seq 0)
    # near the launch pads (the landing is under the helix exit) and never below the ground
    assert (h.pos_w_m[:, :, 2] >= 0.0).all()
    end = h.pos_w_m[-1]
    pads = np.array([s.position_m for s in sc.fleet.spawns])
    assert np.hypot(*(end - pads)[:, :2].T).max() < 2.0
    # disarmed after the touchdown: idle actuators (rotors stopped) from then on, resting at z = 0
    for i, v in enumerate(f["vehicles"]):
        after = h.t_s >= v["landed_at_s"]
        assert after.sum() >= 1 and v["landed_at_s"] > mission.helix.duration_s
        np.testing.assert_array_equal(h.actuators[after, i], 0.0)
        np.testing.assert_array_equal(h.pos_w_m[after, i, 2], 0.0)


def test_battery_use_is_reported_and_follows_the_flight(flown):
    """The flight report's battery figures (fleet/in_process_flight.py) against the airframe's
    constants: while armed the packs drew about the hover current computed from m g = 6 b Ω² and
    P = 6 υ Ω³ / η alone (a little more: the flight climbs and turns), after the touchdown only the
    avionics current; the state of charge follows the charge drawn from the 5000 mAh pack."""
    import math

    from contracts.airframe import load_airframe
    sc, mission, report, h = flown
    a = load_airframe(sc.fleet.plant.airframe)
    bat = a.battery
    omega_h = math.sqrt(a.mass_kg * a.gravity_mps2 / (6 * a.lift_constant_n_per_radps2))
    p_motor = 6 * a.drag_torque_constant_nm_per_radps2 * omega_h ** 3 / bat.drive_efficiency
    soc, volts = np.array(bat.ocv_per_cell_v).T
    e = bat.cells * np.interp(0.97, soc, volts)
    r = bat.internal_resistance_ohm
    i_hover = min(np.roots([r, -(e + r * bat.avionics_current_a), e * bat.avionics_current_a + p_motor]).real)
    f = report["flight"]
    disarmed_states = 0
    for i, v in enumerate(f["vehicles"]):
        b = v["battery"]
        mean_armed_a = b["consumed_mah"] * 3.6 / (v["armed_samples"] * sc.fleet.dt_s)
        assert 1.0 < mean_armed_a / i_hover < 1.05, (i, mean_armed_a, i_hover)
        assert b["final_remaining_pct"] == pytest.approx(100.0 * (1.0 - b["consumed_mah"] / bat.capacity_mah), rel=1e-12)
        seen = [s[i] for s in h.battery]                       # what the autopilot held, per exchange
        assert abs(seen[-1].consumed_mah - b["consumed_mah"]) <= 1.0
        assert b["min_voltage_v"] <= min(s.voltage_v for s in seen) + 5e-4 and 15.5 < b["min_voltage_v"] < 16.5
        after = [s for s in seen if f["mission_time_begin_s"] + s.time_us / 1e6 > v["landed_at_s"] + 0.01]
        assert all(s.current_a == bat.avionics_current_a for s in after)
        disarmed_states += len(after)
    assert disarmed_states >= 1
