"""The ant colonies as planners: optimal on small maps (against scipy's Dijkstra), legal paths
that keep d_min, repeatable seeds, honest failures, and the bookkeeping of a run."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner import plan, plan_scenario
from planner.dijkstra import distances
from planner.errors import PlanningError
from planner.lattice import Constraints, Lattice
from planner.path_repair import erase_loops, join_walks, ray_lengths, shortcut, shortcut_rays
from planner.pheromone import Pheromone
from planner.scenario import load_scenario
from planner.world import World
from tests.planner.random_worlds import cases

COLONIES = ("aco", "eaco", "mmas", "aco-improved", "apf-aco", "aco-apf")
QUICK = {"ants": 20, "iterations": 12}


def optimum(lattice: Lattice, start, goal) -> float:
    return float(distances(lattice, start)[0][goal])


def legal(result, lattice: Lattice) -> None:
    assert result.found, result.message
    assert lattice.check_path(result.grid_path) is None
    assert result.unsafe_points == 0


def wall_world() -> World:
    """20 x 14 nodes, a wall with two gaps of different detours, clearance matters."""
    occ = np.zeros((20, 14), dtype=bool)
    occ[9:11, 0:11] = True
    occ[3:5, 4:14] = True
    occ[14:16, 3:14] = True
    return World(occupied=occ, resolution=5.0, altitude=20.0)


@pytest.mark.parametrize("name", ["maze_30", "paper_grid_30", "paper_3d"])
def test_aco_apf_reaches_the_optimum_on_the_papers_small_maps(name):
    scn = load_scenario(f"missions/{name}.toml")
    lat = Lattice(scn.world, scn.constraints)
    opt = optimum(lat, scn.start_node, scn.goal_node)
    r = plan_scenario(scn, "aco-apf", seed=1)  # the paper's 80 ants x 400 iterations
    legal(r, lat)
    assert tuple(r.grid_path[-1]) == scn.goal_node
    assert r.length_m == pytest.approx(opt, rel=1e-9)


def test_aco_apf_is_optimal_on_a_wall_world_keeping_d_min():
    w = wall_world()
    c = Constraints(d_min=5.0)
    lat = Lattice(w, c)
    r = plan(w, (0, 0), (19, 13), "aco-apf", constraints=c, seed=2, iterations=40)
    legal(r, lat)
    assert r.length_m == pytest.approx(optimum(lat, (0, 0), (19, 13)), rel=1e-9)
    assert np.all(w.clearance[tuple(r.grid_path.T)] >= 5.0)


@pytest.mark.parametrize("name", COLONIES)
def test_every_colony_gives_legal_paths_on_random_worlds(name):
    for case in cases(4, 2) + cases(3, 3, first_seed=50):
        lat = case.lattice
        r = plan(case.world, case.start, case.goal, name, constraints=case.constraints,
                 seed=case.seed, **QUICK)
        legal(r, lat)
        assert tuple(r.grid_path[-1]) == case.goal
        assert r.length_m >= optimum(lat, case.start, case.goal) - 1e-6
        assert len(r.history) == QUICK["iterations"]


def test_same_seed_same_path_different_seeds_differ():
    scn = load_scenario("missions/maze_100.toml")
    a, b, c = (plan_scenario(scn, "aco", seed=s, ants=10, iterations=3) for s in (1, 1, 2))
    np.testing.assert_array_equal(a.grid_path, b.grid_path)
    assert a.history == b.history
    assert a.grid_path.shape != c.grid_path.shape or np.any(a.grid_path != c.grid_path)
    assert a.history != c.history


def test_threads_do_not_change_the_answer():
    scn = load_scenario("missions/maze_30.toml")
    one = plan_scenario(scn, "aco-apf", seed=5, iterations=15, threads=1)
    two = plan_scenario(scn, "aco-apf", seed=5, iterations=15, threads=2)
    again = plan_scenario(scn, "aco-apf", seed=5, iterations=15, threads=2)
    np.testing.assert_array_equal(one.grid_path, two.grid_path)
    np.testing.assert_array_equal(again.grid_path, two.grid_path)  # repeatable on both cores
    assert again.history == two.history
    assert one.history == two.history
    assert one.stats["ant_steps"] == two.stats["ant_steps"]
    # the chooser walked some iterations on both cores (it tries each mode at least once)
    assert one.stats["parallel_iterations"] == 0 and two.stats["parallel_iterations"] >= 1


def test_the_repairs_in_threads_do_not_change_the_answer(monkeypatch):
    """Under the flight cost an iteration's four best walks are repaired on both cores."""
    from planner import colony

    made = []

    class Pool(colony.ThreadPoolExecutor):
        def __init__(self, *a, **k):
            made.append(a)
            super().__init__(*a, **k)

    monkeypatch.setattr(colony, "ThreadPoolExecutor", Pool)
    scn = load_scenario("missions/paper_grid_30.toml")
    runs = [plan_scenario(scn, "aco-apf", seed=3, iterations=30, cost="flight", threads=t)
            for t in (1, 2, 2)]
    assert made == [(2,), (2,)]  # the two runs on two cores, not the one on one
    for r in runs[1:]:
        np.testing.assert_array_equal(r.grid_path, runs[0].grid_path)
        assert r.history == runs[0].history


