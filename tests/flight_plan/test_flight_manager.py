"""FlightManager (autopilot/mission/flight_manager.py) on sim time, driven with hand-made poses."""
from pathlib import Path

import numpy as np
import pytest

from autopilot.mission.flight_plan_build import PlanOptions, build_plan
from autopilot.mission.flight_manager import TOUCHDOWN_CONFIRM_S, FlightManager, VehiclePose
from autopilot.ground.command_protocol import ArmRequested, LandRequested, ModeRequested, TakeoffRequested
from contracts.ground.modes import FlightMode
from contracts.mission_file import load_mission

ROOT = Path(__file__).resolve().parents[2]
MISSION = load_mission(ROOT / "missions" / "plans" / "flight_full_mission.yaml")
OFF = MISSION.offset(0)
AIR = VehiclePose((0.0, 0.5, 1.5), 0.0, False)
GROUND = VehiclePose((0.0, 0.5, 0.0), 0.0, True)


def test_in_the_air_the_helix_is_flown_bit_identically_then_hold():
    fm = FlightManager(MISSION, autostart=True, helix_seq=4, offset_m=OFF)
    for k, us in enumerate((1_000_000, 1_001_000, 3_500_000)):
        ref = fm.reference(us, AIR)
        assert ref == MISSION.sample((us - 1_000_000) / 1e6)
    D = MISSION.helix.duration_s
    end_us = 1_000_000 + int(D * 1e6)
    ref = fm.reference(end_us, AIR)
    assert fm.reached == [4] and fm.mode is FlightMode.HOLD
    s = MISSION.sample(D)
    assert ref.pos_m == s.pos_m and ref.vel_mps == (0.0, 0.0, 0.0)


def test_from_the_ground_takeoff_helix_landing_then_disarm():
    fm = FlightManager(MISSION, autostart=True, helix_seq=0, offset_m=OFF)
    ref = fm.reference(0, GROUND)
    plan = fm.plan
    assert plan.begin_s < -5.0 and fm.mission_time_s(0) == plan.begin_s
    np.testing.assert_allclose(ref.pos_m, np.subtract(GROUND.pos_w_m, OFF), atol=1e-12)
    to_us = lambda t: int(round((t - plan.begin_s) * 1e6))
    assert fm.reference(to_us(0.0), AIR).pos_m == pytest.approx(MISSION.sample(0.0).pos_m, abs=1e-6)  # t on whole us
    fm.reference(to_us(MISSION.helix.duration_s + 0.01), AIR)
    assert fm.reached == [0] and fm.armed
    td = plan.touchdown_s
    fm.reference(to_us(td), GROUND)              # on the ground: the confirmation timer starts
    assert fm.armed
    assert fm.reference(to_us(td + TOUCHDOWN_CONFIRM_S + 0.001), GROUND) is None
    assert not fm.armed and fm.landed and fm.mode is FlightMode.READY
    assert fm.reference(to_us(td + 5.0), GROUND) is None  # waits disarmed


def test_land_mid_helix_is_continuous_and_ends_disarmed():
    fm = FlightManager(MISSION, autostart=True, offset_m=OFF)
    fm.reference(0, AIR)
    before = fm.reference(2_000_000, AIR)
    fm.apply(LandRequested(), 2_001_000)
    after = fm.reference(2_001_000, AIR)
    assert fm.mode is FlightMode.LAND
    # one tick later: position moved by about v dt, velocity and margins continuous
    np.testing.assert_allclose(after.pos_m, np.add(before.pos_m, np.multiply(before.vel_mps, 1e-3)), atol=1e-5)
    np.testing.assert_allclose(after.vel_mps, before.vel_mps, atol=1e-3)
    np.testing.assert_allclose(np.array(after.margins)[:, :2], np.array(before.margins)[:, :2], atol=1e-3)
    td_us = 2_001_000 + int(fm.plan.touchdown_s * 1e6)
    fm.reference(td_us, GROUND)
    assert fm.reference(td_us + 600_000, GROUND) is None and fm.landed


