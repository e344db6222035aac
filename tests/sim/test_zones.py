"""Zone membership: circles and rectangles, by kind, and inside any of several."""

import numpy as np

from app.sim.geometry import in_any_zone, zone_contains, zones_of_kind
from app.sim.spec import Zone

DOCK = Zone(kind="dock", center=(0.0, 0.0), radius=0.1)
WORK = Zone(kind="work", shape="rect", center=(1.0, 0.0), size=(0.4, 0.2))
POINTS = np.array([[0.05, 0.05], [0.2, 0.0], [1.19, 0.09], [1.21, 0.0], [0.6, 0.0]])


def test_circle_and_rect_contain_their_points_only():
    assert zone_contains(DOCK, POINTS).tolist() == [True, False, False, False, False]
    assert zone_contains(WORK, POINTS).tolist() == [False, False, True, False, False]


def test_in_any_zone_is_the_union_and_empty_without_zones():
    assert in_any_zone([DOCK, WORK], POINTS).tolist() == [True, False, True, False, False]
    assert not in_any_zone([], POINTS).any()


def test_zones_of_kind_keeps_order_and_kind():
    zones = [WORK, DOCK, Zone(kind="dock", center=(2.0, 2.0), radius=0.05)]
    assert [z.center for z in zones_of_kind(zones, "dock")] == [(0.0, 0.0), (2.0, 2.0)]
    assert zones_of_kind(zones, "nest") == []
