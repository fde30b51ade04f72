"""The raw feed's telemetry from the snapshot (autopilot/ground/telemetry.py, estimator_report.py;
GROUND_LINK.md "Telemetry"): GPS_RAW_INT is the GPS fix, ESTIMATOR_STATUS and SYS_STATUS's health
bits come from the estimator, each message packed and parsed back by pymavlink and compared with
values computed here by hand; the state feed sends no ESTIMATOR_STATUS and keeps its SYS_STATUS.
The arm check's estimator reasons and their COMMAND_ACK (TEMPORARILY_REJECTED)."""
from __future__ import annotations

import math

import pytest
from ground_wire import wire

from autopilot.estimation import ekf_kernel as K
from autopilot.estimation.navigator import EstimatorStatus
from autopilot.ground import estimator_report as E
from autopilot.ground.command_protocol import CommandServer, NotReady, VehicleStatus
from autopilot.ground.telemetry import GpsModel, LinkFigures, Snapshot, messages
from autopilot.mission.nav_plan import GeoHome
from contracts.ground.dialect import mavlink2 as M
from contracts.ground.modes import FlightMode
from contracts.raw_sensors import GpsFix

ORIGIN = GeoHome(47.397742, 8.545594, 488.0)
NAN = math.nan
GOOD = (M.ESTIMATOR_ATTITUDE | M.ESTIMATOR_VELOCITY_HORIZ | M.ESTIMATOR_VELOCITY_VERT | M.ESTIMATOR_POS_HORIZ_REL
        | M.ESTIMATOR_POS_HORIZ_ABS | M.ESTIMATOR_POS_VERT_ABS | M.ESTIMATOR_PRED_POS_HORIZ_REL
        | M.ESTIMATOR_PRED_POS_HORIZ_ABS)   # 0x33F: what an aligned, aided estimator reports
FIX = GpsFix(vehicle=0, time_us=2_320_000, measured_us=2_200_000, lat_e7=473_977_512, lon_e7=85_455_871,
             alt_mm=488_012, vel_ned_cmps=(300, -400, 12), eph_cm=2, epv_cm=4, fix_type=6, satellites=16)
EST = EstimatorStatus(GOOD, 0.25, 0.5, 0.125, 0.75, 0.0123, 0.0456, 0)
S0, S1 = M.MAV_SYS_STATUS_SENSOR_3D_GYRO, M.MAV_SYS_STATUS_SENSOR_3D_ACCEL
GPS, MAG, BARO, AHRS = (M.MAV_SYS_STATUS_SENSOR_GPS, M.MAV_SYS_STATUS_SENSOR_3D_MAG,
                        M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE, M.MAV_SYS_STATUS_AHRS)
PREARM = M.MAV_SYS_STATUS_PREARM_CHECK


def _snap(**kw) -> Snapshot:
    base = dict(time_us=2_468_000, pos_w_m=(0.84, -0.5, 0.01), vel_w_mps=(0.0, 0.0, 0.0), euler_rad=(0.0, 0.0, 0.1),
                omega_b_rps=(0.0, 0.0, 0.0), on_ground=True, armed=False, mode=FlightMode.READY, mission_t_s=0.0,
                margin_frac=(1.0, 1.0, 1.0), error_m=(0.0, 0.0, 0.0), events=(0, 0, 0), bus_tx=0, bus_rx=0,
                ticks=1234, violations=(0, 0, 0), flying_mission=False, gps_fix=FIX, estimator=EST)
    base.update(kw)
    return Snapshot(**base)


def _one(mid: int, s: Snapshot | None, link: LinkFigures = LinkFigures(prearm_ok=True)):
    """The message ``mid`` for ``s`` through MAVLink 2 framing (pymavlink packs and parses it)."""
    msgs = messages(mid, s, ORIGIN, GpsModel(), link)
    assert len(msgs) == 1, msgs
    return wire(msgs[0], 1, 1)


def test_gps_raw_int_is_the_fix_on_the_raw_feed():
    m = _one(M.MAVLINK_MSG_ID_GPS_RAW_INT, _snap())
    assert m.time_usec == 2_320_000                           # the fix's delivery, not the snapshot's time
    assert (m.lat, m.lon, m.alt, m.alt_ellipsoid) == (473_977_512, 85_455_871, 488_012, 488_012)
    assert (m.eph, m.epv, m.fix_type, m.satellites_visible) == (2, 4, 6, 16)
    assert m.vel == 500                                       # hypot(300, -400) cm/s
    # course of (vn, ve) = (3, -4): 360 - atan(4/3) = 306.8699 deg
    assert m.cog == round((360.0 - math.degrees(math.atan(4.0 / 3.0))) * 100) == 30687
    assert (m.h_acc, m.v_acc, m.vel_acc) == (20, 40, 20)      # mm from eph / epv cm; eph per second
    assert (m.hdg_acc, m.yaw) == (0, 0)