def test_disconnected_goal_is_reported_without_searching():
    occ = np.zeros((40, 40), dtype=bool)
    occ[20, :] = True
    w = World(occupied=occ, resolution=1.0, altitude=20.0)
    for name in ("aco-apf", "aco", "apf"):
        r = plan(w, (0, 0), (39, 39), name)
        assert not r.found
        assert r.message == "no path: the goal is not reachable from the start"
        assert r.history == [] and r.length_m == 0.0


def test_step_cap_ends_walks_and_no_ant_arriving_is_not_found():
    w = wall_world()
    r = plan(w, (0, 0), (19, 13), "aco", step_cap=5, **QUICK)
    assert not r.found
    assert r.message.startswith("no path: no ant reached the goal in 12 iterations")
    assert r.history == [math.inf] * 12 and r.converged_iteration == 0
    assert r.stats["capped"] == 20 * 12 and r.stats["reached"] == 0
    assert r.stats["ant_steps"] == 5 * 20 * 12


def test_backtracking_out_of_dead_ends_is_counted():
    # a comb of dead-end teeth toward the goal: greedy ants walk in and must step back
    occ = np.zeros((23, 12), dtype=bool)
    occ[1:22, 6] = True
    for x in range(2, 22, 2):
        occ[x, 1:6] = True
    w = World(occupied=occ, resolution=1.0, altitude=20.0)
    r = plan(w, (1, 0), (11, 11), "aco-improved", loops=False, shortcut=False, **QUICK)
    assert r.found
    s = r.stats
    assert s["backtracks"] > 0
    assert s["reached"] + s["capped"] + s["exhausted"] + s["pruned"] == 20 * 12
    assert s["ant_steps"] >= s["backtracks"]


def test_history_and_convergence_bookkeeping():
    scn = load_scenario("missions/maze_30.toml")
    r = plan_scenario(scn, "aco", seed=3, ants=15, iterations=25)
    h = np.array(r.history)
    assert len(h) == 25
    finite = h[np.isfinite(h)]
    assert np.all(np.diff(finite) <= 0)  # best-so-far never gets worse
    assert h[r.converged_iteration - 1] == pytest.approx(h[-1])
    assert r.converged_iteration == 1 or h[r.converged_iteration - 2] > h[-1]
    assert r.length_m == pytest.approx(h[-1], rel=1e-12)
    assert r.to_json()["history"][0] == pytest.approx(h[0])


def test_merge_loops_and_shortcut_are_switchable():
    scn = load_scenario("missions/maze_100.toml")
    lat = Lattice(scn.world, scn.constraints)
    raw = plan_scenario(scn, "aco-apf", loops=False, shortcut=False, iterations=8)
    legal(raw, lat)
    s = raw.stats
    assert (s["heuristic"], s["merge"], s["loops"], s["shortcut"]) == ("paper", "none",
                                                                      False, False)
    assert raw.length_m == pytest.approx(s["colony_length_m"])
    merged = plan_scenario(scn, "aco-apf", merge="exact", shortcut=False, iterations=8)
    legal(merged, lat)
    assert merged.length_m < merged.stats["colony_length_m"]  # the merge joins the walks
    with pytest.raises(Exception, match="merge"):
        plan_scenario(scn, "aco-apf", merge="cmsa")


