"""RRT and RRT* on random worlds: collision-free to d_min along every segment (exact checks
and fine sampling), seeded, and RRT*'s length never grows with more samples."""

from __future__ import annotations

import numpy as np
import pytest

from planner import plan
from planner.errors import PlanningError
from planner.lattice import Constraints, Lattice
from planner.metrics import polyline_length
from planner.rrt import RRTParams, RRTStarParams, rrt, rrt_star
from planner.world import World
from tests.planner.random_worlds import Case, cases

CASES = cases(110, 2, first_seed=20_000) + cases(110, 3, first_seed=30_000)


def assert_flyable(case: Case, pts: np.ndarray) -> None:
    """Every segment inside the box and band and >= d_min from every occupied node."""
    lat, w, d_min = case.lattice, case.world, case.constraints.d_min
    assert np.allclose(pts[0], np.array(case.start) * w.resolution)
    assert np.allclose(pts[-1], np.array(case.goal) * w.resolution)
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        assert lat.segment_ok(a, b), (case.seed, a, b)
        assert w.segment_clearance(a, b)[0] >= d_min, (case.seed, a, b)
    # and sampled every resolution / 20, independently of both exact tests
    t = np.linspace(0.0, 1.0, 21)[:-1]
    dense = np.concatenate([a + t[:, None] * (b - a) for a, b in zip(pts[:-1], pts[1:],
                                                                   strict=True)] + [pts[-1:]])
    fine = []
    for a, b in zip(dense[:-1], dense[1:], strict=True):
        n = max(2, int(np.ceil(20 * np.linalg.norm(b - a) / w.resolution)) + 1)
        fine.append(a + np.linspace(0.0, 1.0, n)[:, None] * (b - a))
    fine = np.concatenate(fine)
    assert (w.clearance_at(fine) >= d_min).all(), case.seed
    assert (w.clearance_at(fine) > 0).all(), case.seed
    assert w.in_bounds(fine).all()
    if w.ndim == 3:
        assert lat.in_band(fine[:, 2]).all()


def roomy(case: Case) -> bool:
    """No traversable node has clearance exactly d_min: every lattice corridor has a free
    continuous neighbourhood (where nodes sit exactly at d_min, the continuous free space is
    a knife edge there, which no sampling planner can follow)."""
    lat = case.lattice
    c = case.world.clearance[lat.traversable]
    return case.constraints.d_min == 0 or bool((c > case.constraints.d_min + 1e-9).all())


def test_rrt_and_rrt_star_paths_are_collision_free():
    found = {"rrt": 0, "rrt-star": 0}
    n_roomy = 0
    for case in CASES:
        lat = case.lattice
        n_roomy += roomy(case)
        for name, fn, params in (("rrt", rrt, RRTParams(samples=20_000)),
                                 ("rrt-star", rrt_star, RRTStarParams(samples=600))):
            s = fn(lat, case.start, case.goal, seed=case.seed, params=params)
            if s.points is None:
                assert s.message.startswith("no path")
                continue
            found[name] += roomy(case)
            assert_flyable(case, s.points)
            length = polyline_length(s.points)
            assert length >= np.linalg.norm(np.subtract(case.goal, case.start)) * \
                case.world.resolution - 1e-9
            assert s.history[-1] == pytest.approx(length, rel=1e-9)
    assert n_roomy >= 0.7 * len(CASES)
    assert found["rrt"] >= 0.97 * n_roomy, (found, n_roomy)
    assert found["rrt-star"] >= 0.9 * n_roomy, (found, n_roomy)


def test_rrt_star_length_never_grows_with_more_samples():
    improved = 0
    for case in CASES[:15] + CASES[-15:]:
        lat = case.lattice
        runs = [rrt_star(lat, case.start, case.goal, seed=3, params=RRTStarParams(samples=k))
                for k in (300, 1000, 3000)]
        lengths = [polyline_length(r.points) if r.points is not None else np.inf for r in runs]
        assert lengths[0] >= lengths[1] - 1e-9 and lengths[1] >= lengths[2] - 1e-9, lengths
        improved += lengths[2] < lengths[0] - 1e-9
        h = np.array(runs[2].history)
        assert (np.diff(h[np.isfinite(h)]) <= 1e-12).all()  # best-so-far per sample
        assert h[:300].tolist() == runs[0].history  # a longer run repeats the shorter one
    assert improved >= 10


def test_same_seed_same_path_other_seed_other_path():
    p = RRTParams(samples=20_000)
    case = next(c for c in CASES if c.world.ndim == 3 and roomy(c) and c.constraints.d_min > 0
                and not c.lattice.segment_ok(np.array(c.start) * c.world.resolution,
                                             np.array(c.goal) * c.world.resolution))
    lat = case.lattice
    a = rrt(lat, case.start, case.goal, seed=5, params=p).points
    b = rrt(lat, case.start, case.goal, seed=5, params=p).points
    c = rrt(lat, case.start, case.goal, seed=6, params=p).points
    assert a is not None and c is not None
    assert np.array_equal(a, b)
    assert a.shape != c.shape or not np.array_equal(a, c)


def test_rrt_star_approaches_the_straight_line_in_an_empty_world():
    w = World(np.zeros((21, 21), dtype=bool), 5.0, altitude=10.0)
    lat = Lattice(w, Constraints())
    s = rrt_star(lat, (0, 0), (20, 20), seed=1, params=RRTStarParams(samples=3000))
    straight = 100.0 * np.sqrt(2.0)
    assert straight - 1e-9 <= polyline_length(s.points) < 1.01 * straight


def test_plan_runs_rrt_with_options_and_rejects_bad_ones():
    occ = np.zeros((30, 30), dtype=bool)
    occ[10:20, 5:25] = True
    w = World(occ, 10.0, altitude=20.0)
    c = Constraints(h_min=5.0, h_max=100.0, d_min=10.0, v_max=12.0)
    lengths = {}
    for name in ("rrt", "rrt-star"):
        r = plan(w, (0, 15), (29, 15), name, constraints=c, seed=2, samples=5000)
        assert r.found and r.unsafe_points == 0, name
        # it must pass 10 m above the block's top row (y = 240, x in [100, 190]) or 10 m below
        # its bottom one, so it is at least as long as the best polyline via (145, 250)
        assert r.length_m >= 2 * np.hypot(145.0, 100.0)
        lengths[name] = r.length_m
    assert lengths["rrt-star"] < lengths["rrt"]
    with pytest.raises(PlanningError, match="samples"):
        plan(w, (0, 15), (29, 15), "rrt", constraints=c, samples=0)
    with pytest.raises(PlanningError, match="goal_bias"):
        plan(w, (0, 15), (29, 15), "rrt-star", constraints=c, goal_bias=2.0)
