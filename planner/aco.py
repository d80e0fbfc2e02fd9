"""The ant-colony family of the paper (Sec. 3.1, Eqs. 1-7), its baselines, and the ACO-APF
fusion (Sec. 3.2, Eqs. 15-18): the decisions they share and their equations as functions.

The six variants are the parameter classes of :mod:`planner.aco_variants` (each one's
options, limits and the rules in which it differs); :mod:`planner.colony` is the loop they
share; :mod:`planner.ants` walks the ants (compiled) with the per-step equations, and
:mod:`planner.pheromone` keeps the node pheromone.

=============== ========================================================================
``aco``          Dorigo's ant system: Eq. (1) with eta = 1/d_ij, Eq. (2), every ant deposits
``eaco``         elitist ant system: ``aco`` plus ``elite`` x the best-so-far deposit
``mmas``         MAX-MIN ant system: one ant deposits, tau in [tau_max * tau_ratio, tau_max],
                 tau_max = Q / (rho L_best), pheromone starts at tau_max
``aco-improved`` Sec. 3.1: Eq. (3) initial pheromone, Eq. (4) clamp, Eqs. (5)-(6) heuristic,
                 Eq. (7) adaptive evaporation
``apf-aco``      ``aco`` with the classic field of Eqs. (8)-(10) in the heuristic
``aco-apf``      ``aco-improved`` with the improved field of Eq. (14) in the heuristic,
                 Eqs. (15)-(18)
=============== ========================================================================

The ants walk the move set of ``docs/formats.md`` §1 from the start with a tabu list of the
nodes they entered. Decisions where the paper is open or inconsistent (``docs/decisions.md``),
each testable through the functions below:

* Pheromone lives on nodes: tau_ij of Eq. (1) is the pheromone of the node j entered. One
  value per node (not 26 per node in 3-D) and Eq. (3) is defined per node (decisions P8).
* Eq. (1) puts alpha on tau and beta on eta; Table 1 swaps the names ("heuristic weight"
  alpha = 1.5, "pheromone weight" beta = 2.0). We keep Eq. (1)'s meaning with the chosen
  values: ``alpha = 1.5`` on tau, ``beta = 2.0`` on eta (decisions P6).
* Eq. (2)'s deposit is Dorigo's ant-cycle Q / L_k (decisions P9), Q = the straight-line
  start-goal distance unless given, so deposits are pure numbers <= 1.
* Fig. 6 records "the current shortest path nodes" for the update: ``aco-improved`` and
  ``aco-apf`` deposit on the iteration-best path (weight 2) and the best-so-far path
  (weight 1), which measured a little better than best-so-far alone (decisions P15).
* Eq. (3): M defaults to d(s, e), so nodes on the start-goal line start at 2 tau0' and nodes
  far from it near tau0'. Distances are in lattice spacings throughout.
* Eq. (4): tau_max = 2 (Eq. 3 starts nodes at 1-2). A fixed tau_min cannot suit every
  world: an ant keeps to a converged trail of n nodes only if leaving it is rare per step, so
  a long path needs a far lower bound than a short one (measured: a ratio 0.05 was best on
  30 x 30 maps, and let almost no ant finish on 500 x 500). Unless ``tau_min`` is given, it
  follows Stuetzle and Hoos' MAX-MIN rule from the best path's n nodes: a converged colony
  builds the best path with probability ``p_best`` = 0.05, i.e. (tau_min/tau_max)^alpha =
  (1 - p_best^(1/n)) / ((avg - 1) p_best^(1/n)), avg = half the mean number of legal moves
  (:func:`min_pheromone`). The bound only rises as the best path shortens.
* Eq. (5): theta is the turning angle between the previous move and the next one (0 going
  straight), so s = 1 - cos(theta) penalises turns; at the start there is no turn (s = 0).
* Eq. (6) with a + b = 1 (a = 0.6 on distance, b = 0.4 on direction), the default
  (``heuristic="paper"``). Taken alone with Eq. 1's roulette it is nearly flat far from the
  goal: 1/(a d_je + b s) barely changes between neighbours when d_je is hundreds of spacings
  (decisions P12), so the default colony adds ACS's pseudo-random proportional rule (below).
  ``heuristic="detour"`` measures each step by its detour d_ij + d_je - d_ie (0 for a step
  straight toward the goal): eta = 1 / (eps + a detour + b s), eps = 0.2. ``aco`` takes
  Eq. 1's 1/d_ij (``heuristic="distance"``) or python-motion-planning's 1/d(j, goal)
  (``"goal"``, Eq. 6's form with a = 1, b = 0).
* Eq. (7): R = r sqrt(2 pi) sigma makes the Gaussian's peak r at N_c = N_max / 2; r is the
  Table's ``rho`` (0.5), and rho' is clipped to [rho_min, rho_max] = [0.05, 0.9]
  (decisions P7). N_c counts iterations from 0.
* Eqs. (15)-(17): delta multiplies every candidate's eta alike, so taken literally it cancels
  in Eq. (18)'s normalisation (decisions P1). We weight the force term itself:
  eta_F = (1 - delta) + delta c^(F_t cos phi) (Eq. 16's delta c^(F cos phi) plus the neutral
  share 1 - delta), so the field steers fully at the first iteration and with weight
  delta_min = 0.1 at the end.
* c^(F_t cos phi) overflows for large forces (decisions P2): F_t is divided by the attraction
  at the start, k_att d(s, e), and capped at magnitude 1 (:func:`planner.apf.normalised`), so
  c^(F cos phi) lies in [1/c, c]; c = 2. phi is the angle between the move i' -> j' and F_t
  at i'. The ants read c^x from a 256-point table (:func:`force_lut`): x is rounded to
  the nearest point (by at most 1/255, so c^x is off by < 0.3 % for c = 2), stored as one
  byte per (node, move) (:func:`force_codes`), so no exponential is taken per step.
  ``apf-aco`` uses the same factor with delta = 1 on the classic field.
* Dead ends: the ant steps back to the previous node (backtracking, decisions P13); the dead
  node stays tabu. An ant ends at the goal, when it backtracks to the start with nothing left, or
  at the step cap (moves plus backtracks). The cap is ``step_cap`` when given; otherwise
  max(1000, 10 x the obstacle-free length), doubled after every iteration in which no ant
  arrived and some hit it (never above twice the traversable nodes, by which a backtracking
  walk always ends), and once a path is known ``cap_factor`` x max(its nodes, the
  obstacle-free length) (4; 2 for ``aco-improved`` and ``aco-apf``). A walk also ends when
  it holds :data:`planner.colony.WALK_BUFFER` / ants nodes (2 M nodes for the colony in
  all, unless the first cap needs more), which bounds the memory
  on huge worlds. Ants that do not reach the goal deposit nothing. Counted in
  ``Search.stats``.
* Candidate lists (decisions P14b): an ant weighs at each node the ``candidates`` legal
  moves whose targets are nearest the goal (10 for ``aco-improved`` and ``aco-apf``; 0, every
  legal move, for the baselines) and every legal move only when all of those are closed
  (:func:`planner.ants.candidate_lists`). On the 8-move lattice this changes nothing.
* ``prune``: an ant is dropped as soon as its length so far plus its straight distance to
  the goal exceeds ``prune`` x the best-so-far length (off by default: ``inf``; with the
  greedy detour heuristic the old 1.05 stalled the colony, decisions P12). Counted as
  ``pruned``.
* The default colony of ``aco-improved`` / ``aco-apf`` (decisions D5): ACS's rule, with
  probability ``q0`` (0.5) the candidate of the largest Eq. 1/18 weight, otherwise the
  roulette (:func:`planner.ants.choose`); ACS's local update toward tau_min on every node the
  iteration's ants entered, after the walks so that the thread count cannot change the answer
  (``xi`` = 0.1); MMAS's restart of the trails after ``restart`` (100) iterations without a
  better path; the ants on all cores (``threads`` = 0) in the iterations where that has
  walked faster than one core (:mod:`planner.cores`). The baselines keep Eq. 1's roulette
  (q0 = 0), no local update and no restart. ``stop`` (opt-in, 0 by default) ends a run
  after that many restarts in a row found no better path, recorded as ``stopped_at``: a
  shorter run than the paper's fixed 400 iterations, so reported apart from it.
* The answer is the colony's own best walk, improved per path by switchable steps, on by
  default for ``aco-improved`` and ``aco-apf`` and off for the baselines. ``loops``: each
  arriving ant's walk loses its loops (:func:`planner.path_repair.erase_loops`: from each
  kept node, to the walk's latest node one legal move away; kept when it lowers the cost).
  ``shortcut`` (decisions P14): sub-paths of up to ``shortcut_window`` moves of each
  iteration's best become shorter straight chains of legal moves
  (:func:`planner.path_repair.shortcut`, run by :func:`~planner.path_repair.shortcut_rays`
  with one ray-table lookup per straight run). ``shift`` (decisions D6b, under the flight
  cost only): then runs of up to 32 of its nodes move by one lattice move where that lowers
  the flight cost (:mod:`planner.segment_shift`); with the shifts, the ``repairs`` (4) best
  distinct walks of the iteration get both and the cheapest result is its best (decisions
  D6c). ``merge="exact"`` (off by default) replaces the
  iteration's best by the shortest chain of legal moves through the nodes of every walk of
  the iteration and of the best-so-far path (:func:`planner.path_repair.join_walks`): Blum's
  construct-merge-solve (CMSA), not ant colony optimisation, since on a lattice the union of
  80 walks usually holds the optimum whatever the ants learnt. ``colony_length_m`` in the
  stats is the best single walk (after ``loops``), before the shortcut, the shifts or the
  merge.
* ``cost="flight"`` (decisions D6, :mod:`planner.flight_cost`): the colony minimises length
  + turns + climb + exposure instead of the length; the same terms enter Eq. 6's distance.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

# the largest alpha and beta: beyond ~20 the best candidate already wins every choice, and
# tau^alpha overflows a float long before alpha reaches 2^31 (found by bench/fuzz.py)
EXPONENT_MAX = 20.0
LUT_SIZE = 256  # points of c^x on [-1, 1] for the force factor: one byte per move

# The per-step equations run inside the compiled walk and live beside it, in planner.ants:
# heuristic_distance (Eq. 1's eta), heuristic_paper (Eq. 6), heuristic_detour, force_factor
# (Eq. 16 decided), choice_weight (Eqs. 1/18's numerator) and roulette (the draw).


def initial_pheromone(coords: Sequence[np.ndarray], start: Sequence[float],
                      goal: Sequence[float], tau0: float, M: float) -> np.ndarray:
    """Eq. (3): tau0(i) = tau0' (1 + M / (d_si + d_ie)) at points i given as one coordinate
    array per axis (any shapes that broadcast: a sparse meshgrid covers a whole lattice
    without an (N, ndim) array). Each distance is the square root of the squares summed axis
    by axis, in axis order."""
    d = np.sqrt(sum((x - s) ** 2.0 for x, s in zip(coords, start, strict=True)))  # d_si
    d += np.sqrt(sum((x - e) ** 2.0 for x, e in zip(coords, goal, strict=True)))  # + d_ie
    return tau0 * (1.0 + M / d)


def clamp(tau: np.ndarray, tau_min: float, tau_max: float) -> np.ndarray:
    """Eq. (4): pheromone limited to [tau_min, tau_max]. (The compiled deposit,
    :func:`planner.ants.deposit`, clamps each value it writes the same way.)"""
    return np.clip(tau, tau_min, tau_max)


def min_pheromone(tau_max: float, n: float, avg: float, p_best: float, alpha: float) -> float:
    """Eq. (4)'s tau_min by the MAX-MIN rule: (tau_min / tau_max)^alpha =
    (1 - p_best^(1/n)) / ((avg - 1) p_best^(1/n)) for a best path of n nodes, avg choices."""
    root = p_best ** (1.0 / max(n, 1.0))
    f = (1.0 - root) / (max(avg - 1.0, 1e-9) * root)
    return tau_max * min(1.0, f) ** (1.0 / alpha if alpha > 0 else 1.0)


def direction_factor(d_prev: np.ndarray, d_next: np.ndarray) -> np.ndarray:
    """Eq. (5): s = 1 - cos(theta), theta the turning angle between moves f->i' and i'->j'."""
    a, b = np.asarray(d_prev, dtype=float), np.asarray(d_next, dtype=float)
    cos = np.sum(a * b, axis=-1) / (np.linalg.norm(a, axis=-1) * np.linalg.norm(b, axis=-1))
    return 1.0 - cos


