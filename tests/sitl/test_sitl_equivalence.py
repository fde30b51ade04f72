"""SITL through real processes (router, hexa-sim, 4 hexa-autopilots, Zenoh bus) computes the
same run as the in-process runner, run after run.

The in-process runner (fleet/in_process.py) is the independent implementation: one
loop, no sockets, no Zenoh, the same delivery rule (data of tick k used from tick k+1) applied
by list indexing instead of BUS_SEQ relays and a per-neighbour ring. Agreement of every report
field is the evidence that wire quantisation, relays and the bus change nothing.
"""
from __future__ import annotations

import copy
import json

import pytest
import yaml

from sitl_harness import REPO, Ports, differences, free_port_block, run_launcher, scenario_dict, write_scenario
from contracts.scenario import load_scenario
from fleet.in_process import run_scenario

DURATION_S = 3.0
WALL_FIELDS = ("wall_s", "real_time_factor", "run_dir")

VARIANTS = {
    "plain": {},
    # seeded white noise on every measured quantity (simulator/disturbances.py)
    "noise": {"noise": {"position_std_m": 0.001, "velocity_std_mps": 0.002, "angle_std_rad": 0.001,
                        "rate_std_rps": 0.01}},
    # neighbour-broadcast trigger: publish on a relative change of e_i, keep-alive every 250 ticks
    "broadcast": {"broadcast": {"mode": "relative", "lam": 0.1, "mu": 0.001, "max_silence_ticks": 250}},
    # the lockstep at the controller's rate: both loops every 2 ms, one exchange per 2 physics
    # steps (the plant integrates two 1 ms steps with the answer held), noise on
    "exchange2": {"exchange_dt_s": 0.002,
                  "controller": {"preset": "paper", "strategy": "relative",
                                 "overrides": {"RATE_INNER_DIV": 2, "RATE_OUTER_DIV": 2}},
                  "noise": {"position_std_m": 0.001, "velocity_std_mps": 0.002, "angle_std_rad": 0.001,
                            "rate_std_rps": 0.01}},
}