def test_gps_raw_int_course_unknown_at_rest_and_speed_clamped():
    rest = _one(M.MAVLINK_MSG_ID_GPS_RAW_INT, _snap(gps_fix=GpsFix(0, 5, 0, 1, 2, 3, (0, 0, 5), 7, 9, 3, 16)))
    assert (rest.vel, rest.cog, rest.fix_type) == (0, 65535, 3)
    east = _one(M.MAVLINK_MSG_ID_GPS_RAW_INT, _snap(gps_fix=GpsFix(0, 5, 0, 1, 2, 3, (0, 1, 0), 7, 9, 3, 16)))
    assert (east.vel, east.cog) == (1, 9000)                  # 1 cm/s east: known, 90 deg
    fast = _one(M.MAVLINK_MSG_ID_GPS_RAW_INT, _snap(gps_fix=GpsFix(0, 5, 0, 1, 2, 3, (-30000, -70000, 0), 7, 9, 3, 16)))
    assert fast.vel == 65534 and fast.cog == round((180.0 + math.degrees(math.atan2(7.0, 3.0))) * 100) % 36000


def test_gps_raw_int_on_the_state_feed_is_the_measured_state():
    """No estimator in the snapshot: the state feed's rule (the snapshot's own position)."""
    s = _snap(gps_fix=None, estimator=None, pos_w_m=(10.0, -20.0, 3.0))
    m = _one(M.MAVLINK_MSG_ID_GPS_RAW_INT, s)
    r = 6378137.0
    assert m.time_usec == s.time_us
    assert m.lat == round((ORIGIN.lat_deg + math.degrees(10.0 / r)) * 1e7)
    assert m.lon == round((ORIGIN.lon_deg + math.degrees(20.0 / (r * math.cos(math.radians(ORIGIN.lat_deg))))) * 1e7)
    assert m.alt == 491_000


def test_estimator_status_fields():
    m = _one(M.MAVLINK_MSG_ID_ESTIMATOR_STATUS, _snap())
    assert m.time_usec == 2_468_000 and m.flags == 0x33F
    assert (m.vel_ratio, m.pos_horiz_ratio, m.pos_vert_ratio, m.mag_ratio) == (0.25, 0.5, 0.125, 0.75)
    assert (m.hagl_ratio, m.tas_ratio) == (0.0, 0.0)
    assert m.pos_horiz_accuracy == pytest.approx(0.0123, rel=1e-7) and m.pos_vert_accuracy == pytest.approx(0.0456,
                                                                                                          rel=1e-7)


def test_no_estimator_status_on_the_state_feed_or_before_the_first_state():
    assert messages(M.MAVLINK_MSG_ID_ESTIMATOR_STATUS, _snap(estimator=None, gps_fix=None), ORIGIN, GpsModel(),
                    LinkFigures()) == []
    assert messages(M.MAVLINK_MSG_ID_ESTIMATOR_STATUS, None, ORIGIN, GpsModel(), LinkFigures()) == []


@pytest.mark.parametrize("flags,fail,unhealthy", [
    (GOOD, 0, 0),
    (GOOD, 1 << 2, GPS),                                        # horizontal position rejected
    (GOOD, 1 << 0, GPS),                                        # horizontal velocity rejected
    (GOOD & ~M.ESTIMATOR_POS_HORIZ_ABS, 0, GPS),                # not aided
    (GOOD, 1 << 5, MAG),                                        # reject_mag_y
    (GOOD, 1 << 7, MAG),                                        # reject_yaw
    (GOOD & ~M.ESTIMATOR_POS_VERT_ABS, 0, BARO),
    (GOOD, 1 << 3, BARO),                                       # height rejected
    (GOOD & ~M.ESTIMATOR_ATTITUDE, 0, AHRS),
    (0, 0, GPS | BARO | AHRS),
])
def test_sys_status_health_from_the_estimator(flags, fail, unhealthy):
    m = _one(M.MAVLINK_MSG_ID_SYS_STATUS, _snap(estimator=EST._replace(flags=flags, innovation_fail_flags=fail)))
    present = S0 | S1 | GPS | MAG | BARO | AHRS | PREARM
    assert m.onboard_control_sensors_present == m.onboard_control_sensors_enabled == present
    assert m.onboard_control_sensors_health == present & ~unhealthy


def test_sys_status_on_the_state_feed_and_with_the_lockstep_link_down():
    state = _one(M.MAVLINK_MSG_ID_SYS_STATUS, _snap(estimator=None, gps_fix=None))
    assert state.onboard_control_sensors_present == S0 | S1 | GPS | PREARM == state.onboard_control_sensors_health
    down = _one(M.MAVLINK_MSG_ID_SYS_STATUS, _snap(link_ok=False))
    assert down.onboard_control_sensors_present == S0 | S1 | GPS | MAG | BARO | AHRS | PREARM
    assert down.onboard_control_sensors_health == PREARM


