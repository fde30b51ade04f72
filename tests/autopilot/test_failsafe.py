"""The failsafe state machine on its own (autopilot/mission/failsafe.py): PX4's parameter values
map to the actions PX4 documents; each source acts once per episode; actions escalate and a
regained link cancels nothing; the envelope-breach episode rule; the heartbeat's critical flag."""
import pytest

from autopilot.mission.failsafe import (EPISODE_GAP_S, Action, FailsafeParams, Failsafes, GF_ACTIONS,
                                     NAV_DLL_ACTIONS)
from autopilot.mission.geofence import FenceCircle, Geofence
from autopilot.params.vehicle_params import load_params, with_param
from contracts.config_error import ConfigError
from contracts.ground.modes import FlightMode

HOME = (0.0, 0.0, 0.0)
INSIDE = (1.0, 1.0, 1.0)


def tick(fs, k, pos=(0.0, 0.0, 2.0), margins=(0.5, 0.5, 0.5), armed=True, flying=True):
    return fs.step(k * 2000, armed, flying, pos, HOME, margins if flying else None)


def test_px4_values_mean_px4_actions_and_unknown_values_are_refused():
    # PX4 NAV_DLL_ACT: 0 disabled, 1 hold, 2 return, 3 land; GF_ACTION: 0 none, 1 warning, 2 hold,
    # 3 return, 5 land (4 terminate is not offered)
    assert NAV_DLL_ACTIONS == {0: Action.NONE, 1: Action.HOLD, 2: Action.RETURN, 3: Action.LAND}
    assert GF_ACTIONS == {0: Action.NONE, 1: Action.WARN, 2: Action.HOLD, 3: Action.RETURN, 5: Action.LAND}
    p = load_params("flight", 0)
    assert p.failsafe == FailsafeParams()            # table defaults: link loss off, fence hold, warn
    q = with_param(with_param(p, "NAV_DLL_ACT", 3), "GF_ACTION", 5)
    assert q.failsafe.dll_action is Action.LAND and q.failsafe.gf_action is Action.LAND
    for name, bad in (("GF_ACTION", 4), ("NAV_DLL_ACT", 5), ("ENV_BREACH_ACT", 3)):
        with pytest.raises(ConfigError, match=name):
            with_param(p, name, bad)


def test_link_loss_acts_once_and_regaining_cancels_nothing():
    fs = Failsafes(FailsafeParams(dll_action=Action.LAND))
    assert tick(fs, 0).mode is None
    fs.on_link_lost(10.2)
    d = tick(fs, 1)
    assert d.mode is FlightMode.LAND and "link lost" in d.texts[0][1] and "land" in d.texts[0][1]
    assert fs.critical
    assert tick(fs, 2).mode is None                     # once per episode
    fs.on_link_regained()
    d = tick(fs, 3)
    assert d.mode is None and "stays until you command a mode" in d.texts[0][1]
    assert fs.in_force is Action.LAND and fs.critical   # still the failsafe's landing
    fs.user_mode()
    assert fs.in_force is Action.NONE and not fs.critical
    fs.on_link_lost(10.0)                               # a second loss is a second episode
    assert tick(fs, 4).mode is FlightMode.LAND


def test_link_loss_on_the_ground_waits_for_flight_and_disabled_only_warns():
    fs = Failsafes(FailsafeParams(dll_action=Action.RETURN))
    fs.on_link_lost(10.0)
    assert tick(fs, 0, armed=False, flying=False).mode is None
    assert tick(fs, 1).mode is FlightMode.RTL           # acts when the vehicle flies with the link lost
    off = Failsafes(FailsafeParams(dll_action=Action.NONE))
    off.on_link_lost(10.0)
    d = tick(off, 0)
    assert d.mode is None and "NAV_DLL_ACT 0, no action" in d.texts[0][1]


