"""MISSION_CURRENT.mission_state (autopilot/sitl_vehicle.py ``_mission_state``): ``hexa-gcs wait``
ends on COMPLETE, which for a plan that ends on the ground means touched down and disarmed
(README "What the main job shows"), however long the land detector takes after the plan's end."""
from types import SimpleNamespace

from autopilot.sitl_vehicle import _mission_state
from contracts.ground.dialect import mavlink2 as M


def _flight(**kw):
    base = dict(mission=object(), nav_items=(), flying_mission=False, done=False, landed=False, armed=False,
                plan=SimpleNamespace(touchdown_s=40.0))
    return SimpleNamespace(**{**base, **kw})


def test_a_landing_plan_is_complete_once_landed_and_disarmed_not_at_its_end():
    assert _mission_state(_flight(flying_mission=True, armed=True)) == M.MISSION_STATE_ACTIVE
    # the plan's end reached, the vehicle still armed on its way to a confirmed touchdown
    assert _mission_state(_flight(done=True, armed=True)) == M.MISSION_STATE_ACTIVE
    assert _mission_state(_flight(done=True, landed=True)) == M.MISSION_STATE_COMPLETE
    assert _mission_state(_flight(landed=True)) == M.MISSION_STATE_COMPLETE


def test_a_plan_ending_aloft_is_complete_at_its_end_and_no_plan_is_no_mission():
    aloft = SimpleNamespace(touchdown_s=None)
    assert _mission_state(_flight(done=True, armed=True, plan=aloft)) == M.MISSION_STATE_COMPLETE
    assert _mission_state(_flight()) == M.MISSION_STATE_NOT_STARTED
    assert _mission_state(_flight(mission=None)) == M.MISSION_STATE_NO_MISSION