def test_takeoff_command_climbs_and_holds_and_needs_ground_and_arming():
    fm = FlightManager(MISSION, options=PlanOptions(takeoff_alt_m=3.0), offset_m=OFF)
    fm.apply(TakeoffRequested(None), 0)
    assert fm.reference(0, GROUND) is None and "not armed" in fm.notes[-1]
    fm.apply(ArmRequested(True, False), 1000)
    fm.apply(ModeRequested(FlightMode.TAKEOFF), 1000)
    fm.reference(1000, GROUND)
    assert fm.mode is FlightMode.TAKEOFF
    end = fm.reference(1000 + int(fm.plan.end_s * 1e6) + 1, AIR)
    assert end.pos_m[2] + OFF[2] == pytest.approx(3.0, abs=1e-9) and fm.mode is FlightMode.HOLD


def to_us(t_s: float) -> int:
    return int(round(t_s * 1e6))


def _nav_manager(acceptance_m=2.0, radius_item=0.0):
    """Take-off to 3 m, a waypoint 20 m north with a 1 s hold (item param2 = radius_item), land."""
    from autopilot.mission.flight_plan_build import LandStep, PlanOptions, TakeoffStep, WaypointStep
    opt = PlanOptions(cruise_mps=2.0, accel_mps2=1.0, spinup_s=0.0)
    fm = FlightManager(None, options=opt, acceptance_m=acceptance_m)
    steps = [TakeoffStep(3.0, 0), WaypointStep((20.0, 0.0, 3.0), 1.0, 1, radius_item), LandStep(None, 2)]
    fm.plan = build_plan(steps, (0.0, 0.0, 0.0), 0.0, opt)
    fm.armed, fm.mode, fm.started_us = True, FlightMode.MISSION, 0
    return fm


def test_a_waypoint_is_reached_by_position_not_by_the_timer():
    """The reference comes to rest on the waypoint at its arrival time; a vehicle still 3 m short
    (outside NAV_ACC_RAD 2 m) holds the plan there: no MISSION_ITEM_REACHED, the reference stays
    on the waypoint; once inside, the 1 s hold runs from then, then REACHED and the landing."""
    fm = _nav_manager()
    arrival = fm.plan.waypoints[0][0]
    lag = VehiclePose((17.0, 0.0, 3.0), 0.0, False)            # 3 m short
    us = 0
    while us <= to_us(arrival + 5.0):
        ref = fm.reference(us, lag if us > to_us(arrival - 1.0) else VehiclePose(
            fm.plan.state(fm.mission_time_s(us)).pos_m, 0.0, False))
        us += 10_000
    assert 1 not in fm.reached
    np.testing.assert_allclose(ref.pos_m, (20.0, 0.0, 3.0), atol=1e-9)   # resting on the waypoint
    assert ref.vel_mps == (0.0, 0.0, 0.0)
    inside = VehiclePose((18.5, 0.0, 3.0), 0.0, False)         # 1.5 m: inside 2 m
    accepted_us = us
    while 1 not in fm.reached:
        fm.reference(us, inside)
        us += 10_000
    held = (us - accepted_us) / 1e6
    assert 1.0 <= held <= 1.0 + 0.03                          # the hold runs after acceptance
    ref = fm.reference(us + 2_000_000, inside)
    assert ref.pos_m[2] < 3.0                                 # then the landing descends


def test_the_items_own_radius_overrides_the_default():
    fm = _nav_manager(acceptance_m=5.0, radius_item=0.5)
    arrival = fm.plan.waypoints[0][0]
    near = VehiclePose((19.0, 0.0, 3.0), 0.0, False)           # 1 m: inside 5 m, outside 0.5 m
    for us in range(0, to_us(arrival + 4.0), 10_000):
        fm.reference(us, near)
    assert 1 not in fm.reached
    fm2 = _nav_manager(acceptance_m=5.0)                       # no item radius: 5 m accepts 1 m
    for us in range(0, to_us(arrival + 2.0), 10_000):
        fm2.reference(us, near)
    assert 1 in fm2.reached


