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


@pytest.mark.parametrize("name", ["ros_5m", "paper_3d"])
def test_the_fast_validity_check_gives_the_exact_rules_answer(name):
    scn = bm.load(name)
    w, d_min = scn.world, scn.constraints.d_min
    valid = ompl_peer._validity(w, d_min)
    rng = np.random.default_rng(7)
    pts = rng.random((4000, w.ndim)) * w.extent
    # and states right at d_min from an obstacle, where the node bound cannot decide
    occ = np.argwhere(w.occupied)[rng.integers(0, int(w.occupied.sum()), 500)] * w.resolution
    u = rng.normal(size=(500, w.ndim))
    ring = occ + d_min * (1 + rng.uniform(-0.02, 0.02, (500, 1))) * u / np.linalg.norm(
        u, axis=1, keepdims=True)
    pts = np.clip(np.concatenate([pts, ring]), 0.0, w.extent)
    c = w.clearance_at(pts)
    exact = (c >= d_min) & (c > 0)
    assert 0.05 < exact.mean() < 0.98  # both answers occur
    assert [valid(list(p)) for p in pts] == exact.tolist()
