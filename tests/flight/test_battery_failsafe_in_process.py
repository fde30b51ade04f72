"""The low-battery return flown in process: the main job's four rigid
six-rotors (missions/scenarios/fleet_flight.yaml), UAV3 with a small, partly charged pack (1500 mAh at 25 %),
COM_LOW_BAT_ACT = 1 (return). UAV3 warns at BAT_LOW_THR, returns home at BAT_CRIT_THR and lands
on its launch point before the emergency level; UAV1, UAV2 and UAV4 finish the helix inside
their envelopes. Truths: the launch point, the thresholds, the charge drawn against the pack's
capacity (the simulator's own bookkeeping is checked in tests/simulator)."""
from pathlib import Path

import numpy as np
import pytest
import yaml

from contracts.mission_file import load_mission
from contracts.scenario import load_scenario
from fleet.in_process import run_strategy

ROOT = Path(__file__).resolve().parents[2]
SETTINGS = {"COM_LOW_BAT_ACT": 1, "BAT_LOW_THR": 0.2, "BAT_CRIT_THR": 0.12, "BAT_EMERGEN_THR": 0.03}
CAPACITY_MAH, SOC0 = 1500.0, 0.25


@pytest.fixture(scope="module")
def flown(tmp_path_factory):
    d = yaml.safe_load((ROOT / "missions" / "scenarios" / "fleet_flight.yaml").read_text())
    d["mission"] = str(ROOT / "missions" / "plans" / "paper_helix_fleet.yaml")
    d["vehicles"][2]["battery"] = {"capacity_mah": CAPACITY_MAH, "initial_soc": SOC0}
    p = tmp_path_factory.mktemp("bat") / "scenario.yaml"
    p.write_text(yaml.safe_dump(d))
    sc = load_scenario(p)
    mission = load_mission(sc.mission_path)
    report, hist = run_strategy(sc, mission, "relative", None, extra_overrides=SETTINGS)
    return sc, mission, report, hist


def test_the_smallest_pack_returns_home_at_the_critical_level(flown):
    sc, mission, report, h = flown
    v = report["flight"]["vehicles"][2]
    texts = [e["text"] for e in v["failsafe"]]
    assert any(t.startswith("battery low: 20 %") for t in texts), texts
    crit = [e for e in v["failsafe"] if e["text"].startswith("failsafe: battery critical: 12 %")]
    assert crit and crit[0]["text"].endswith(": return"), texts
    assert not any("emergency" in t for t in texts), texts              # home before the emergency level
    assert 0.0 < crit[0]["t_s"] < mission.helix.duration_s              # during the helix
    launch = np.asarray(sc.fleet.spawns[2].position_m)
    assert v["landed"] and not v["armed_at_end"] and v["final_on_ground"]
    assert np.hypot(*(np.asarray(v["final_pos_w_m"][:2]) - launch[:2])) < 0.15
    assert v["plan_envelope_violations"] == {"x": 0, "y": 0, "z": 0}
    b = v["battery"]
    used = b["consumed_mah"] / CAPACITY_MAH
    assert b["final_remaining_pct"] == pytest.approx(100 * (SOC0 - used), abs=0.5)
    assert 3.0 < b["final_remaining_pct"] < 12.0


def test_the_others_finish_the_helix_inside_their_envelopes(flown):
    sc, mission, report, h = flown
    for i in (0, 1, 3):
        v = report["flight"]["vehicles"][i]
        assert v["failsafe"] == [], v["failsafe"]
        assert v["landed"] and v["landed_at_s"] > mission.helix.duration_s
        assert v["plan_envelope_violations"] == {"x": 0, "y": 0, "z": 0}
        assert report["vehicles"][i]["envelope_violations"] == {"x": 0, "y": 0, "z": 0}
        assert v["battery"]["final_remaining_pct"] > 90.0             # the default 5000 mAh pack
