"""Segment shifts (planner.segment_shift): a hand case whose answer is known, and on random
worlds a brute force over every single shift that checks the kernel's cost accounting."""

from __future__ import annotations

import numpy as np
import pytest

from planner import plan, plan_scenario
from planner.aco_variants import ACOAPF
from planner.colony import Colony
from planner.costs import CostWeights
from planner.flight_cost import CostModel
from planner.lattice import Constraints, Lattice
from planner.scenario import load_scenario
from planner.segment_shift import shift_path
from planner.world import World

from .random_worlds import random_case

FLIGHT = CostWeights("flight", w_turn=1.0, w_climb=1.0, w_descent=0.5, w_clear=5.0)
WINDOW = 32


def cost(model: CostModel, nodes: np.ndarray) -> float:
    return float(model.terms(nodes)[4])


def test_a_path_along_a_wall_moves_to_the_corridor_centre():
    occ = np.zeros((12, 7), dtype=bool)
    occ[:, 0] = occ[:, 6] = True  # a corridor: y = 1 .. 5 free, its centre y = 3
    lat = Lattice(World(occ, 1.0, altitude=20.0), Constraints())
    model = CostModel(lat, (11, 3), FLIGHT, d_se=11.0)
    hug = np.array([(0, 3), (1, 2)] + [(x, 1) for x in range(2, 10)] + [(10, 2), (11, 3)])
    out = shift_path(model, hug)
    assert lat.check_path(out) is None
    assert out.tolist() == [[x, 3] for x in range(12)]  # straight down the middle
    assert cost(model, out) == pytest.approx(11.0)  # no turn, no exposure: the length
    assert cost(model, hug) > 11.0 + 1.0


def test_without_exposure_a_straight_path_stays():
    lat = Lattice(World(np.zeros((8, 5), dtype=bool), 1.0, altitude=20.0), Constraints())
    model = CostModel(lat, (7, 2), FLIGHT, d_se=7.0)
    line = np.array([(x, 2) for x in range(8)])
    assert shift_path(model, line).tolist() == line.tolist()


def _single_shifts(lat: Lattice, p: np.ndarray):
    """Every path that one segment shift makes of ``p``, by the module's rules, brute force:
    p[i..j] moved by one move o, each moved node one legal move from its old place, the
    result a chain of legal moves with distinct nodes and the same ends."""
    n = len(p)
    for i in range(1, n - 1):
        for o in lat.offsets:
            for j in range(i, min(i + WINDOW, n - 1)):
                if not all(lat.is_legal_move(tuple(p[k]), tuple(p[k] + o))
                           for k in range(i, j + 1)):
                    break
                q = p.copy()
                q[i:j + 1] += o
                if len({tuple(v) for v in q}) < n or lat.check_path(q) is not None:
                    continue
                yield q


def _walk(lat: Lattice, start, goal, rng: np.random.Generator) -> np.ndarray:
    """A loop-erased random walk biased toward the goal: a wiggly legal path."""
    path = [tuple(start)]
    for _ in range(20_000):
        if path[-1] == tuple(goal):
            return np.array(path)
        nbs = [nb for nb, _ in lat.neighbours(path[-1])]
        w = np.array([1.0 / (1.0 + np.linalg.norm(np.subtract(nb, goal))) for nb in nbs])
        nb = nbs[rng.choice(len(nbs), p=w / w.sum())]
        if nb in path:
            path = path[:path.index(nb) + 1]
        else:
            path.append(nb)
    return np.array(path)


@pytest.mark.parametrize("seed,ndim", [(s, 2) for s in range(6)] + [(s, 3) for s in range(4)])
def test_the_result_is_legal_no_dearer_and_no_single_shift_improves_it(seed, ndim):
    case = random_case(300 + seed, ndim)
    lat = case.lattice
    model = CostModel(lat, case.goal, FLIGHT, d_se=max(1.0, float(np.linalg.norm(
        np.subtract(case.goal, case.start)))))
    rng = np.random.default_rng(seed)
    paths = [_walk(lat, case.start, case.goal, rng)]
    r = plan(case.world, case.start, case.goal, algorithm="dijkstra",
             constraints=case.constraints, seed=seed)
    if r.found:
        paths.append(np.asarray(r.grid_path))
    for p in paths:
        if len(p) < 3:
            continue
        out = shift_path(model, p, WINDOW, max_passes=10_000)
        assert lat.check_path(out) is None
        assert len(out) == len(p) and len({tuple(v) for v in out}) == len(out)
        assert out[0].tolist() == p[0].tolist() and out[-1].tolist() == p[-1].tolist()
        c = cost(model, out)
        assert c <= cost(model, p) + 1e-9
        # the kernel's cost bookkeeping: were any term miscounted, some improving shift
        # would be left undone (or a dearer one made)
        best = min((cost(model, q) for q in _single_shifts(lat, out)), default=np.inf)
        assert best >= c - 1e-6, (seed, ndim, c, best)


def test_the_colony_shifts_under_the_flight_cost_only_and_it_pays():
    occ = np.zeros((41, 7), dtype=bool)
    occ[:, 0] = occ[:, 6] = True  # a corridor; start and goal against its wall
    w = World(occ, 5.0, altitude=20.0)
    start, goal = (0, 1), (40, 1)
    ref = plan(w, start, goal, "dijkstra-flight")
    runs = {shift: plan(w, start, goal, "aco-apf", cost="flight", shift=shift, seed=1,
                        iterations=60) for shift in (True, False)}
    assert runs[True].stats["shift"] is True and runs[False].stats["shift"] is False
    assert plan(w, start, goal, "aco-apf", seed=1, iterations=5).stats["shift"] is False
    with_, without = (runs[s].cost["total_m"] for s in (True, False))
    assert ref.cost["total_m"] - 1e-9 <= with_ <= 1.001 * ref.cost["total_m"]
    assert without > 1.05 * with_  # the shortcut leaves it on the wall


def test_the_colony_keeps_the_cheapest_of_its_best_walks_after_the_repairs():
    """Under the flight cost the raw walks' order is a poor guess of the repaired order:
    ``repairs`` = 4 keeps the cheapest of the four best distinct walks after the shortcut and
    the shifts, which on paper_grid_30's first iteration is never the raw best's."""
    scn = load_scenario("missions/paper_grid_30.toml")
    lat = Lattice(scn.world, scn.constraints)
    for seed in range(1, 4):
        c = Colony(lat, scn.start_node, scn.goal_node, seed,
                   ACOAPF(cost="flight", repairs=4, iterations=1))
        c.walk(0)
        _, got = c.iteration_best()
        walks: list[np.ndarray] = []
        for k in np.argsort(c.lengths, kind="stable"):
            w = c.paths[k, :c.plen[k]]
            if np.isfinite(c.lengths[k]) and not any(np.array_equal(w, v) for v in walks):
                walks.append(w.copy())
        repaired = [c._repair(w, c.path_cost(w), c.where)[1] for w in walks[:4]]
        assert got == pytest.approx(min(repaired), rel=1e-12)
        assert got < repaired[0] - 1e-6, seed  # the raw best's repair is not the cheapest
    assert plan_scenario(scn, "aco-apf", seed=1, ants=10, iterations=2).stats["repairs"] == 1
    run = plan_scenario(scn, "aco-apf", seed=1, ants=3, iterations=2, cost="flight")
    assert run.stats["repairs"] == 3  # at most one per ant
