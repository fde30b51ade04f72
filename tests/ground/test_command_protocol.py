"""COMMAND_LONG/INT -> COMMAND_ACK decisions, dedup of retries, replies to REQUEST_MESSAGE."""
from __future__ import annotations

import math

from ground_wire import wire

from autopilot.ground.command_protocol import (ArmRequested, CommandServer, LandRequested, MessageIntervalRequested,
                                               MissionCurrentRequested, MissionStartRequested, ModeRequested,
                                               TakeoffRequested, VehicleStatus)
from contracts.ground.dialect import mavlink2 as M
from contracts.ground.modes import FlightMode

NAN = math.nan
SDK = (245, 191)
HOME = M.MAVLink_home_position_message(473977420, 85455940, 488000, 1.0, -2.0, -3.0, [1.0, 0.0, 0.0, 0.0],
                                       0.0, 0.0, 0.0, 5)
GROUND = VehicleStatus(armed=False, landed=True, mode=FlightMode.READY, mission_items=19, home=HOME)
ARMED = VehicleStatus(armed=True, landed=True, mode=FlightMode.READY, mission_items=19)
FLYING = VehicleStatus(armed=True, landed=False, mode=FlightMode.HOLD, mission_items=19)


def cmd(command, *params, confirmation=0):
    p = list(params) + [NAN] * (7 - len(params))
    return wire(M.MAVLink_command_long_message(1, 1, command, confirmation, *p), *SDK)


def server(refusal=None):
    calls = []

    def check():
        calls.append(1)
        return refusal
    return CommandServer(1, uid=0xABCDEF01, arm_check=check), calls


def ack_of(step):
    acks = [m for m in step.messages if m.get_type() == "COMMAND_ACK"]
    assert len(acks) == 1
    return acks[0]


def test_arm_accepted_addressed_to_requester_with_event():
    s, _ = server()
    st = s.handle(cmd(400, 1.0), 0.0, GROUND)
    a = ack_of(st)
    assert (a.command, a.result, a.target_system, a.target_component) == (400, M.MAV_RESULT_ACCEPTED, 245, 191)
    assert st.events == (ArmRequested(True, False),)


def test_arm_refused_with_reason_from_callback():
    s, calls = server("no valid mission loaded")
    st = s.handle(cmd(400, 1.0), 0.0, GROUND)
    assert ack_of(st).result == M.MAV_RESULT_DENIED and st.events == () and calls == [1]
    assert "no valid mission" in wire(st.messages[0], 1, 1).text


def test_disarm_in_air_rejected_unless_forced():
    s, _ = server()
    assert ack_of(s.handle(cmd(400, 0.0), 0.0, FLYING)).result == M.MAV_RESULT_TEMPORARILY_REJECTED
    st = s.handle(cmd(400, 0.0, 21196.0), 1.0, FLYING)
    assert ack_of(st).result == M.MAV_RESULT_ACCEPTED and st.events == (ArmRequested(False, True),)


def test_retry_with_higher_confirmation_is_not_executed_twice():
    s, calls = server()
    first = s.handle(cmd(400, 1.0, confirmation=0), 0.0, GROUND)
    again = s.handle(cmd(400, 1.0, confirmation=1), 0.5, GROUND)
    assert again.events == () and ack_of(again).result == ack_of(first).result and calls == [1]
    fresh = s.handle(cmd(400, 1.0, confirmation=0), 0.6, GROUND)     # confirmation 0: a new command
    assert fresh.events == (ArmRequested(True, False),) and calls == [1, 1]
    late = s.handle(cmd(400, 1.0, confirmation=1), 10.0, GROUND)     # outside the window: new again
    assert late.events and calls == [1, 1, 1]


def test_takeoff_land_need_armed():
    s, _ = server()
    assert ack_of(s.handle(cmd(22), 0.0, GROUND)).result == M.MAV_RESULT_TEMPORARILY_REJECTED
    st = s.handle(cmd(22, NAN, NAN, NAN, NAN, NAN, NAN, 2.5), 0.0, ARMED)
    assert ack_of(st).result == M.MAV_RESULT_ACCEPTED and st.events == (TakeoffRequested(2.5),)
    assert s.handle(cmd(22, confirmation=0), 1.0, ARMED).events == (TakeoffRequested(None),)
    assert s.handle(cmd(21), 0.0, FLYING).events == (LandRequested(),)


