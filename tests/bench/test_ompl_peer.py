"""bench.ompl_peer drives OMPL 2.0.1 (in the test extra) on ros_5m: the paths it reports are
OMPL's own, safe by our exact clearance rule, start and end where asked, are no shorter than
the any-angle optimum, and a seed gives one answer."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bench import measure as bm
from bench import ompl_peer
from planner import plan_scenario


@pytest.fixture(scope="module")
def room():
    scn = bm.load("ros_5m")
    theta = plan_scenario(scn, "theta", margin=False)
    return scn, theta.length_m


def test_ompl_is_installed_with_the_tests():
    assert ompl_peer.available() is None


@pytest.mark.parametrize("planner", ["ompl-rrt", "ompl-rrtconnect"])
def test_a_first_solution_is_safe_ends_at_the_goal_and_repeats_with_its_seed(room, planner):
    scn, theta_m = room
    # RRT and RRTConnect stop at their first solution, so a generous budget does not change
    # the answer and a loaded machine cannot either
    a = ompl_peer.run("ros_5m", planner, seed=3, budget_s=30.0)
    b = ompl_peer.run("ros_5m", planner, seed=3, budget_s=30.0)
    assert a["found"] and a["unsafe_points"] == 0
    pts = np.array(a["points"])
    assert np.allclose(pts[0], scn.mission.start) and np.allclose(pts[-1], scn.mission.goal)
    assert a["length_m"] == pytest.approx(float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum()))
    # every state OMPL returns keeps d_min, measured exactly by the world (not by OMPL)
    assert (scn.world.clearance_at(pts) >= scn.constraints.d_min).all()
    # no continuous path is shorter than the any-angle optimum (Theta* is within 1-2 % of it)
    assert a["length_m"] >= 0.97 * theta_m
    assert b["points"] == a["points"]  # one seed, one answer
    c = ompl_peer.run("ros_5m", planner, seed=4, budget_s=30.0)
    assert c["found"] and not math.isclose(c["length_m"], a["length_m"])  # the seed is used
