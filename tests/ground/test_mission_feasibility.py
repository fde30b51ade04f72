"""Missions judged at upload: each bad item answers its MISSION_ACK code with a STATUSTEXT naming
the item, and the stored plan stays as it was (downloaded back and compared); a plan that makes
no flight plan is refused at upload; a mission start that cannot be flown is DENIED."""
from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest
from ground_link_sim import item_fields
from ground_wire import wire

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "gcs"))
from gcs_harness import free_port  # noqa: E402

from autopilot.ground.command_protocol import CommandServer, VehicleStatus  # noqa: E402
from autopilot.ground.link import GroundLink, GroundLinkConfig  # noqa: E402
from autopilot.ground.mission_protocol import MissionServer, UploadFailed, UploadState  # noqa: E402
from autopilot.ground.telemetry import Snapshot  # noqa: E402
from autopilot.mission.flight_manager import FlightManager  # noqa: E402
from autopilot.mission.geofence import GeofenceError, fence_from_items  # noqa: E402
from autopilot.mission.nav_plan import GeoHome, NavItemError, item_step  # noqa: E402
from contracts.ground.dialect import mavlink2 as M  # noqa: E402
from contracts.ground.mission_items import renumber  # noqa: E402
from contracts.ground.modes import FlightMode  # noqa: E402

QGC = (255, 190)
SDK = (245, 191)
NAN = math.nan
LAT, LON = 473977420, 85455940          # the default home, degrees * 1e7
REL = M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT


def item(cmd, seq=0, p=(NAN,) * 4, x=LAT, y=LON, z=5.0, frame=REL, mission_type=0):
    return M.MAVLink_mission_item_int_message(1, 1, seq, frame, cmd, 0, 1, *p, x, y, z, mission_type)


def good_plan():
    return renumber([item(22, z=5.0), item(16, p=(1.0, 0.5, NAN, NAN), x=LAT + 100), item(178, p=(1.0, 2.0, -1, 0)),
                     item(16, p=(0.0, 0.0, 0.0, NAN), x=LAT + 200), item(21, x=0, y=0, z=0.0)])


def send(v, msg, t=0.0, who=QGC):
    return v.handle(wire(msg, *who), t)


def kinds(step):
    return [m.get_type() for m in step.messages]


def upload(v, items, t=0.0, who=QGC, mission_type=0):
    step = send(v, M.MAVLink_mission_count_message(1, 1, len(items), mission_type), t, who)
    for it in items:
        step = send(v, it, t, who)
        if "MISSION_ACK" in kinds(step):
            break
    return step


def download(v, mission_type=0, who=SDK):
    """The plan as a ground station reads it back: REQUEST_LIST, REQUEST_INT per item, ACK."""
    count = [m for m in send(v, M.MAVLink_mission_request_list_message(1, 1, mission_type), who=who).messages
             if m.get_type() == "MISSION_COUNT"][0].count
    out = []
    for k in range(count):
        (it,) = send(v, M.MAVLink_mission_request_int_message(1, 1, k, mission_type), who=who).messages
        out.append(item_fields(wire(it, 1, 1)))
    send(v, M.MAVLink_mission_ack_message(1, 1, M.MAV_MISSION_ACCEPTED, mission_type), who=who)
    return out


def text_of(step) -> str:
    chunks = [wire(m, 1, 1) for m in step.messages if m.get_type() == "STATUSTEXT"]
    return "".join(c.text for c in chunks)


def ack_of(step):
    acks = [m for m in step.messages if m.get_type() == "MISSION_ACK"]
    assert len(acks) == 1, kinds(step)
    return acks[0]


