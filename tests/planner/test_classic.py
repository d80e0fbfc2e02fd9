"""Graph planners on random worlds: Dijkstra, A* and JPS agree with an independent Dijkstra to
1e-9; Theta* is never longer than the lattice optimum and its segments are flyable."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra as cs_dijkstra

from planner import plan
from planner.astar import astar
from planner.dijkstra import dijkstra, distances
from planner.graph_search import SegmentChecker
from planner.jps import forced, jps, tables
from planner.lattice import Constraints, Lattice
from planner.metrics import polyline_length
from planner.theta import theta
from planner.world import World
from tests.planner.random_worlds import cases

CASES_2D = cases(250, 2)
CASES_3D = cases(250, 3, first_seed=10_000)


def reference(lattice: Lattice, start, goal) -> float:
    """Dijkstra by scipy on a graph built here from the traversable mask alone
    (docs/formats.md §1: a move is legal when every node of the cell it crosses is
    traversable)."""
    trav = lattice.traversable
    shape, nd = trav.shape, trav.ndim
    idx = np.arange(trav.size).reshape(shape)
    rows, cols, w = [], [], []
    for d in itertools.product((-1, 0, 1), repeat=nd):
        if not any(d):
            continue
        # sources a for which a + d stays inside: the slice of the array that can move by d
        src = tuple(slice(max(0, -v), n - max(0, v)) for v, n in zip(d, shape, strict=True))
        ok = trav[src].copy()
        for e in itertools.product(*[(0, v) if v else (0,) for v in d]):
            ok &= trav[tuple(slice(s.start + k, s.stop + k) for s, k in zip(src, e,
                                                                           strict=True))]
        dst = tuple(slice(s.start + k, s.stop + k) for s, k in zip(src, d, strict=True))
        rows.append(idx[src][ok])
        cols.append(idx[dst][ok])
        w.append(np.full(int(ok.sum()), math.sqrt(sum(v * v for v in d)) *
                         lattice.world.resolution))
    n = trav.size
    g = csr_matrix((np.concatenate(w), (np.concatenate(rows), np.concatenate(cols))),
                   shape=(n, n))
    dist = cs_dijkstra(g, indices=np.ravel_multi_index(start, shape))
    return float(dist[np.ravel_multi_index(goal, shape)])


def _length(lattice: Lattice, path: np.ndarray) -> float:
    return polyline_length(lattice.world.coords(path))


@pytest.mark.parametrize("batch", [CASES_2D, CASES_3D], ids=["2d", "3d"])
def test_dijkstra_astar_jps_are_optimal(batch):
    worse = 0
    for case in batch:
        lat = case.lattice
        want = reference(lat, case.start, case.goal)
        assert math.isfinite(want)
        for fn in (dijkstra, astar, jps):
            s = fn(lat, case.start, case.goal)
            assert lat.check_path(s.path) is None, (case.seed, fn.__name__)
            assert tuple(s.path[0]) == case.start and tuple(s.path[-1]) == case.goal
            got = _length(lat, s.path)
            assert got == pytest.approx(want, rel=1e-9, abs=1e-9), (case.seed, fn.__name__)
        # any-angle: never longer than the lattice optimum, every segment flyable
        s = theta(lat, case.start, case.goal)
        pts = lat.world.coords(s.path)
        assert polyline_length(pts) <= want + 1e-9, case.seed
        worse += polyline_length(pts) < want - 1e-9
        for a, b in zip(pts[:-1], pts[1:], strict=True):
            assert lat.segment_ok(a, b), (case.seed, a, b)
            assert lat.world.segment_clearance(a, b)[0] >= case.constraints.d_min
    assert worse > len(batch) // 3  # Theta* really cuts corners, on many of the worlds


def test_jps_expands_fewer_nodes_than_astar():
    a_total = j_total = 0
    for case in CASES_2D[:40] + CASES_3D[:40]:
        lat = case.lattice
        a_total += astar(lat, case.start, case.goal).stats["expanded"]
        j_total += jps(lat, case.start, case.goal).stats["expanded"]
    assert j_total < 0.6 * a_total


@pytest.mark.parametrize("ndim", [2, 3])
def test_full_block_has_no_forced_move(ndim):
    # JPS skips the forced-move test where a node's move mask is full; that is only sound if
    # the rules never need a node outside the 3x3(x3) block: here everything else is blocked
    occ = np.ones((5,) * ndim, dtype=bool)
    occ[(slice(1, 4),) * ndim] = False
    lat = Lattice(World(occ, 1.0, altitude=0.0 if ndim == 2 else None), Constraints())
    mask = lat.move_mask.ravel()
    nm = len(lat.offsets)
    centre = lat.flat((2,) * ndim)
    assert mask[centre] == (1 << nm) - 1
    natmask, cand, subs, nsub, swap, alt_n, alt1, alt2, supp = tables(ndim)
    for d in range(nm):
        got = forced(mask, lat.strides.astype(np.int64), np.uint32(0), cand, swap, alt_n, alt1,
                     alt2, centre, d)
        assert got == 0, (d, bin(got))
    # and the natural moves are the sub-moves: 1 / 3 / 7 of them for 1 / 2 / 3 axes
    counts = [bin(int(natmask[d])).count("1") for d in range(nm)]
    assert sorted(set(counts)) == ([1, 3] if ndim == 2 else [1, 3, 7])


def test_forced_move_beside_a_wall_end():
    # moving east along y = 1 past the end of a wall at y = 2 (x <= 2): (3, 2) and (4, 2)
    # become reachable only through x = (3, 1), the textbook forced neighbours
    occ = np.zeros((7, 4), dtype=bool)
    occ[0:3, 2] = True
    lat = Lattice(World(occ, 1.0, altitude=0.0), Constraints())
    natmask, cand, subs, nsub, swap, alt_n, alt1, alt2, supp = tables(2)
    east = int(np.flatnonzero((lat.offsets == [1, 0]).all(axis=1))[0])
    z = lat.flat((3, 1))
    bits = forced(lat.move_mask.ravel(), lat.strides.astype(np.int64),
                  np.uint32((1 << 8) - 1), cand, swap, alt_n, alt1, alt2, z, east)
    moves = {tuple(int(v) for v in lat.offsets[m]) for m in range(8) if bits >> m & 1}
    assert moves == {(0, 1), (1, 1)}


def test_distances_match_reference_everywhere():
    for case in CASES_3D[:5]:
        lat = case.lattice
        dist, pred = distances(lat, case.start)
        want = reference(lat, case.start, case.goal)
        assert dist[case.goal] == pytest.approx(want, rel=1e-12)
        assert dist[case.start] == 0.0 and pred[lat.flat(case.start)] == -9999
        assert np.isinf(dist[~lat.traversable]).all()


def test_plan_runs_every_graph_planner_on_a_scenario():
    occ = np.zeros((30, 30), dtype=bool)
    occ[10:20, 5:25] = True
    w = World(occ, 10.0, altitude=20.0)
    c = Constraints(h_min=5.0, h_max=100.0, d_min=10.0, v_max=12.0)
    lengths = {}
    for name in ("dijkstra", "astar", "jps", "theta"):
        r = plan(w, (0, 15), (29, 15), name, constraints=c)
        assert r.found and r.unsafe_points == 0, name
        lengths[name] = r.length_m
    assert lengths["astar"] == pytest.approx(lengths["dijkstra"], rel=1e-12)
    assert lengths["jps"] == pytest.approx(lengths["dijkstra"], rel=1e-12)
    assert lengths["theta"] < lengths["dijkstra"]
    # hand value: nodes exactly d_min from the block are allowed, so the way round is along
    # y = 25 (10 above the start, one nearer than y = 4): 18 diagonals, 11 + 2 axis moves
    assert lengths["dijkstra"] == pytest.approx(10.0 * (18 * math.sqrt(2) + 13), rel=1e-12)


def test_numba_segment_check_agrees_with_lattice_segment_ok():
    # the planners' fast exact check may only refuse what clears d_min by less than 1e-9
    rng = np.random.default_rng(5)
    agree = total = 0
    for case in CASES_2D[:60] + CASES_3D[:60]:
        lat, w = case.lattice, case.world
        fast = SegmentChecker(lat)
        lo = np.zeros(w.ndim)
        for _ in range(40):
            a, b = rng.uniform(lo, w.extent), rng.uniform(lo, w.extent)
            if rng.random() < 0.5:  # node to node, where ties with d_min happen
                a, b = np.rint(a / w.resolution) * w.resolution, np.rint(b / w.resolution) * \
                    w.resolution
            mine, ref = fast.ok(a, b), lat.segment_ok(a, b)
            assert not mine or ref, (case.seed, a, b)
            if ref and not mine:  # refused: then it clears d_min by a hair at most
                assert w.segment_clearance(a, b)[0] <= case.constraints.d_min * (1 + 1e-8) + 1e-8
            agree += mine == ref
            total += 1
    assert agree >= 0.97 * total
