"""The battery model (simulator/battery.py) against independent computations: the cell curve
read from the YAML and interpolated by numpy, the operating point solved by numpy's polynomial
roots, the hover current from the airframe's constants alone, charge and energy integrated
by the trapezoid rule from a per-step record of a flight; and the one-line errors of the
airframe's ``battery:`` and the scenario's ``vehicles[k].battery``."""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from contracts.airframe import AIRFRAME_DIR, load_airframe, parse_airframe
from contracts.battery_pack import BatteryOverride
from contracts.config_error import ConfigError
from contracts.scenario import FleetConfig, PlantConfig, Spawn, parse_scenario
from simulator.battery import FleetBattery, ocv_cell_v
from simulator.plant_factory import FleetSimulation

MISSIONS = Path(__file__).resolve().parents[2] / "missions"
RAW = yaml.safe_load((AIRFRAME_DIR / "hexa_2kg.yaml").read_text())
BAT = RAW["battery"]
SOC_PTS = np.array([p[0] for p in BAT["ocv_per_cell_v"]])
V_PTS = np.array([p[1] for p in BAT["ocv_per_cell_v"]])
CELLS, R, ETA, I_AV = BAT["cells"], BAT["internal_resistance_ohm"], BAT["drive_efficiency"], BAT["avionics_current_a"]
UPS, B_LIFT = RAW["drag_torque_constant_nm_per_radps2"], RAW["lift_constant_n_per_radps2"]
CAP_C = BAT["capacity_mah"] * 3.6


def ocv_pack(soc):
    return CELLS * np.interp(soc, SOC_PTS, V_PTS)


def current_from_roots(e, p_motor):
    """The smaller real root of (E − R I)(I − I_av) = P_motor, by numpy's polynomial roots."""
    roots = np.roots([R, -(e + R * I_AV), e * I_AV + p_motor])
    return float(min(r.real for r in roots if abs(r.imag) < 1e-9))


def fleet(n=1, z=10.0, batteries=()):
    return FleetConfig(plant=PlantConfig(kind="rigid", airframe="hexa_2kg"),
                       spawns=tuple(Spawn(position_m=(3.0 * i, 0.0, z)) for i in range(n)), dt_s=0.001,
                       batteries=tuple(batteries))


def test_ocv_curve_is_interpolated_linearly_and_held_at_its_ends():
    grid = np.array([SOC_PTS, V_PTS])
    for soc in np.concatenate([np.linspace(0.0, 1.0, 997), SOC_PTS, [-0.3, -1e-9, 1.0 + 1e-9, 2.0]]):
        assert ocv_cell_v(float(soc), grid) == pytest.approx(np.interp(soc, SOC_PTS, V_PTS), abs=1e-12), soc
    assert ocv_cell_v(0.5, grid) == 3.84 and ocv_cell_v(-1.0, grid) == 3.27 and ocv_cell_v(7.0, grid) == 4.20


@pytest.mark.parametrize("omega", [0.0, 100.0, 400.0, 707.1, 1000.0])
def test_terminal_voltage_is_ocv_minus_ir_and_power_balances_at_a_steady_point(omega):
    a = load_airframe("hexa_2kg")
    bat = FleetBattery(a.battery, UPS, 3, 0.001, [BatteryOverride(), BatteryOverride(initial_soc=0.5),
                                                   BatteryOverride(initial_soc=0.07)])
    speeds = np.full((3, 6), omega)
    bat.step(speeds, np.ones(3, dtype=bool))
    p_motor = 6 * UPS * omega ** 3 / ETA
    for i, soc in enumerate((1.0, 0.5, 0.07)):
        e = ocv_pack(soc)
        cur, v = bat.current_a[i], bat.voltage_v[i]
        assert v == pytest.approx(e - cur * R, rel=1e-12)
        assert v * cur == pytest.approx(p_motor + v * I_AV, rel=1e-12)       # P = V I
        assert cur == pytest.approx(current_from_roots(e, p_motor), rel=1e-9)
    assert (bat.power_limited_steps == 0).all()


