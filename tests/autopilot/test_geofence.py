"""The geofence (autopilot/mission/geofence.py) against independent truths: matplotlib's polygon
test for random points, the circle's distance, PX4's inclusion/exclusion rule, and the FENCE
items' lat/lon mapped back by the ground link's own GLOBAL_POSITION_INT formula."""
import math

import numpy as np
import pytest
from matplotlib.path import Path as MplPath

from autopilot.mission.geofence import (BREACH_BOUNDARY, BREACH_MAXALT, FenceCircle, FencePolygon, Geofence,
                                     GeofenceError, fence_from_items)
from autopilot.mission.nav_plan import GeoHome
from contracts.ground.mission_items import Item

HOME = GeoHome()
R = 6378137.0


def latlon_e7(x: float, y: float) -> tuple[int, int]:
    """W (x North, y West) -> lat/lon * 1e7, the ground link's GLOBAL_POSITION_INT formula."""
    lat = HOME.lat_deg + math.degrees(x / R)
    lon = HOME.lon_deg + math.degrees(-y / (R * math.cos(math.radians(HOME.lat_deg))))
    return int(round(lat * 1e7)), int(round(lon * 1e7))


def fence_item(seq: int, command: int, xy: tuple[float, float], param1: float, frame: int = 5) -> Item:
    lat, lon = latlon_e7(*xy)
    return Item(1, 1, seq, frame, command, 0, 1, param1, 0.0, 0.0, 0.0, lat, lon, 0.0, 1)


def test_polygon_agrees_with_matplotlib_on_random_points():
    rng = np.random.default_rng(7)
    verts = ((0.0, 0.0), (10.0, 0.0), (12.0, 6.0), (5.0, 3.0), (0.0, 8.0))  # concave
    poly = FencePolygon(verts, inclusion=True)
    ref = MplPath(np.array(verts + (verts[0],)))
    pts = rng.uniform(-2.0, 14.0, size=(2000, 2))
    for p in pts:
        d_edge = min(_dist_to_segment(p, verts[k - 1], verts[k]) for k in range(len(verts)))
        if d_edge < 1e-6:
            continue
        assert poly.contains(tuple(p)) == ref.contains_point(p), p


def _dist_to_segment(p, a, b):
    a, b, p = np.asarray(a), np.asarray(b), np.asarray(p)
    t = np.clip(np.dot(p - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
    return float(np.linalg.norm(p - (a + t * (b - a))))


def test_edges_belong_inside_an_inclusion_and_outside_an_exclusion_is_breach():
    sq = ((0.0, 0.0), (4.0, 0.0), (4.0, 4.0), (0.0, 4.0))
    incl = Geofence((FencePolygon(sq, True),))
    assert incl.breach((4.0, 2.0, 1.0), None) is None            # on the edge: inside
    assert incl.breach((4.001, 2.0, 1.0), None).breach_type == BREACH_BOUNDARY
    excl = Geofence((FencePolygon(sq, False),))
    assert excl.breach((4.0, 2.0, 1.0), None) is not None          # on the edge of an exclusion: breach
    assert excl.breach((4.001, 2.0, 1.0), None) is None


def test_px4_rule_any_exclusion_breaches_any_inclusion_suffices():
    a = FenceCircle((0.0, 0.0), 5.0, True)
    b = FenceCircle((20.0, 0.0), 5.0, True)
    hole = FenceCircle((20.0, 0.0), 1.0, False)
    g = Geofence((a, b, hole))
    assert g.breach((0.0, 4.9, 0.0), None) is None          # inside a
    assert g.breach((23.0, 0.0, 0.0), None) is None         # inside b
    assert "outside every inclusion" in g.breach((10.0, 0.0, 0.0), None).reason
    assert "exclusion circle" in g.breach((20.5, 0.0, 0.0), None).reason


def test_distance_and_height_limits_are_about_home():
    g = Geofence()
    home = (1.0, 1.0, 0.0)
    assert g.breach((1.0 + 30.0, 1.0, 5.0), home, max_hor_m=30.0, max_ver_m=10.0) is None   # exactly at the limit
    b = g.breach((1.0 + 30.0, 1.0 + 0.5, 5.0), home, max_hor_m=30.0)
    assert b.breach_type == BREACH_BOUNDARY and "GF_MAX_HOR_DIST" in b.reason
    b = g.breach((1.0, 1.0, 10.5), home, max_ver_m=10.0)
    assert b.breach_type == BREACH_MAXALT and "GF_MAX_VER_DIST" in b.reason
    assert g.breach((500.0, 0.0, 500.0), home) is None       # 0 = no limit


def test_fence_items_map_back_to_the_metres_they_were_made_from():
    items = [fence_item(0, 5004, (12.0, -3.0), 2.5)]
    items += [fence_item(1 + k, 5001, xy, 4) for k, xy in enumerate(((-50.0, -50.0), (50.0, -50.0), (50.0, 50.0),
                                                                    (-50.0, 50.0)))]
    items.append(fence_item(5, 5000, (1.0, 2.0), 0.0))
    g = fence_from_items(items, HOME)
    circle, poly = g.zones
    assert isinstance(circle, FenceCircle) and not circle.inclusion and circle.radius_m == 2.5
    np.testing.assert_allclose(circle.centre_w_m, (12.0, -3.0), atol=0.02)   # 1e-7 deg ~ 1 cm
    assert isinstance(poly, FencePolygon) and poly.inclusion and len(poly.vertices_w_m) == 4
    np.testing.assert_allclose(poly.vertices_w_m[2], (50.0, 50.0), atol=0.02)
    np.testing.assert_allclose(g.return_point_w_m, (1.0, 2.0), atol=0.02)
    assert g.breach((12.0, -3.0, 2.0), None) is not None and g.breach((0.0, 0.0, 2.0), None) is None


@pytest.mark.parametrize("items, words", [
    ([fence_item(0, 5003, (0.0, 0.0), 0.0)], "radius"),
    ([fence_item(0, 5003, (0.0, 0.0), float("nan"))], "radius"),
    ([fence_item(k, 5001, (float(k), 0.0), 3) for k in range(2)], "next 3 items"),
    ([fence_item(0, 5001, (0.0, 0.0), 2), fence_item(1, 5001, (1.0, 0.0), 2)], ">= 3"),
    ([fence_item(0, 5003, (0.0, 0.0), 3.0, frame=1)], "not a global frame"),
    ([fence_item(0, 5003, (50000.0, 0.0), 3.0)], "km from home"),
])
def test_bad_fence_plans_are_refused_naming_the_item(items, words):
    with pytest.raises(GeofenceError) as err:
        fence_from_items(items, HOME)
    assert words in str(err.value) and err.value.seq is not None
