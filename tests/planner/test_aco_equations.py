"""Eqs. (1)-(7) and (15)-(18) of the paper against hand computations, and the compiled step
weights against the same formulas."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner import PlanningError, ants, plan
from planner import aco as A
from planner.aco_variants import ACOAPF
from planner.world import World

S2 = math.sqrt(2.0)


def test_eq3_initial_pheromone_larger_near_the_start_goal_line():
    start, goal = (0.0, 0.0), (4.0, 0.0)
    pts = np.array([[2.0, 0.0], [2.0, 1.5], [0.0, 3.0]])
    # d_si + d_ie = 4, 5, 8 with tau0' = 1, M = 4
    np.testing.assert_allclose(A.initial_pheromone(pts.T, start, goal, 1.0, 4.0),
                               [2.0, 1.8, 1.5], rtol=1e-12)
    np.testing.assert_allclose(A.initial_pheromone(pts.T, start, goal, 0.5, 4.0),
                               [1.0, 0.9, 0.75], rtol=1e-12)


def test_eq3_on_a_sparse_lattice_grid_is_the_formula_at_every_node():
    # the colony calls it so: one coordinate array per axis, broadcast, no (N, ndim) array
    shape, start, goal = (7, 5, 3), (0, 4, 1), (6, 0, 2)
    grids = np.meshgrid(*[np.arange(n) for n in shape], indexing="ij", sparse=True)
    tau = A.initial_pheromone(grids, start, goal, 0.7, 3.0)
    assert tau.shape == shape
    for node in [(0, 0, 0), (3, 2, 1), (6, 4, 2), (0, 4, 1)]:
        d = math.dist(node, start) + math.dist(node, goal)
        assert tau[node] == pytest.approx(0.7 * (1 + 3.0 / d), rel=1e-12)


def test_eq4_clamp():
    np.testing.assert_array_equal(A.clamp(np.array([0.05, 1.0, 7.0]), 0.1, 5.0),
                                  [0.1, 1.0, 5.0])


def test_eq5_direction_factor_of_known_turns():
    prev = np.array([1, 0])
    turns = np.array([[1, 0], [1, 1], [0, 1], [-1, 1], [-1, 0]])
    np.testing.assert_allclose(A.direction_factor(prev, turns),
                               [0.0, 1 - S2 / 2, 1.0, 1 + S2 / 2, 2.0], atol=1e-12)
    # 3-D: (1,0,0) then (1,1,1): cos = 1/sqrt(3)
    assert A.direction_factor([1, 0, 0], [1, 1, 1]) == pytest.approx(1 - 1 / math.sqrt(3))


def test_eq6_heuristic_for_a_45_degree_turn():
    s = 1 - S2 / 2  # a 45 degree turn
    assert ants.heuristic_paper(5.0, s, 0.6, 0.4) == pytest.approx(1 / (3.0 + 0.4 * 0.2928932),
                                                                rel=1e-6)
    assert ants.heuristic_paper(5.0, s, 0.6, 0.4) == pytest.approx(0.320805, rel=1e-5)


def test_detour_heuristic_is_largest_straight_toward_the_goal():
    # from (0,0) toward the goal (10,0): diagonal move to (1,1), detour sqrt2 + sqrt82 - 10
    eta = ants.heuristic_detour(S2, math.sqrt(82), 10.0, 0.0, 0.6, 0.4, 0.2)
    assert eta == pytest.approx(1 / (0.2 + 0.6 * 0.4695985), rel=1e-6)
    assert eta == pytest.approx(2.07573, rel=1e-5)
    straight = ants.heuristic_detour(1.0, 9.0, 10.0, 0.0, 0.6, 0.4, 0.2)
    assert straight == pytest.approx(5.0)  # zero detour, no turn: 1 / eps


def test_eq7_adaptive_evaporation_peaks_at_r_in_mid_run():
    assert A.adaptive_rho(200, 400, 0.5, 0.01, 0.9) == pytest.approx(0.5, rel=1e-12)
    assert A.adaptive_rho(100, 400, 0.5, 0.01, 0.9) == pytest.approx(0.5 * math.exp(-0.5))
    assert A.adaptive_rho(0, 400, 0.5, 0.01, 0.9) == pytest.approx(0.5 * math.exp(-2.0))
    assert A.adaptive_rho(0, 400, 0.5, 0.1, 0.9) == 0.1  # clipped to rho_min
    assert A.adaptive_rho(200, 400, 0.95, 0.1, 0.9) == 0.9  # clipped to rho_max


def test_eq17_regulation_factor_and_its_floor():
    assert A.regulation_factor(0, 400, 0.1) == 1.0
    assert A.regulation_factor(100, 400, 0.1) == pytest.approx(0.75)
    assert A.regulation_factor(380, 400, 0.1) == 0.1  # 0.05 is floored


def test_eqs15_16_force_influence_really_decays_with_the_iteration():
    # taken literally, delta multiplies every candidate alike and cancels in Eq. 18; our
    # eta_F = (1 - delta) + delta c^(F cos phi) must change the choice as delta falls
    c = 2.0
    f_cos = np.array([1.0, -1.0])  # one move along the force, one against it
    contrast = []
    for n_c in (0, 200, 399):
        delta = A.regulation_factor(n_c, 400, 0.1)
        f = ants.force_factor(A.force_power(f_cos, c), delta)
        contrast.append(f[0] / f[1])
    np.testing.assert_allclose(contrast, [4.0, 1.5 / 0.75, 1.1 / 0.95], rtol=1e-12)
    p_early = A.probabilities([1, 1], ants.force_factor(A.force_power(f_cos, c), 1.0), 1.5, 2.0)
    p_late = A.probabilities([1, 1], ants.force_factor(A.force_power(f_cos, c), 0.1), 1.5, 2.0)
    np.testing.assert_allclose(p_early, [16 / 17, 1 / 17], rtol=1e-12)
    assert p_late[0] == pytest.approx(1.1 ** 2 / (1.1 ** 2 + 0.95 ** 2))


def test_eq1_probabilities():
    p = A.probabilities([1.0, 4.0], [2.0, 1.0], 1.5, 2.0)  # weights 4 and 8
    np.testing.assert_allclose(p, [1 / 3, 2 / 3], rtol=1e-12)


def test_the_walks_draw_follows_eq1_probabilities():
    # the compiled roulette picks candidate q for u in [F_{q-1}, F_q) of the cumulative
    # probabilities: P_q = w_q / total
    tau, eta, alpha, beta = np.array([0.5, 1.0, 2.0, 1.5]), np.array([3.0, 1.0, 0.5, 2.0]), \
        1.5, 2.0
    w = ants.choice_weight(tau ** alpha, eta, beta)
    cum = np.cumsum(A.probabilities(tau, eta, alpha, beta))
    for u in np.linspace(0.0, 1.0, 1001, endpoint=False):
        q = ants.roulette(w, 4, float(w.sum()), float(u))
        assert q == min(3, int(np.searchsorted(cum, u, side="right"))), u
    # every weight underflowed: uniform over the candidates
    assert [ants.roulette(np.zeros(4), 4, 0.0, u) for u in (0.0, 0.3, 0.6, 0.99)] == [0, 1, 2, 3]


def test_max_min_lower_bound_rule():
    # n = 10 nodes, avg = 4 choices, p_best = 0.05, alpha = 1
    root = 0.05 ** 0.1
    expected = (1 - root) / (3 * root)
    assert A.min_pheromone(2.0, 10, 4.0, 0.05, 1.0) == pytest.approx(2.0 * expected)
    assert A.min_pheromone(2.0, 10, 4.0, 0.05, 1.5) == pytest.approx(
        2.0 * expected ** (1 / 1.5))
    # a longer best path needs a lower bound (ants must keep to a longer trail)
    assert A.min_pheromone(2.0, 1000, 4.0, 0.05, 1.5) < A.min_pheromone(2.0, 50, 4.0, 0.05, 1.5)


def test_step_weights_are_eq18_numerators():
    """The compiled weights of every open move at a known node equal
    tau_j^alpha (eta_ds)^beta from the Python equations (detour and paper forms, with the
    force factor), and a tabu target gets none."""
    world = World(occupied=np.zeros((5, 5), dtype=bool), resolution=1.0, altitude=10.0)
    from planner.lattice import Constraints, Lattice

    lat = Lattice(world, Constraints())
    goal = (4, 2)
    cur = lat.flat((2, 2))
    offsets = lat.offsets
    gd = np.array([math.dist(lat.unflat(i), goal) for i in range(25)], dtype=np.float32)
    tau = np.linspace(0.5, 2.0, 25)
    alpha, beta, delta, c = 1.5, 2.0, 0.6, 2.0
    force = np.array([0.3, -0.4])  # F_t at the current node (normalised units)
    unit = offsets / np.linalg.norm(offsets, axis=1, keepdims=True)
    field = np.zeros((25, 2), dtype=np.float32)
    field[cur] = force
    lut = A.force_lut(c)
    stab = A.turn_table(offsets)
    prev = 7  # arrived by move (1, 1)
    stamp = np.zeros(25, dtype=np.int32)
    tabu = lat.flat((3, 2))
    stamp[tabu] = stamp[cur] = 9  # the ant's own node is on its tabu list
    codes = A.force_codes(field, unit)
    mlen = np.linalg.norm(offsets, axis=1)
    for hmode, form in ((ants.H_DETOUR, "detour"), (ants.H_PAPER, "paper")):
        ttab, ga, gc, ec = ants.step_table(hmode, 0.6, 0.4, 0.2, stab, mlen, np.zeros(8),
                                           np.zeros(4))
        fp = np.zeros(ants.N_FP)
        fp[[ants.FP_GA, ants.FP_GC, ants.FP_EC, ants.FP_BETA]] = [ga, gc, ec, beta]
        fp[ants.FP_SCALE], fp[ants.FP_FLOOR] = 1.0, 0.0
        cand = np.zeros(8, dtype=np.int64)
        cm = np.zeros(8, dtype=np.int64)
        w = np.zeros(8)
        mask, strides = lat.move_mask.ravel(), lat.strides.astype(np.int64)
        nbr, nnb = ants.candidate_lists(mask, strides, gd, 8)  # every legal move
        n, total = ants.step_weights(cur, prev, gd, stamp, 9, mask, strides, mlen, tau ** alpha,
                                     ttab, ants.force_factor(lut, delta), codes, ants.G_CODES,
                                     fp, cand, cm, w, np.zeros(1, dtype=np.float32), nbr, nnb)
        assert n == 7 and tabu not in cand[:n]
        for q in range(n):
            m, j = cm[q], cand[q]
            s = A.direction_factor(offsets[prev], offsets[m])
            d_je, d_ie = float(gd[j]), float(gd[cur])
            if form == "detour":
                eta = ants.heuristic_detour(np.linalg.norm(offsets[m]), d_je, d_ie, s,
                                         0.6, 0.4, 0.2)
            else:
                eta = ants.heuristic_paper(d_je, s, 0.6, 0.4)
            # the table holds c^x at x = -1 .. 1 in 255 steps; x is rounded to the nearest
            x = unit[m] @ field[cur].astype(float)
            xq = np.round((x + 1) * 127.5) / 127.5 - 1
            assert abs(xq - x) <= 1 / 255 + 1e-12
            eta_f = ants.force_factor(A.force_power(xq, c), delta)
            assert w[q] == pytest.approx(tau[j] ** alpha * (eta * eta_f) ** beta, rel=1e-9)
            exact = ants.force_factor(A.force_power(x, c), delta)
            assert w[q] == pytest.approx(tau[j] ** alpha * (eta * exact) ** beta, rel=5e-3)
        assert total == pytest.approx(w[:n].sum())


def test_force_table_ends_and_middle():
    lut = A.force_lut(2.0)
    assert len(lut) == 256
    assert lut[0] == pytest.approx(0.5) and lut[-1] == pytest.approx(2.0)
    assert np.sqrt(lut[127] * lut[128]) == pytest.approx(1.0)  # x = -+1/255 around 0
    codes = A.force_codes(np.array([[1.0, 0.0], [0.0, 0.0]], dtype=np.float32),
                          np.array([[1.0, 0.0], [-1.0, 0.0]]))
    np.testing.assert_array_equal(codes, [255, 0, 128, 128])


def test_force_codes_round_every_node_and_move_like_the_kernel():
    # the compiled codes against numpy's: x = F . u summed axis by axis in float64, rounded
    # half up to the nearest of 256 points, on random fields and the exact half-way points
    from planner.apf import unit_moves
    from planner.lattice import move_offsets

    rng = np.random.default_rng(17)
    for nd in (2, 3):
        unit = unit_moves(move_offsets(nd))
        field = (rng.random((5000, nd)) * 2 - 1).astype(np.float32)
        field[:3] = 0.0
        field[1, 0], field[2, 0] = 1.0, -1.0
        x = field.astype(np.float64)[:, None, 0] * unit[None, :, 0]
        for ax in range(1, nd):
            x = x + field.astype(np.float64)[:, None, ax] * unit[None, :, ax]
        want = np.clip(np.floor((x + 1.0) * 127.5 + 0.5), 0, 255).astype(np.uint8).ravel()
        np.testing.assert_array_equal(A.force_codes(field, unit), want)


def test_force_codes_of_nodes_without_a_legal_move_are_neutral_and_the_rest_unchanged():
    # the colony passes its move mask: no ant stands on a node without a legal move, so
    # those get x = 0's code and every other node keeps its own
    from planner.apf import unit_moves
    from planner.lattice import move_offsets

    rng = np.random.default_rng(5)
    for nd in (2, 3):
        unit = unit_moves(move_offsets(nd))
        field = (rng.random((300, nd)) * 2 - 1).astype(np.float32)
        mask = rng.integers(0, 3, 300).astype(np.uint32)  # a third of the nodes closed
        full = A.force_codes(field, unit).reshape(300, -1)
        cut = A.force_codes(field, unit, mask=mask).reshape(300, -1)
        open_ = mask != 0
        np.testing.assert_array_equal(cut[open_], full[open_])
        assert (cut[~open_] == 128).all() and (~open_).sum() > 50


def test_parameters_are_checked():
    world = World(occupied=np.zeros((4, 4), dtype=bool), resolution=1.0, altitude=10.0)
    with pytest.raises(PlanningError, match="a \\+ b = 1"):
        plan(world, (0, 0), (3, 3), "aco-apf", a=0.5, b=0.6)
    with pytest.raises(PlanningError, match="heuristic"):
        plan(world, (0, 0), (3, 3), "aco-improved", heuristic="straight")
    with pytest.raises(PlanningError, match="unknown option 'k_add'"):
        plan(world, (0, 0), (3, 3), "aco", k_add=1.0)
    p = ACOAPF()
    assert (p.ants, p.iterations, p.alpha, p.beta, p.rho) == (80, 400, 1.5, 2.0, 0.5)


def test_flight_cost_enters_eta_as_the_steps_turn_climb_and_exposure():
    """Under the flight cost the paper's eta is 1 / (a (d_je + extra) + b s), extra = w_turn s
    + the move's climb cost + w_clear e(j) d_ij (planner.flight_cost.step_cost)."""
    from planner.flight_cost import step_cost
    from planner.lattice import Constraints, Lattice

    lat = Lattice(World(np.zeros((3, 3, 3), dtype=bool), 1.0), Constraints())
    offsets = lat.offsets
    mlen = np.linalg.norm(offsets, axis=1)
    stab = A.turn_table(offsets)
    cur = lat.flat((1, 1, 1))
    gd = np.array([math.dist(lat.unflat(i), (2, 2, 2)) for i in range(27)], dtype=np.float32)
    expo = np.linspace(0.0, 1.0, 27).astype(np.float32)
    cw = np.array([2.0, 1.0, 0.5, 3.0])  # w_turn, w_climb, w_descent, w_clear
    mcl = np.where(offsets[:, 2] > 0, 1.0 * offsets[:, 2], -0.5 * offsets[:, 2]).astype(float)
    ttab, ga, gc, ec = ants.step_table(ants.H_PAPER, 0.6, 0.4, 0.0, stab, mlen, mcl, cw)
    fp = np.zeros(ants.N_FP)
    fp[[ants.FP_GA, ants.FP_GC, ants.FP_EC, ants.FP_BETA]] = [ga, gc, ec, 1.0]
    fp[ants.FP_SCALE] = 1.0
    stamp = np.zeros(27, dtype=np.int32)
    stamp[cur] = 9
    cand, cm, w = np.zeros(26, dtype=np.int64), np.zeros(26, dtype=np.int64), np.zeros(26)
    prev = 25  # arrived by (1, 1, 1)
    mask, strides = lat.move_mask.ravel(), lat.strides.astype(np.int64)
    nbr, nnb = ants.candidate_lists(mask, strides, gd, 26)
    n, _ = ants.step_weights(cur, prev, gd, stamp, 9, mask, strides, mlen, np.ones(27), ttab,
                             np.ones(2), np.zeros(1, dtype=np.uint8), ants.G_NONE, fp, cand,
                             cm, w, expo, nbr, nnb)
    assert n == 26
    for q in range(n):
        m, j = cm[q], cand[q]
        s = A.direction_factor(offsets[prev], offsets[m])
        dz = offsets[m][2]
        extra = 2.0 * s + (1.0 * dz if dz > 0 else -0.5 * dz) + 3.0 * expo[j] * mlen[m]
        assert step_cost(prev, m, j, mlen, stab, mcl, expo, cw) == pytest.approx(extra)
        assert w[q] == pytest.approx(1 / (0.6 * (gd[j] + extra) + 0.4 * s), rel=1e-6)


