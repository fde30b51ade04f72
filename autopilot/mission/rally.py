"""Rally points and the return target (pure).

RALLY plan items are MAV_CMD_NAV_RALLY_POINT (5100) with a position in any frame the mission
items use (``nav_plan.item_position_w``: flat earth about the W origin). A return (RTL mode, or a
failsafe's return) flies to the nearest of home and the rally points, by horizontal distance
from where the vehicle is when it starts returning, and lands there: PX4's RTL_TYPE 0
("return to the closest safe point, home or rally point, via the direct path"). The rally
point's altitude is not used: the return transits at the current altitude and lands.
"""
from __future__ import annotations

from typing import Any, Sequence

from autopilot.mission.flight_plan import FlightPlanError, Vec3, nearest_horizontal
from autopilot.mission.nav_plan import GeoHome, item_position_w

CMD_RALLY_POINT = 5100


def rally_from_items(items: Sequence[Any], origin: GeoHome) -> tuple[Vec3, ...]:
    """W positions of RALLY plan items (FlightPlanError naming the item otherwise)."""
    out = []
    for it in items:
        if it.command != CMD_RALLY_POINT:
            raise FlightPlanError(f"rally item {it.seq}: command {it.command} is not MAV_CMD_NAV_RALLY_POINT (5100)")
        out.append(item_position_w(it, origin))
    return tuple(out)


def return_target(pos_w_m: Sequence[float], home_w_m: Sequence[float],
                  rally_w_m: Sequence[Sequence[float]]) -> tuple[Vec3, int | None]:
    """(target, rally index or None for home): the nearest safe point horizontally (module rule)."""
    points = [tuple(home_w_m), *(tuple(r) for r in rally_w_m)]
    k = nearest_horizontal(pos_w_m, points)
    p = points[k]
    return (float(p[0]), float(p[1]), float(p[2])), (None if k == 0 else k - 1)
