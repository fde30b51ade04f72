"""vehicle_step's silent-neighbour rule (module docstring of vehicle_controller): an in-neighbour
that has not published yet stands in with the vehicle's own values (e_m = e_i, y_m = y_i), so
it must give exactly the same tick as a neighbour that did publish those values — and a
neighbour with other values must change the tick (the edge is really used).
"""
from __future__ import annotations

from pathlib import Path

from autopilot.control.vehicle_controller import Measurement, NeighbourState, initial_state, vehicle_step
from autopilot.vehicle_setup import build_vehicle
from contracts.mission import mission_time_s
from contracts.mission_file import load_mission
from contracts.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[2]


def _setup():
    sc = load_scenario(ROOT / "missions" / "scenarios" / "paper_scenario.yaml")
    mission = load_mission(sc.mission_path)
    cfg = build_vehicle(sc, mission, 3)          # UAV4: in-neighbours UAV1 and UAV3, b = 0
    assert cfg.in_neighbours == (0, 2) and cfg.leader_gain == 0.0
    return cfg, mission


def _meas(k: int) -> Measurement:
    return Measurement((0.1 + 1e-3 * k, 0.4, 0.002 * k), (0.01, -0.02, 0.5), (0.5 - 1e-3 * k, 0.1, 0.5),
                       (0.02, -0.01, 0.03 * k))


def test_silent_neighbour_equals_a_neighbour_with_the_own_values():
    cfg, mission = _setup()
    other = NeighbourState(3, 1, 0, (0.05, -0.02, 0.01), (0.3, 0.4, 0.1))
    st_a = st_b = initial_state()
    for k in range(20):
        meas, ref = _meas(k), mission.sample(mission_time_s(1000 * k))
        out_a, st_a = vehicle_step(cfg, st_a, meas, ref, [None, other])
        own = NeighbourState(1, k + 1, 1000 * k, out_a.att_error_rad, meas.euler_rad)
        out_b, st_b = vehicle_step(cfg, st_b, meas, ref, [own, other])
        assert out_a == out_b and st_a == st_b


def test_a_neighbour_with_other_values_changes_the_command():
    cfg, mission = _setup()
    meas, ref = _meas(0), mission.sample(0.0)
    other = NeighbourState(3, 1, 0, (0.05, -0.02, 0.01), (0.3, 0.4, 0.1))
    out_silent, _ = vehicle_step(cfg, initial_state(), meas, ref, [None, other])
    moved = NeighbourState(1, 1, 0, (0.2, 0.2, 0.2), (0.7, 0.3, 0.7))
    out_moved, _ = vehicle_step(cfg, initial_state(), meas, ref, [moved, other])
    assert all(a != b for a, b in zip(out_silent.held_cmd, out_moved.held_cmd))
    assert out_silent.actuators[:3] == out_moved.actuators[:3]   # the position loop has no neighbours