def test_the_default_colony_learns_on_maze_100():
    """The colony's own walks give the answer (no merge): optimal on maze_100, found after
    iteration 1, the convergence curve descending."""
    scn = load_scenario("missions/maze_100.toml")
    lat = Lattice(scn.world, scn.constraints)
    r = plan_scenario(scn, "aco-apf", seed=1)
    legal(r, lat)
    assert r.stats["merge"] == "none"
    assert r.length_m <= 1.02 * optimum(lat, scn.start_node, scn.goal_node)
    finite = [h for h in r.history if math.isfinite(h)]
    assert r.converged_iteration > 1 and finite[0] > finite[-1]


def test_loop_elimination_cuts_a_walk_to_its_neighbour_jumps():
    # a 5 x 5 room: 0,0 -> 1,0 -> 2,0 -> 2,1 -> 1,1 -> 1,2 -> 2,2: (1,0) sees (1,1) and
    # (2,1); (0,0) sees (1,1) diagonally, (1,1) sees (2,2)
    w = World(occupied=np.zeros((5, 5), dtype=bool), resolution=1.0, altitude=20.0)
    lat = Lattice(w, Constraints())
    walk = [(0, 0), (1, 0), (2, 0), (2, 1), (1, 1), (1, 2), (2, 2)]
    row = np.array([lat.flat(n) for n in walk], dtype=np.int32)
    stamp, where = np.zeros(25, dtype=np.int32), np.zeros(25, dtype=np.int32)
    n = erase_loops(row, len(row), stamp, -3, where, lat.move_mask.ravel(),
                    lat.strides.astype(np.int64))
    assert [tuple(v) for v in lat.unflat(row[:n])] == [(0, 0), (1, 1), (2, 2)]
    # the walk's own variant gives the same nodes and their length, 2 sqrt(2)
    from planner.ants import erase_loops_length

    row2 = np.array([lat.flat(n) for n in walk], dtype=np.int32)
    n2, length = erase_loops_length(row2, len(row2), stamp, -4, where, lat.move_mask.ravel(),
                                    lat.strides.astype(np.int64),
                                    np.linalg.norm(lat.offsets, axis=1))
    np.testing.assert_array_equal(row2[:n2], row[:n])
    assert length == pytest.approx(2 * math.sqrt(2))


def test_shortcut_pass_never_lengthens_and_stays_legal():
    for case in cases(30, 2, first_seed=200) + cases(15, 3, first_seed=300):
        lat = case.lattice
        r = plan(case.world, case.start, case.goal, "aco", constraints=case.constraints,
                 ants=5, iterations=2, seed=case.seed)
        coords = r.grid_path.astype(np.int64)
        cst = np.array([int(np.prod(lat.shape[i + 1:])) for i in range(lat.ndim)])
        out = shortcut(coords, lat.move_mask.ravel(), cst, 16, 50)
        assert lat.check_path(out) is None
        assert tuple(out[0]) == case.start and tuple(out[-1]) == case.goal
        before = np.linalg.norm(np.diff(coords, axis=0), axis=1).sum()
        after = np.linalg.norm(np.diff(out, axis=0), axis=1).sum()
        assert after <= before + 1e-9
        # the ray table (one lookup per straight run) takes exactly the same chains, with a
        # window (48) whose runs reach far
        strides = lat.strides.astype(np.int64)
        rays = ray_lengths(lat.move_mask.ravel(), strides)
        for window in (16, 48):
            np.testing.assert_array_equal(
                shortcut_rays(coords, rays, cst, window, 50),
                shortcut(coords, lat.move_mask.ravel(), cst, window, 50))