def test_fence_breach_per_episode_with_fence_status():
    fence = Geofence((FenceCircle((5.0, 0.0), 1.0, False),))
    fs = Failsafes(FailsafeParams(gf_action=Action.RETURN), fence)
    assert fs.fence_status() == (0, 0, 0, 0)
    assert tick(fs, 0, pos=(3.0, 0.0, 2.0)).mode is None
    d = tick(fs, 1, pos=(4.2, 0.0, 2.0))
    assert d.mode is FlightMode.RTL and "exclusion circle" in d.texts[0][1]
    assert fs.fence_status() == (1, 1, 3, 2)            # breached, once, BOUNDARY, at 2 ms
    assert tick(fs, 2, pos=(4.5, 0.0, 2.0)).mode is None
    gap = int(EPISODE_GAP_S / 0.002)
    k = 3
    for _ in range(gap // 2):                           # on the edge: in and out is one episode
        assert tick(fs, k, pos=(3.9, 0.0, 2.0)).texts == ()
        assert tick(fs, k + 1, pos=(4.1, 0.0, 2.0)).texts == ()
        k += 2
    assert fs.fence_status()[:2] == (1, 1)
    texts = []
    for _ in range(gap + 1):
        texts += tick(fs, k, pos=(3.5, 0.0, 2.0)).texts
        k += 1
    assert "back inside" in texts[0][1] and fs.fence_status()[0] == 0
    fs.user_mode()
    assert tick(fs, k, pos=(4.5, 0.0, 2.0)).mode is FlightMode.RTL   # a new episode acts again
    assert fs.fence_status()[1] == 2


def test_fence_warning_and_none_never_change_the_mode():
    fence = Geofence((FenceCircle((0.0, 0.0), 1.0, True),))
    for act in (Action.WARN, Action.NONE):
        fs = Failsafes(FailsafeParams(gf_action=act), fence)
        d = tick(fs, 0, pos=(3.0, 0.0, 1.0))
        assert d.mode is None and fs.breach is not None
        assert bool(d.texts) == (act is Action.WARN)


def test_actions_escalate_never_soften_and_no_ground_holds():
    fence = Geofence((FenceCircle((5.0, 0.0), 1.0, False),))
    fs = Failsafes(FailsafeParams(dll_action=Action.HOLD, gf_action=Action.LAND), fence)
    fs.on_link_lost(10.0)
    assert tick(fs, 0).mode is FlightMode.HOLD
    assert tick(fs, 1, pos=(5.0, 0.0, 2.0)).mode is FlightMode.LAND     # escalates
    fs2 = Failsafes(FailsafeParams(dll_action=Action.HOLD, gf_action=Action.LAND), fence)
    assert tick(fs2, 0, pos=(5.0, 0.0, 2.0)).mode is FlightMode.LAND
    fs2.on_link_lost(10.0)
    d = tick(fs2, 1, pos=(5.0, 0.0, 2.0))
    assert d.mode is None and "land already in force" in d.texts[0][1]  # never softens
    paper = Failsafes(FailsafeParams(dll_action=Action.LAND), can_land=False)
    paper.on_link_lost(10.0)
    d = tick(paper, 0)
    assert d.mode is FlightMode.HOLD and "no ground" in d.texts[0][1]


def test_envelope_breach_episode_rule_and_policy():
    fs = Failsafes(FailsafeParams(env_action=Action.WARN))
    assert tick(fs, 0, margins=(0.2, 0.1, 0.3)).texts == ()
    d = tick(fs, 1, margins=(0.2, -0.01, 0.3))
    assert d.mode is None and "envelope breach 1 on y" in d.texts[0][1] and fs.critical
    gap = int(EPISODE_GAP_S / 0.002)
    k = 2
    for _ in range(gap // 2):                          # back inside, then out again within the gap
        assert tick(fs, k, margins=(0.2, 0.05, 0.3)).texts == ()
        k += 1
    assert tick(fs, k, margins=(-0.1, 0.05, 0.3)).texts == ()   # the same episode: no new warning
    k += 1
    for _ in range(gap + 1):
        tick(fs, k)
        k += 1
    assert not fs.envelope_outside and not fs.critical
    d = tick(fs, k, margins=(0.2, 0.05, 0.0))          # margin 0 is on the boundary: outside
    assert "envelope breach 2 on z" in d.texts[0][1]
    assert fs.envelope_episodes == 2 and fs.envelope_samples_outside == 3
    hold = Failsafes(FailsafeParams(env_action=Action.HOLD))
    assert tick(hold, 0, margins=(-0.1, 0.5, 0.5)).mode is FlightMode.HOLD


def test_disarming_ends_every_episode_and_arming_check_names_the_zone():
    fence = Geofence((FenceCircle((0.0, 0.0), 2.0, True),))
    fs = Failsafes(FailsafeParams(gf_action=Action.HOLD, dll_action=Action.LAND), fence)
    assert fs.arming_problem((0.5, 0.5, 0.0)) is None
    assert "outside the inclusion circle" in fs.arming_problem((3.0, 0.0, 0.0))
    tick(fs, 0, pos=(3.0, 0.0, 2.0))
    assert fs.in_force is Action.HOLD
    tick(fs, 1, armed=False, flying=False)
    assert fs.in_force is Action.NONE and fs.breach is None and not fs.critical


def test_battery_levels_rise_once_and_act_per_com_low_bat_act():
    p = FailsafeParams(bat_low_frac=0.2, bat_crit_frac=0.12, bat_emergency_frac=0.05, bat_action=3)
    fs = Failsafes(p)
    assert tick(fs, 0).texts == () and fs.battery_level == 0
    d = fs.step(2000, True, True, (0.0, 0.0, 2.0), HOME, (0.5, 0.5, 0.5), 0.20)
    assert d.mode is None and d.texts[0][1].startswith("battery low: 20 %") and fs.battery_level == 1
    assert fs.step(4000, True, True, (0.0, 0.0, 2.0), HOME, (0.5, 0.5, 0.5), 0.25).texts == ()   # never falls
    d = fs.step(6000, True, True, (0.0, 0.0, 2.0), HOME, (0.5, 0.5, 0.5), 0.11)
    assert d.mode is FlightMode.RTL and "battery critical" in d.texts[0][1] and fs.critical   # 3: return ...
    d = fs.step(8000, True, True, (0.0, 0.0, 2.0), HOME, (0.5, 0.5, 0.5), 0.04)
    assert d.mode is FlightMode.LAND and "battery emergency" in d.texts[0][1]                  # ... land
    assert "battery critical" in fs.arming_problem((0.0, 0.0, 0.0), 0.04)
    for action, mode in ((0, None), (1, FlightMode.RTL), (2, FlightMode.LAND)):
        f = Failsafes(FailsafeParams(bat_action=action))
        d = f.step(0, True, True, (0.0, 0.0, 2.0), HOME, (0.5, 0.5, 0.5), 0.06)    # below the default 7 %
        assert d.mode is mode and "battery" in d.texts[0][1]
    f = Failsafes(FailsafeParams(bat_action=1))
    assert f.step(0, True, True, (0.0, 0.0, 2.0), HOME, None, float("nan")).texts == ()   # unknown: nothing


def test_a_lost_position_estimate_lands_once_per_episode():
    """EKF2_NOAID_TOUT / COM_POS_FS_EPH (the raw feed): no GPS position fused for longer than the
    timeout, or an accuracy worse than the threshold, makes a flying vehicle land, once, with
    the reason; the estimate valid again ends the episode but not the landing."""
    fs = Failsafes(FailsafeParams(noaid_timeout_s=5.0, pos_fs_eph_m=5.0))

    def step(k, since_s, eph_m, flying=True):
        return fs.step(k * 2000, True, flying, (0.0, 0.0, 2.0), HOME, (0.5, 0.5, 0.5) if flying else None,
                       None, (since_s, eph_m))

    assert step(0, 0.2, 0.05).mode is None and not fs.critical
    assert step(1, 4.9, 4.9).mode is None                       # both just inside their limits
    d = step(2, 5.1, 0.3)
    assert d.mode is FlightMode.LAND and "EKF2_NOAID_TOUT" in d.texts[0][1] and fs.critical
    assert step(3, 6.0, 0.3).mode is None                       # one episode: no second action
    d = step(4, 0.2, 0.05)
    assert d.mode is None and "valid again" in d.texts[0][1]
    assert fs.in_force is Action.LAND                           # the landing stays
    d = step(5, 0.2, 7.5)
    assert "COM_POS_FS_EPH" in d.texts[0][1]                    # a new episode, named by its cause
    assert d.mode is None                                        # land is already in force
    fs2 = Failsafes(FailsafeParams())
    d = fs2.step(0, True, False, (0.0, 0.0, 0.0), HOME, None, None, (9.0, 0.1))
    assert d.mode is None and "position estimate lost" in d.texts[0][1]   # not flying: a text only
