"""An ordinary mission (NAV_TAKEOFF, two NAV_WAYPOINTs, DO_CHANGE_SPEED, NAV_LAND) flown by one
rigid hexa_2kg vehicle in process: the real FlightManager, the real controller (flight preset,
cascade) and the rigid plant with wind and noise, in a loop like the runner's.

Truths: the items are written in MAVLink's frames (GLOBAL_RELATIVE_ALT_INT lat/lon by the test's
own flat-earth formula, LOCAL_NED metres * 1e4 with a down z); positions are checked on the
plant's true state when each MISSION_ITEM_REACHED is announced.
"""
import math
from pathlib import Path

import numpy as np
import pytest

from autopilot.mission.flight_plan_build import PlanOptions
from autopilot.mission.nav_plan import GeoHome
from autopilot.control.vehicle_controller import Measurement, initial_state, vehicle_step
from autopilot.mission.flight_manager import FlightManager, VehiclePose
from autopilot.ground.command_protocol import MissionStartRequested
from autopilot.vehicle_setup import build_vehicle
from contracts.ground.dialect import mavlink2 as M
from contracts.mission_file import load_mission
from contracts.scenario import parse_scenario
from simulator.plant_factory import FleetSimulation

ROOT = Path(__file__).resolve().parents[2]
HOME = GeoHome(47.397742, 8.545594, 488.0)
R_EARTH = 6378137.0
WP1_W = (6.0, -4.0, 3.0)      # W: 6 m North, 4 m East, 3 m up
WP2_W = (6.0, 3.0, 2.0)


def _latlon(x_n, y_w):
    lat = HOME.lat_deg + math.degrees(x_n / R_EARTH)
    lon = HOME.lon_deg + math.degrees(-y_w / (R_EARTH * math.cos(math.radians(HOME.lat_deg))))
    return int(round(lat * 1e7)), int(round(lon * 1e7))


def _item(seq, frame, cmd, p=(0.0, 0.0, 0.0, 0.0), x=0, y=0, z=0.0):
    return M.MAVLink_mission_item_int_message(1, 1, seq, frame, cmd, 0, 1, *p, x, y, z, 0)


def _items():
    lat1, lon1 = _latlon(WP1_W[0], WP1_W[1])
    rel = M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    return [
        _item(0, rel, M.MAV_CMD_NAV_TAKEOFF, (0.0, 0.0, 0.0, math.nan), 0, 0, 2.0),
        _item(1, rel, M.MAV_CMD_NAV_WAYPOINT, (1.0, 0.3, 0.0, math.nan), lat1, lon1, WP1_W[2]),
        _item(2, M.MAV_FRAME_MISSION, M.MAV_CMD_DO_CHANGE_SPEED, (1.0, 1.5, -1.0, 0.0)),
        # LOCAL_NED: x North, y East (= -W y), z Down (= -W z), metres * 1e4
        _item(3, M.MAV_FRAME_LOCAL_NED, M.MAV_CMD_NAV_WAYPOINT, (1.0, 0.3, 0.0, math.nan),
              int(WP2_W[0] * 1e4), int(-WP2_W[1] * 1e4), -WP2_W[2]),
        _item(4, rel, M.MAV_CMD_NAV_LAND, (0.0, 0.0, 0.0, math.nan), 0, 0, 0.0),
    ]


def _scenario():
    return parse_scenario({
        "name": "one", "mission": str(ROOT / "missions" / "plans" / "flight_full_mission.yaml"), "mode": "cascade",
        "seed": 5, "plant": {"kind": "rigid", "airframe": "hexa_2kg"},
        "wind": {"mean_w_mps": [1.0, 0.5, 0.0], "gust_std_mps": 0.3},
        "noise": {"position_std_m": 0.002, "velocity_std_mps": 0.02, "angle_std_rad": 0.001, "rate_std_rps": 0.003},
        "graph": {"leader_gains": [1], "adjacency": [[0]]}, "controller": {"preset": "flight"},
        "vehicles": [{"position_m": [0.0, 0.0, 0.0]}]}, str(ROOT / "missions" / "one.yaml"))


@pytest.fixture(scope="module")
def flown():
    sc = _scenario()
    mission = load_mission(sc.mission_path)
    cfg = build_vehicle(sc, mission, 0)
    sim = FleetSimulation(sc.fleet, np.random.default_rng(sc.fleet.seed))
    fm = FlightManager(None, options=PlanOptions(cruise_mps=1.0, climb_mps=1.0, descent_mps=1.0), home=HOME,
                       offset_m=cfg.offset_m)
    fm.set_plan(None, 0, _items())
    fm.apply(MissionStartRequested(0, None), 0)
    st = initial_state()
    reached, pos, t_of = [], [], []
    for k in range(90000):
        true = sim.true_state()
        noisy = sim.noise.apply(true)
        r = np.concatenate([noisy.pos_w_m[0], noisy.vel_w_mps[0], noisy.euler_rad[0],
                            noisy.omega_b_rps[0]]).astype(np.float32).tolist()
        ref = fm.reference(true.time_us, VehiclePose((r[0], r[1], r[2]), r[8], bool(true.on_ground[0])))
        for q in fm.reached:
            reached.append((q, true.time_us / 1e6, true.pos_w_m[0].copy()))
        fm.reached.clear()
        pos.append(true.pos_w_m[0].copy())
        t_of.append(true.time_us / 1e6)
        if ref is None:
            if fm.landed:
                break
            act = np.zeros(6)
        else:
            meas = Measurement((r[0], r[1], r[2]), (r[3], r[4], r[5]), (r[6], r[7], r[8]), (r[9], r[10], r[11]))
            out, st = vehicle_step(cfg, st, meas, ref, [])
            act = np.array(out.actuators, dtype=np.float32).astype(float)
        sim.step(act[None, :])
    return fm, reached, np.array(pos), np.array(t_of), sim.true_state()


def test_items_reached_in_order_at_their_positions(flown):
    fm, reached, pos, t, final = flown
    assert [q for q, _, _ in reached] == [0, 1, 2, 3, 4]
    by = {q: (tt, p) for q, tt, p in reached}
    assert by[0][1][2] == pytest.approx(2.0, abs=0.15)                       # take-off altitude
    np.testing.assert_allclose(by[1][1], WP1_W, atol=0.15)
    np.testing.assert_allclose(by[3][1], WP2_W, atol=0.15)
    assert by[2][0] == by[1][0]                                               # the speed change is immediate
    # it waits the hold time (param1 = 1 s) at each waypoint: still there 0.9 s before its reached
    k1 = int(np.searchsorted(t, by[1][0] - 0.9))
    np.testing.assert_allclose(pos[k1], WP1_W, atol=0.15)


def test_change_speed_makes_the_second_leg_faster(flown):
    fm, reached, pos, t, final = flown
    by = {q: tt for q, tt, _ in reached}
    v = np.linalg.norm(np.diff(pos, axis=0), axis=1) / np.diff(t)
    leg1 = (t[1:] > by[0]) & (t[1:] < by[1] - 1.0)
    leg2 = (t[1:] > by[2]) & (t[1:] < by[3] - 1.0)
    assert v[leg1].max() == pytest.approx(1.0, abs=0.15)
    assert v[leg2].max() == pytest.approx(1.5, abs=0.2)


def test_lands_under_the_last_waypoint_and_disarms(flown):
    fm, reached, pos, t, final = flown
    assert fm.landed and not fm.armed
    assert final.on_ground[0] and final.pos_w_m[0, 2] == 0.0
    np.testing.assert_allclose(final.pos_w_m[0, :2], WP2_W[:2], atol=0.2)