def test_mission_start_and_px4_auto_mission_mode_are_equivalent():
    s, _ = server()
    st = s.handle(cmd(300, 0.0, 5.0), 0.0, ARMED)
    assert ack_of(st).result == M.MAV_RESULT_ACCEPTED and st.events == (MissionStartRequested(0, 5),)
    st = s.handle(cmd(176, 129.0, 4.0, 4.0), 0.0, ARMED)          # MAVSDK start_mission()
    assert ack_of(st).result == M.MAV_RESULT_ACCEPTED and st.events == (MissionStartRequested(0, None),)
    s2, _ = server("envelope not loaded")
    assert ack_of(s2.handle(cmd(176, 129.0, 4.0, 4.0), 0.0, ARMED)).result == M.MAV_RESULT_DENIED
    assert ack_of(s2.handle(cmd(300), 0.0, ARMED)).result == M.MAV_RESULT_DENIED
    empty = VehicleStatus(True, True, FlightMode.READY, 0)
    assert ack_of(s.handle(cmd(300, 0.0), 1.0, empty)).result == M.MAV_RESULT_DENIED
    assert ack_of(s.handle(cmd(300, 0.0, 40.0), 2.0, ARMED)).result == M.MAV_RESULT_DENIED


def test_set_mode_other_modes():
    s, _ = server()
    assert s.handle(cmd(176, 129.0, 4.0, 3.0), 0.0, FLYING).events == (ModeRequested(FlightMode.HOLD),)
    assert ack_of(s.handle(cmd(176, 129.0, 3.0, 0.0), 0.0, FLYING)).result == M.MAV_RESULT_DENIED   # POSCTL
    assert ack_of(s.handle(cmd(176, 0.0, 4.0, 3.0), 1.0, FLYING)).result == M.MAV_RESULT_DENIED     # not custom


def test_request_message_autopilot_version_and_home():
    s, _ = server()
    st = s.handle(cmd(512, 148.0), 0.0, GROUND)
    assert ack_of(st).result == M.MAV_RESULT_ACCEPTED
    av = wire(st.messages[-1], 1, 1)
    assert av.get_type() == "AUTOPILOT_VERSION" and av.uid == 0xABCDEF01
    assert av.capabilities & 4 and av.capabilities & 8192
    st = s.handle(cmd(512, 242.0), 0.0, GROUND)
    home = wire(st.messages[-1], 1, 1)
    assert (home.latitude, home.x, home.y, home.z) == (473977420, 1.0, -2.0, -3.0)   # the telemetry's own home
    booting = VehicleStatus(armed=False, landed=True, mode=FlightMode.READY, mission_items=0)
    assert ack_of(s.handle(cmd(410), 0.0, booting)).result == M.MAV_RESULT_TEMPORARILY_REJECTED
    assert wire(s.handle(cmd(410), 0.0, GROUND).messages[-1], 1, 1).get_type() == "HOME_POSITION"
    assert wire(s.handle(cmd(520, 1.0), 0.0, GROUND).messages[-1], 1, 1).get_type() == "AUTOPILOT_VERSION"
    assert ack_of(s.handle(cmd(512, 9999.0), 0.0, GROUND)).result == M.MAV_RESULT_DENIED


def test_interval_current_and_unknown():
    s, _ = server()
    st = s.handle(cmd(511, 245.0, 1e6), 0.0, GROUND)
    assert st.events == (MessageIntervalRequested(245, 1000000),)
    assert s.handle(cmd(224, 3.0), 0.0, GROUND).events == (MissionCurrentRequested(3),)
    assert ack_of(s.handle(cmd(224, 19.0), 0.0, GROUND)).result == M.MAV_RESULT_DENIED
    assert ack_of(s.handle(cmd(183, 1.0), 0.0, GROUND)).result == M.MAV_RESULT_UNSUPPORTED


def test_command_int_and_targets():
    s, _ = server()
    ci = wire(M.MAVLink_command_int_message(1, 0, 0, 22, 0, 0, NAN, NAN, NAN, NAN, 0, 0, 4.0), *SDK)
    assert s.handle(ci, 0.0, ARMED).events == (TakeoffRequested(4.0),)
    other = wire(M.MAVLink_command_long_message(2, 1, 400, 0, 1.0, *[NAN] * 6), *SDK)
    assert s.handle(other, 0.0, GROUND).messages == ()
