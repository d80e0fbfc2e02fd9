"""Post-processing: line-of-sight pruning, corner smoothing that keeps d_min, and the speed
profile of Eq. 21 (every segment's speed <= v_max)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.astar import astar
from planner.errors import PlanningError
from planner.lattice import Constraints, Lattice
from planner.metrics import polyline_length
from planner.postprocess import (
    corner_radius,
    fillet_arc,
    prune_line_of_sight,
    smooth_corners,
    time_parameterise,
)
from planner.world import World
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


def test_smoothing_never_brings_the_path_closer_than_d_min():
    rounded = corners = 0
    for case in CASES:
        lat, _, wp = _waypoints(case)
        w, d_min = case.world, case.constraints.d_min
        sm = smooth_corners(lat, wp, radius=3 * w.resolution)
        rounded += len(sm.fillets)
        corners += max(0, len(wp) - 2)
        p = sm.points
        assert np.array_equal(p[0], wp[0]) and np.array_equal(p[-1], wp[-1])
        assert polyline_length(p) <= polyline_length(wp) + 1e-9  # fillets cut corners
        for a, b in zip(p[:-1], p[1:], strict=True):
            assert lat.segment_ok(a, b), case.seed
            assert w.segment_clearance(a, b)[0] >= d_min, case.seed
        t = np.linspace(0.0, 1.0, 41)[:, None]
        fine = np.concatenate([a + t * (b - a) for a, b in zip(p[:-1], p[1:], strict=True)])
        assert (w.clearance_at(fine) >= d_min).all(), case.seed
    # the test really smooths: most corners get a fillet (the rest are too tight to round)
    assert corners > 100 and rounded >= 0.8 * corners, (rounded, corners)


def test_fillet_of_a_right_angle_by_hand():
    a, p, b = np.array([0.0, 0.0]), np.array([100.0, 0.0]), np.array([100.0, 100.0])
    arc, centre, theta = fillet_arc(a, p, b, 20.0, math.radians(5.0))
    assert theta == pytest.approx(math.pi / 2)
    assert centre == pytest.approx([80.0, 20.0])
    assert arc[0] == pytest.approx([80.0, 0.0]) and arc[-1] == pytest.approx([100.0, 20.0])
    assert np.linalg.norm(arc - centre, axis=1) == pytest.approx(np.full(len(arc), 20.0))
    # 18 chords of 5 degrees: 18 * 2 R sin(2.5 deg)
    assert polyline_length(arc) == pytest.approx(18 * 40.0 * math.sin(math.radians(2.5)))


def test_fillet_shrinks_where_the_full_radius_would_clip_an_obstacle():
    occ = np.zeros((30, 30), dtype=bool)
    occ[17, 3] = True  # inside the corner (20, 0)-(20, 20), 3 nodes from both legs
    w = World(occ, 1.0, altitude=10.0)
    lat = Lattice(w, Constraints(d_min=1.0))
    wp = np.array([[0.0, 0.0], [20.0, 0.0], [20.0, 20.0]])
    assert all(lat.segment_ok(a, b) for a, b in zip(wp[:-1], wp[1:], strict=True))
    sm = smooth_corners(lat, wp, radius=10.0)
    (f,) = sm.fillets
    assert f.radius < 10.0 and f.radius in (5.0, 2.5, 1.25)  # halved until clear
    assert min(w.segment_clearance(a, b)[0] for a, b in zip(sm.points[:-1], sm.points[1:],
                                                              strict=True)) >= 1.0
    free = smooth_corners(Lattice(World(np.zeros((30, 30), bool), 1.0, altitude=10.0),
                                  Constraints()), wp, radius=10.0)
    assert free.fillets[0].radius == 10.0


def test_speed_profile_by_hand():
    # 100 m straight, v_max 10, a 2: 25 m to accelerate, 50 m cruise, 25 m to stop: 15 s
    tm = time_parameterise(np.array([[0.0, 0.0], [100.0, 0.0]]), v_max=10.0, a_max=2.0)
    assert tm.duration == pytest.approx(15.0)
    assert tm.peak[0] == pytest.approx(10.0) and tm.mean[0] == pytest.approx(100.0 / 15.0)
    # 16 m: a triangle, peak sqrt(a l) = sqrt(32) m/s, 2 sqrt(32) / 2 s
    tm = time_parameterise(np.array([[0.0, 0.0, 5.0], [0.0, 16.0, 5.0]]), 10.0, 2.0)
    assert tm.peak[0] == pytest.approx(math.sqrt(32.0))
    assert tm.duration == pytest.approx(math.sqrt(32.0))
    # a right-angle corner between 100 m legs: r = 50 m, sqrt(a_lat r) = 10 m/s there
    tm = time_parameterise(np.array([[0.0, 0.0], [100.0, 0.0], [100.0, 100.0]]), 12.0, 2.0)
    assert corner_radius(tm.points)[1] == pytest.approx(50.0)
    assert tm.speeds == pytest.approx([0.0, 10.0, 0.0])


def test_speeds_never_exceed_v_max_and_respect_the_acceleration_limit():
    rng = np.random.default_rng(7)
    for case in CASES[:120]:
        lat, _, wp = _waypoints(case)
        sm = smooth_corners(lat, wp, radius=2 * case.world.resolution).points
        if len(sm) < 2:
            continue
        v_max, a_max = float(rng.uniform(2, 15)), float(rng.uniform(0.5, 4))
        tm = time_parameterise(sm, v_max, a_max)
        assert (tm.peak <= v_max + 1e-12).all() and (tm.speeds <= v_max + 1e-12).all()
        assert (tm.mean <= tm.peak + 1e-9).all()
        legs = np.linalg.norm(np.diff(tm.points, axis=0), axis=1)
        assert (np.abs(np.diff(tm.speeds ** 2)) <= 2 * a_max * legs + 1e-9).all()
        assert tm.speeds[0] == 0.0 and tm.speeds[-1] == 0.0
        # the sampled motion agrees: positions along the path, speeds from differences
        t = np.linspace(0.0, tm.duration, 4001)
        pos, speed = tm.sample(t)
        assert pos[0] == pytest.approx(tm.points[0]) and pos[-1] == pytest.approx(tm.points[-1])
        assert (speed <= v_max + 1e-9).all()
        step = np.linalg.norm(np.diff(pos, axis=0), axis=1) / np.diff(t)
        assert (step <= v_max * (1 + 1e-6)).all()
        assert polyline_length(pos) == pytest.approx(polyline_length(tm.points), rel=1e-3)


def test_bad_limits_are_user_errors():
    pts = np.array([[0.0, 0.0], [10.0, 0.0]])
    with pytest.raises(PlanningError, match="v_max"):
        time_parameterise(pts, math.inf, 1.0)
    with pytest.raises(PlanningError, match="a_max"):
        time_parameterise(pts, 5.0, 0.0)
    with pytest.raises(PlanningError, match="two distinct points"):
        time_parameterise(pts[:1], 5.0, 1.0)