BAD_ITEMS = [
    # (what, the bad item at seq 2 of a take-off / waypoint / bad / landing plan, result, words in the reason)
    ("negative acceptance radius", item(16, p=(0.0, -2.25, 0.0, NAN)), M.MAV_MISSION_INVALID_PARAM2,
     "MAV_CMD_NAV_WAYPOINT acceptance radius -2.25 m must be >= 0"),
    ("infinite acceptance radius", item(16, p=(0.0, math.inf, 0.0, NAN)), M.MAV_MISSION_INVALID_PARAM2,
     "acceptance radius inf m"),
    ("negative hold time", item(16, p=(-1.0, 0.0, 0.0, NAN)), M.MAV_MISSION_INVALID_PARAM1,
     "MAV_CMD_NAV_WAYPOINT hold time -1 s must be >= 0"),
    ("infinite yaw", item(16, p=(0.0, 0.0, 0.0, -math.inf)), M.MAV_MISSION_INVALID_PARAM4,
     "yaw (param4) must be finite or NaN"),
    ("latitude 91 deg", item(16, x=910_000_000), M.MAV_MISSION_INVALID_PARAM5_X, "latitude 91 deg out of -90..90"),
    ("longitude 181 deg", item(16, y=1_810_000_000), M.MAV_MISSION_INVALID_PARAM6_Y,
     "longitude 181 deg out of -180..180"),
    ("NaN altitude", item(16, z=NAN), M.MAV_MISSION_INVALID_PARAM7, "altitude z is not finite (nan)"),
    ("infinite altitude", item(16, z=math.inf), M.MAV_MISSION_INVALID_PARAM7, "altitude z is not finite (inf)"),
    ("infinite take-off altitude", item(22, z=-math.inf), M.MAV_MISSION_INVALID_PARAM7,
     "MAV_CMD_NAV_TAKEOFF altitude z is not finite (-inf)"),
    ("unsupported command", item(183, p=(1.0, 1500.0, 0.0, 0.0)), M.MAV_MISSION_UNSUPPORTED,
     "unsupported command MAV_CMD_DO_SET_SERVO"),
    ("unsupported frame", item(16, frame=M.MAV_FRAME_MISSION), M.MAV_MISSION_UNSUPPORTED_FRAME,
     "MAV_CMD_NAV_WAYPOINT frame MAV_FRAME_MISSION (2) is not flown"),
    ("body frame landing point", item(21, frame=M.MAV_FRAME_BODY_FRD), M.MAV_MISSION_UNSUPPORTED_FRAME,
     "MAV_CMD_NAV_LAND frame MAV_FRAME_BODY_FRD (12) is not flown"),
    ("zero speed", item(178, p=(1.0, 0.0, -1.0, 0.0), frame=M.MAV_FRAME_MISSION), M.MAV_MISSION_INVALID_PARAM2,
     "MAV_CMD_DO_CHANGE_SPEED speed 0 m/s must be > 0"),
    ("negative speed", item(178, p=(1.0, -3.0, -1.0, 0.0), frame=M.MAV_FRAME_MISSION), M.MAV_MISSION_INVALID_PARAM2,
     "speed -3 m/s must be > 0 (or -1 / NaN: no change)"),
    ("infinite speed", item(178, p=(1.0, math.inf, -1.0, 0.0), frame=M.MAV_FRAME_MISSION),
     M.MAV_MISSION_INVALID_PARAM2, "speed inf m/s"),
]


@pytest.mark.parametrize("what,bad,result,reason", BAD_ITEMS, ids=[b[0] for b in BAD_ITEMS])
def test_a_bad_item_is_refused_on_arrival_with_its_code_and_the_plan_kept(what, bad, result, reason):
    v = MissionServer(sysid=1)
    assert ack_of(upload(v, good_plan())).type == M.MAV_MISSION_ACCEPTED
    before = download(v)
    plan = renumber([item(22), item(16, x=LAT + 300), bad, item(21, x=0, y=0)])
    step = send(v, M.MAVLink_mission_count_message(1, 1, len(plan), 0), 1.0)
    for k in range(2):
        assert kinds(send(v, plan[k], 1.0)) == ["MISSION_REQUEST_INT"]
    step = send(v, plan[2], 1.0)
    # the answer to the bad item ends the upload: its reason, then the ACK; item 3 is never asked for
    assert kinds(step)[-1] == "MISSION_ACK" and set(kinds(step)[:-1]) == {"STATUSTEXT"}
    ack = ack_of(step)
    assert (ack.type, ack.target_system, ack.target_component, ack.mission_type) == (result, *QGC, 0)
    text = text_of(step)
    assert text.startswith("mission item 2: ") and reason in text, text
    assert isinstance(step.events[0], UploadFailed) and step.events[0].result == result
    assert v.state is UploadState.IDLE
    assert ack_of(send(v, plan[2], 1.5)).type == result       # our ACK lost: the repeat gets it again
    assert download(v) == before                               # nothing changed onboard