def _fly(sim, profile, dt=0.001):
    """Run (seconds, rotor command, armed) segments; record per physics step the rotor speeds at
    its start and, after it, the reported current, voltage, charge and energy."""
    rec = {k: [] for k in ("omega", "armed", "i", "v", "q_mah", "e_j")}
    b = sim.battery
    rec["i"].append(b.current_a[0]), rec["v"].append(b.voltage_v[0])
    rec["q_mah"].append(b.consumed_mah[0]), rec["e_j"].append(b.energy_j[0])
    for seconds, cmd, armed in profile:
        for _ in range(round(seconds / dt)):
            rec["omega"].append(sim.plant.rotor_speeds_radps()[0])
            rec["armed"].append(armed)
            sim.step(np.full((1, 6), cmd), np.array([armed]))
            rec["i"].append(b.current_a[0]), rec["v"].append(b.voltage_v[0])
            rec["q_mah"].append(b.consumed_mah[0]), rec["e_j"].append(b.energy_j[0])
    return {k: np.array(v) for k, v in rec.items()}


def test_hover_current_equals_the_one_computed_from_the_airframe_constants():
    a = load_airframe("hexa_2kg")
    sim = FleetSimulation(fleet(), np.random.default_rng(1))
    rec = _fly(sim, [(1.0, a.hover_command(), True)])
    omega_h = math.sqrt(RAW["mass_kg"] * RAW["gravity_mps2"] / (6 * B_LIFT))      # m g = 6 b Ω²
    assert sim.plant.rotor_speeds_radps()[0] == pytest.approx(np.full(6, omega_h), rel=1e-9)
    p_shaft = 6 * UPS * omega_h ** 3
    soc = 1.0 - np.trapezoid(rec["i"][:-1], dx=0.001) / CAP_C                        # charge drawn before the last step
    expect = current_from_roots(ocv_pack(soc), p_shaft / ETA)
    assert rec["i"][-1] == pytest.approx(expect, rel=1e-6)
    assert 18.0 < expect < 19.0 and p_shaft == pytest.approx(222.7, abs=0.1)    # the YAML comment's figures


def test_charge_and_energy_over_a_flight_balance():
    a = load_airframe("hexa_2kg")
    sim = FleetSimulation(fleet(z=0.0), np.random.default_rng(1))
    profile = [(0.3, 0.0, False), (0.2, 0.0, True), (1.0, 0.62, True), (1.0, a.hover_command(), True),
               (0.8, 0.9, True), (0.5, 0.3, True), (0.4, 0.5, False)]
    rec = _fly(sim, profile)
    t = np.arange(len(rec["i"])) * 0.001
    assert sim.true_state().pos_w_m[0, 2] > 1.0            # it flew
    # consumed charge = ∫ I dt (trapezoid over the reported currents)
    q_trap_mah = np.trapezoid(rec["i"], t) / 3.6
    assert rec["q_mah"][-1] == pytest.approx(q_trap_mah, rel=2e-3)
    assert rec["q_mah"][-1] > 8.0
    # terminal energy = ∫ V I dt, and it is what the motors and the avionics took
    i_step, v_step = rec["i"][1:], rec["v"][1:]              # the current and voltage of each step
    omega = rec["omega"]
    p_shaft = UPS * (np.abs(omega) ** 3).sum(axis=1) * rec["armed"]
    assert rec["e_j"][-1] == pytest.approx(np.trapezoid(rec["v"] * rec["i"], t), rel=2e-3)
    assert rec["e_j"][-1] == pytest.approx(((p_shaft / ETA + v_step * I_AV) * 0.001).sum(), rel=1e-9)
    # chemical energy ∫ E(soc) I dt = terminal energy + ∫ R I² dt (E from the independent curve)
    soc = 1.0 - rec["q_mah"][:-1] * 3.6 / CAP_C
    chem = (ocv_pack(soc) * i_step * 0.001).sum()
    assert chem == pytest.approx(rec["e_j"][-1] + (R * i_step ** 2 * 0.001).sum(), rel=1e-9)
    assert rec["v"].min() == pytest.approx(sim.battery.min_voltage_v[0], abs=0.0)


def test_a_disarmed_vehicle_draws_the_avionics_current_only():
    sim = FleetSimulation(fleet(n=2), np.random.default_rng(1))
    sim.plant.set_state(0, rotor_speeds_radps=np.full(6, 600.0))     # spinning, but disarmed
    sim.plant.set_state(1, rotor_speeds_radps=np.full(6, 600.0))
    for _ in range(500):
        sim.step(np.full((2, 6), 0.5), np.array([False, True]))
    assert sim.battery.current_a[0] == pytest.approx(I_AV, rel=1e-12)
    soc_last_step = 1.0 - I_AV * 0.499 / CAP_C                        # at the start of the last step
    assert sim.battery.voltage_v[0] == pytest.approx(ocv_pack(soc_last_step) - R * I_AV, rel=1e-12)
    assert sim.battery.consumed_mah[0] == pytest.approx(I_AV * 0.5 / 3.6, rel=1e-9)
    assert sim.battery.current_a[1] > 5.0


