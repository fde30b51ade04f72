"""The ground link's default telemetry rates (autopilot/GROUND_LINK.md "Telemetry"), shared by the
vehicle that streams them and the report that checks them from a .tlog."""
from __future__ import annotations

from contracts.ground.dialect import mavlink2 as M

#: message id -> default interval [s]; SET_MESSAGE_INTERVAL changes them per link
DEFAULT_INTERVALS_S = {
    M.MAVLINK_MSG_ID_HEARTBEAT: 1.0, M.MAVLINK_MSG_ID_SYS_STATUS: 1.0, M.MAVLINK_MSG_ID_ATTITUDE: 0.05,
    M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 0.05, M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 0.2,
    M.MAVLINK_MSG_ID_MISSION_CURRENT: 1.0, M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 1.0,
    M.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT: 0.2, M.MAVLINK_MSG_ID_NAMED_VALUE_INT: 0.2,
    M.MAVLINK_MSG_ID_FENCE_STATUS: 1.0, M.MAVLINK_MSG_ID_GPS_RAW_INT: 0.2,
    M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 0.1, M.MAVLINK_MSG_ID_VFR_HUD: 0.25, M.MAVLINK_MSG_ID_ALTITUDE: 0.1,
    M.MAVLINK_MSG_ID_HOME_POSITION: 2.0, M.MAVLINK_MSG_ID_BATTERY_STATUS: 1.0,
    M.MAVLINK_MSG_ID_ESTIMATOR_STATUS: 2.0,   # PX4's normal-mode rate; sent on the raw feed only
}


def default_rates_hz() -> dict[str, float]:
    """Message name -> default rate [Hz]."""
    return {M.mavlink_map[mid].msgname: 1.0 / s for mid, s in DEFAULT_INTERVALS_S.items()}
