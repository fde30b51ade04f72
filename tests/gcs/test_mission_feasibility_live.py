"""Missions judged at upload, against one real vehicle (hexa-sim + hexa-autopilot --ground, rigid
plant resting on its ground) driven by raw pymavlink on its GCS link: with no plan, a mission
start (DO_SET_MODE AUTO.MISSION, MISSION_START) is DENIED with its reason and the mode stays; a
good plan is accepted; a bad item, then a plan that makes no flight plan, are refused at upload
with their MISSION_ACK code and STATUSTEXT, and the good plan is what downloads back after each;
a PARAM_SET that makes the stored helix envelope unholdable denies the mission start.
Tests run in file order on the one vehicle."""
from __future__ import annotations

import math
import os
import time

import pytest

os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402

from contracts.ground.dialect import mavlink2 as M  # noqa: E402
from contracts.ground.mission_items import encode_plan  # noqa: E402
from contracts.ground.modes import FlightMode, mode_from_custom  # noqa: E402
from contracts.mission_file import load_mission  # noqa: E402
from gcs_harness import REPO, start_vehicle, stop_vehicle, wait_for  # noqa: E402

LAT, LON = 473977420, 85455940
REL = M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
NAN = math.nan


def item(seq, cmd, p=(NAN,) * 4, x=LAT, y=LON, z=3.0, frame=REL):
    return M.MAVLink_mission_item_int_message(1, 1, seq, frame, cmd, 0, 1, *p, x, y, z, 0)


GOOD = [item(0, 22, z=3.0), item(1, 16, (0.0, 1.0, 0.0, NAN), LAT + 200, LON + 150, 3.25),
        item(2, 178, (1.0, 1.5, -1.0, 0.0), 0, 0, 0.0, M.MAV_FRAME_MISSION),
        item(3, 16, (0.0, 0.5, 0.0, NAN), LAT + 100, LON + 300, 2.875), item(4, 21, x=0, y=0, z=0.0)]


def fields(it) -> tuple:
    vals = (it.seq, it.frame, it.command, it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z)
    return tuple("nan" if isinstance(v, float) and math.isnan(v) else v for v in vals)


