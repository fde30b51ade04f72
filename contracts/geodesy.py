"""The W origin on the earth and the one flat-earth rule every side uses to go between W
(x North, y West, z Up, metres about home) and latitude / longitude / altitude AMSL.

    x = R rad(lat - lat0),   y = -R cos(lat0) rad(lon - lon0),   z = alt - alt0,   R = 6378137 m

(the WGS-84 equatorial radius; a local tangent-plane approximation, good to millimetres over
the few hundred metres a fleet flies). The default home is PX4's SITL default (Zurich).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

EARTH_RADIUS_M = 6378137.0


@dataclass(frozen=True)
class GeoHome:
    """The W origin on the earth (autopilot/GROUND_LINK.md default home)."""

    lat_deg: float = 47.397742
    lon_deg: float = 8.545594
    alt_m: float = 488.0


def geo_to_w(home: GeoHome, lat_deg: float, lon_deg: float) -> tuple[float, float]:
    """(x North, y West) [m] of a latitude/longitude, flat earth about ``home``."""
    x = EARTH_RADIUS_M * math.radians(lat_deg - home.lat_deg)
    y = -EARTH_RADIUS_M * math.cos(math.radians(home.lat_deg)) * math.radians(lon_deg - home.lon_deg)
    return x, y


def geodetic(origin: GeoHome, pos_w_m) -> tuple[int, int, int]:
    """(lat * 1e7, lon * 1e7, alt AMSL [mm]) of a W position, rounded as MAVLink carries them
    (the exact inverse of ``geo_to_w`` up to that rounding)."""
    x, y, z = pos_w_m
    lat = origin.lat_deg + math.degrees(x / EARTH_RADIUS_M)
    lon = origin.lon_deg + math.degrees(-y / (EARTH_RADIUS_M * math.cos(math.radians(origin.lat_deg))))
    return int(round(lat * 1e7)), int(round(lon * 1e7)), int(round((origin.alt_m + z) * 1000))