@pytest.fixture(scope="module")
def sitl(tmp_path_factory):
    """variant -> (scenario path, SITL JSON report); each variant flown once per module."""
    cache: dict[str, tuple] = {}
    scenarios = tmp_path_factory.mktemp("scenarios")

    def fly(variant: str, tag: str = "a"):
        """``tag`` names a repeat: the same scenario file flown again into its own run folder."""
        key = f"{variant}-{tag}"
        if key not in cache:
            d = tmp_path_factory.mktemp(key)
            scen = scenarios / f"{variant}.yaml"
            if not scen.exists():
                write_scenario(scenarios, variant, **VARIANTS[variant])
            base = free_port_block(5)
            out = d / "report.json"
            run_launcher(scen, Ports(base, base + 4), d / "run", DURATION_S, out, timeout_s=60)
            cache[key] = (scen, json.loads(out.read_text()))
        return cache[key][0], copy.deepcopy(cache[key][1])

    return fly


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_sitl_report_equals_in_process(sitl, variant):
    scen, sitl_report = sitl(variant)
    ref, _ = run_scenario(load_scenario(scen), ["relative"], DURATION_S)
    got = sitl_report["runs"][0]["vehicles"]
    want = ref["runs"][0]["vehicles"]
    diffs = differences(got, want, "vehicles", tol=1e-9)
    assert not diffs, "\n".join(diffs[:20])
    # the comparison is not vacuous: the controllers triggered and the bus carried data
    assert all(v["samples"] == round(DURATION_S / 0.001) for v in got)  # every physics step is a sample
    assert all(sum(v["events"].values()) > 0 for v in got)
    if variant == "exchange2":  # the controller ran once per exchange: at most one event per 2 steps
        assert all(max(v["events"].values()) <= v["samples"] // 2 for v in got)
    assert got[3]["neighbour_messages"]["received"] > 0  # UAV4 hears UAV1 and UAV3


def test_noise_changes_the_run(sitl):
    """The noise variant really is noisy (guards against a scenario edit that did nothing)."""
    plain = sitl("plain")[1]["runs"][0]["vehicles"]
    noisy = sitl("noise")[1]["runs"][0]["vehicles"]
    assert [v["events"] for v in plain] != [v["events"] for v in noisy]


def test_two_sitl_runs_identical_apart_from_wall_clock(sitl):
    a = sitl("plain", "a")[1]
    b = sitl("plain", "b")[1]
    for rep in (a, b):
        rep.pop("wall_s")
        for run in rep["runs"]:
            for k in WALL_FIELDS:
                run.pop(k)
    assert a["runs"][0]["vehicles"][0]["samples"] == 3000
    assert a == b


def test_relative_broadcast_publishes_90_percent_less(sitl):
    every = sitl("plain")[1]["runs"][0]["vehicles"]
    rel = sitl("broadcast")[1]["runs"][0]["vehicles"]
    for v in every:  # every_tick: one publication per tick
        assert v["neighbour_messages"]["sent"] == v["samples"]
    for v in rel:
        sent, samples = v["neighbour_messages"]["sent"], v["samples"]
        assert 0 < sent <= 0.1 * samples, (v["sysid"], sent, samples)
        # the keep-alive alone publishes samples / 250 times
        assert sent >= samples // 250
        assert sum(v["envelope_violations"].values()) == 0
    # a follower hears no more messages than its in-neighbours published (UAV4 <- UAV1, UAV3)
    assert rel[3]["neighbour_messages"]["received"] <= rel[0]["neighbour_messages"]["sent"] + \
        rel[2]["neighbour_messages"]["sent"]


def test_a_whole_flight_report_equals_in_process(tmp_path):
    """A flying scenario (missions/scenarios/fleet_flight.yaml: four rigid six-rotors resting on the ground,
    wind, noise, battery) for 6 s of sim time from the first tick: the take-off, with the
    reference and margins each vehicle flew taken from its own record. The same flight plans
    (shared flight timing), the same --duration, the same report, figure for figure. On the
    state feed with the flight noise (a vehicle flies from the first tick); the raw feed's
    landed flight is the next test."""
    from contracts.mission_file import load_mission
    from fleet.in_process import run_strategy
    from fleet.state_feed import state_feed

    scen = tmp_path / "scenario.yaml"
    scen.write_text(yaml.safe_dump(state_feed(scenario_dict(REPO / "missions" / "scenarios" / "fleet_flight.yaml"))))
    base = free_port_block(5)
    out = tmp_path / "report.json"
    run_launcher(scen, Ports(base, base + 4), tmp_path / "run", 6.0, out, timeout_s=120)
    got = json.loads(out.read_text())["runs"][0]
    sc = load_scenario(scen)
    want, _ = run_strategy(sc, load_mission(sc.mission_path), "relative", 6.0)
    for v in got["flight"]["vehicles"]:
        assert v["armed_samples"] == 6000                 # flying from the first tick, every step
        assert sum(v["events"].values()) > 0
        assert max(v["max_abs_error_m"].values()) > 0.0
    assert [sorted(v) for v in got["flight"]["vehicles"]] == [sorted(v) for v in want["flight"]["vehicles"]]
    diffs = differences(got["flight"]["vehicles"], want["flight"]["vehicles"], "flight", tol=0.0)
    assert not diffs, "\n".join(diffs[:20])
    assert got["flight"]["mission_time_begin_s"] == want["flight"]["mission_time_begin_s"] < -5.0
    assert got["flight"]["all_landed"] is want["flight"]["all_landed"] is False


def test_a_landed_flight_on_raw_sensors_report_equals_in_process(tmp_path):
    """The same fleet flying a 2 s helix to the end on the raw feed (HIL_SENSOR / HIL_GPS, each
    vehicle on its own estimator): take-off, helix, landing, disarm. The run ends at the same
    exchange in both (hexa-sim --until-landed; the in-process runner stops when every vehicle
    has disarmed), and the whole-flight section — envelope figures on the truth, items reached,
    landing time, final state, mode, failsafes, battery — and the estimator's error figures are
    the same, figure for figure."""
    from contracts.mission_file import load_mission
    from fleet.in_process import run_strategy

    mission = yaml.safe_load((REPO / "missions" / "plans" / "paper_helix_fleet.yaml").read_text())
    mission["helix"]["duration_s"] = 2.0
    (tmp_path / "mission.yaml").write_text(yaml.safe_dump(mission))
    scen_d = yaml.safe_load((REPO / "missions" / "scenarios" / "fleet_flight.yaml").read_text())
    scen_d["mission"] = str(tmp_path / "mission.yaml")
    assert scen_d["sensors"]["feed"] == "raw"
    scen = tmp_path / "scenario.yaml"
    scen.write_text(yaml.safe_dump(scen_d))
    base = free_port_block(5)
    out = tmp_path / "report.json"
    run_launcher(scen, Ports(base, base + 4), tmp_path / "run", 60.0, out, timeout_s=180)
    run = json.loads(out.read_text())["runs"][0]
    got = run["flight"]
    sc = load_scenario(scen)
    want_run = run_strategy(sc, load_mission(sc.mission_path), "relative", 60.0)[0]
    want = want_run["flight"]
    assert got["all_landed"] is want["all_landed"] is True
    for v in got["vehicles"]:
        assert v["landed"] and not v["armed_at_end"] and v["final_on_ground"] and v["final_mode"] == "READY"
        assert v["final_speed_mps"] < 0.05 and v["battery"]["consumed_mah"] > 0.0
        assert sum(v["plan_envelope_violations"].values()) == 0     # on the truth
    diffs = differences(got, want, "flight", tol=0.0)
    assert not diffs, "\n".join(diffs[:20])
    diffs = differences(run["estimator"], want_run["estimator"], "estimator", tol=0.0)
    assert not diffs, "\n".join(diffs[:20])
    for e in run["estimator"]:   # an RTK-aided estimate: centimetres, a few degrees at most
        assert e["exchanges"] > 1000
        assert 0.0 < e["position_m"]["rms"] < 0.08 and e["attitude_rad"]["max"] < 0.2
