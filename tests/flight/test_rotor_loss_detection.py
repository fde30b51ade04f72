"""The rotor-loss detector (autopilot/control/rotor_loss_detector.py) in closed loop with the
rigid plant in process (fleet/rotor_failure_hover.py): a hexa_2kg hovering under the main
job's wind and sensor noise loses a rotor at a known time; the detector, fed only the
commands and the measured body rates, names that rotor quickly and raises nothing over a
healthy 20 s hover."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from autopilot.control import rotor_loss_detector as rld
from contracts.airframe import load_airframe
from contracts.scenario import load_scenario
from fleet.rotor_failure_hover import fly_hover
from fleet.state_feed import load_on_state_feed

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "missions" / "scenarios" / "fleet_flight.yaml"   # wind 1.5 m/s + gusts
DETECTION_BOUND_S = 0.25      # docs/rotor_failure.md §4: measured 0.06-0.08 s


@pytest.fixture(scope="module")
def scenario():
    """The main job's fleet on the state feed with the flight noise: the detector's noise margins are measured on it."""
    return load_on_state_feed(SCENARIO)


def test_the_hover_harness_refuses_a_raw_feed_scenario():
    """The harness sends its vehicle (spawned aloft) its state plus noise; a raw-feed scenario's estimator is not modelled."""
    with pytest.raises(ValueError, match="flies the state feed"):
        fly_hover(load_scenario(SCENARIO), 0.1)


@pytest.mark.parametrize("rotor", range(6))
def test_a_rotor_cut_in_hover_is_named_within_the_bound(scenario, rotor):
    r = fly_hover(scenario, 1.6, failure=(1.0, rotor, "off"), stop_at_detection=False)
    assert r.detected_rotor == rotor
    assert 0.0 < r.detected_s - r.failure_s < DETECTION_BOUND_S
    assert r.detected_kind == "off"            # 0.6 s after the cut the rotor has spun down
    assert r.max_residual_radps2 < 1.5         # before the cut: noise only (threshold 6)


def test_no_false_alarm_over_a_healthy_20_s_hover(scenario):
    r = fly_hover(scenario, 20.0, failure=None)
    assert r.detected_rotor is None and r.lost_s is None
    # the filtered residual stays well under the threshold (6 rad/s²) with the scenario's noise
    assert r.max_residual_radps2 < 1.5


def test_compiled_core_equals_the_plain_function():
    af = load_airframe("hexa_2kg")
    a = rld.detector_arrays(af, 0.002)
    rng = np.random.default_rng(8)
    s_py = rld.new_detector_state(af.rotor_speed_min_radps)
    s_nb = s_py.copy()
    for k in range(400):
        omega = rng.normal(0, 0.5, 3) + (np.array([3.0, -2.0, 0.1]) * (k - 200) * 0.002 if k > 200 else 0.0)
        cmd = np.clip(0.67 + rng.normal(0, 0.05, 6), 0, 1)
        out_py = rld.detector_step(a.torque_per_w, a.inertia, a.signature, a.spin, a.limits, s_py, omega, cmd)
        out_nb = rld._compiled_step(a.torque_per_w, a.inertia, a.signature, a.spin, a.limits, s_nb, omega, cmd)
        assert out_py == out_nb and np.array_equal(s_py, s_nb)


def test_signature_of_opposite_rotors_is_opposite_on_the_alternating_hexa():
    """Why only the sign names the rotor: rotors r and r + 3 of PNPNPN have opposite levers and
    opposite spins, so their torque columns are exact negatives (docs/rotor_failure.md §4)."""
    a = rld.detector_arrays(load_airframe("hexa_2kg"), 0.002)
    for r in range(3):
        np.testing.assert_allclose(a.signature[:, r], -a.signature[:, r + 3], rtol=1e-12, atol=1e-18)


@pytest.mark.parametrize("layout, rotor, yaw_held", [("PNPNPN", 0, False), ("PNPNPN", 3, False),
                                                     ("PPNNPN", 1, True)])
def test_detection_then_reallocation_holds_the_hover(scenario, layout, rotor, yaw_held):
    """Detected, the failed rotor is taken out of the allocation (failed_rotor_allocation.py):
    the vehicle keeps its point; on PNPNPN it turns slowly (yaw given up, docs/rotor_failure.md
    §3.2), on PPNNPN with rotor 2 lost it holds yaw too. Without reallocation it flips."""
    r = fly_hover(scenario, 4.0, failure=(1.0, rotor, "off"), spin_layout=layout, reallocate=True)
    assert r.detected_rotor == rotor and r.lost_s is None
    assert r.max_error_m < 0.3 and r.max_tilt_rad < np.radians(20.0)
    if yaw_held:
        assert abs(r.final_yaw_rate_rps) < 0.2
    else:
        assert 0.3 < abs(r.final_yaw_rate_rps) < 3.0


def test_without_reallocation_the_vehicle_is_lost(scenario):
    r = fly_hover(scenario, 2.5, failure=(1.0, 0, "off"), stop_at_detection=False)
    assert r.detected_rotor == 0 and r.max_tilt_rad > np.radians(90.0)


def test_a_rotor_stuck_well_below_its_command_is_named_stuck():
    """Open loop, true rates: rotor 5 stuck at 400 rad/s while hover (707 rad/s) is commanded
    leaves 32 % of the modelled Ω²: more than half missing (flagged), more than a quarter
    left (STUCK, not OFF)."""
    from contracts.scenario import Spawn
    from simulator.rigid_plant import RigidFleetPlant
    af = load_airframe("hexa_2kg")
    plant = RigidFleetPlant(af, [Spawn((0.0, 0.0, 50.0), (0.0, 0.0, 0.0))], 0.001)
    om_h = af.hover_rotor_speed_radps()
    speeds = np.full(6, om_h)
    speeds[4] = 400.0
    plant.set_state(0, rotor_speeds_radps=speeds)
    plant.set_rotor_failure(0, 4, "stuck")
    det = rld.RotorLossDetector(af, 0.002)
    det.reset(om_h)
    cmd = np.full(6, af.hover_command())
    for _ in range(100):                      # 0.2 s of exchanges, two physics steps each
        det.step(plant.true_state().omega_b_rps[0], cmd)
        plant.step(cmd[None, :])
        plant.step(cmd[None, :])
    assert det.rotor == 4 and det.kind == "stuck"


def test_on_the_helix_no_alarm_then_a_cut_is_named_and_the_helix_flown_on():
    """Manoeuvring (missions/scenarios/flight_helix.yaml, the helix from its start): the
    residual stays at noise level for 3 s, a cut of rotor 3 is named, and with reallocation the
    vehicle keeps tracking the helix."""
    sc = load_scenario(ROOT / "missions" / "scenarios" / "flight_helix.yaml")
    r = fly_hover(sc, 5.0, failure=(3.0, 2, "off"), follow_helix=True, reallocate=True)
    assert r.max_residual_radps2 < 1.5
    assert r.detected_rotor == 2 and r.detected_s - r.failure_s < DETECTION_BOUND_S
    assert r.lost_s is None and r.max_error_m < 0.3