def test_home_is_where_it_armed_and_rtl_goes_to_the_nearest_rally_point():
    """PX4's RTL_TYPE 0: the closest of home and the rally points, horizontally, from where the
    vehicle is when the return starts; it lands there."""
    from autopilot.mission.flight_plan_build import PlanOptions as Opt
    fm = FlightManager(MISSION, options=Opt(spinup_s=0.0), takeoff=True, land=True, offset_m=OFF)
    rest = VehiclePose((0.0, 0.5, 0.0), 0.0, True)
    fm.reference(0, rest)
    assert fm.home_w_m == rest.pos_w_m                      # before arming: where it was first seen
    fm.reference(10_000, VehiclePose((0.01, 0.49, 0.0), 0.0, True))
    assert fm.home_w_m == rest.pos_w_m                      # does not follow the noise
    fm.apply(ArmRequested(True, False), 20_000)
    armed_at = VehiclePose((0.02, 0.5, 0.0), 0.0, True)
    fm.reference(20_000, armed_at)
    assert fm.home_w_m == armed_at.pos_w_m                  # home = where it armed
    fm.apply(TakeoffRequested(3.0), 30_000)
    fm.reference(30_000, armed_at)
    assert fm.mode is FlightMode.TAKEOFF
    us = 50_000
    while us < 20_000_000:
        fm.reference(us, VehiclePose(tuple(np.add(fm.plan.state(fm.mission_time_s(us)).pos_m, OFF)), 0.0, False))
        us += 20_000
    fm.rally_w_m = ((20.0, 0.0, 0.0), (1.0, 4.0, 0.0), (-30.0, 0.0, 0.0))
    here = (0.0, 3.0, 3.0)                                  # 1.4 m from rally point 2, 2.5 m from home
    fm.apply(ModeRequested(FlightMode.RTL), us)
    fm.reference(us, VehiclePose(here, 0.0, False))
    assert fm.notes[-1] == "mode RTL to rally point 2 (1.0, 4.0) m"
    end = fm.plan.state(fm.plan.end_s)
    np.testing.assert_allclose(np.add(end.pos_m, OFF)[:2], (1.0, 4.0), atol=1e-9)   # lands at the rally point
    fm.rally_w_m = ((20.0, 0.0, 0.0),)
    fm.apply(ModeRequested(FlightMode.HOLD), us + 20_000)
    fm.reference(us + 20_000, VehiclePose(here, 0.0, False))
    fm.apply(ModeRequested(FlightMode.RTL), us + 40_000)
    fm.reference(us + 40_000, VehiclePose(here, 0.0, False))
    assert fm.notes[-1] == "mode RTL to home"


def test_a_helix_lead_starts_every_helix_on_the_same_tick_whatever_was_measured():
    """Two vehicles of one fleet rest at different measured heights (noise) and distances from
    their helix entries: without a lead their take-offs take different times; with the fleet's
    lead each pads its spin-up hold, so both plans begin exactly the lead before the helix."""
    lead = 20.0
    plans = []
    for pose in (GROUND, VehiclePose((1.0, -0.3, 0.013), 0.2, True)):
        free = FlightManager(MISSION, autostart=True, offset_m=OFF)
        free.reference(0, pose)
        padded = FlightManager(MISSION, autostart=True, offset_m=OFF, helix_lead_s=lead)
        padded.reference(0, pose)
        assert -free.plan.begin_s < lead
        assert padded.plan.begin_s == pytest.approx(-lead, abs=1e-9)
        # the padding is a longer rest: the first reference is where the vehicle rests, as without it
        assert padded.plan.sample(padded.plan.begin_s).pos_m == free.plan.sample(free.plan.begin_s).pos_m
        plans.append(free.plan)
    assert abs(plans[0].begin_s - plans[1].begin_s) > 0.05   # the two take-offs really differ


def test_an_uploaded_mission_gets_the_lead_every_vehicle_computes_for_it():
    """A fleet flown from a ground station: the mission arrives after start-up, and each vehicle
    pads its take-off to the lead the same function gives for that mission (hexa-fleet up), not
    to a lead fixed at start-up."""
    from dataclasses import replace
    other = replace(MISSION)   # another upload (its own object): the function may give it another lead
    leads = {id(MISSION): 21.0, id(other): 24.5}
    for mission in (MISSION, other):
        for pose in (GROUND, VehiclePose((1.0, -0.3, 0.013), 0.2, True)):
            fm = FlightManager(None, offset_m=OFF, helix_lead_of=lambda m: leads[id(m)])
            fm.set_plan(mission)
            fm.apply(ArmRequested(True, False), 0)
            fm.apply(ModeRequested(FlightMode.MISSION), 0)
            fm.reference(0, pose)
            assert fm.mode is FlightMode.MISSION
            assert fm.plan.begin_s == pytest.approx(-leads[id(mission)], abs=1e-9)