def test_items_within_their_rules_are_accepted_verbatim():
    v = MissionServer(sysid=1)
    plan = renumber([item(22, p=(NAN,) * 4), item(16, p=(NAN, NAN, NAN, NAN)), item(16, p=(0.0, 0.0, 0.0, 1.5)),
                     item(178, p=(1.0, -1.0, -1.0, 0.0), frame=M.MAV_FRAME_MISSION),
                     item(178, p=(NAN,) * 4, frame=M.MAV_FRAME_MISSION), item(20, frame=M.MAV_FRAME_MISSION),
                     item(16, x=-900_000_000, y=1_800_000_000, frame=M.MAV_FRAME_GLOBAL_INT),
                     item(16, x=12_000, y=-5_000, z=-3.0, frame=M.MAV_FRAME_LOCAL_NED),
                     item(21, x=0, y=0, z=NAN, frame=M.MAV_FRAME_MISSION)])
    assert ack_of(upload(v, plan)).type == M.MAV_MISSION_ACCEPTED
    assert download(v) == [item_fields(wire(i, *QGC)) for i in plan]


def test_the_legacy_mission_item_is_judged_as_the_item_int_it_stands_for():
    v = MissionServer(sysid=1)
    upload(v, good_plan())
    before = download(v)
    send(v, M.MAVLink_mission_count_message(1, 1, 2, 0), 1.0)
    send(v, M.MAVLink_mission_item_message(1, 1, 0, REL, 22, 0, 1, NAN, NAN, NAN, NAN, 47.4, 8.5, 5.0, 0), 1.0)
    step = send(v, M.MAVLink_mission_item_message(1, 1, 1, REL, 16, 0, 1, 0.0, 0.0, 0.0, NAN, 91.0, 8.5, 5.0, 0),
                1.0)
    assert ack_of(step).type == M.MAV_MISSION_INVALID_PARAM5_X and "latitude 91 deg" in text_of(step)
    assert download(v) == before


def test_rally_and_fence_positions_are_judged_with_field_codes():
    v = MissionServer(sysid=1)
    rally = [item(5100, p=(0.0,) * 4, mission_type=2)]
    assert ack_of(upload(v, rally, mission_type=2)).type == M.MAV_MISSION_ACCEPTED
    before = download(v, 2)
    step = upload(v, [item(5100, p=(0.0,) * 4, y=-1_850_000_000, mission_type=2)], 1.0, mission_type=2)
    assert ack_of(step).type == M.MAV_MISSION_INVALID_PARAM6_Y and "MAV_CMD_NAV_RALLY_POINT longitude" in text_of(step)
    step = upload(v, [item(5100, frame=M.MAV_FRAME_MISSION, mission_type=2)], 2.0, mission_type=2)
    assert ack_of(step).type == M.MAV_MISSION_UNSUPPORTED_FRAME
    assert download(v, 2) == before
    step = upload(v, [item(16, mission_type=1)], 3.0, mission_type=1)
    assert ack_of(step).type == M.MAV_MISSION_UNSUPPORTED and "not a fence item" in text_of(step)
    home = GeoHome()
    for fence, code in [([item(5003, p=(10.0, 0, 0, 0), x=950_000_000, mission_type=1)],
                         M.MAV_MISSION_INVALID_PARAM5_X),
                        ([item(5003, p=(10.0, 0, 0, 0), y=1_900_000_000, mission_type=1)],
                         M.MAV_MISSION_INVALID_PARAM6_Y),
                        ([item(5003, p=(-1.0, 0, 0, 0), mission_type=1)], M.MAV_MISSION_INVALID_PARAM1),
                        ([item(5003, p=(10.0, 0, 0, 0), frame=M.MAV_FRAME_LOCAL_NED, mission_type=1)],
                         M.MAV_MISSION_UNSUPPORTED_FRAME)]:
        with pytest.raises(GeofenceError) as err:
            fence_from_items(fence, home)
        assert err.value.result == code, err.value