def test_at_tick_zero_the_pack_feeds_the_avionics():
    sim = FleetSimulation(fleet(z=0.0, batteries=[BatteryOverride(300.0, 0.6)]), np.random.default_rng(1))
    b = sim.battery
    assert b.current_a[0] == pytest.approx(I_AV) and b.consumed_mah[0] == 0.0 and b.soc[0] == 0.6
    assert b.voltage_v[0] == pytest.approx(ocv_pack(0.6) - R * I_AV) and b.capacity_mah[0] == 300.0


def test_small_and_partly_charged_pack_of_one_vehicle():
    sim = FleetSimulation(fleet(n=2, batteries=[BatteryOverride(), BatteryOverride(300.0, 0.6)]),
                          np.random.default_rng(1))
    for _ in range(1000):
        sim.step(np.full((2, 6), 0.5))
    b = sim.battery
    np.testing.assert_allclose(b.soc, [1.0, 0.6] - b.consumed_mah / [5000.0, 300.0], rtol=0, atol=1e-12)
    # the same rotors draw the same power from the emptier pack, at a lower voltage: more current
    # (the avionics' V I_av is what differs: 0.3 A times the voltage difference, for 1 s)
    assert b.energy_j[0] - b.energy_j[1] == pytest.approx(I_AV * (b.voltage_v[0] - b.voltage_v[1]), rel=0.02)
    i, v = b.current_a, b.voltage_v          # the last step: the ESCs take V (I − I_av), the same for both
    assert (i[1] - I_AV) / (i[0] - I_AV) == pytest.approx(v[0] / v[1], rel=1e-12)
    assert b.consumed_mah[1] > 1.05 * b.consumed_mah[0]


def test_a_pack_that_cannot_deliver_is_clamped_and_reported_never_nan():
    a = load_airframe("hexa_2kg")
    weak = dataclasses.replace(a.battery, internal_resistance_ohm=2.0)
    bat = FleetBattery(weak, UPS, 2, 0.001, [BatteryOverride(), BatteryOverride(capacity_mah=0.5)])
    for _ in range(3000):                     # full throttle: 840 W asked, at most ~35 W on offer
        bat.step(np.full((2, 6), 1000.0), np.ones(2, dtype=bool))
    e = ocv_pack(bat.soc + bat.current_a * 0.001 / (bat.capacity_mah * 3.6))   # at the last step's start
    assert np.isfinite(bat.current_a).all() and np.isfinite(bat.voltage_v).all()
    np.testing.assert_allclose(bat.current_a, (e + 2.0 * I_AV) / (2 * 2.0), rtol=1e-9)   # the most it gives
    np.testing.assert_allclose(bat.voltage_v, (e - 2.0 * I_AV) / 2, rtol=1e-9)
    assert (bat.power_limited_steps == 3000).all()
    assert bat.soc[1] < 0.0 and bat.voltage_v[1] == pytest.approx((CELLS * 3.27 - 2.0 * I_AV) / 2)  # OCV(0) held


# ---------------------------------------------------------------- one-line errors

def _airframe_with(**battery):
    d = yaml.safe_load((AIRFRAME_DIR / "hexa_2kg.yaml").read_text())
    d["battery"].update(battery)
    return d


