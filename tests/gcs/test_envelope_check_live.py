"""The vehicle knows what it can hold: a cascade vehicle (hexa-sim + hexa-autopilot
--ground, the main job's fleet_flight scenario on the state feed, one vehicle on the ground) refuses at upload an
envelope its loop cannot hold (MISSION_ACK INVALID, the STATUSTEXT reason, the previous plan
kept), and refuses arming when a parameter change made the stored envelope unholdable."""
from __future__ import annotations

import json
import os
import time

import pytest
import yaml

os.environ["MAVLINK20"] = "1"

from contracts.mission_file import load_mission  # noqa: E402
from fleet.envelope_scale import scale_envelope  # noqa: E402
from gcs import cli  # noqa: E402
from gcs.link import GcsLink  # noqa: E402
from gcs.plan_file import mission_to_dict  # noqa: E402
from gcs_harness import REPO, start_vehicle, stop_vehicle, wait_for  # noqa: E402

MISSION = REPO / "missions" / "plans" / "paper_helix_fleet.yaml"


@pytest.fixture(scope="module")
def vehicle(tmp_path_factory):
    d = tmp_path_factory.mktemp("cascade")
    # on the state feed: the refusals name the loop's own margins (on the raw feed the estimator's
    # error bound is added: tests/autopilot/test_envelope_feasibility.py)
    v = start_vehicle(d, "fleet_flight.yaml", "paper_helix_fleet.yaml", state_feed=True)
    try:
        link = GcsLink([1], gcs_port_base=v.gcs_port)
        heard = []

        def up() -> bool:
            link.heartbeat(time.monotonic())
            heard.extend(m for m in link.recv(0.1) if m.get_type() == "HEARTBEAT")
            assert all(p.poll() is None for p in v.procs), (d / "autopilot.log").read_text()
            return bool(heard)

        wait_for(up, 60, "vehicle heartbeat")
        link.close()
        yield v
    finally:
        stop_vehicle(v)


def run(capsys, v, *args) -> tuple[int, str, str]:
    code = cli.main(["--gcs-port-base", str(v.gcs_port), *args])
    out = capsys.readouterr()
    return code, out.out, out.err


def scaled_plan(tmp_path, scale: float):
    p = tmp_path / f"scaled_{scale:g}.yaml"
    p.write_text(yaml.safe_dump(mission_to_dict(scale_envelope(load_mission(MISSION), scale)), sort_keys=False))
    return p


def test_an_envelope_the_loop_cannot_hold_is_refused_at_upload_and_the_plan_kept(vehicle, capsys, tmp_path):
    assert run(capsys, vehicle, "upload", str(scaled_plan(tmp_path, 0.5)))[0] == 0  # 45 mm: holdable
    code, kept, _ = run(capsys, vehicle, "download")
    assert code == 0
    # a tenth of the paper's margins: 9 mm at the tightest instants, below the 20 mm the bounded
    # loop holds against POS_DIST_ACC 1.0 m/s^2 at its K_crit ~ 50 1/s^2
    code, _, err = run(capsys, vehicle, "upload", str(scaled_plan(tmp_path, 0.1)))
    assert code == 1
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "upload rejected MAV_MISSION_INVALID: " in lines[0], err
    assert "envelope not holdable: x: the 9.0 mm margin" in lines[0] and "widen it to more than 20.0 mm" in lines[0]
    code, again, err = run(capsys, vehicle, "download")
    assert code == 0 and json.loads(again) == json.loads(kept), (again, err)


def test_arming_is_refused_when_a_parameter_makes_the_stored_envelope_unholdable(vehicle, capsys, tmp_path):
    assert run(capsys, vehicle, "upload", str(MISSION))[0] == 0
    try:
        # the paper's unbounded barrier: the 90 mm margin needs a stiffness of 130 1/s^2 > K_crit
        assert run(capsys, vehicle, "params", "set", "POS_XI_BOUND", "0")[0] == 0
        code, _, err = run(capsys, vehicle, "arm")
        assert code == 1
        assert "arm rejected MAV_RESULT_DENIED" in err and "envelope not holdable: x: the 0.090 m margin" in err, err
        assert "set POS_XI_BOUND 1 or widen it to at least 0.153 m" in err
    finally:
        assert run(capsys, vehicle, "params", "set", "POS_XI_BOUND", "1")[0] == 0
