"""The flight cost (planner.flight_cost) against hand values, its exact reference against a
brute force over every path of a small world, and the colony on it."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from planner import plan
from planner.costs import CostWeights
from planner.flight_cost import CostModel, exposure, flight_optimum, score
from planner.lattice import Constraints, Lattice
from planner.world import World

S2 = math.sqrt(2.0)
TURN45 = 1.0 - S2 / 2  # Eq. 5's s of a 45 degree turn
FLIGHT = CostWeights("flight", w_turn=1.0, w_climb=1.0, w_descent=0.5, w_clear=0.0)


def open_world(shape: tuple[int, ...]) -> Lattice:
    w = World(np.zeros(shape, dtype=bool), 1.0, altitude=20.0 if len(shape) == 2 else None)
    return Lattice(w, Constraints())


def test_terms_of_a_known_path_are_the_hand_values():
    lat = open_world((5, 3))
    zigzag = np.array([(0, 0), (1, 1), (2, 1), (3, 2), (4, 2)])
    length, turn, climb, clear, total = CostModel(lat, (4, 2), FLIGHT).terms(zigzag)
    assert length == pytest.approx(2 + 2 * S2)
    assert turn == pytest.approx(3 * TURN45)  # three 45 degree inflections
    assert climb == 0 and clear == 0
    assert total == pytest.approx(2 + 2 * S2 + 3 * TURN45)


def test_climb_and_descent_are_weighted_apart():
    lat = open_world((4, 1, 4))
    up_down = np.array([(0, 0, 0), (1, 0, 1), (2, 0, 2), (3, 0, 1)])
    _, turn, climb, _, total = CostModel(lat, (3, 0, 1), FLIGHT).terms(up_down)
    assert climb == pytest.approx(2 * 1.0 + 1 * 0.5)
    assert turn == pytest.approx(1.0)  # (1,0,1) then (1,0,-1): 90 degrees, s = 1
    assert total == pytest.approx(3 * S2 + 1.0 + 2.5)


def test_exposure_is_eqs_11_and_13_at_a_node_next_to_a_wall():
    occ = np.zeros((6, 6), dtype=bool)
    occ[:, 5] = True
    lat = Lattice(World(occ, 1.0, altitude=20.0), Constraints())
    e = exposure(lat, (0, 0)).reshape(6, 6)
    # node (3, 4): rho = 1, d_g = 5; 1/2 k_rep (1 - 1/2)^2 d_g^2 + k_add / 2 (defaults)
    assert e[3, 4] == pytest.approx(0.5 * 0.01 * 0.25 * 25 + 0.5, rel=1e-6)
    # rho = 2: the repulsion's (1/rho - 1/d0) is 0 and the escape force's range is 1.5
    assert e[3, 3] == 0.0


def test_the_exact_reference_has_one_turn_where_a_zigzag_has_three():
    lat = open_world((5, 3))
    nodes, cost = flight_optimum(CostModel(lat, (4, 2), FLIGHT), (0, 0), (4, 2))
    assert cost == pytest.approx(2 + 2 * S2 + TURN45)
    assert lat.check_path(nodes) is None


def _all_simple_paths(lat: Lattice, start, goal, max_len):
    """Every simple path of at most ``max_len`` moves (a brute force for tiny worlds)."""
    out, stack = [], [[start]]
    while stack:
        p = stack.pop()
        if p[-1] == goal:
            out.append(np.array(p))
            continue
        if len(p) > max_len:
            continue
        for nb, _ in lat.neighbours(p[-1]):
            if nb not in p:
                stack.append(p + [nb])
    return out


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_the_exact_reference_is_the_brute_force_optimum(seed):
    rng = np.random.default_rng(seed)
    occ = rng.random((4, 4)) < 0.2
    occ[0, 0] = occ[3, 3] = False
    lat = Lattice(World(occ, 1.0, altitude=20.0), Constraints())
    w = CostWeights("flight", w_turn=2.0, w_clear=3.0)
    model = CostModel(lat, (3, 3), w, d_se=float(np.hypot(3, 3)))
    paths = _all_simple_paths(lat, (0, 0), (3, 3), 9)
    if not paths:
        pytest.skip("no path in this draw")
    best = min(model.terms(p)[4] for p in paths)
    nodes, cost = flight_optimum(model, (0, 0), (3, 3))
    assert cost == pytest.approx(best, rel=1e-9)
    assert model.terms(nodes)[4] == pytest.approx(cost, rel=1e-9)


def test_dijkstra_flight_is_a_planner_and_the_colony_reaches_its_optimum():
    occ = np.zeros((16, 12), dtype=bool)
    occ[5:7, 0:8] = True
    occ[10:12, 4:12] = True
    w = World(occ, 5.0, altitude=20.0)
    opts = {"w_turn": 2.0, "w_clear": 5.0}
    ref = plan(w, (0, 0), (15, 11), "dijkstra-flight", **opts)
    assert ref.found and ref.cost["kind"] == "flight"
    assert ref.cost["total_m"] == pytest.approx(ref.stats["cost_m"], rel=1e-9)
    astar = plan(w, (0, 0), (15, 11), "astar")
    lat = Lattice(w, Constraints())
    a_cost = score(lat, (0, 0), (15, 11), astar.grid_path, CostWeights("flight", **opts))
    assert a_cost >= ref.cost["total_m"] - 1e-9
    col = plan(w, (0, 0), (15, 11), "aco-apf", cost="flight", seed=1, iterations=60, **opts)
    assert col.cost["total_m"] >= ref.cost["total_m"] - 1e-9
    assert col.cost["total_m"] <= 1.02 * ref.cost["total_m"]
    assert col.cost["total_m"] == pytest.approx(col.history[-1], rel=1e-9)


def test_weights_are_checked():
    with pytest.raises(Exception, match="w_turn"):
        plan(World(np.zeros((3, 3), dtype=bool), 1.0, altitude=20.0), (0, 0), (2, 2),
             "aco-apf", cost="flight", w_turn=-1.0)
    with pytest.raises(Exception, match="cost"):
        plan(World(np.zeros((3, 3), dtype=bool), 1.0, altitude=20.0), (0, 0), (2, 2),
             "aco-apf", cost="time")


def test_every_move_pair_has_its_turn_in_the_table():
    lat = open_world((3, 3, 3))
    m = CostModel(lat, (2, 2, 2), FLIGHT)
    for a, b in itertools.product(range(26), repeat=2):
        u, v = lat.offsets[a], lat.offsets[b]
        cos = u @ v / (np.linalg.norm(u) * np.linalg.norm(v))
        assert m.stab[a, b] == pytest.approx(1 - cos, abs=1e-12)