@pytest.mark.parametrize("change, message", [
    ({"ocv_per_cell_v": [[0.0, 3.3], [0.5, 3.9], [0.6, 3.85], [1.0, 4.2]]},
     r"battery\.ocv_per_cell_v\[2\]: 3.85 V at soc 0.6 is not above 3.9 V .*monotone"),
    ({"ocv_per_cell_v": [[0.0, 3.3], [0.5, 3.9], [0.5, 4.0], [1.0, 4.2]]}, r"soc 0.5 does not increase"),
    ({"ocv_per_cell_v": [[0.1, 3.3], [1.0, 4.2]]}, r"must run from soc 0 to soc 1"),
    ({"ocv_per_cell_v": [[0.0, 3.3]]}, r"at least 2 \[soc, volts\] pairs"),
    ({"ocv_per_cell_v": [[0.0, -3.3], [1.0, 4.2]]}, r"volts: must be > 0"),
    ({"drive_efficiency": 0.0}, r"drive_efficiency: must be > 0"),
    ({"drive_efficiency": 1.2}, r"drive_efficiency: must be in \(0, 1\]"),
    ({"cells": 0}, r"battery\.cells: expected a whole number"),
    ({"cells": 4.5}, r"battery\.cells: expected a whole number"),
    ({"cells": 16}, r"67.200 V, more than BATTERY_STATUS carries"),
    ({"capacity_mah": -5}, r"capacity_mah: must be > 0"),
    ({"internal_resistance_ohm": -0.01}, r"internal_resistance_ohm: must be >= 0"),
    ({"avionics_current_a": "lots"}, r"avionics_current_a: expected a finite number"),
    ({"volts": 12}, r"battery: unknown key 'volts'"),
])
def test_bad_airframe_battery_is_one_line(change, message):
    with pytest.raises(ConfigError, match=message) as err:
        parse_airframe(_airframe_with(**change), "hexa_2kg.yaml")
    assert "\n" not in str(err.value) and str(err.value).startswith("hexa_2kg.yaml: battery")


def test_missing_battery_key_is_one_line():
    d = yaml.safe_load((AIRFRAME_DIR / "hexa_2kg.yaml").read_text())
    del d["battery"]["drive_efficiency"]
    with pytest.raises(ConfigError, match="hexa_2kg.yaml: battery: missing key 'drive_efficiency'"):
        parse_airframe(d, "hexa_2kg.yaml")


def _scenario(name="flight_helix.yaml", **vehicle0):
    d = yaml.safe_load((MISSIONS / "scenarios" / name).read_text())
    d["vehicles"][0].update(vehicle0)
    return parse_scenario(d, str(MISSIONS / "scenarios" / name))


@pytest.mark.parametrize("battery, message", [
    ({"cells": 3}, r"vehicles\[0\]\.battery: unknown key 'cells' \(allowed: capacity_mah, initial_soc\)"),
    ({"initial_soc": 1.5}, r"vehicles\[0\]\.battery\.initial_soc: must be in \(0, 1\]"),
    ({"initial_soc": 0.0}, r"vehicles\[0\]\.battery\.initial_soc: must be > 0"),
    ({"capacity_mah": -300}, r"vehicles\[0\]\.battery\.capacity_mah: must be > 0"),
    ([300], r"vehicles\[0\]\.battery: expected a mapping"),
])
def test_bad_scenario_battery_is_one_line(battery, message):
    with pytest.raises(ConfigError, match=message) as err:
        _scenario(battery=battery)
    assert "\n" not in str(err.value)


def test_scenario_battery_override_is_read_and_refused_without_a_battery():
    s = _scenario(battery={"capacity_mah": 300, "initial_soc": 0.6})
    assert s.fleet.batteries[0] == BatteryOverride(300.0, 0.6) and s.fleet.batteries[1] == BatteryOverride()
    with pytest.raises(ConfigError, match=r"vehicles\[0\]\.battery: the paper plant has no battery"):
        _scenario("paper_scenario.yaml", battery={"initial_soc": 0.5})
    paper_frame = dataclasses.replace(s.fleet, plant=PlantConfig(kind="rigid", airframe=str(AIRFRAME_DIR / "paper.yaml")))
    with pytest.raises(ConfigError, match=r"vehicles\[0\]\.battery: the rigid plant of airframe .*has no battery"):
        FleetSimulation(paper_frame, np.random.default_rng(1))
    assert FleetSimulation(dataclasses.replace(paper_frame, batteries=()), np.random.default_rng(1)).battery is None


def test_paper_airframe_and_plant_have_no_battery():
    assert load_airframe("paper").battery is None
    paper = FleetConfig(plant=PlantConfig(kind="paper", airframe="paper"), spawns=(Spawn(),))
    assert FleetSimulation(paper, np.random.default_rng(1)).battery is None
    hexa_on_paper = FleetConfig(plant=PlantConfig(kind="paper", airframe="hexa_2kg"), spawns=(Spawn(),))
    assert FleetSimulation(hexa_on_paper, np.random.default_rng(1)).battery is None
