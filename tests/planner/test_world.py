"""World model: rasterising each obstacle kind, clearance, move rules, geodesy (issue 2)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from planner.lattice import Constraints, Lattice, legal_move_mask, move_offsets, traversable_mask
from planner.obstacles import Box, Cylinder, Hill, Polygon, Sphere
from planner.world import Origin, World, rasterise


def nodes_of(occ: np.ndarray) -> set[tuple[int, ...]]:
    return {tuple(int(v) for v in n) for n in np.argwhere(occ)}


# -- rasterising: node sets computed by hand -------------------------------------------------
def test_box_3d_includes_its_faces():
    occ = rasterise((6, 6, 4), 10.0, (Box((10, 20, 0), (30, 30, 10)),))
    want = {(i, j, k) for i in (1, 2, 3) for j in (2, 3) for k in (0, 1)}
    assert nodes_of(occ) == want


def test_box_2d_is_a_column_and_3d_box_in_2d_world_is_sliced_at_altitude():
    occ = rasterise((5, 5), 1.0, (Box((1, 1), (2, 3)),), altitude=50.0)
    assert nodes_of(occ) == {(1, 1), (1, 2), (1, 3), (2, 1), (2, 2), (2, 3)}
    low = Box((0, 0, 0), (4, 4, 10))
    assert not rasterise((5, 5), 1.0, (low,), altitude=20.0).any()
    assert rasterise((5, 5), 1.0, (low,), altitude=10.0).all()


def test_box_on_float_lattice_counts_boundary_nodes():
    # 3 * 0.05 = 0.15000000000000002: the node on the face is still on it
    occ = rasterise((10, 10), 0.05, (Box((0.15, 0.15), (0.25, 0.2)),), altitude=0.0)
    assert nodes_of(occ) == {(i, j) for i in (3, 4, 5) for j in (3, 4)}


def test_cylinder():
    occ = rasterise((7, 7, 3), 1.0, (Cylinder((3, 3), 1.5, (0, 1)),))
    ring = {(3, 3), (2, 3), (4, 3), (3, 2), (3, 4), (2, 2), (2, 4), (4, 2), (4, 4)}  # d <= 1.5
    assert nodes_of(occ) == {(i, j, k) for (i, j) in ring for k in (0, 1)}
    # radius exactly reaching a node includes it
    occ = rasterise((7, 7), 1.0, (Cylinder((3, 3), 2.0),), altitude=5.0)
    assert (1, 3) in nodes_of(occ) and (1, 2) not in nodes_of(occ)  # d=2 in, d=sqrt5 out


def test_sphere():
    occ = rasterise((5, 5, 5), 2.0, (Sphere((4, 4, 4), 2.0),))
    assert nodes_of(occ) == {(2, 2, 2), (1, 2, 2), (3, 2, 2), (2, 1, 2), (2, 3, 2), (2, 2, 1),
                             (2, 2, 3)}


def test_polygon_prism_with_boundary():
    tri = Polygon(((0, 0), (4, 0), (0, 4)), (0, 2))
    occ = rasterise((6, 6, 4), 1.0, (tri,))
    # x + y <= 4 with x, y >= 0 (the hypotenuse is on the boundary), z in [0, 2]
    want = {(i, j, k) for i in range(5) for j in range(5) if i + j <= 4 for k in range(3)}
    assert nodes_of(occ) == want


def test_concave_polygon():
    u = Polygon(((0, 0), (4, 0), (4, 4), (3, 4), (3, 1), (1, 1), (1, 4), (0, 4)))
    occ = rasterise((5, 5), 1.0, (u,), altitude=0.0)
    assert not occ[2, 2] and not occ[2, 3] and occ[0, 3] and occ[3, 3] and occ[2, 1]
    assert nodes_of(occ) == {(i, j) for i in range(5) for j in range(5)} - {(2, 2), (2, 3),
                                                                                 (2, 4)}


def test_hill_literal_formula_and_ground():
    h = Hill((20, 20), 25.0, 10.0)
    occ = rasterise((5, 5, 4), 10.0, (h,))
    # at the centre the surface is 25 m: z = 0, 10, 20 occupied, 30 not
    assert occ[2, 2].tolist() == [True, True, True, False]
    # one node away (d = 10): 25 * exp(-0.5) = 15.16 m -> z = 0, 10
    assert occ[1, 2].tolist() == [True, True, False, False]
    # d = sqrt(200): 25 * exp(-1) = 9.2 m -> only the ground
    assert occ[1, 1].tolist() == [True, False, False, False]
    # far away the surface is ~0 but z = 0 is still "under" it: solid ground everywhere
    assert occ[:, :, 0].all()


def test_independent_rasteriser_agrees_on_random_worlds():
    rng = np.random.default_rng(7)
    for trial in range(30):
        shape = (int(rng.integers(3, 9)), int(rng.integers(3, 9)), int(rng.integers(2, 6)))
        r = float(rng.choice([1.0, 2.5, 10.0, 0.05]))
        obs = []
        for _ in range(4):
            c = rng.uniform(0, np.array(shape) * r)
            kind = rng.integers(5)
            if kind == 0:
                obs.append(Box(tuple(np.round(c - r, 2)), tuple(np.round(c + 1.5 * r, 2))))
            elif kind == 1:
                obs.append(Cylinder(tuple(c[:2]), float(r * rng.uniform(0.5, 2)),
                                    (0.0, float(c[2]))))
            elif kind == 2:
                obs.append(Sphere(tuple(c), float(r * rng.uniform(0.5, 2))))
            elif kind == 3:
                obs.append(Polygon(((c[0], c[1]), (c[0] + 2 * r, c[1]), (c[0], c[1] + 3 * r)),
                                   (0.0, float(c[2]))))
            else:
                obs.append(Hill(tuple(c[:2]), float(2 * r), float(r)))
        occ = rasterise(shape, r, tuple(obs))
        # naive reference: loop over every node and every obstacle
        ref = np.zeros(shape, dtype=bool)
        for idx in itertools.product(*map(range, shape)):
            x, y, z = (v * r for v in idx)
            ref[idx] = any(_naive_inside(o, x, y, z) for o in obs)
        assert (occ == ref).all(), trial


def _naive_inside(o, x, y, z) -> bool:
    e = 1e-9
    if isinstance(o, Box):
        return all(lo - e <= v <= hi + e for v, lo, hi in zip((x, y, z), o.min, o.max, strict=True))
    if isinstance(o, Cylinder):
        return (math.hypot(x - o.center[0], y - o.center[1]) <= o.radius + e
                and o.z[0] - e <= z <= o.z[1] + e)
    if isinstance(o, Sphere):
        return math.dist((x, y, z), o.center) <= o.radius + e
    if isinstance(o, Hill):
        d2 = (x - o.center[0]) ** 2 + (y - o.center[1]) ** 2
        return z <= o.height * math.exp(-d2 / (2 * o.sigma**2)) + e
    (ax, ay), (bx, by), (cx, cy) = o.vertices  # triangles only here: barycentric test
    den = (by - cy) * (ax - cx) + (cx - bx) * (ay - cy)
    a = ((by - cy) * (x - cx) + (cx - bx) * (y - cy)) / den
    b = ((cy - ay) * (x - cx) + (ax - cx) * (y - cy)) / den
    return min(a, b, 1 - a - b) >= -1e-9 and o.z[0] - e <= z <= o.z[1] + e


# -- clearance ------------------------------------------------------------------------------
def test_clearance_is_euclidean_metres_to_nearest_occupied_node():
    occ = np.zeros((6, 5, 4), dtype=bool)
    occ[1, 1, 1] = True
    occ[5, 4, 3] = True
    w = World(occ, 2.0)
    assert w.clearance[1, 1, 1] == 0.0
    assert w.clearance[4, 1, 1] == pytest.approx(6.0)
    assert w.clearance[3, 3, 2] == pytest.approx(2.0 * math.sqrt(4 + 1 + 1))  # to (5, 4, 3)
    assert w.clearance[5, 4, 0] == pytest.approx(6.0)  # 3 nodes below the other one
    assert np.isinf(World(np.zeros((3, 3), dtype=bool), 1.0).clearance).all()


def test_clearance_at_continuous_points_is_exact():
    occ = np.zeros((10, 10), dtype=bool)
    occ[3:7, 3:7] = True  # solid block: only its surface is in the KD-tree
    w = World(occ, 1.0, altitude=0.0)
    pts = np.array([[0.0, 0.0], [5.0, 5.0], [4.6, 4.4], [1.5, 5.0], [8.0, 8.5]])
    d = w.clearance_at(pts)
    brute = np.array([np.min(np.linalg.norm(np.argwhere(occ) - p, axis=1)) for p in pts])
    assert d == pytest.approx(brute, abs=1e-12)


def test_segment_clearance_matches_brute_force():
    rng = np.random.default_rng(3)
    occ = rng.random((12, 12, 6)) < 0.08
    w = World(occ, 1.5)
    occ_pts = np.argwhere(occ) * 1.5
    for _ in range(40):
        a, b = rng.uniform(0, [16.5, 16.5, 7.5], size=(2, 3))
        t = np.linspace(0, 1, 4001)[:, None]
        seg = a + t * (b - a)
        brute = min(np.min(np.linalg.norm(occ_pts - p, axis=1)) for p in seg)
        d, node = w.segment_clearance(a, b)
        assert d <= brute + 1e-12 and d == pytest.approx(brute, abs=2e-3)
        assert occ[node]
        assert w.segment_is_clear(a, b, d - 1e-6) and not w.segment_is_clear(a, b, d + 1e-6)


def test_swept_clearance_is_horizontal_hand_values():
    # one node at (10, 0, 0) on a 1 m lattice, the segment 4 m above it, along y
    occ = np.zeros((21, 21, 11), dtype=bool)
    occ[10, 0, 0] = True
    w = World(occ, 1.0)
    a, b = np.array([10.0, 0.0, 4.0]), np.array([10.0, 20.0, 4.0])
    # straight above the node: a sideways swing brings it no nearer
    assert w.swept_clearance(a, b, 3.0, 10.0) == (pytest.approx(4.0), (10, 0, 0))
    # 5 m to the east of the node, a 3 m swing leaves 2 m sideways and 4 m up
    a2, b2 = a + [5.0, 0.0, 0.0], b + [5.0, 0.0, 0.0]
    assert w.swept_clearance(a2, b2, 3.0, 10.0)[0] == pytest.approx(math.hypot(2.0, 4.0))
    assert w.swept_clearance(a2, b2, 6.0, 10.0)[0] == pytest.approx(4.0)
    assert w.swept_clearance(a2, b2, 0.0, 10.0)[0] == pytest.approx(w.segment_clearance(a2,
                                                                                          b2)[0])
    # nodes beyond the radius do not count
    assert w.swept_clearance(a2, b2, 3.0, 4.0) == (math.inf, None)
    # on a 2-D world every offset is horizontal
    w2 = World(occ[:, :, 0], 1.0, altitude=0.0)
    assert w2.swept_clearance(a2[:2], b2[:2], 3.0, 10.0)[0] == pytest.approx(2.0)


def test_swept_clearance_matches_brute_force():
    rng = np.random.default_rng(5)
    occ = rng.random((12, 12, 6)) < 0.05
    w = World(occ, 1.5)
    occ_pts = np.argwhere(occ) * 1.5
    ring = np.linspace(0.0, 2 * np.pi, 120, endpoint=False)
    disc = np.stack([np.cos(ring), np.sin(ring), 0 * ring], axis=1)
    for _ in range(6):
        a, b = rng.uniform(0, [16.5, 16.5, 7.5], size=(2, 3))
        s = float(rng.uniform(0.5, 4.0))
        # the swept set's points: the segment shifted to points of discs of radius s
        t = np.linspace(0, 1, 81)[:, None, None]
        r = np.linspace(0.0, s, 9)[None, :, None, None]
        pts = (a + t[..., None] * (b - a) + r * disc[None, None]).reshape(-1, 3)
        brute = min(float(np.min(np.linalg.norm(pts - c, axis=1))) for c in occ_pts)
        d, node = w.swept_clearance(a, b, s, 100.0)
        # exact, so no larger than the sampled minimum, and within the samples' spacing
        assert d <= brute + 1e-9 and d == pytest.approx(brute, abs=0.4)
        assert occ[node]
        # the same distance from the nodes, the segment sampled finely: the disc nearest a
        # node is reached along the horizontal line to it
        q = a + np.linspace(0, 1, 5001)[:, None] * (b - a)
        fine = min(float(np.min(np.hypot(np.maximum(np.hypot(*(q[:, :2] - c[:2]).T) - s, 0),
                                         q[:, 2] - c[2]))) for c in occ_pts)
        assert d == pytest.approx(fine, abs=1e-3)


# -- traversability and the move rule ------------------------------------------------------------
def test_traversable_applies_d_min_and_band():
    occ = np.zeros((5, 1, 5), dtype=bool)
    occ[0, 0, :] = True
    w = World(occ, 10.0)
    t = traversable_mask(w, Constraints(h_min=10.0, h_max=30.0, d_min=15.0))
    # x = 0 occupied, x = 10 only 10 m away; z = 0 and z = 40 outside the band
    assert nodes_of(t) == {(i, 0, k) for i in (2, 3, 4) for k in (1, 2, 3)}


def test_no_corner_cutting_2d():
    trav = np.ones((3, 3), dtype=bool)
    trav[1, 0] = False  # blocks the diagonals (0,0)->(1,1)? no: that cell is (0..1, 0..1)
    offs = [tuple(o) for o in move_offsets(2)]
    mask = legal_move_mask(trav)
    bit = 1 << offs.index((1, 1))
    assert not mask[0, 0] & bit  # square (0,0)-(1,1) contains the blocked (1,0)
    assert mask[0, 1] & bit  # square (0,1)-(1,2) is free
    assert not mask[0, 0] & (1 << offs.index((1, 0)))  # straight into the blocked node
    assert len(offs) == 8


def test_no_corner_cutting_3d_needs_whole_cube():
    trav = np.ones((2, 2, 2), dtype=bool)
    offs = [tuple(o) for o in move_offsets(3)]
    assert len(offs) == 26
    d111 = 1 << offs.index((1, 1, 1))
    assert legal_move_mask(trav)[0, 0, 0] & d111
    for blocked in itertools.product((0, 1), repeat=3):
        if blocked == (0, 0, 0):
            continue
        t = trav.copy()
        t[blocked] = False
        assert not legal_move_mask(t)[0, 0, 0] & d111, blocked
    # a face diagonal only needs its own square, not the cube
    t = trav.copy()
    t[0, 0, 1] = False
    assert legal_move_mask(t)[0, 0, 0] & (1 << offs.index((1, 1, 0)))
    assert not legal_move_mask(t)[0, 0, 0] & (1 << offs.index((1, 0, 1)))


def test_legal_moves_keep_d_min_along_the_segment():
    rng = np.random.default_rng(11)
    occ = rng.random((9, 9, 5)) < 0.12
    w = World(occ, 3.0)
    lat = Lattice(w, Constraints(d_min=3.5))
    for node in np.argwhere(lat.traversable)[:150]:
        for nb, _ in lat.neighbours(tuple(node)):
            d, _ = w.segment_clearance(node * 3.0, np.array(nb) * 3.0)
            assert d >= 3.5 - 1e-9


# -- geodesy --------------------------------------------------------------------------------
def test_enu_geodetic_round_trip_under_a_millimetre_over_5_km():
    w = World(np.zeros((2, 2, 2), dtype=bool), 1.0, Origin(47.397742, 8.545594, 488.0))
    rng = np.random.default_rng(5)
    enu = np.column_stack([rng.uniform(-5000, 5000, 500), rng.uniform(-5000, 5000, 500),
                           rng.uniform(0, 500, 500)])
    back = w.from_geodetic(w.to_geodetic(enu))
    assert np.max(np.linalg.norm(back - enu, axis=1)) < 1e-3
    lla = w.to_geodetic(np.array([[0.0, 0.0, 20.0], [0.0, 1000.0, 0.0]]))
    assert lla[0].tolist() == pytest.approx([47.397742, 8.545594, 508.0])
    # 1 km north is about 0.008993 degrees of latitude at 47.4 N
    assert lla[1, 0] - 47.397742 == pytest.approx(1000 / 111_195, rel=3e-3)
    assert lla[1, 2] == 488.0  # z is height above home, whatever the distance


def test_a_world_keeps_one_lattice_per_constraint_set_and_a_pickle_starts_afresh():
    import pickle

    from planner import lattice as L
    from planner import plan

    occ = np.zeros((12, 12), dtype=bool)
    occ[4:8, 3:9] = True
    w = World(occupied=occ, resolution=1.0, altitude=10.0)
    a, b = Constraints(d_min=1.0), Constraints(d_min=2.0)
    lat = Lattice.of(w, a)
    assert Lattice.of(w, Constraints(d_min=1.0)) is lat  # equal constraints: the same one
    assert Lattice.of(w, b) is not lat and Lattice.of(w, b).constraints == b
    other = World(occupied=occ.copy(), resolution=1.0, altitude=10.0)
    assert Lattice.of(other, a) is not lat  # another world, its own
    for d in range(L.KEPT + 1):  # the oldest goes
        Lattice.of(w, Constraints(d_min=3.0 + d))
    assert len(w.memo["lattices"]) == L.KEPT and a not in w.memo["lattices"]
    # a plan through the kept lattice equals one on a fresh copy of the world
    first = plan(w, (0, 0), (11, 11), "astar", constraints=b)
    copy = pickle.loads(pickle.dumps(w))
    assert copy.memo == {} and not np.shares_memory(copy.occupied, w.occupied)
    again = plan(copy, (0, 0), (11, 11), "astar", constraints=b)
    assert again.length_m == first.length_m > 0
    np.testing.assert_array_equal(again.grid_path, first.grid_path)
    assert len(copy.memo["lattices"]) == 1



def test_no_planner_changes_the_lattice_a_world_keeps_for_the_next_query():
    # every algorithm plans twice on one world (the second time on the kept lattice, the
    # colony's ray table included) and once on a fresh copy: the same answer each time
    import pickle

    from planner import algorithms, plan

    rng = np.random.default_rng(4)
    occ = rng.random((14, 12, 6)) < 0.12
    occ[0, 0, 0] = occ[13, 11, 5] = False
    w = World(occupied=occ, resolution=1.0)
    fresh = pickle.loads(pickle.dumps(w))
    c = Constraints(d_min=0.5)
    opts = {"ants": 6, "iterations": 4}
    for alg in algorithms():
        kw = opts if "aco" in alg else {}
        runs = [plan(x, (0, 0, 0), (13, 11, 5), alg, constraints=c, seed=3, **kw)
                for x in (w, w, fresh)]
        for r in runs[1:]:
            assert r.found == runs[0].found, alg
            np.testing.assert_array_equal(r.grid_path, runs[0].grid_path, err_msg=alg)
        # and what the world keeps is still what a fresh world makes
        kept, made = Lattice.of(w, c), Lattice(pickle.loads(pickle.dumps(fresh)), c)
        for name in ("traversable", "move_mask", "rays"):
            np.testing.assert_array_equal(getattr(kept, name), getattr(made, name),
                                          err_msg=f"{alg} changed the kept {name}")
        np.testing.assert_array_equal(w.nearest_occupied_index, made.world.nearest_occupied_index)
        np.testing.assert_array_equal(w.clearance, made.world.clearance)
