"""Third-party client: MAVSDK 4.x (the `mavsdk` wheel calls the C++ library directly, no
mavsdk_server) connects to a real vehicle's API link, reads telemetry and round-trips the
hexafleet plan (helix 31000 and the user-range envelope items) with mission_raw."""
from __future__ import annotations

import math
import time

import numpy as np
import pytest

mavsdk = pytest.importorskip("mavsdk")

from gcs.plan_file import load_plan  # noqa: E402
from gcs_harness import REPO, start_vehicle, stop_vehicle  # noqa: E402

HELIX = REPO / "missions" / "plans" / "paper_helix.yaml"
FIELDS = ("seq", "frame", "command", "current", "autocontinue", "param1", "param2", "param3", "param4",
          "x", "y", "z", "mission_type")


def _f32(v):
    return float(np.float32(v)) if isinstance(v, float) else v


@pytest.fixture(scope="module")
def system(tmp_path_factory):
    from mavsdk import ComponentType, Configuration, Mavsdk
    v = start_vehicle(tmp_path_factory.mktemp("mavsdk"))
    drone = None
    try:
        drone = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        drone.add_any_connection(f"udpin://127.0.0.1:{v.api_remote_port}")
        sysobj = None
        t0 = time.monotonic()
        while sysobj is None and time.monotonic() - t0 < 60:
            assert all(p.poll() is None for p in v.procs)
            sysobj = drone.first_autopilot(1.0)
        assert sysobj is not None, "MAVSDK found no autopilot within 60 s"
        yield sysobj
    finally:
        stop_vehicle(v)
        if drone is not None:
            drone.destroy()


def test_mavsdk_reads_telemetry(system):
    from mavsdk.plugins.telemetry.telemetry import Telemetry
    assert system.get_system_id() == 1
    tel = Telemetry(system)
    t0 = time.monotonic()
    pos = tel.position()
    while math.isnan(pos.latitude_deg) and time.monotonic() - t0 < 10:
        time.sleep(0.2)
        pos = tel.position()
    # home 47.397742 N, 8.545594 E (GROUND_LINK.md); the vehicle sits within metres of it
    assert pos.latitude_deg == pytest.approx(47.397742, abs=1e-4)
    assert pos.longitude_deg == pytest.approx(8.545594, abs=1e-4)
    assert tel.armed() is False


def test_mavsdk_mission_raw_round_trip_with_user_items(system):
    from mavsdk.plugins.mission_raw.mission_raw import MissionItem, MissionRaw
    mr = MissionRaw(system)
    items = load_plan(HELIX)
    assert items[0].command == 31000
    sent = []
    for k, it in enumerate(items):
        vals = {f: getattr(it, f) for f in FIELDS}
        vals["current"] = 1 if k == 0 else 0      # MAVSDK insists on exactly one current item
        sent.append(vals)
    mr.upload_mission([MissionItem(*[v[f] for f in FIELDS]) for v in sent])
    got = mr.download_mission()
    assert len(got) == len(items)
    for a, v in zip(got, sent):                   # stored and returned verbatim (float32 on the wire)
        assert tuple(_f32(getattr(a, f)) for f in FIELDS) == tuple(_f32(v[f]) for f in FIELDS)
