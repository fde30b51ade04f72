"""Ordinary mission items (MISSION_ITEM_INT fields) -> flight steps (pure).

The items are the ones ``contracts.ground.mission_items`` stores verbatim: NAV_WAYPOINT 16,
NAV_RETURN_TO_LAUNCH 20, NAV_LAND 21, NAV_TAKEOFF 22, DO_CHANGE_SPEED 178 (common.xml), plus
the hexafleet helix block, which enters the step list at the helix item's seq.

Positions go to W (x North, y West, z Up) about the home of autopilot/GROUND_LINK.md, by the
same flat-earth rule the ground link uses for GLOBAL_POSITION_INT (its exact inverse):
    x = R * rad(lat - lat0),   y = -R * cos(lat0) * rad(lon - lon0),   R = 6378137 m.
Frames (MISSION_ITEM_INT: x, y = lat, lon * 1e7 in global frames, metres * 1e4 in local ones):
    GLOBAL (0), GLOBAL_INT (5)                      z = altitude AMSL: W z = z - home altitude
    GLOBAL_RELATIVE_ALT (3), GLOBAL_RELATIVE_ALT_INT (6)   z = altitude above home: W z = z
    LOCAL_NED (1)                                    (N, E, D) about home: W = (N, -E, -D)
    LOCAL_ENU (4)                                    (E, N, U) about home: W = (N, -E, U)
NAV_TAKEOFF: z = altitude (x, y ignored). NAV_LAND: x = y = 0 means "here". NAV_WAYPOINT:
param1 = hold time [s] (NaN = 0), param2 = acceptance radius [m] (0 or NaN: NAV_ACC_RAD). DO_CHANGE_SPEED: param2 = speed [m/s]; -1 or NaN = no change
(the speed type param1 is ignored: ground speed). The parameter rules are those of
``contracts.ground.mission_items.check_nav_item`` (the upload checks them too); a broken rule,
or a position more than MAX_RANGE_M from home, raises NavItemError (a FlightPlanError naming the
item and its MAV_MISSION_RESULT).
"""
from __future__ import annotations

import math
from typing import Any, Sequence

from autopilot.mission.flight_plan import FlightPlanError, Vec3
from autopilot.mission.flight_plan_build import (HelixStep, LandStep, ReturnStep, SpeedStep, Step, TakeoffStep,
                                              WaypointStep)
from contracts.geodesy import EARTH_RADIUS_M, GeoHome, geo_to_w  # noqa: F401 (re-exported)
from contracts.ground.dialect import mavlink2
from contracts.ground.mission_items import PlanError, check_nav_item, check_position
from contracts.mission import Mission

XY_LOCAL_SCALE = 1e4   # MISSION_ITEM_INT x/y in local frames: metres * 1e4
LATLON_SCALE = 1e7     # MISSION_ITEM_INT x/y in global frames: degrees * 1e7

FRAME_GLOBAL, FRAME_LOCAL_NED, FRAME_GLOBAL_REL, FRAME_LOCAL_ENU = 0, 1, 3, 4
FRAME_GLOBAL_INT, FRAME_GLOBAL_REL_INT = 5, 6
CMD_WAYPOINT, CMD_RTL, CMD_LAND, CMD_TAKEOFF, CMD_CHANGE_SPEED = 16, 20, 21, 22, 178
#: farther than this from home a position is refused (a typo, not a flight) [m]
MAX_RANGE_M = 10000.0


class NavItemError(FlightPlanError):
    """An item that cannot be flown: ``seq``, ``result`` (MAV_MISSION_RESULT), ``reason``."""

    def __init__(self, result: int, seq: int, reason: str) -> None:
        self.result, self.seq, self.reason = result, seq, reason
        super().__init__(f"mission item {seq}: {reason}")


def _checked(check, item: Any, *args) -> None:
    try:
        check(item, *args)
    except PlanError as err:
        raise NavItemError(err.result, err.seq, err.reason) from None