def turn_table(offsets: np.ndarray) -> np.ndarray:
    """Eq. (5)'s s for every (previous move, next move) pair, (M + 1, M); row M (no previous
    move, at the start) is 0. The walk reads s from it."""
    o = np.asarray(offsets, dtype=float)
    s = direction_factor(o[:, None, :], o[None, :, :])
    return np.vstack([s, np.zeros((1, len(o)))])


def adaptive_rho(n_c: float, n_max: float, r: float, rho_min: float,
                 rho_max: float) -> float:
    """Eq. (7): rho' = R / (sqrt(2 pi) sigma) exp(-(N_c - mu)^2 / (2 sigma^2)), mu = N_max/2,
    sigma = N_max/4, R = r sqrt(2 pi) sigma (peak r at N_c = mu), clipped to [rho_min, rho_max]."""
    mu, sigma = 0.5 * n_max, 0.25 * n_max
    R = r * math.sqrt(2 * math.pi) * sigma
    rho = R / (math.sqrt(2 * math.pi) * sigma) * math.exp(-(n_c - mu) ** 2 / (2 * sigma ** 2))
    return min(rho_max, max(rho_min, rho))


def regulation_factor(n_c: float, n_max: float, delta_min: float) -> float:
    """Eq. (17): delta = (N_max - N_c) / N_max, floored at delta_min."""
    return max(delta_min, (n_max - n_c) / n_max)


