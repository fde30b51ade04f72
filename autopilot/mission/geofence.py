"""The geofence: the FENCE plan's zones in W, and the breach test (pure).

FENCE plan items (common.xml MAV_CMD_NAV_FENCE_*, x/y = latitude/longitude * 1e7 in a global
frame, mapped to W by ``nav_plan.geo_to_w``, the ground link's own flat-earth rule):
  * 5001 POLYGON_VERTEX_INCLUSION, 5002 POLYGON_VERTEX_EXCLUSION: param1 = the polygon's vertex
    count; that many consecutive items of the same command are its vertices (>= 3);
  * 5003 CIRCLE_INCLUSION, 5004 CIRCLE_EXCLUSION: param1 = radius [m] > 0, x/y = centre;
  * 5000 RETURN_POINT: accepted and kept with the plan; a return goes home (PX4's RTL_TYPE 0).
Zones are vertical prisms (the FENCE items' altitude is ignored, as PX4 does); the vertical
limit is GF_MAX_VER_DIST.

Breach (PX4's rule, Geofence::isInsidePolygonOrCircle): inside any exclusion zone, or outside
every inclusion zone when there is at least one; or farther than GF_MAX_HOR_DIST horizontally
from home, or higher than GF_MAX_VER_DIST above it (0 = no limit). The boundary belongs to the
inside of an inclusion zone and to the outside of an exclusion zone.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence, Union

from autopilot.mission.nav_plan import (FRAME_GLOBAL, FRAME_GLOBAL_INT, FRAME_GLOBAL_REL, FRAME_GLOBAL_REL_INT,
                                     LATLON_SCALE, MAX_RANGE_M, GeoHome, geo_to_w)
from contracts.config_error import ConfigError
from contracts.ground.dialect import mavlink2

CMD_RETURN_POINT, CMD_POLY_INCL, CMD_POLY_EXCL, CMD_CIRCLE_INCL, CMD_CIRCLE_EXCL = 5000, 5001, 5002, 5003, 5004
GLOBAL_FRAMES = (FRAME_GLOBAL, FRAME_GLOBAL_INT, FRAME_GLOBAL_REL, FRAME_GLOBAL_REL_INT)

#: FENCE_STATUS.breach_type (common.xml FENCE_BREACH)
BREACH_NONE, BREACH_MAXALT, BREACH_BOUNDARY = 0, 2, 3

XY = tuple[float, float]


class GeofenceError(ConfigError):
    """A FENCE plan that cannot be enforced; ``seq``: the item at fault, ``result``: the
    MAV_MISSION_RESULT the upload answers (MAV_MISSION_INVALID unless a field is at fault)."""

    def __init__(self, seq: int | None, reason: str, result: int = mavlink2.MAV_MISSION_INVALID) -> None:
        super().__init__(reason if seq is None else f"fence item {seq}: {reason}")
        self.seq = seq
        self.reason = reason   # without the item: a mission-protocol refusal names the item itself
        self.result = result


@dataclass(frozen=True)
class FenceCircle:
    centre_w_m: XY
    radius_m: float
    inclusion: bool

    def contains(self, p: XY) -> bool:
        return math.hypot(p[0] - self.centre_w_m[0], p[1] - self.centre_w_m[1]) <= self.radius_m

    def describe(self) -> str:
        return (f"{'inclusion' if self.inclusion else 'exclusion'} circle r = {self.radius_m:g} m at "
                f"({self.centre_w_m[0]:.1f}, {self.centre_w_m[1]:.1f}) m")


@dataclass(frozen=True)
class FencePolygon:
    vertices_w_m: tuple[XY, ...]
    inclusion: bool

    def contains(self, p: XY) -> bool:
        """Even-odd ray casting; a point on an edge counts as inside."""
        x, y = p
        inside = False
        vs = self.vertices_w_m
        for k in range(len(vs)):
            (x1, y1), (x2, y2) = vs[k - 1], vs[k]
            if _on_segment(x, y, x1, y1, x2, y2):
                return True
            if (y1 > y) != (y2 > y) and x < x1 + (y - y1) * (x2 - x1) / (y2 - y1):
                inside = not inside
        return inside

    def describe(self) -> str:
        return f"{'inclusion' if self.inclusion else 'exclusion'} polygon of {len(self.vertices_w_m)} vertices"


def _on_segment(x: float, y: float, x1: float, y1: float, x2: float, y2: float) -> bool:
    cross = (x2 - x1) * (y - y1) - (y2 - y1) * (x - x1)
    if abs(cross) > 1e-9 * max(1.0, math.hypot(x2 - x1, y2 - y1)):
        return False
    return min(x1, x2) - 1e-9 <= x <= max(x1, x2) + 1e-9 and min(y1, y2) - 1e-9 <= y <= max(y1, y2) + 1e-9


Zone = Union[FenceCircle, FencePolygon]


@dataclass(frozen=True)
class Breach:
    """A breach: FENCE_STATUS type and a one-line reason."""

    breach_type: int
    reason: str


@dataclass(frozen=True)
class Geofence:
    zones: tuple[Zone, ...] = ()
    return_point_w_m: XY | None = None

    def breach(self, pos_w_m: Sequence[float], home_w_m: Sequence[float] | None, max_hor_m: float = 0.0,
               max_ver_m: float = 0.0) -> Breach | None:
        """The breach at ``pos_w_m`` (module rule), or None when inside."""
        p = (float(pos_w_m[0]), float(pos_w_m[1]))
        for z in self.zones:
            if not z.inclusion and z.contains(p):
                return Breach(BREACH_BOUNDARY, f"inside the {z.describe()}")
        incl = [z for z in self.zones if z.inclusion]
        if incl and not any(z.contains(p) for z in incl):
            return Breach(BREACH_BOUNDARY, "outside every inclusion zone" if len(incl) > 1
                          else f"outside the {incl[0].describe()}")
        if home_w_m is not None:
            if max_ver_m > 0.0 and pos_w_m[2] - home_w_m[2] > max_ver_m:
                return Breach(BREACH_MAXALT, f"{pos_w_m[2] - home_w_m[2]:.1f} m above home > GF_MAX_VER_DIST "
                                             f"{max_ver_m:g} m")
            d = math.hypot(p[0] - home_w_m[0], p[1] - home_w_m[1])
            if max_hor_m > 0.0 and d > max_hor_m:
                return Breach(BREACH_BOUNDARY, f"{d:.1f} m from home > GF_MAX_HOR_DIST {max_hor_m:g} m")
        return None

    def arming_problem(self, pos_w_m: Sequence[float]) -> str | None:
        """Why a vehicle at ``pos_w_m`` may not arm (a zone breached), or None. The distance
        limits are about home, which arming sets there: they cannot be breached at arming."""
        b = self.breach(pos_w_m, None)
        return None if b is None else f"geofence: {b.reason}"


NO_FENCE = Geofence()


def _xy(item: Any, home: GeoHome) -> XY:
    if item.frame not in GLOBAL_FRAMES:
        raise GeofenceError(item.seq, f"frame {item.frame} is not a global frame "
                                      f"(latitude/longitude)", mavlink2.MAV_MISSION_UNSUPPORTED_FRAME)
    lat, lon = item.x / LATLON_SCALE, item.y / LATLON_SCALE
    if not -90.0 <= lat <= 90.0:
        raise GeofenceError(item.seq, f"latitude {lat:g} deg out of -90..90",
                            mavlink2.MAV_MISSION_INVALID_PARAM5_X)
    if not -180.0 <= lon <= 180.0:
        raise GeofenceError(item.seq, f"longitude {lon:g} deg out of -180..180",
                            mavlink2.MAV_MISSION_INVALID_PARAM6_Y)
    xy = geo_to_w(home, lat, lon)
    if math.hypot(*xy) > MAX_RANGE_M:
        raise GeofenceError(item.seq, f"{math.hypot(*xy) / 1000:.1f} km from home "
                                      f"(more than {MAX_RANGE_M / 1000:g} km: a typo?)")
    return xy


def fence_from_items(items: Sequence[Any], home: GeoHome) -> Geofence:
    """The Geofence of FENCE plan items (MISSION_ITEM_INT fields; module docstring)."""
    zones: list[Zone] = []
    ret = None
    k = 0
    while k < len(items):
        it = items[k]
        if it.command in (CMD_POLY_INCL, CMD_POLY_EXCL):
            n = it.param1
            if not (math.isfinite(n) and n == int(n) and n >= 3):
                raise GeofenceError(it.seq, f"a polygon needs param1 = its vertex count "
                                            f">= 3, got {n:g}", mavlink2.MAV_MISSION_INVALID_PARAM1)
            n = int(n)
            group = items[k:k + n]
            if len(group) < n or any(g.command != it.command or g.param1 != it.param1 for g in group):
                raise GeofenceError(it.seq, f"the polygon announces {n} vertices but the "
                                            f"next {n} items are not all its vertices")
            zones.append(FencePolygon(tuple(_xy(g, home) for g in group), it.command == CMD_POLY_INCL))
            k += n
            continue
        if it.command in (CMD_CIRCLE_INCL, CMD_CIRCLE_EXCL):
            r = it.param1
            if not (math.isfinite(r) and r > 0.0):
                raise GeofenceError(it.seq, f"circle radius param1 must be > 0 m, got {r:g}",
                                    mavlink2.MAV_MISSION_INVALID_PARAM1)
            zones.append(FenceCircle(_xy(it, home), float(r), it.command == CMD_CIRCLE_INCL))
        elif it.command == CMD_RETURN_POINT:
            ret = _xy(it, home)
        else:
            raise GeofenceError(it.seq, f"command {it.command} is not a fence item",
                                mavlink2.MAV_MISSION_UNSUPPORTED)
        k += 1
    return Geofence(tuple(zones), ret)
