"""SITL through real processes (router, hexa-sim, 4 hexa-autopilots, Zenoh bus) computes the
same run as the in-process runner, run after run.

The in-process runner (fleet/in_process.py) is the independent implementation: one
loop, no sockets, no Zenoh, the same delivery rule (data of tick k used from tick k+1) applied
by list indexing instead of BUS_SEQ relays and a per-neighbour ring. Agreement of every report
field is the evidence that wire quantisation, relays and the bus change nothing.
"""
from __future__ import annotations

import json

import pytest
import yaml

from sitl_harness import (REPO, SITL_VARIANT_DURATION_S, SITL_VARIANTS, Ports, differences, free_port_block,
                          run_launcher, scenario_dict)
from contracts.scenario import load_scenario

DURATION_S = SITL_VARIANT_DURATION_S
WALL_FIELDS = ("wall_s", "real_time_factor", "run_dir")


@pytest.fixture
def sitl(sitl_runs):
    """(variant, tag) -> (scenario path, SITL JSON report): each variant (sitl_harness.SITL_VARIANTS)
    flown once per session, a fresh copy of its report per call."""
    def fly(variant: str, tag: str = "a"):
        run = sitl_runs.sitl(variant, tag)
        return run.scenario, run.report

    return fly


@pytest.mark.parametrize("variant", list(SITL_VARIANTS))
def test_sitl_report_equals_in_process(sitl, sitl_runs, variant):
    _, sitl_report = sitl(variant)
    ref = sitl_runs.in_process(variant)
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
    wind, noise, battery) for 3 s of sim time from the first tick: the spin-up and the start of the
    climb, with the reference and margins each vehicle flew taken from its own record. The same
    flight plans (shared flight timing), the same --duration, the same report, figure for figure.
    3 s suffice: the claim is the cut at --duration inside a whole flight, and the take-off
    alone lasts more than 5 s (the whole flight to its landing is the next test's). On the
    state feed with the flight noise (a vehicle flies from the first tick)."""
    from contracts.mission_file import load_mission
    from fleet.in_process import run_strategy
    from fleet.state_feed import state_feed

    scen = tmp_path / "scenario.yaml"
    scen.write_text(yaml.safe_dump(state_feed(scenario_dict(REPO / "missions" / "scenarios" / "fleet_flight.yaml"))))
    base = free_port_block(5)
    out = tmp_path / "report.json"
    run_launcher(scen, Ports(base, base + 4), tmp_path / "run", 3.0, out, timeout_s=120)
    got = json.loads(out.read_text())["runs"][0]
    sc = load_scenario(scen)
    want, _ = run_strategy(sc, load_mission(sc.mission_path), "relative", 3.0)
    for v in got["flight"]["vehicles"]:
        assert v["armed_samples"] == 3000                 # flying from the first tick, every step
        assert sum(v["events"].values()) > 0
        assert max(v["max_abs_error_m"].values()) > 0.0
    assert [sorted(v) for v in got["flight"]["vehicles"]] == [sorted(v) for v in want["flight"]["vehicles"]]
    diffs = differences(got["flight"]["vehicles"], want["flight"]["vehicles"], "flight", tol=0.0)
    assert not diffs, "\n".join(diffs[:20])
    assert got["flight"]["mission_time_begin_s"] == want["flight"]["mission_time_begin_s"] < -5.0
    assert got["flight"]["all_landed"] is want["flight"]["all_landed"] is False


def test_a_landed_flight_on_raw_sensors_report_equals_in_process(tmp_path):
    """The same fleet flying a 1 s helix to the end on the raw feed (HIL_SENSOR / HIL_GPS, each
    vehicle on its own estimator): take-off, helix, landing, disarm (the helix's length adds
    nothing the comparison needs; take-off and landing are most of the ~25 s flown). The run
    ends at the same exchange in both (hexa-sim --until-landed; the in-process runner stops when
    every vehicle has disarmed), and the whole-flight section — envelope figures on the truth,
    items reached, landing time, final state, mode, failsafes, battery — and the estimator's error
    figures are the same, figure for figure."""
    from contracts.mission_file import load_mission
    from fleet.in_process import run_strategy

    mission = yaml.safe_load((REPO / "missions" / "plans" / "paper_helix_fleet.yaml").read_text())
    mission["helix"]["duration_s"] = 1.0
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
    # an RTK-aided estimate: centimetres; the attitude within the tilt of the accelerometer's
    # turn-on bias (3 sigma: 0.59 m/s^2, 3.4 deg) turned into heading through the field's 63 deg
    # inclination (x 2), and the slow drift of the rotation about the field: under 0.2 rad
    for e in run["estimator"]:
        assert e["exchanges"] > 1000
        assert 0.0 < e["position_m"]["rms"] < 0.08 and e["attitude_rad"]["max"] < 0.2
