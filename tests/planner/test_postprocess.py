"""Post-processing: line-of-sight pruning keeps the ends, never lengthens the path and gives
segments that are legal."""

from __future__ import annotations

import numpy as np

from planner.astar import astar
from planner.metrics import polyline_length
from planner.postprocess import prune_line_of_sight
from tests.planner.random_worlds import cases

CASES = cases(140, 2, first_seed=40_000) + cases(100, 3, first_seed=50_000)


def _waypoints(case):
    lat = case.lattice
    path = astar(lat, case.start, case.goal).path
    pts = lat.world.coords(path)
    return lat, pts, pts[prune_line_of_sight(lat, pts)]


def test_pruned_waypoints_are_flyable_and_shorter():
    for case in CASES:
        lat, pts, wp = _waypoints(case)
        assert np.array_equal(wp[0], pts[0]) and np.array_equal(wp[-1], pts[-1])
        assert polyline_length(wp) <= polyline_length(pts) + 1e-9
        assert all(lat.segment_ok(a, b) for a, b in zip(wp[:-1], wp[1:], strict=True))
