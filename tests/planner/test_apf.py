"""Eqs. (8)-(14): forces at a known point by hand, the field over a lattice, and the ``apf``
planner (reaches the goal in the open, reports a local minimum honestly)."""

from __future__ import annotations

import numpy as np
import pytest

from planner import apf as F
from planner import plan
from planner.lattice import Constraints, Lattice
from planner.world import World

P = F.FieldParams(k_att=1.0, k_rep=0.01, d0=2.0, lam=2.0, k_add=1.0, d_a=1.5)


def one_obstacle() -> tuple[np.ndarray, tuple[int, int]]:
    occ = np.zeros((10, 10), dtype=bool)
    occ[3, 5] = True
    return occ, (7, 7)


def test_eq8_attraction():
    np.testing.assert_allclose(F.attraction([3, 4], [7, 7], 1.0), [4.0, 3.0])
    np.testing.assert_allclose(F.attraction([3, 4], [7, 7], 0.5), [2.0, 1.5])


def test_eq9_classic_repulsion_and_its_range():
    np.testing.assert_allclose(F.repulsion_classic([1.0, 1.5, 2.0, 3.0], 0.01, 2.0),
                               [0.005, 0.01 * (1 / 1.5 - 0.5) / 2.25, 0.0, 0.0], atol=1e-15)


def test_eq12_improved_repulsion_at_a_known_point():
    # rho = 1, d_g = 5: F_rep1 = 0.01 (1 - 1/2) 25 = 0.125; F_rep2 = 0.01 (1/2)^2 5 = 0.0125
    f1, f2 = F.repulsion_improved(1.0, 5.0, 0.01, 2.0, 2.0)
    assert f1 == pytest.approx(0.125)
    assert f2 == pytest.approx(0.0125)
    f1, f2 = F.repulsion_improved(3.0, 5.0, 0.01, 2.0, 2.0)  # beyond d0
    assert f1 == 0.0 and f2 == 0.0
    f1, f2 = F.repulsion_improved(1.0, 0.0, 0.01, 2.0, 2.0)  # vanishes at the goal
    assert f1 == 0.0 and f2 == 0.0


def test_eq13_escape_force():
    np.testing.assert_allclose(F.escape([1.0, 1.2, 2.0], 1.0, 1.5), [1.0, 1 / 1.728, 0.0])


def test_eq14_total_force_on_the_lattice_at_a_known_point():
    occ, goal = one_obstacle()
    field = F.force_field(occ, goal, P, improved=True)
    # q = (3, 4): rho = 1 from (3, 5), n = (0, -1); u = (0.8, 0.6), d_g = 5
    # F_att (4, 3) + F_rep1 0.125 n + (F_rep2 0.0125 + F_add 1) u
    np.testing.assert_allclose(field[3, 4], [4.0 + 1.0125 * 0.8, 3.0 - 0.125 + 1.0125 * 0.6],
                               rtol=1e-12)
    np.testing.assert_allclose(field[3, 4], [4.81, 3.4825], rtol=1e-12)
    # beyond d0 and d_a only the attraction acts
    np.testing.assert_allclose(field[3, 1], [4.0, 6.0], rtol=1e-12)
    np.testing.assert_allclose(field[7, 7], [0.0, 0.0], atol=1e-15)
    classic = F.force_field(occ, goal, P, improved=False)
    np.testing.assert_allclose(classic[3, 4], [4.0, 3.0 - 0.005], rtol=1e-12)


def test_field_matches_the_equations_everywhere():
    rng = np.random.default_rng(3)
    occ = rng.random((9, 7, 5)) < 0.15
    goal = (8, 1, 2)
    occ[goal] = False
    field = F.force_field(occ, goal, P)
    occupied = np.argwhere(occ)
    for q in np.argwhere(~occ)[::3]:
        d = np.linalg.norm(occupied - q, axis=1)
        rho = d.min()
        q0 = occupied[np.argmin(d)]
        g = np.subtract(goal, q)
        dg = np.linalg.norm(g)
        u = g / dg if dg else np.zeros(3)
        n = (q - q0) / rho
        f1, f2 = F.repulsion_improved(rho, dg, P.k_rep, P.d0, P.lam)
        want = P.k_att * g + f1 * n + (f2 + F.escape(rho, P.k_add, P.d_a)) * u
        if rho <= max(P.d0, P.d_a) and np.sum(d == rho) > 1:
            continue  # equidistant obstacles: either is "the nearest"
        np.testing.assert_allclose(field[tuple(q)], want, rtol=1e-9, atol=1e-12)


def test_normalised_caps_the_magnitude_so_the_exponent_cannot_overflow():
    G = F.normalised(np.array([[3.0, 4.0], [0.3, 0.4], [3e8, 4e8]]), 10.0)
    np.testing.assert_allclose(G, [[0.3, 0.4], [0.03, 0.04], [0.6, 0.8]])
    assert np.all(np.isfinite(2.0 ** G.sum(axis=1)))


def test_apf_reaches_the_goal_in_the_open():
    w = World(occupied=np.zeros((10, 10), dtype=bool), resolution=5.0, altitude=20.0)
    r = plan(w, (0, 0), (9, 9), "apf")
    assert r.found and r.cells == 10
    assert r.length_m == pytest.approx(9 * np.sqrt(2) * 5.0)
    assert r.history == []


def test_apf_reports_a_local_minimum_where_it_is_stuck():
    # a U open to the west holds the start; the goal lies east of its bottom wall
    occ = np.zeros((12, 11), dtype=bool)
    occ[5, 2:9] = True
    occ[1:6, 2] = True
    occ[1:6, 8] = True
    w = World(occupied=occ, resolution=10.0, altitude=20.0)
    r = plan(w, (3, 5), (10, 5), "apf", constraints=Constraints(d_min=0.0))
    assert not r.found
    assert r.message.startswith("no path: apf stuck in a local minimum at node (4, 5)")
    assert "(40, 50 m)" in r.message
    lat = Lattice(w, Constraints())
    assert lat.is_traversable((4, 5))
    # the same world is solvable: the failure is the field's, not the map's
    assert plan(w, (3, 5), (10, 5), "dijkstra").found


def test_the_field_from_the_worlds_kept_feature_transform_is_the_same_to_the_bit():
    # the colony and the APF planner read the repulsion's directions from the world's kept
    # feature transform (World.nearest_occupied_index), and its distances are scipy's own
    from scipy import ndimage

    rng = np.random.default_rng(11)
    for shape, goal in (((23, 17), (20, 3)), ((13, 11, 7), (12, 1, 3))):
        occ = rng.random(shape) < 0.2
        occ[goal] = False
        w = World(occupied=occ, resolution=5.0, altitude=20.0 if len(shape) == 2 else None)
        rho = ndimage.distance_transform_edt(~occ)
        np.testing.assert_array_equal(F._feature_distance(w.nearest_occupied_index), rho)
        for improved in (True, False):
            np.testing.assert_array_equal(
                F.force_field(occ, goal, P, improved, nearest=w.nearest_occupied_index),
                F.force_field(occ, goal, P, improved))
    empty = World(occupied=np.zeros((4, 4), dtype=bool), resolution=1.0, altitude=5.0)
    assert empty.nearest_occupied_index is None