def test_the_flight_steps_fly_by_the_same_rules():
    """nav_plan refuses what the upload refuses, with the same code and reason (one rule)."""
    for what, bad, result, reason in BAD_ITEMS:
        if bad.command == 183:
            continue                      # never reaches nav_plan: the decoder refuses it first
        with pytest.raises(NavItemError) as err:
            item_step(wire(renumber([bad], 2)[0], *QGC), GeoHome())
        assert err.value.result == result and str(err.value).startswith("mission item 2: ") and \
            reason in str(err.value), (what, err.value)


# ----------------------------------------------------------------------------- the link: whole plans, mode changes

SNAP = Snapshot(1_000_000, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), True, False,
                FlightMode.READY, 0.0, (1.0, 1.0, 1.0), (0.0, 0.0, 0.0), (0, 0, 0), 0, 0, 10, (0, 0, 0), False)


@pytest.fixture
def link():
    """A GroundLink (its sockets bound, its thread not started) with the flight manager's plan check."""
    cfg = GroundLinkConfig(0, gcs_local_port=free_port(), gcs_remote_port=free_port(), api_local_port=free_port(),
                           api_remote_port=free_port())
    gl = GroundLink(cfg, lambda: [], lambda n, v: None)
    flight = FlightManager(None)
    gl.plan_check = lambda pose, mission, nav, seq, rally: flight.mission_plan(pose, mission, nav, seq,
                                                                                 flight.offset_m, rally)
    gl.snapshot = SNAP
    try:
        yield gl
    finally:
        for p in gl.ports:
            p.sock.close()


def command(gl, command_id, *params):
    p = list(params) + [NAN] * (7 - len(params))
    msg = wire(M.MAVLink_command_long_message(1, 1, command_id, 0, *p), *SDK)
    status = VehicleStatus(armed=True, landed=True, mode=FlightMode.READY,
                           mission_items=len(gl.missions.plan()))
    return gl.commands.handle(msg, 0.0, status)


def command_ack(step):
    acks = [m for m in step.messages if m.get_type() == "COMMAND_ACK"]
    assert len(acks) == 1
    return acks[0]


def test_a_plan_that_makes_no_flight_plan_is_refused_at_upload(link):
    assert ack_of(upload(link.missions, good_plan())).type == M.MAV_MISSION_ACCEPTED
    before = download(link.missions)
    after_landing = renumber([item(22), item(21, x=0, y=0), item(16)])
    step = upload(link.missions, after_landing, 1.0)
    assert ack_of(step).type == M.MAV_MISSION_INVALID
    assert "cannot be flown: item 2 follows the landing: a landing ends the plan" in text_of(step)
    under = renumber([item(22, z=0.05), item(21, x=0, y=0)])      # a take-off to 5 cm
    step = upload(link.missions, under, 2.0)
    assert ack_of(step).type == M.MAV_MISSION_INVALID and "take-off altitude 0.050 m is not above" in text_of(step)
    far = renumber([item(22), item(16, x=LAT + 1_000_000), item(21, x=0, y=0)])   # 0.1 deg north: 11 km
    step = upload(link.missions, far, 3.0)
    assert ack_of(step).type == M.MAV_MISSION_INVALID
    text = text_of(step)
    assert text.startswith("mission item 1: position (11131") and "more than 10000 m from home" in text
    assert download(link.missions) == before


