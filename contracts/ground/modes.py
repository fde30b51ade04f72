"""Flight modes and the HEARTBEAT fields that announce them (pure).

custom_mode uses PX4's layout, which MAVSDK applies to every non-ArduPilot autopilot
(docs/protocols.md §3): ``custom_mode = main_mode << 16 | sub_mode << 24``. PX4 main modes: AUTO = 4;
AUTO sub modes: READY 1, TAKEOFF 2, LOITER 3, MISSION 4, RTL 5, LAND 6.
HEARTBEAT: type HEXAROTOR (13), autopilot GENERIC (0); base_mode = CUSTOM_MODE_ENABLED, plus
SAFETY_ARMED (128) when armed, plus AUTO|GUIDED|STABILIZE for the AUTO modes, as PX4 does.
"""
from __future__ import annotations

import enum

from contracts.ground.dialect import Message, mavlink2

PX4_MAIN_AUTO = 4


class FlightMode(enum.Enum):
    """Modes hexafleet flies; value = (PX4 main mode, PX4 sub mode)."""

    READY = (PX4_MAIN_AUTO, 1)       # on the ground, waiting
    TAKEOFF = (PX4_MAIN_AUTO, 2)
    HOLD = (PX4_MAIN_AUTO, 3)        # PX4 AUTO.LOITER
    MISSION = (PX4_MAIN_AUTO, 4)
    RTL = (PX4_MAIN_AUTO, 5)
    LAND = (PX4_MAIN_AUTO, 6)


def custom_mode(mode: FlightMode) -> int:
    """HEARTBEAT.custom_mode of ``mode`` in PX4's layout."""
    main, sub = mode.value
    return (main << 16) | (sub << 24)


def mode_from_px4(main_mode: int, sub_mode: int) -> FlightMode | None:
    """The FlightMode of a PX4 (main, sub) pair, e.g. DO_SET_MODE params 2 and 3; None if unknown."""
    for m in FlightMode:
        if m.value == (main_mode, sub_mode):
            return m
    return None


def mode_from_custom(custom: int) -> FlightMode | None:
    """Inverse of ``custom_mode``."""
    return mode_from_px4((custom >> 16) & 0xFF, (custom >> 24) & 0xFF)


def base_mode(armed: bool, mode: FlightMode) -> int:
    """HEARTBEAT.base_mode flags (MAV_MODE_FLAG)."""
    flags = mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    if armed:
        flags |= mavlink2.MAV_MODE_FLAG_SAFETY_ARMED
    if mode.value[0] == PX4_MAIN_AUTO:
        flags |= (mavlink2.MAV_MODE_FLAG_AUTO_ENABLED | mavlink2.MAV_MODE_FLAG_GUIDED_ENABLED
                  | mavlink2.MAV_MODE_FLAG_STABILIZE_ENABLED)
    return flags


def system_status(armed: bool, faulted: bool = False, booting: bool = False) -> int:
    """HEARTBEAT.system_status (MAV_STATE): BOOT, STANDBY (disarmed), ACTIVE (armed), CRITICAL (fault)."""
    if faulted:
        return mavlink2.MAV_STATE_CRITICAL
    if booting:
        return mavlink2.MAV_STATE_BOOT
    return mavlink2.MAV_STATE_ACTIVE if armed else mavlink2.MAV_STATE_STANDBY


def heartbeat(armed: bool, mode: FlightMode, faulted: bool = False, booting: bool = False) -> Message:
    """The vehicle's 1 Hz HEARTBEAT (docs/protocols.md §3)."""
    return mavlink2.MAVLink_heartbeat_message(mavlink2.MAV_TYPE_HEXAROTOR, mavlink2.MAV_AUTOPILOT_GENERIC,
                                              base_mode(armed, mode), custom_mode(mode),
                                              system_status(armed, faulted, booting), 3)