def test_acs_rule_takes_the_best_below_q0_and_the_roulette_above():
    w = np.array([1.0, 5.0, 2.0, 2.0])
    for u in (0.0, 0.3, 0.699):
        assert ants.choose(w, 4, 10.0, u, 0.7) == 1
    # above q0, u is rescaled to (u - q0) / (1 - q0) for Eq. 1's roulette
    for u in np.linspace(0.7, 0.999, 50):
        assert ants.choose(w, 4, 10.0, u, 0.7) == ants.roulette(w, 4, 10.0, (u - 0.7) / 0.3)
    assert ants.choose(w, 4, 10.0, 0.05, 0.0) == 0  # q0 = 0: the roulette alone


def test_acs_local_update_counts_every_entry():
    # alpha = 1, scale = 1: tau <- (1 - xi)^c tau + (1 - (1 - xi)^c) tau0 for c entries
    x = np.array([1.0, 2.0, 0.5, 1.5])
    paths = np.array([[0, 1, 2], [0, 1, 3]], dtype=np.int32)
    visits = np.zeros(4, dtype=np.int32)
    ants.local_update(x, 1.0, 0.1, 1.0, 0.1, 2.0, paths, np.array([3, 2]), 0.2, 0.1, visits)
    # node 0 is each walk's start (not entered); node 1 twice, 2 once, 3 not (plen 2)
    np.testing.assert_allclose(x, [1.0, 0.64 * 2.0 + 0.36 * 0.1, 0.8 * 0.5 + 0.2 * 0.1, 1.5])
    assert not visits.any()
