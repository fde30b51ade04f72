"""GCS mission client against the vehicle machine, in memory, on clean and lossy links."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from ground_link_sim import LossyLink, item_fields, run
from ground_wire import wire

from autopilot.ground.mission_protocol import MissionServer
from contracts.ground.dialect import mavlink2 as M
from contracts.ground.mission_items import encode_plan, renumber
from contracts.ground.mission_transfer import ITEM_TIMEOUT_S, MAX_RETRIES
from contracts.mission_file import load_mission
from gcs.mission_client import ClientState, MissionClient

PAPER = Path(__file__).resolve().parents[2] / "missions" / "plans" / "paper_helix.yaml"
GCS = (255, 190)
VEH = (1, 1)


def nav(cmd, p=(math.nan,) * 4):
    return M.MAVLink_mission_item_int_message(0, 0, 0, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, cmd, 0, 1, *p,
                                              473977420, 85455940, 5.0, 0)


def paper_plan():
    return encode_plan(load_mission(PAPER), [nav(22)], [nav(16, (0.0, math.nan, 0.0, 1.0)), nav(21)])


def wired(rng=None, **loss):
    return LossyLink(GCS, rng, **loss), LossyLink(VEH, rng, **loss)


def as_received(items):
    return [item_fields(wire(i, *GCS)) for i in items]


def test_clean_upload_then_download_returns_the_plan_verbatim_and_clear_empties_it():
    v, c = MissionServer(1), MissionClient(1)
    items = paper_plan()
    up, down = wired()
    run(v, c, c.start_upload(items, 0.0), up, down)
    assert c.result.ok and c.result.result_name == "MAV_MISSION_ACCEPTED"
    assert [item_fields(i) for i in v.plan()] == as_received(items)
    run(v, c, c.start_download(1.0), up, down, t0_s=1.0)
    assert c.result.ok and c.result.operation == "download"
    assert [item_fields(i) for i in c.result.items] == as_received(items)
    mission, navs = v.decoded()
    ref = load_mission(PAPER)
    assert mission.helix == ref.helix and [n.command for n in navs] == [22, 16, 21]   # helix values exact in float32
    assert mission.envelope[0].upper.constant_m == float(np.float32(0.6)) != 0.6        # float32 on the wire
    run(v, c, c.start_clear(2.0), up, down, t0_s=2.0)
    assert c.result.ok and v.plan() == ()
    run(v, c, c.start_download(3.0), up, down, t0_s=3.0)
    assert c.result.ok and c.result.items == ()


def test_rejection_reaches_the_client_with_code_name_and_reason():
    v, c = MissionServer(1), MissionClient(1)
    items = paper_plan()
    b = items[1]        # the helix item (after the takeoff)
    items[1] = M.MAVLink_mission_item_int_message(0, 0, 1, b.frame, b.command, 0, 1, -0.5, b.param2, b.param3,
                                                  b.param4, b.x, b.y, b.z, 0)
    up, down = wired()
    run(v, c, c.start_upload(items, 0.0), up, down)
    assert not c.result.ok and c.result.result_name == "MAV_MISSION_INVALID_PARAM1"
    assert "helix.radius_m" in c.result.reason and "mission item 1" in c.result.reason
    assert v.plan() == ()


def test_denied_upload_names_denied():
    v, c = MissionServer(1), MissionClient(1)
    v.uploads_denied = "armed"
    up, down = wired()
    run(v, c, c.start_upload(paper_plan(), 0.0), up, down)
    assert (c.result.ok, c.result.result_name) == (False, "MAV_MISSION_DENIED") and "armed" in c.result.reason


def test_silent_vehicle_times_out_naming_what_was_awaited_after_five_resends():
    c = MissionClient(1)
    first = c.start_upload(paper_plan(), 0.0)
    assert [m.get_type() for m in first.messages] == ["MISSION_COUNT"]
    resent = []
    t = 0.0
    while c.result is None:
        t = round(t + 0.01, 9)
        resent += c.tick(t).messages
    assert [m.get_type() for m in resent] == ["MISSION_COUNT"] * MAX_RETRIES
    assert t == pytest.approx((MAX_RETRIES + 1) * ITEM_TIMEOUT_S, abs=0.011)
    assert c.result.result_name == "TIMEOUT" and c.result.reason == "timeout awaiting MISSION_REQUEST_INT 0"
    assert c.state is ClientState.IDLE


def test_download_timeout_names_the_missing_item():
    v, c = MissionServer(1), MissionClient(1)
    up, down = wired()
    run(v, c, c.start_upload(paper_plan(), 0.0), up, down)
    step = c.start_download(1.0)
    count = v.handle(wire(step.messages[0], *GCS), 1.0).messages[0]
    req = c.handle(wire(count, *VEH), 1.0).messages[0]
    item0 = v.handle(wire(req, *GCS), 1.0).messages[0]
    c.handle(wire(item0, *VEH), 1.0)                       # then the vehicle goes silent
    t = 1.0
    while c.result is None:
        t = round(t + 0.01, 9)
        c.tick(t)
    assert c.result.reason == "timeout awaiting MISSION_ITEM_INT 1" and not c.result.ok


def test_messages_from_other_systems_are_ignored():
    c = MissionClient(1)
    c.start_download(0.0)
    other = wire(M.MAVLink_mission_count_message(255, 190, 3, 0), 2, 1)
    assert c.handle(other, 0.0).messages == () and c.state is ClientState.LISTING


@pytest.mark.parametrize("seed", range(12))
def test_lossy_link_upload_completes_identically_or_fails_cleanly(seed):
    """20 % drops, 10 % duplicates, 0..40 ms delays (reordering). Never a half-written plan."""
    rng = np.random.default_rng(seed)
    v, c = MissionServer(1), MissionClient(1)
    old = renumber([nav(22), nav(21)])
    up, down = wired()
    run(v, c, c.start_upload(old, 0.0), up, down)
    assert c.result.ok
    new = paper_plan()
    up, down = wired(rng, p_drop=0.2, p_dup=0.1, max_delay_s=0.04)
    run(v, c, c.start_upload(new, 1.0), up, down, t0_s=1.0, t_end_s=40.0)
    assert c.result is not None
    stored = [item_fields(i) for i in v.plan()]
    assert stored in (as_received(old), as_received(new))      # atomic: old or new, nothing between
    if c.result.ok:
        assert stored == as_received(new)
    else:
        assert c.result.result_name in ("TIMEOUT", "MAV_MISSION_OPERATION_CANCELLED")
    assert up.dropped + down.dropped > 0                        # the link really lost messages
    # and the plan downloads back identically over the same lossy link
    run(v, c, c.start_download(50.0), up, down, t0_s=50.0, t_end_s=90.0)
    if c.result.ok:
        assert [item_fields(i) for i in c.result.items] == stored


def test_lossy_links_mostly_succeed():
    """At 20 % loss, 5 retries per step should make failures rare (a regression guard on retries)."""
    ok = 0
    for seed in range(100, 110):
        rng = np.random.default_rng(seed)
        v, c = MissionServer(1), MissionClient(1)
        up, down = wired(rng, p_drop=0.2, p_dup=0.1, max_delay_s=0.04)
        run(v, c, c.start_upload(paper_plan(), 0.0), up, down, t_end_s=40.0)
        ok += c.result.ok and len(v.plan()) == 19
    assert ok >= 9


def test_very_lossy_link_exercises_clean_failures():
    """At 45 % loss some transfers must give up; every one that does leaves old-or-new, never a mix."""
    failures = 0
    for seed in range(20):
        rng = np.random.default_rng(1000 + seed)
        v, c = MissionServer(1), MissionClient(1)
        new = paper_plan()
        up, down = wired(rng, p_drop=0.45, p_dup=0.1, max_delay_s=0.04)
        run(v, c, c.start_upload(new, 0.0), up, down, t_end_s=60.0)
        stored = [item_fields(i) for i in v.plan()]
        assert stored in ([], as_received(new))
        if c.result.ok:
            assert stored == as_received(new)
        else:
            failures += 1
            assert c.result.result_name in ("TIMEOUT", "MAV_MISSION_OPERATION_CANCELLED")
            assert c.result.result_name != "TIMEOUT" or c.result.reason.startswith("timeout awaiting MISSION_")
    assert failures >= 1