class Gcs:
    """Raw pymavlink on the vehicle's GCS telemetry port (it answers the vehicle's GCS socket)."""

    def __init__(self, port: int) -> None:
        self.m = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255, source_component=190)

    def recv(self, kinds: set[str], timeout_s: float):
        """The next message of one of ``kinds`` from system 1 within ``timeout_s`` (None if none);
        STATUSTEXTs on the way are kept in ``texts``."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            msg = self.m.recv_match(blocking=True, timeout=0.05)
            if msg is None or msg.get_srcSystem() != 1:
                continue
            kind = msg.get_type()
            if kind == "STATUSTEXT":
                self.texts.append(msg.text)
            if kind in kinds:
                return msg
        return None

    def mode(self) -> FlightMode | None:
        hb = self.recv({"HEARTBEAT"}, 5.0)
        assert hb is not None, "no HEARTBEAT"
        return mode_from_custom(hb.custom_mode)

    def command(self, cmd: int, *params: float):
        """COMMAND_LONG (retried with confirmation + 1) -> its COMMAND_ACK and the STATUSTEXTs before it."""
        self.texts: list[str] = []
        p = list(params) + [NAN] * (7 - len(params))
        for k in range(5):
            self.m.mav.command_long_send(1, 1, cmd, k, *p)
            end = time.monotonic() + 1.0
            while time.monotonic() < end:
                ack = self.recv({"COMMAND_ACK"}, end - time.monotonic())
                if ack is not None and ack.command == cmd:
                    return ack
        raise AssertionError(f"no COMMAND_ACK for command {cmd}")

    def upload(self, items):
        """MISSION_COUNT, each requested item, to the MISSION_ACK; returns it (STATUSTEXTs in ``texts``)."""
        self.texts = []
        self.m.mav.mission_count_send(1, 1, len(items), 0)
        for _ in range(len(items) + 10):
            msg = self.recv({"MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"}, 3.0)
            assert msg is not None, "the vehicle stopped answering the upload"
            if msg.get_type() == "MISSION_ACK":
                return msg
            self.m.mav.send(items[msg.seq])
        raise AssertionError("upload did not end with a MISSION_ACK")

    def download(self) -> list[tuple]:
        self.texts = []
        self.m.mav.mission_request_list_send(1, 1, 0)
        count = self.recv({"MISSION_COUNT"}, 3.0)
        assert count is not None, "no MISSION_COUNT"
        out = []
        for seq in range(count.count):
            for _ in range(5):
                self.m.mav.mission_request_int_send(1, 1, seq, 0)
                it = self.recv({"MISSION_ITEM_INT"}, 1.0)
                if it is not None and it.seq == seq:
                    out.append(fields(it))
                    break
            else:
                raise AssertionError(f"item {seq} never came")
        self.m.mav.mission_ack_send(1, 1, M.MAV_MISSION_ACCEPTED, 0)
        return out

    def close(self) -> None:
        self.m.close()


@pytest.fixture(scope="module")
def vehicle(tmp_path_factory):
    d = tmp_path_factory.mktemp("feasibility")
    v = start_vehicle(d, "fleet_flight.yaml", "paper_helix_fleet.yaml")
    gcs = None
    try:
        gcs = Gcs(v.telemetry_port)
        gcs.texts = []

        def up() -> bool:
            assert all(p.poll() is None for p in v.procs), (d / "autopilot.log").read_text()[-3000:]
            gcs.m.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            return gcs.recv({"GLOBAL_POSITION_INT"}, 0.2) is not None
        wait_for(up, 60, "the vehicle's position telemetry on its GCS link")
        yield gcs, d
    finally:
        if gcs is not None:
            gcs.close()
        stop_vehicle(v)


def test_with_no_plan_a_mission_start_is_denied_and_the_mode_stays(vehicle):
    gcs, _ = vehicle
    before = gcs.mode()
    for cmd, params in [(M.MAV_CMD_DO_SET_MODE, (129.0, 4.0, 4.0)), (M.MAV_CMD_MISSION_START, (0.0, 0.0))]:
        ack = gcs.command(cmd, *params)
        assert ack.result == M.MAV_RESULT_DENIED, ack
        assert any(t.startswith("Mission start denied: no mission loaded") for t in gcs.texts), gcs.texts
    assert gcs.mode() is before is not FlightMode.MISSION


def test_a_bad_item_is_refused_at_upload_and_the_good_plan_kept(vehicle):
    gcs, _ = vehicle
    ack = gcs.upload(GOOD)
    assert ack.type == M.MAV_MISSION_ACCEPTED, (ack, gcs.texts)
    good = gcs.download()
    assert good == [fields(i) for i in GOOD]
    bad = list(GOOD)
    bad[3] = item(3, 16, (0.0, -2.25, 0.0, NAN), LAT + 100, LON + 300, 2.875)
    ack = gcs.upload(bad)
    assert ack.type == M.MAV_MISSION_INVALID_PARAM2, (ack, gcs.texts)
    assert "mission item 3: MAV_CMD_NAV_WAYPOINT acceptance radius -2.25 m must be >= 0" in "".join(gcs.texts)
    assert gcs.download() == good
    lat91 = list(GOOD)
    lat91[1] = item(1, 16, (0.0, 1.0, 0.0, NAN), 910_000_000, LON, 3.0)
    ack = gcs.upload(lat91)
    assert ack.type == M.MAV_MISSION_INVALID_PARAM5_X and "latitude 91 deg" in "".join(gcs.texts), gcs.texts
    assert gcs.download() == good


def test_a_plan_that_cannot_be_flown_is_refused_at_upload_and_the_good_plan_kept(vehicle):
    gcs, _ = vehicle
    good = gcs.download()
    assert good == [fields(i) for i in GOOD]
    after_landing = [item(0, 22), item(1, 21, x=0, y=0, z=0.0), item(2, 16, x=LAT + 100)]
    ack = gcs.upload(after_landing)
    assert ack.type == M.MAV_MISSION_INVALID, (ack, gcs.texts)
    assert "cannot be flown: item 2 follows the landing" in "".join(gcs.texts), gcs.texts
    assert gcs.download() == good


def test_a_parameter_set_that_makes_the_stored_envelope_unholdable_denies_the_mission_start(vehicle):
    gcs, _ = vehicle
    helix = encode_plan(load_mission(REPO / "missions" / "plans" / "paper_helix_fleet.yaml"))
    for it in helix:
        it.target_system, it.target_component = 1, 1
    ack = gcs.upload(helix)
    assert ack.type == M.MAV_MISSION_ACCEPTED, (ack, gcs.texts)
    before = gcs.mode()

    def set_param(value: float) -> None:
        for _ in range(5):
            gcs.m.mav.param_set_send(1, 1, b"POS_XI_BOUND", value, M.MAV_PARAM_TYPE_REAL32)
            pv = gcs.recv({"PARAM_VALUE"}, 1.0)
            if pv is not None and pv.param_id == "POS_XI_BOUND" and pv.param_value == value:
                return
        raise AssertionError(f"POS_XI_BOUND {value} not confirmed")

    set_param(0.0)      # the paper's unbounded barrier: the 90 mm margin needs more than K_crit
    try:
        ack = gcs.command(M.MAV_CMD_DO_SET_MODE, 129.0, 4.0, 4.0)
        assert ack.result == M.MAV_RESULT_DENIED, ack
        text = "".join(gcs.texts)
        assert text.startswith("Mission start denied: envelope not holdable: x: the 0.090 m margin"), gcs.texts
        assert gcs.mode() is before is not FlightMode.MISSION
    finally:
        set_param(1.0)