def test_the_reject_bits_are_the_estimators():
    assert (E.REJECT_HOR_VEL, E.REJECT_VER_VEL, E.REJECT_HOR_POS, E.REJECT_VER_POS, E.REJECT_MAG, E.REJECT_YAW) == (
        K.REJECT_HOR_VEL, K.REJECT_VER_VEL, K.REJECT_HOR_POS, K.REJECT_VER_POS, K.REJECT_MAG, K.REJECT_YAW)
    assert (K.EST_ATTITUDE, K.EST_POS_HORIZ_ABS, K.EST_POS_VERT_ABS) == (
        M.ESTIMATOR_ATTITUDE, M.ESTIMATOR_POS_HORIZ_ABS, M.ESTIMATOR_POS_VERT_ABS)


@pytest.mark.parametrize("flags,acc,words", [
    (GOOD & ~M.ESTIMATOR_ATTITUDE, 0.01, "attitude"),
    (GOOD & ~M.ESTIMATOR_VELOCITY_HORIZ, 0.01, "horizontal velocity"),
    (GOOD & ~M.ESTIMATOR_POS_HORIZ_ABS, 0.01, "horizontal position"),
    (GOOD & ~M.ESTIMATOR_POS_VERT_ABS, 0.01, "vertical position"),
    (GOOD, 5.5, "horizontal accuracy 5.50 m (COM_POS_FS_EPH 5 m)"),
    (GOOD, NAN, "horizontal accuracy"),
])
def test_estimator_arming_problem(flags, acc, words):
    why = E.arming_problem(EST._replace(flags=flags, pos_horiz_accuracy_m=acc), 5.0)
    assert isinstance(why, NotReady) and why.startswith("estimator not ready: ") and words in why


def test_a_valid_estimate_does_not_block_arming():
    assert E.arming_problem(EST, 5.0) is None
    assert E.arming_problem(EST._replace(pos_horiz_accuracy_m=5.0), 5.0) is None


def _cmd(command, *params):
    p = list(params) + [NAN] * (7 - len(params))
    return wire(M.MAVLink_command_long_message(1, 1, command, 0, *p), 245, 191)


def _answer(step):
    [ack] = [m for m in step.messages if m.get_type() == "COMMAND_ACK"]
    texts = [wire(m, 1, 1).text for m in step.messages if m.get_type() == "STATUSTEXT"]
    return ack.result, texts


GROUND = VehicleStatus(armed=False, landed=True, mode=FlightMode.READY, mission_items=3)


def test_arm_and_mission_start_refused_temporarily_while_the_estimator_is_not_ready():
    for reason in (E.NOT_ALIGNED, E.arming_problem(EST._replace(flags=0), 5.0)):
        s = CommandServer(1, 7, lambda r=reason: r)
        result, texts = _answer(s.handle(_cmd(M.MAV_CMD_COMPONENT_ARM_DISARM, 1.0), 0.0, GROUND))
        assert result == M.MAV_RESULT_TEMPORARILY_REJECTED and s.handle(_cmd(400, 1.0), 0.0, GROUND).events == ()
        assert "".join(texts) == f"Arming denied: {reason}"        # in STATUSTEXT chunks of 50 characters
        result, texts = _answer(s.handle(_cmd(M.MAV_CMD_MISSION_START, 0.0, 2.0), 1.0, GROUND))
        assert result == M.MAV_RESULT_TEMPORARILY_REJECTED and texts[0].startswith("Mission start denied: estim")
    other = CommandServer(1, 7, lambda: "no mission loaded")     # other reasons stay DENIED
    assert _answer(other.handle(_cmd(400, 1.0), 0.0, GROUND))[0] == M.MAV_RESULT_DENIED


def test_estimator_status_by_request_message():
    s = CommandServer(1, 7, lambda: None)
    est = messages(M.MAVLINK_MSG_ID_ESTIMATOR_STATUS, _snap(), ORIGIN, GpsModel(), LinkFigures())[0]
    st = s.handle(_cmd(M.MAV_CMD_REQUEST_MESSAGE, 230.0), 0.0, VehicleStatus(False, True, FlightMode.READY, 0,
                                                                            estimator=est))
    assert _answer(st)[0] == M.MAV_RESULT_ACCEPTED
    got = wire(st.messages[-1], 1, 1)
    assert got.get_type() == "ESTIMATOR_STATUS" and got.flags == GOOD
    assert _answer(s.handle(_cmd(512, 230.0), 1.0, GROUND))[0] == M.MAV_RESULT_DENIED   # the state feed: none