def item_position_w(item: Any, home: GeoHome) -> Vec3:
    """W position [m] of a positional item (module docstring)."""
    _checked(check_position, item)
    f = item.frame
    if f in (FRAME_GLOBAL, FRAME_GLOBAL_INT, FRAME_GLOBAL_REL, FRAME_GLOBAL_REL_INT):
        x, y = geo_to_w(home, item.x / LATLON_SCALE, item.y / LATLON_SCALE)
        z = float(item.z) - (home.alt_m if f in (FRAME_GLOBAL, FRAME_GLOBAL_INT) else 0.0)
    elif f == FRAME_LOCAL_NED:
        x, y, z = item.x / XY_LOCAL_SCALE, -(item.y / XY_LOCAL_SCALE), -float(item.z)
    elif f == FRAME_LOCAL_ENU:
        x, y, z = item.y / XY_LOCAL_SCALE, -(item.x / XY_LOCAL_SCALE), float(item.z)
    else:
        raise FlightPlanError(f"mission item {item.seq}: frame {f} is not flown (use GLOBAL, GLOBAL_RELATIVE_ALT "
                              f"(_INT), LOCAL_NED or LOCAL_ENU)")
    if math.hypot(x, y) > MAX_RANGE_M:
        raise NavItemError(mavlink2.MAV_MISSION_INVALID, item.seq,
                           f"position ({x:.1f}, {y:.1f}, {z}) m is more than {MAX_RANGE_M:g} m from home")
    return (x, y, z)


def _nan0(v: float) -> float:
    return 0.0 if math.isnan(v) else float(v)


def item_step(item: Any, home: GeoHome) -> Step:
    """The flight step of one ordinary item."""
    _checked(check_nav_item, item)
    c = item.command
    if c == CMD_WAYPOINT:
        return WaypointStep(item_position_w(item, home), _nan0(item.param1), item.seq, _nan0(item.param2))
    if c == CMD_TAKEOFF:
        return TakeoffStep(item_altitude_w(item, home), item.seq)
    if c == CMD_LAND:
        if item.x == 0 and item.y == 0:
            return LandStep(None, item.seq)
        x, y, _ = item_position_w(item, home)
        return LandStep((x, y), item.seq)
    if c == CMD_RTL:
        return ReturnStep(item.seq)
    if c == CMD_CHANGE_SPEED:
        v = item.param2
        return SpeedStep(math.nan if (math.isnan(v) or v == -1.0) else float(v), item.seq)
    raise FlightPlanError(f"mission item {item.seq}: command {c} is not flown")


def item_altitude_w(item: Any, home: GeoHome) -> float:
    """W altitude z [m] of an item's z field in its frame (module docstring)."""
    f = item.frame
    if f in (FRAME_GLOBAL, FRAME_GLOBAL_INT):
        return float(item.z) - home.alt_m
    if f in (FRAME_GLOBAL_REL, FRAME_GLOBAL_REL_INT, FRAME_LOCAL_ENU):
        return float(item.z)
    if f == FRAME_LOCAL_NED:
        return -float(item.z)
    raise FlightPlanError(f"mission item {item.seq}: frame {f} is not flown")


def steps_from_items(nav_items: Sequence[Any], home: GeoHome, mission: Mission | None = None,
                     helix_seq: int | None = None) -> list[Step]:
    """Flight steps in seq order; the helix (if any) enters at ``helix_seq``. DO_CHANGE_SPEED with
    no speed (-1, NaN) becomes SpeedStep(NaN): a marker for MISSION_ITEM_REACHED only."""
    entries: list[tuple[int, Step]] = [(it.seq, item_step(it, home)) for it in nav_items]
    if mission is not None:
        entries.append((helix_seq if helix_seq is not None else -1, HelixStep(mission, helix_seq)))
    entries.sort(key=lambda e: e[0])
    return [e[1] for e in entries]