def test_a_mission_start_with_no_plan_or_one_that_cannot_be_flown_is_denied(link):
    for cmd_args in [(M.MAV_CMD_DO_SET_MODE, 129.0, 4.0, 4.0), (M.MAV_CMD_MISSION_START, 0.0, 0.0)]:
        step = command(link, *cmd_args)
        assert command_ack(step).result == M.MAV_RESULT_DENIED and step.events == ()
        assert "Mission start denied: no mission loaded" in text_of(step)
    assert ack_of(upload(link.missions, good_plan())).type == M.MAV_MISSION_ACCEPTED
    step = command(link, M.MAV_CMD_DO_SET_MODE, 129.0, 4.0, 4.0)
    assert command_ack(step).result == M.MAV_RESULT_ACCEPTED and len(step.events) == 1
    # what the plan check says now (a parameter or a rally plan changed since the upload)
    link.plan_check = lambda *a: (_ for _ in ()).throw(NavItemError(M.MAV_MISSION_INVALID, 3, "no longer flyable"))
    for cmd_args in [(M.MAV_CMD_DO_SET_MODE, 129.0, 4.0, 4.0), (M.MAV_CMD_MISSION_START, 0.0, 0.0)]:
        step = command(link, *cmd_args)
        assert command_ack(step).result == M.MAV_RESULT_DENIED and step.events == ()
        assert text_of(step) == "Mission start denied: mission item 3: no longer flyable"


def test_a_parameter_that_makes_the_envelope_unholdable_denies_the_mission_start(link):
    """The envelope check at the start sees the parameters now (the memo is keyed on them)."""
    from contracts.ground.mission_items import encode_plan
    from contracts.mission_file import load_mission
    paper = load_mission(Path(__file__).resolve().parents[2] / "missions" / "plans" / "paper_helix.yaml")
    verdict = {"reason": None}
    link.envelope_check = lambda m: verdict["reason"]
    link.snapshot = SNAP._replace(on_ground=False)          # the paper plant: the helix from where it is
    assert ack_of(upload(link.missions, [wire(i, *QGC) for i in encode_plan(paper)])).type == M.MAV_MISSION_ACCEPTED
    verdict["reason"] = "x: the 0.090 m margin at t = 0.00 s needs a position stiffness of 130 1/s^2"
    step = command(link, M.MAV_CMD_DO_SET_MODE, 129.0, 4.0, 4.0)
    assert command_ack(step).result == M.MAV_RESULT_DENIED and step.events == ()
    assert text_of(step) == f"Mission start denied: envelope not holdable: {verdict['reason']}"


def test_the_command_server_asks_its_start_check_at_a_mission_start():
    s = CommandServer(1, uid=1, arm_check=lambda: None, start_check=lambda: "the plan is not flyable")
    st = s.handle(wire(M.MAVLink_command_long_message(1, 1, 300, 0, 0, 0, NAN, NAN, NAN, NAN, NAN), *SDK), 0.0,
                  VehicleStatus(True, True, FlightMode.READY, 3))
    assert command_ack(st).result == M.MAV_RESULT_DENIED and "Mission start denied: the plan is not flyable" in \
        text_of(st)


def test_before_the_first_state_the_plan_is_judged_from_rest_at_home(link):
    link.snapshot = None
    step = upload(link.missions, renumber([item(22), item(21, x=0, y=0), item(16)]))
    assert ack_of(step).type == M.MAV_MISSION_INVALID and "item 2 follows the landing" in text_of(step)
    assert ack_of(upload(link.missions, good_plan(), 1.0)).type == M.MAV_MISSION_ACCEPTED


def test_the_links_fence_answers_the_field_at_fault(link):
    good = [item(5003, p=(25.0, 0, 0, 0), mission_type=1)]
    assert ack_of(upload(link.missions, good, mission_type=1)).type == M.MAV_MISSION_ACCEPTED
    before = download(link.missions, 1)
    step = upload(link.missions, [item(5003, p=(-1.0, 0, 0, 0), mission_type=1)], 1.0, mission_type=1)
    assert ack_of(step).type == M.MAV_MISSION_INVALID_PARAM1
    assert text_of(step) == "mission item 0: circle radius param1 must be > 0 m, got -1"
    step = upload(link.missions, [item(5003, p=(25.0, 0, 0, 0), x=-910_000_000, mission_type=1)], 2.0,
                  mission_type=1)
    assert ack_of(step).type == M.MAV_MISSION_INVALID_PARAM5_X and "latitude -91 deg" in text_of(step)
    assert download(link.missions, 1) == before
