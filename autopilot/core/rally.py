"""Rally points and the return target (pure).

RALLY plan items are MAV_CMD_NAV_RALLY_POINT (5100) with a position in any frame the mission
items use (``nav_plan.item_position_w``: flat earth about the W origin). A return (RTL mode, or a
failsafe's return) flies to the nearest of home and the rally points, by horizontal distance
from where the vehicle is when it starts returning, and lands there: PX4's RTL_TYPE 0
("return to the closest safe point, home or rally point, via the direct path"). The rally
point's altitude is not used: the return transits at the current altitude and lands.
"""
from __future__ import annotations

import math
from typing import Any, Sequence

from autopilot.core.flight_plan import FlightPlanError, Vec3
from autopilot.core.nav_plan import GeoHome, item_position_w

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
    best = (float(home_w_m[0]), float(home_w_m[1]), float(home_w_m[2]))
    best_d, which = math.hypot(pos_w_m[0] - best[0], pos_w_m[1] - best[1]), None
    for k, r in enumerate(rally_w_m):
        d = math.hypot(pos_w_m[0] - r[0], pos_w_m[1] - r[1])
        if d < best_d:
            best, best_d, which = (float(r[0]), float(r[1]), float(r[2])), d, k
    return best, which