def test_ray_lengths_count_the_legal_moves_in_a_row():
    for case in cases(12, 2, first_seed=210) + cases(8, 3, first_seed=310):
        lat = case.lattice
        mask, strides = lat.move_mask.ravel(), lat.strides.astype(np.int64)
        rays = ray_lengths(mask, strides)
        rng = np.random.default_rng(case.seed)
        for u in rng.choice(len(mask), size=40):
            for m in range(len(strides)):
                k, v = 0, int(u)
                while int(mask[v]) >> m & 1 and k < 255:
                    k, v = k + 1, v + int(strides[m])
                assert rays[u, m] == k
    # saturation: a 300-node row reads 255 at its start, and the 299-move run along it that
    # shortcuts a detour through the next row (two lookups) is still found legal
    w = World(occupied=np.zeros((300, 2), dtype=bool), resolution=1.0, altitude=20.0)
    lat = Lattice(w, Constraints())
    rays = ray_lengths(lat.move_mask.ravel(), lat.strides.astype(np.int64))
    assert rays.max() == 255
    detour = np.array([[0, 0]] + [[x, 1] for x in range(1, 299)] + [[299, 0]], dtype=np.int64)
    cst = np.array([2, 1], dtype=np.int64)
    out = shortcut_rays(detour, rays, cst, 400, 50)
    np.testing.assert_array_equal(out, [[x, 0] for x in range(300)])
    np.testing.assert_array_equal(out, shortcut(detour, lat.move_mask.ravel(), cst, 400, 50))


def test_candidate_lists_keep_the_legal_moves_nearest_the_goal():
    from planner import ants

    for case in cases(10, 3, first_seed=320):
        lat = case.lattice
        mask, strides = lat.move_mask.ravel(), lat.strides.astype(np.int64)
        gd = np.linalg.norm(np.indices(lat.shape).reshape(lat.ndim, -1).T
                            - np.array(case.goal), axis=1).astype(np.float32)
        nbr, nnb = ants.candidate_lists(mask, strides, gd, 10)
        for u in range(len(mask)):
            legal = [m for m in range(26) if int(mask[u]) >> m & 1]
            count, cut = int(nnb[u]) & 0x7F, bool(int(nnb[u]) & 0x80)
            listed = [int(m) for m in nbr[u, :count]]
            assert cut == (len(legal) > 10) and listed == sorted(listed)
            if not cut:
                assert listed == legal
                continue
            assert count == 10 and set(listed) <= set(legal)
            worst = max(gd[u + strides[m]] for m in listed)
            assert all(gd[u + strides[m]] >= worst for m in set(legal) - set(listed))


def one_walk(path, *args):
    """:func:`join_walks` of a single walk, to its own last node."""
    return join_walks(path.reshape(1, -1), np.array([len(path)]), path[-1:], *args)


def test_erasing_one_walk_is_the_shortest_way_through_its_own_nodes():
    # an ant that snaked through a 6 x 6 room: the shortest chain through those nodes is
    # the diagonal
    w = World(occupied=np.zeros((6, 6), dtype=bool), resolution=1.0, altitude=20.0)
    lat = Lattice(w, Constraints())
    snake = [(x if y % 2 == 0 else 5 - x, y) for y in range(6) for x in range(6)]
    flat = np.array([lat.flat(n) for n in snake], dtype=np.int32)
    local = np.full(36, -1, dtype=np.int32)
    out = one_walk(flat, lat.move_mask.ravel(), lat.strides.astype(np.int64),
                   np.linalg.norm(lat.offsets, axis=1), local)
    nodes = lat.unflat(out)
    assert tuple(nodes[0]) == (0, 0) and tuple(nodes[-1]) == snake[-1]
    assert lat.check_path(nodes) is None
    assert np.linalg.norm(np.diff(nodes, axis=0), axis=1).sum() == pytest.approx(
        optimum(lat, (0, 0), snake[-1]))
    assert np.all(local == -1)


def test_pheromone_store_reads_like_clamping_at_every_evaporation():
    tau = Pheromone(np.array([1.0, 1.0, 2.0]), 1.5, 0.2, 2.0)
    nodes = np.array([2], dtype=np.int32)
    ref = np.array([1.0, 1.0, 2.0])
    for k in range(12):
        tau.evaporate(0.3)
        ref = np.maximum(ref * 0.7, 0.2)
        if k % 3 == 0:
            tau.deposit(nodes, 0.5)
            ref[2] = min(2.0, ref[2] + 0.5)
        np.testing.assert_allclose(tau.values(), ref, rtol=1e-12)