def force_power(f_cos: np.ndarray, c: float) -> np.ndarray:
    """Eq. (15)'s c^(F_t cos phi); :func:`planner.ants.force_factor` blends it by delta."""
    return np.power(float(c), np.asarray(f_cos, dtype=float))


def force_lut(c: float, size: int = LUT_SIZE) -> np.ndarray:
    """c^x at x = -1 .. 1 in ``size`` even steps: the kernel rounds F cos phi to the nearest."""
    return force_power(np.linspace(-1.0, 1.0, size), c)


def force_codes(field: np.ndarray, unit: np.ndarray, size: int = LUT_SIZE,
                mask: np.ndarray | None = None) -> np.ndarray:
    """Per (node, move): the index into :func:`force_lut` nearest to x = F cos phi =
    field[node] . unit[move], flat uint8 (N * M); the same rounding as the kernel's
    (compiled: :func:`planner.ants.move_codes`, one pass over the nodes). Given the flat
    move ``mask``, a node without a legal move (no ant ever stands there) gets x = 0's code
    for every move instead."""
    from planner import ants

    bits = np.zeros(0, dtype=np.uint32) if mask is None else np.ascontiguousarray(mask)
    return ants.move_codes(np.ascontiguousarray(field), np.asarray(unit, dtype=np.float64),
                           int(size), bits)


def probabilities(tau: np.ndarray, eta: np.ndarray, alpha: float, beta: float) -> np.ndarray:
    """Eqs. (1)/(18): P_j = tau_j^alpha eta_j^beta / sum over the allowed j, with the walk's
    numerator :func:`planner.ants.choice_weight`."""
    from planner import ants

    w = ants.choice_weight(np.asarray(tau, dtype=float) ** alpha, np.asarray(eta, dtype=float),
                           float(beta))
    return w / w.sum()
