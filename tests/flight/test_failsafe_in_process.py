"""Failsafes flown in process (fleet/in_process_flight.py + autopilot/mission/failsafe.py) on the
main job's fleet (missions/scenarios/fleet_flight.yaml, four rigid vehicles, take-off -> helix -> landing):

  * UAV2 loses its ground-station link at mission time 5 s with NAV_DLL_ACT = 3 (land): it stops
    where it is, descends, touches down there and disarms;
  * UAV3's fence has an exclusion circle across its helix with GF_ACTION = 3 (return): it turns
    back at the circle's edge, flies home at its altitude and lands on its launch point;
  * UAV1 and UAV4 fly the whole mission as without the failsafes.
Truths: the geometry of the circle (distance from its centre), the launch and loss positions,
the ground plane z = 0, and the nominal run of the same scenario."""
from pathlib import Path

import numpy as np
import pytest

from autopilot.mission.geofence import FenceCircle, Geofence
from contracts.mission_file import load_mission
from contracts.scenario import load_scenario
from fleet.in_process import run_strategy
from fleet.in_process_flight import FleetFailsafeSetup

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "missions" / "scenarios" / "fleet_flight.yaml"
LOSS_AT_S = 5.0
CIRCLE = FenceCircle((0.0, 1.5), 0.6, inclusion=False)   # UAV3's helix (centre (0, 2.5), r 0.5) dips into it


@pytest.fixture(scope="module")
def flown():
    sc = load_scenario(SCENARIO)
    mission = load_mission(sc.mission_path)
    setup = FleetFailsafeSetup(fences={2: Geofence((CIRCLE,))}, link_lost_at_s={1: LOSS_AT_S})
    report, hist = run_strategy(sc, mission, "relative", None, extra_overrides={"NAV_DLL_ACT": 3, "GF_ACTION": 3},
                                failsafe=setup)
    return sc, mission, report["flight"]["vehicles"], hist


def test_link_loss_lands_uav2_where_it_was(flown):
    sc, mission, vehicles, h = flown
    v = vehicles[1]
    texts = [e["text"] for e in v["failsafe"]]
    assert any("link lost" in t and ": land" in t for t in texts), texts
    assert v["landed"] and not v["armed_at_end"] and v["final_on_ground"]
    k = int(np.argmin(np.abs(h.t_s - LOSS_AT_S)))
    at_loss = h.pos_w_m[k, 1]
    assert at_loss[2] > 3.0                                   # it was flying the helix
    # "stop" decelerates from the helix's 0.7 m/s over a smooth quintic (~3 s, 0.84 m), then the
    # landing descends straight down from the rest point
    armed = ~np.isnan(h.ref_w_m[:, 1, 0])
    descent = armed & (h.t_s > LOSS_AT_S + 4.0)
    rest_xy = h.ref_w_m[descent, 1, :2]
    assert np.ptp(rest_xy, axis=0).max() < 1e-6                # a vertical descent
    assert np.hypot(*(rest_xy[0] - at_loss[:2])) < 1.2         # the stop is short
    assert np.hypot(*(np.asarray(v["final_pos_w_m"][:2]) - rest_xy[0])) < 0.05   # touched down under it
    assert abs(v["final_pos_w_m"][2]) < 0.02                  # on the ground plane
    assert v["landed_at_s"] < mission.helix.duration_s        # long before the helix would have ended
    assert v["plan_envelope_violations"] == {"x": 0, "y": 0, "z": 0}   # the landing is a smooth plan too


def test_exclusion_fence_turns_uav3_back_home(flown):
    sc, mission, vehicles, h = flown
    v = vehicles[2]
    texts = [e["text"] for e in v["failsafe"]]
    assert any("geofence breached" in t and "exclusion circle" in t and ": return" in t for t in texts), texts
    assert v["fence_breaches"] >= 1
    launch = np.asarray(sc.fleet.spawns[2].position_m)
    assert v["landed"] and not v["armed_at_end"]
    assert np.hypot(*(np.asarray(v["final_pos_w_m"][:2]) - launch[:2])) < 0.15      # home, on its launch point
    d = np.hypot(h.pos_w_m[:, 2, 0] - CIRCLE.centre_w_m[0], h.pos_w_m[:, 2, 1] - CIRCLE.centre_w_m[1])
    assert d.min() > CIRCLE.radius_m - 0.35                   # it stopped just inside the edge, not across
    first_in = int(np.flatnonzero(d <= CIRCLE.radius_m)[0])
    assert 2.0 < h.t_s[first_in] < 4.0                         # where the helix meets the circle (t ~ 2.7 s)
    assert v["landed_at_s"] < mission.helix.duration_s
    assert v["plan_envelope_violations"] == {"x": 0, "y": 0, "z": 0}


def test_the_other_vehicles_fly_on(flown):
    sc, mission, vehicles, h = flown
    for i in (0, 3):
        v = vehicles[i]
        assert v["failsafe"] == [] and v["landed"] and not v["armed_at_end"]
        assert v["plan_envelope_violations"] == {"x": 0, "y": 0, "z": 0}
        assert v["landed_at_s"] > mission.helix.duration_s      # after the whole helix
        assert v["min_plan_margin"]["z"] > 0.5
