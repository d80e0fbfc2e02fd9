"""bench.route_coverage: the share of a route near the walks, and the walks' recorder."""

import numpy as np
import pytest

from bench import measure as bm
from bench import route_coverage as rc
from planner import colony, plan_scenario


def test_the_share_of_a_route_near_visited_nodes_by_hand():
    seen = np.zeros((10, 10), dtype=bool)
    seen[0, 0] = True
    route = np.array([[0, 0], [2, 2], [3, 3], [5, 0]])
    assert rc.near_share(seen, route, 2) == 0.5  # (0, 0) and (2, 2): Chebyshev 0 and 2
    assert rc.near_share(seen, route, 0) == 0.25
    assert rc.near_share(seen, route, 3) == 0.75  # (3, 3) joins, (5, 0) is 5 away


def test_the_share_in_3d_looks_at_the_plan_only():
    seen = np.zeros((10, 10, 8), dtype=bool)
    seen[4, 4, 7] = True
    route = np.array([[4, 4, 0], [6, 6, 3], [7, 4, 1]])
    assert rc.near_share(seen, route, 2) == pytest.approx(2 / 3)


def test_the_recorder_marks_the_arrived_walks_and_changes_nothing():
    scn = bm.load("paper_grid_30")
    opts = {"seed": 3, "ants": 10, "iterations": 6, "margin": False, "cost": "flight"}
    plain = plan_scenario(scn, "aco-apf", **opts)
    walk = colony.Colony.walk
    with rc.recorded_walks(scn.world.shape) as seen:
        recorded = plan_scenario(scn, "aco-apf", **opts)
    assert colony.Colony.walk is walk
    np.testing.assert_array_equal(recorded.grid_path, plain.grid_path)
    assert seen[tuple(scn.start_node)] and seen[tuple(scn.goal_node)]
    assert 0 < seen.sum() < seen.size
    # outside the block nothing is recorded any more
    before = seen.copy()
    plan_scenario(scn, "aco-apf", **{**opts, "seed": 4})
    np.testing.assert_array_equal(seen, before)