def test_erasure_recombines_the_walks_of_several_ants():
    w = World(occupied=np.zeros((6, 6), dtype=bool), resolution=1.0, altitude=20.0)
    lat = Lattice(w, Constraints())
    a = [(0, 0), (1, 1), (2, 2), (3, 3), (2, 4), (1, 5), (2, 5), (3, 5), (4, 5), (5, 5)]
    b = [(0, 0), (1, 0), (2, 0), (3, 0), (4, 1), (4, 2), (4, 3), (4, 4), (5, 5)]
    args = (lat.move_mask.ravel(), lat.strides.astype(np.int64),
            np.linalg.norm(lat.offsets, axis=1), np.full(36, -1, dtype=np.int32))

    def through(*walks):
        rows = np.zeros((len(walks), 12), dtype=np.int32)
        for r, walk in enumerate(walks):
            rows[r, :len(walk)] = [lat.flat(n) for n in walk]
        lengths = np.array([len(walk) for walk in walks])
        goal = np.array([lat.flat((5, 5))], dtype=np.int32)
        nodes = lat.unflat(join_walks(rows, lengths, goal, *args))
        return nodes, np.linalg.norm(np.diff(nodes, axis=0), axis=1).sum()

    assert through(a)[1] == pytest.approx(5 * np.sqrt(2) + 2)
    assert through(b)[1] == pytest.approx(6 + 2 * np.sqrt(2))
    nodes, length = through(a, b)
    assert length == pytest.approx(5 * np.sqrt(2))  # the diagonal, half from each walk
    assert lat.check_path(nodes) is None
    # nothing joins the start to a goal that no walk touches
    assert len(one_walk(np.array([0, 1, 35], dtype=np.int32), *args)) == 0


def test_stagnation_stop_ends_the_run_after_fruitless_restarts_and_says_so():
    scn = load_scenario("missions/maze_30.toml")
    full = plan_scenario(scn, "aco-apf", seed=3, iterations=60, restart=5)
    r = plan_scenario(scn, "aco-apf", seed=3, iterations=60, restart=5, stop=2)
    n = r.stats["stopped_at"]
    assert full.stats["stopped_at"] is None and len(full.history) == 60
    # two restarts 5 iterations apart with no better path after the last improvement
    last = r.converged_iteration
    assert n == len(r.history) == last + 10 < 60
    assert r.history == full.history[:n]  # the same run up to the stop
    with pytest.raises(PlanningError, match="restart > 0"):
        plan_scenario(scn, "aco-apf", restart=0, stop=1)


def test_candidate_lists_change_nothing_in_2d_and_cut_3d_only():
    # 2-D nodes have at most 8 legal moves: any list of 8 or more is every legal move, so the
    # walks are the same walks; in 3-D a list of 26 is the full rule and 6 is not
    scn = load_scenario("missions/maze_30.toml")
    runs = [plan_scenario(scn, "aco-apf", candidates=c, seed=3, margin=False, **QUICK)
            for c in (0, 8, 20)]
    for r in runs[1:]:
        np.testing.assert_array_equal(r.grid_path, runs[0].grid_path)
        assert r.stats["ant_steps"] == runs[0].stats["ant_steps"]
    scn3 = load_scenario("missions/paper_3d.toml")
    full, all26, cut = (plan_scenario(scn3, "aco-apf", candidates=c, seed=3, margin=False,
                                      **QUICK) for c in (0, 26, 6))
    assert full.stats["ant_steps"] == all26.stats["ant_steps"]
    np.testing.assert_array_equal(full.grid_path, all26.grid_path)
    assert cut.stats["ant_steps"] != full.stats["ant_steps"]
    assert cut.found and full.found


def test_cap_factor_and_candidates_are_checked():
    w = World(occupied=np.zeros((4, 4), dtype=bool), resolution=1.0, altitude=10.0)
    with pytest.raises(PlanningError, match="cap_factor"):
        plan(w, (0, 0), (3, 3), "aco-apf", cap_factor=0.5)
    with pytest.raises(PlanningError, match="candidates"):
        plan(w, (0, 0), (3, 3), "aco-apf", candidates=27)
