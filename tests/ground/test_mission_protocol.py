"""Vehicle side of the mission protocol: every handshake and error path, without sockets."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from ground_link_sim import item_fields
from ground_wire import wire

from autopilot.ground.mission_protocol import (CurrentChanged, MissionServer, PlanAccepted, PlanCleared,
                                               UploadFailed, UploadState)
from contracts.ground.dialect import mavlink2
from contracts.ground.mission_items import encode_plan, renumber
from contracts.ground.mission_transfer import ITEM_TIMEOUT_S, MAX_RETRIES
from contracts.mission_file import load_mission

PAPER = Path(__file__).resolve().parents[2] / "missions" / "plans" / "paper_helix.yaml"
QGC = (255, 190)
SDK = (245, 191)
M = mavlink2


def nav(cmd, seq=0, mission_type=0, p=(math.nan,) * 4, z=5.0):
    return M.MAVLink_mission_item_int_message(1, 1, seq, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, cmd, 0, 1, *p,
                                              473977420, 85455940, z, mission_type)


def nav_plan(n=3):
    return renumber([nav(22)] + [nav(16) for _ in range(n - 2)] + [nav(21)])


def send(v, msg, t=0.0, who=QGC):
    return v.handle(wire(msg, *who), t)


def kinds(step):
    return [m.get_type() for m in step.messages]


def only(step, kind):
    found = [m for m in step.messages if m.get_type() == kind]
    assert len(found) == 1, kinds(step)
    return found[0]


def upload(v, items, t=0.0, who=QGC, mission_type=0):
    """Full upload; returns the last Step."""
    step = send(v, M.MAVLink_mission_count_message(1, 1, len(items), mission_type), t, who)
    for it in items:
        step = send(v, it, t, who)
    return step


def test_upload_handshake_addresses_requester_and_replaces_plan():
    v = MissionServer(sysid=1)
    items = nav_plan(3)
    s = send(v, M.MAVLink_mission_count_message(1, 1, 3, 0))
    req = only(s, "MISSION_REQUEST_INT")
    assert (req.target_system, req.target_component, req.seq, req.mission_type) == (255, 190, 0, 0)
    assert v.state is UploadState.RECEIVING
    assert only(send(v, items[0]), "MISSION_REQUEST_INT").seq == 1
    assert only(send(v, items[1]), "MISSION_REQUEST_INT").seq == 2
    s = send(v, items[2])
    ack = only(s, "MISSION_ACK")
    assert (ack.type, ack.target_system, ack.target_component) == (M.MAV_MISSION_ACCEPTED, 255, 190)
    cur = only(s, "MISSION_CURRENT")
    assert (cur.seq, cur.total, cur.mission_state) == (0, 3, M.MISSION_STATE_NOT_STARTED)
    assert [type(e) for e in s.events] == [PlanAccepted, CurrentChanged]
    assert [item_fields(i) for i in v.plan()] == [item_fields(wire(i, *QGC)) for i in items]
    assert math.isnan(v.plan()[0].param1)      # NaN stored verbatim
    assert v.state is UploadState.IDLE


def test_out_of_sequence_item_dropped_and_expected_re_requested_duplicates_ignored():
    v = MissionServer(sysid=1)
    items = nav_plan(3)
    send(v, M.MAVLink_mission_count_message(1, 1, 3, 0))
    assert only(send(v, items[2]), "MISSION_REQUEST_INT").seq == 0        # ahead: dropped, 0 again
    assert only(send(v, items[0]), "MISSION_REQUEST_INT").seq == 1
    assert send(v, items[0]).messages == ()                                # duplicate: silent
    assert only(send(v, M.MAVLink_mission_count_message(1, 1, 3, 0)), "MISSION_REQUEST_INT").seq == 1
    send(v, items[1])
    assert only(send(v, items[2]), "MISSION_ACK").type == M.MAV_MISSION_ACCEPTED
    assert [i.seq for i in v.plan()] == [0, 1, 2]


def test_item_timeout_re_requests_five_times_then_cancels_keeping_old_plan():
    v = MissionServer(sysid=1)
    upload(v, nav_plan(3))
    old = v.plan()
    send(v, M.MAVLink_mission_count_message(1, 1, 4, 0), t=10.0)
    assert v.tick(10.0 + ITEM_TIMEOUT_S - 1e-6).messages == ()
    for k in range(1, MAX_RETRIES + 1):   # nothing came: the re-requests alternate with the legacy kind
        s = v.tick(10.0 + k * ITEM_TIMEOUT_S)
        assert kinds(s) == ["MISSION_REQUEST" if k % 2 else "MISSION_REQUEST_INT"] and s.messages[0].seq == 0
    s = v.tick(10.0 + (MAX_RETRIES + 1) * ITEM_TIMEOUT_S)      # 1.5 s after the COUNT
    assert kinds(s) == ["STATUSTEXT", "MISSION_ACK"]
    assert only(s, "MISSION_ACK").type == M.MAV_MISSION_OPERATION_CANCELLED
    assert isinstance(s.events[0], UploadFailed)
    assert v.plan() == old and v.state is UploadState.IDLE


def test_rejected_plan_answers_code_and_reason_and_keeps_old_plan():
    v = MissionServer(sysid=1)
    upload(v, nav_plan(3))
    old = v.plan()
    items = [wire(i, *QGC) for i in encode_plan(load_mission(PAPER))]
    bad = list(items)
    b = bad[0]
    bad[0] = M.MAVLink_mission_item_int_message(1, 1, 0, b.frame, b.command, 0, 1, b.param1, math.nan, b.param3,
                                                b.param4, b.x, b.y, b.z, 0)
    s = upload(v, bad, t=1.0)
    assert kinds(s)[-1] == "MISSION_ACK" and set(kinds(s)[:-1]) == {"STATUSTEXT"}
    assert only(s, "MISSION_ACK").type == M.MAV_MISSION_INVALID_PARAM2
    chunks = [wire(m, 1, 1) for m in s.messages[:-1]]          # long reasons are chunked (id, chunk_seq)
    assert [c.chunk_seq for c in chunks] == list(range(len(chunks))) and len({c.id for c in chunks}) == 1
    text = "".join(c.text for c in chunks)
    assert text.startswith("mission item 0:") and "param2 is not finite" in text
    assert isinstance(s.events[0], UploadFailed) and s.events[0].result == M.MAV_MISSION_INVALID_PARAM2
    assert v.plan() == old
    s = upload(v, items, t=2.0)                       # the good one is accepted and decoded
    assert only(s, "MISSION_ACK").type == M.MAV_MISSION_ACCEPTED
    mission, navs = v.decoded()
    assert mission.helix.radius_m == 0.5 and navs == []


def test_uploads_and_clears_denied_while_flag_set():
    v = MissionServer(sysid=1)
    upload(v, nav_plan(3))
    v.uploads_denied = "vehicle is flying"
    s = send(v, M.MAVLink_mission_count_message(1, 1, 3, 0))
    assert only(s, "MISSION_ACK").type == M.MAV_MISSION_DENIED and "flying" in only(s, "STATUSTEXT").text
    s = send(v, M.MAVLink_mission_clear_all_message(1, 1, 0))
    assert only(s, "MISSION_ACK").type == M.MAV_MISSION_DENIED
    assert len(v.plan()) == 3 and v.state is UploadState.IDLE
    v.uploads_denied = None
    assert only(send(v, M.MAVLink_mission_count_message(1, 1, 3, 0)), "MISSION_REQUEST_INT").seq == 0


def test_clear_all_and_count_zero_clear_and_types_are_separate():
    v = MissionServer(sysid=1)
    upload(v, nav_plan(3))
    fence = renumber([nav(M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, mission_type=1, p=(4, 0, 0, 0))
                      for _ in range(4)])
    assert only(upload(v, fence, mission_type=1), "MISSION_ACK").type == M.MAV_MISSION_ACCEPTED
    assert len(v.plan(0)) == 3 and len(v.plan(1)) == 4
    s = send(v, M.MAVLink_mission_clear_all_message(1, 1, 1))
    assert only(s, "MISSION_ACK").mission_type == 1 and v.plan(1) == () and len(v.plan(0)) == 3
    s = send(v, M.MAVLink_mission_count_message(1, 1, 0, 0))
    assert only(s, "MISSION_ACK").type == M.MAV_MISSION_ACCEPTED and v.plan(0) == ()
    assert PlanCleared(0) in s.events and only(s, "MISSION_CURRENT").mission_state == M.MISSION_STATE_NO_MISSION
    upload(v, nav_plan(3)); upload(v, fence, mission_type=1)
    s = send(v, M.MAVLink_mission_clear_all_message(1, 1, M.MAV_MISSION_TYPE_ALL))
    assert only(s, "MISSION_ACK").mission_type == M.MAV_MISSION_TYPE_ALL
    assert v.plan(0) == () and v.plan(1) == ()


def test_fence_and_rally_reject_foreign_items_and_rally_is_stored():
    v = MissionServer(sysid=1)
    s = upload(v, renumber([nav(16, mission_type=1)]), mission_type=1)
    assert only(s, "MISSION_ACK").type == M.MAV_MISSION_UNSUPPORTED and v.plan(1) == ()
    s = upload(v, renumber([nav(16, mission_type=2)]), mission_type=2)
    assert only(s, "MISSION_ACK").type == M.MAV_MISSION_UNSUPPORTED and v.plan(2) == ()
    rally = renumber([nav(M.MAV_CMD_NAV_RALLY_POINT, mission_type=2), nav(M.MAV_CMD_NAV_RALLY_POINT, mission_type=2)])
    s = upload(v, rally, mission_type=2)
    assert only(s, "MISSION_ACK").type == M.MAV_MISSION_ACCEPTED and len(v.plan(2)) == 2
    s = send(v, M.MAVLink_mission_clear_all_message(1, 1, M.MAV_MISSION_TYPE_ALL))
    assert v.plan(2) == ()


def test_download_list_items_legacy_request_and_bad_seq():
    v = MissionServer(sysid=1)
    upload(v, nav_plan(3))
    s = send(v, M.MAVLink_mission_request_list_message(1, 1, 0), who=SDK)
    c = only(s, "MISSION_COUNT")
    assert (c.count, c.target_system, c.target_component) == (3, 245, 191)
    it = only(send(v, M.MAVLink_mission_request_int_message(1, 1, 1, 0), who=SDK), "MISSION_ITEM_INT")
    assert (it.seq, it.command, it.target_system, it.target_component) == (1, 16, 245, 191)
    assert math.isnan(it.param1) and it.x == 473977420
    legacy = send(v, M.MAVLink_mission_request_message(1, 1, 2, 0), who=SDK)
    assert kinds(legacy) == ["MISSION_ITEM_INT"] and legacy.messages[0].seq == 2
    bad = send(v, M.MAVLink_mission_request_int_message(1, 1, 3, 0), who=SDK)
    assert only(bad, "MISSION_ACK").type == M.MAV_MISSION_INVALID_SEQUENCE
    assert send(v, M.MAVLink_mission_ack_message(1, 1, 0, 0), who=SDK).messages == ()


def test_download_snapshot_is_not_mixed_with_a_concurrent_upload():
    v = MissionServer(sysid=1)
    upload(v, nav_plan(3))
    send(v, M.MAVLink_mission_request_list_message(1, 1, 0), who=SDK)
    upload(v, nav_plan(5), t=0.1)                         # QGC replaces the plan meanwhile
    assert len(v.plan()) == 5
    got = [only(send(v, M.MAVLink_mission_request_int_message(1, 1, k, 0), 0.2, SDK), "MISSION_ITEM_INT").command
           for k in range(3)]
    assert got == [22, 16, 21]                            # the old 3-item plan, consistently
    send(v, M.MAVLink_mission_ack_message(1, 1, 0, 0), 0.3, SDK)
    assert only(send(v, M.MAVLink_mission_request_int_message(1, 1, 2, 0), 0.4, SDK), "MISSION_ITEM_INT").command == 16


@pytest.mark.parametrize("ts,tc,answered", [(1, 1, True), (1, 0, True), (0, 0, True), (2, 1, False), (1, 5, False)])
def test_targets_accepted_only_for_us(ts, tc, answered):
    v = MissionServer(sysid=1)
    s = send(v, M.MAVLink_mission_request_list_message(ts, tc, 0))
    assert bool(s.messages) is answered


def test_set_current_and_progress_hooks():
    v = MissionServer(sysid=1)
    upload(v, nav_plan(3))
    s = send(v, M.MAVLink_mission_set_current_message(1, 1, 2))
    assert only(s, "MISSION_CURRENT").seq == 2 and s.events == (CurrentChanged(2),)
    s = send(v, M.MAVLink_mission_set_current_message(1, 1, 9))
    assert kinds(s) == ["STATUSTEXT"] and v.current_seq == 2
    assert v.set_current(2).events == ()                  # no change, no event
    assert only(v.item_reached(1), "MISSION_ITEM_REACHED").seq == 1
    s = v.set_mission_state(M.MISSION_STATE_ACTIVE)
    assert only(s, "MISSION_CURRENT").mission_state == M.MISSION_STATE_ACTIVE
    assert v.set_mission_state(M.MISSION_STATE_ACTIVE).messages == ()


def test_second_gcs_is_denied_while_busy_and_lost_final_ack_is_repeated():
    v = MissionServer(sysid=1)
    items = nav_plan(3)
    send(v, M.MAVLink_mission_count_message(1, 1, 3, 0))
    s = send(v, M.MAVLink_mission_count_message(1, 1, 2, 0), who=SDK)
    ack = only(s, "MISSION_ACK")
    assert (ack.type, ack.target_system) == (M.MAV_MISSION_DENIED, 245)
    assert send(v, items[0], who=SDK).messages == ()      # items from the other GCS are not used
    for it in items:
        s = send(v, it)
    assert only(s, "MISSION_ACK").type == M.MAV_MISSION_ACCEPTED
    again = send(v, items[2], t=0.5)                       # our ACK was lost: the GCS repeats the item
    assert only(again, "MISSION_ACK").type == M.MAV_MISSION_ACCEPTED and again.events == ()
    v.tick(5.0)
    assert send(v, items[2], t=5.0).messages == ()         # memory of the ACK expires


def test_gcs_cancel_keeps_old_plan():
    v = MissionServer(sysid=1)
    upload(v, nav_plan(3))
    send(v, M.MAVLink_mission_count_message(1, 1, 5, 0))
    send(v, nav_plan(5)[0])
    s = send(v, M.MAVLink_mission_ack_message(1, 1, M.MAV_MISSION_OPERATION_CANCELLED, 0))
    assert isinstance(s.events[0], UploadFailed) and len(v.plan()) == 3 and v.state is UploadState.IDLE


def test_too_many_items_is_no_space():
    v = MissionServer(sysid=1)
    s = send(v, M.MAVLink_mission_count_message(1, 1, 5000, 0))
    assert only(s, "MISSION_ACK").type == M.MAV_MISSION_NO_SPACE


def test_a_partner_that_answers_only_the_legacy_request_uploads_with_mission_item():
    """MAVProxy 1.8: MISSION_REQUEST_INT goes unanswered; the re-request is MISSION_REQUEST, the
    answer a float MISSION_ITEM; from then on legacy requests; stored as the ITEM_INT it means."""
    v = MissionServer(sysid=1)
    plan = nav_plan(3)
    s = send(v, M.MAVLink_mission_count_message(1, 1, 3, 0), t=0.0)
    assert kinds(s) == ["MISSION_REQUEST_INT"]
    s = v.tick(ITEM_TIMEOUT_S)
    assert kinds(s) == ["MISSION_REQUEST"] and s.messages[0].seq == 0
    for k, it in enumerate(plan):
        legacy = M.MAVLink_mission_item_message(1, 1, k, it.frame, it.command, 0, 1, it.param1, it.param2,
                                                it.param3, it.param4, it.x / 1e7, it.y / 1e7, it.z, 0)
        s = send(v, legacy, t=ITEM_TIMEOUT_S + 0.01 * (k + 1))
        if k < 2:
            assert kinds(s) == ["MISSION_REQUEST"] and s.messages[0].seq == k + 1
    assert only(s, "MISSION_ACK").type == M.MAV_MISSION_ACCEPTED
    got = v.plan()
    f32 = lambda e7: round(float(np.float32(e7 / 1e7)) * 1e7)   # MISSION_ITEM carries float32 degrees  # noqa: E731
    assert [(g.seq, g.frame, g.command, g.x, g.y, g.z) for g in got] == \
        [(k, it.frame, it.command, f32(it.x), f32(it.y), it.z) for k, it in enumerate(plan)]
