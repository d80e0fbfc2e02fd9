"""The ant-colony family of the paper (Sec. 3.1, Eqs. 1-7), its baselines, and the ACO-APF
fusion (Sec. 3.2, Eqs. 15-18), registered with :func:`planner.plan`.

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

The ants (compiled, :mod:`planner.ants`) walk the SPEC §2 move set from the start with a tabu
list of the nodes they entered. Decisions where the paper is open or inconsistent
(``notes/paper.md``), each testable through the functions below:

* Pheromone lives on nodes: tau_ij of Eq. (1) is the pheromone of the node j entered. One
  value per node (not 26 per node in 3-D) and Eq. (3) is defined per node (note 8).
* Eq. (1) puts alpha on tau and beta on eta; Table 1 swaps the names ("heuristic weight"
  alpha = 1.5, "pheromone weight" beta = 2.0). We keep Eq. (1)'s meaning with the chosen
  values: ``alpha = 1.5`` on tau, ``beta = 2.0`` on eta (note 6).
* Eq. (2)'s deposit is Dorigo's ant-cycle Q / L_k (note 9), Q = the straight-line start-goal
  distance unless given, so deposits are pure numbers <= 1.
* Fig. 6 records "the current shortest path nodes" for the update: ``aco-improved`` and
  ``aco-apf`` deposit on the iteration-best path (weight 2) and the best-so-far path
  (weight 1), which measured a little better than best-so-far alone (note 15).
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
* Eq. (6) with a + b = 1 (a = 0.6 on distance, b = 0.4 on direction). Taken literally
  (``heuristic="paper"``) it is nearly flat far from the goal: 1/(a d_je + b s) barely changes
  between neighbours when d_je is hundreds of spacings (note 12). The default
  ``heuristic="detour"`` measures each step by its detour d_ij + d_je - d_ie (0 for a step
  straight toward the goal): eta = 1 / (eps + a detour + b s), eps = 0.2.
* Eq. (7): R = r sqrt(2 pi) sigma makes the Gaussian's peak r at N_c = N_max / 2; r is the
  Table's ``rho`` (0.5), and rho' is clipped to [rho_min, rho_max] = [0.05, 0.9] (note 7).
  N_c counts iterations from 0.
* Eqs. (15)-(17): delta multiplies every candidate's eta alike, so taken literally it cancels
  in Eq. (18)'s normalisation (note 1). We weight the force term itself: eta_F = (1 - delta)
  + delta c^(F_t cos phi) (Eq. 16's delta c^(F cos phi) plus the neutral share 1 - delta), so
  the field steers fully at the first iteration and with weight delta_min = 0.1 at the end.
* c^(F_t cos phi) overflows for large forces (note 2): F_t is divided by the attraction at the
  start, k_att d(s, e), and capped at magnitude 1 (:func:`planner.apf.normalised`), so
  c^(F cos phi) lies in [1/c, c]; c = 2. phi is the angle between the move i' -> j' and F_t
  at i'. The ants read c^x from a 256-point table (:func:`force_lut`): x is rounded to
  the nearest point (by at most 1/255, so c^x is off by < 0.3 % for c = 2), stored as one
  byte per (node, move) (:func:`force_codes`), so no exponential is taken per step.
  ``apf-aco`` uses the same factor with delta = 1 on the classic field.
* Dead ends: the ant steps back to the previous node (backtracking, note 13); the dead node
  stays tabu. An ant ends at the goal, when it backtracks to the start with nothing left, or
  at the step cap (moves plus backtracks). The cap is ``step_cap`` when given; otherwise
  max(1000, 10 x the obstacle-free length), doubled after every iteration in which no ant
  arrived and some hit it (never above twice the traversable nodes, by which a backtracking
  walk always ends), and once a path is known max(4 x its nodes, 4 x the obstacle-free
  length). A walk also ends when it holds ``WALK_BUFFER`` / ants nodes (2 M nodes for the
  colony in all, unless the first cap needs more), which bounds the memory on huge worlds.
  Ants that do not reach the goal deposit nothing. Counted in ``Search.stats``.
* ``aco-improved`` / ``aco-apf`` drop an ant as soon as its length so far plus its straight
  distance to the goal exceeds ``prune`` (1.05) x the best-so-far length: it could no longer
  come near the best, and only the best paths deposit. Counted as ``pruned``.
* Each iteration's best path is improved before it deposits and competes for the
  best-so-far, in two switchable steps, on by default for ``aco-improved`` and ``aco-apf``
  and off for the baselines. ``erase``: loop elimination, generalised to the colony: the
  shortest chain of legal moves from the start to the goal through the nodes of every walk
  of the iteration (those that arrived and those dropped on the way) and of the best-so-far
  path (:func:`planner.ants.join_walks`). A tabu walk fills open space with snakes and
  loops, and dropped ants have explored side routes: this joins the good pieces, and the
  result can only be a chain the ants walked. ``shortcut`` (note 14): sub-paths of up to
  ``shortcut_window`` moves become shorter straight chains of legal moves
  (:func:`planner.ants.shortcut`). ``colony_length_m`` in the stats is the best single
  walk, before either step.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, fields

import numpy as np

from planner import apf as apf_mod
from planner.api import register
from planner.lattice import Lattice
from planner.result import Search

HEURISTICS = ("detour", "paper")
WALK_BUFFER = 1 << 21  # nodes of all walks of an iteration kept at most (8 MB), see the cap
# the largest alpha and beta: beyond ~20 the best candidate already wins every choice, and
# tau^alpha overflows a float long before alpha reaches 2^31 (found by bench/fuzz.py)
EXPONENT_MAX = 20.0
LUT_SIZE = 256  # points of c^x on [-1, 1] for the force factor: one byte per move


# -- the equations ----------------------------------------------------------------------------
def initial_pheromone(points: np.ndarray, start: np.ndarray, goal: np.ndarray, tau0: float,
                      M: float) -> np.ndarray:
    """Eq. (3): tau0(i) = tau0' (1 + M / (d_si + d_ie)) for points i (..., ndim)."""
    p = np.asarray(points, dtype=float)
    d_si = np.linalg.norm(p - np.asarray(start, dtype=float), axis=-1)
    d_ie = np.linalg.norm(p - np.asarray(goal, dtype=float), axis=-1)
    return tau0 * (1.0 + M / (d_si + d_ie))


def clamp(tau: np.ndarray, tau_min: float, tau_max: float) -> np.ndarray:
    """Eq. (4): pheromone limited to [tau_min, tau_max]."""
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


def heuristic_paper(d_je: np.ndarray, s: np.ndarray, a: float, b: float) -> np.ndarray:
    """Eq. (6): eta = 1 / (a d_je + b s)."""
    return 1.0 / (a * np.asarray(d_je, dtype=float) + b * np.asarray(s, dtype=float))


def heuristic_detour(d_ij: np.ndarray, d_je: np.ndarray, d_ie: np.ndarray, s: np.ndarray,
                     a: float, b: float, eps: float) -> np.ndarray:
    """The detour form of Eq. (6): eta = 1 / (eps + a (d_ij + d_je - d_ie) + b s)."""
    detour = np.asarray(d_ij, dtype=float) + np.asarray(d_je, dtype=float) - d_ie
    return 1.0 / (eps + a * detour + b * np.asarray(s, dtype=float))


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


def force_factor(f_cos: np.ndarray, c: float, delta: float) -> np.ndarray:
    """Eqs. (15)-(16), decided: eta_F = (1 - delta) + delta c^(F_t cos phi) (see the module)."""
    return (1.0 - delta) + delta * np.power(c, np.asarray(f_cos, dtype=float))


def force_lut(c: float, size: int = LUT_SIZE) -> np.ndarray:
    """c^x at x = -1 .. 1 in ``size`` even steps: the kernel rounds F cos phi to the nearest."""
    return np.power(float(c), np.linspace(-1.0, 1.0, size))


def force_codes(field: np.ndarray, unit: np.ndarray, size: int = LUT_SIZE) -> np.ndarray:
    """Per (node, move): the index into :func:`force_lut` nearest to x = F cos phi =
    field[node] . unit[move], flat uint8 (N * M); the same rounding as the kernel's."""
    n, nd = field.shape
    half = 0.5 * (size - 1)
    out = np.empty((n, len(unit)), dtype=np.uint8)
    f = field.astype(np.float64)
    for m, u in enumerate(np.asarray(unit, dtype=np.float64)):
        x = f[:, 0] * u[0]
        for ax in range(1, nd):
            x += f[:, ax] * u[ax]  # summed axis by axis, as the kernel does
        out[:, m] = np.clip(np.floor((x + 1.0) * half + 0.5), 0, size - 1)
    return out.ravel()


def probabilities(tau: np.ndarray, eta: np.ndarray, alpha: float, beta: float) -> np.ndarray:
    """Eqs. (1)/(18): P_j = tau_j^alpha eta_j^beta / sum over the allowed j."""
    w = np.asarray(tau, dtype=float) ** alpha * np.asarray(eta, dtype=float) ** beta
    return w / w.sum()


# -- parameters -------------------------------------------------------------------------------
def _check(cond: bool, what: str) -> None:
    if not cond:
        raise ValueError(what)


@dataclass(frozen=True)
class AntSystem:
    """``aco``: Dorigo's ant system. Table 1's choice: 80 ants, 400 iterations, rho 0.5,
    alpha 1.5 on tau, beta 2.0 on eta (Eq. 1's meaning; the Table swaps the names).

    ``tau0`` initial pheromone; ``Q`` deposit constant in metres (None: the straight-line
    start-goal distance); ``step_cap`` moves per ant (0: automatic, see the module);
    ``erase`` detour erasure and ``shortcut`` / ``shortcut_window`` the local shortcut pass
    of each iteration's best path (see the module); ``threads`` ants walk on this
    many cores (0 = all; the answer is the same). One by default: the walk is one parallel
    region per iteration, and on a machine shared with other busy processes each region waits
    for a descheduled worker, which measured several times slower than one thread.
    """

    ants: int = 80
    iterations: int = 400
    alpha: float = 1.5
    beta: float = 2.0
    rho: float = 0.5
    tau0: float = 1.0
    Q: float | None = None
    step_cap: int = 0
    erase: bool = False
    shortcut: bool = False
    shortcut_window: int = 16
    threads: int = 1

    def __post_init__(self) -> None:
        _check(self.ants >= 1, f"ants must be >= 1 (got {self.ants})")
        _check(self.iterations >= 1, f"iterations must be >= 1 (got {self.iterations})")
        _check(self.ants * self.iterations < 2**31 - 1, "ants x iterations must be < 2^31")
        _check(0 <= self.alpha <= EXPONENT_MAX,
               f"alpha must be in [0, {EXPONENT_MAX:g}] (got {self.alpha})")
        _check(0 <= self.beta <= EXPONENT_MAX,
               f"beta must be in [0, {EXPONENT_MAX:g}] (got {self.beta})")
        _check(0 < self.rho <= 1, f"rho must be in (0, 1] (got {self.rho})")
        _check(self.tau0 > 0, f"tau0 must be > 0 (got {self.tau0})")
        _check(self.Q is None or self.Q > 0, f"Q must be > 0 (got {self.Q})")
        _check(self.step_cap >= 0, f"step_cap must be >= 0 (got {self.step_cap})")
        _check(self.shortcut_window >= 2,
               f"shortcut_window must be >= 2 (got {self.shortcut_window})")
        _check(self.threads >= 0, f"threads must be >= 0 (got {self.threads})")


@dataclass(frozen=True)
class ElitistAntSystem(AntSystem):
    """``eaco``: the best-so-far path gets ``elite`` extra ant deposits every iteration."""

    elite: float = 8.0

    def __post_init__(self) -> None:
        super().__post_init__()
        _check(self.elite >= 0, f"elite must be >= 0 (got {self.elite})")


@dataclass(frozen=True)
class MaxMinAntSystem(AntSystem):
    """``mmas``: the iteration-best ant deposits (the best-so-far every ``global_every``-th
    iteration); tau in [tau_ratio tau_max, tau_max] with tau_max = Q / (rho L_best), and
    tau starts at tau_max estimated from the straight-line length."""

    tau_ratio: float = 0.01
    global_every: int = 5

    def __post_init__(self) -> None:
        super().__post_init__()
        _check(0 < self.tau_ratio < 1, f"tau_ratio must be in (0, 1) (got {self.tau_ratio})")
        _check(self.global_every >= 1, f"global_every must be >= 1 (got {self.global_every})")


@dataclass(frozen=True)
class ImprovedACO(AntSystem):
    """``aco-improved`` (Sec. 3.1). ``rho`` is Eq. (7)'s peak r; ``rho_min``/``rho_max`` its
    clip; ``a``/``b`` Eq. (6)'s weights (a + b = 1); ``M`` Eq. (3) (None: d(s, e) in
    spacings); ``tau0`` Eq. (3)'s tau0'; ``tau_min``/``tau_max`` Eq. (4) (``tau_min`` None:
    the MAX-MIN rule with ``p_best``, see the module); ``heuristic`` "detour" (default) or
    "paper" (Eq. 6 literally); ``eps`` the detour form's floor; ``prune`` drops an ant
    beyond that multiple of the best length; ``erase`` / ``shortcut`` improve each
    iteration's best path (see the module)."""

    rho_min: float = 0.05
    rho_max: float = 0.9
    a: float = 0.6
    b: float = 0.4
    M: float | None = None
    tau_min: float | None = None
    tau_max: float = 2.0
    p_best: float = 0.05
    heuristic: str = "detour"
    eps: float = 0.2
    prune: float = 1.05
    erase: bool = True
    shortcut: bool = True

    def __post_init__(self) -> None:
        super().__post_init__()
        _check(0 < self.rho_min <= self.rho_max <= 1,
               f"need 0 < rho_min <= rho_max <= 1 (got {self.rho_min}, {self.rho_max})")
        _check(self.a >= 0 and self.b >= 0 and abs(self.a + self.b - 1) < 1e-9,
               f"a and b must be >= 0 with a + b = 1 (got {self.a} + {self.b})")
        _check(self.M is None or self.M >= 0, f"M must be >= 0 (got {self.M})")
        _check(self.tau_max > 0 and (self.tau_min is None or 0 < self.tau_min < self.tau_max),
               f"need 0 < tau_min < tau_max (got {self.tau_min}, {self.tau_max})")
        _check(0 < self.p_best < 1, f"p_best must be in (0, 1) (got {self.p_best})")
        _check(self.heuristic in HEURISTICS,
               f"heuristic must be one of {', '.join(HEURISTICS)} (got {self.heuristic!r})")
        _check(self.eps > 0, f"eps must be > 0 (got {self.eps})")
        _check(self.prune >= 1, f"prune must be >= 1 (got {self.prune})")


_F = apf_mod.FieldParams


@dataclass(frozen=True)
class ACOAPF(ImprovedACO):
    """``aco-apf``: ``aco-improved`` plus the improved field (gains and ranges as
    :class:`planner.apf.FieldParams`), Eq. (15)'s base ``c`` and Eq. (17)'s ``delta_min``."""

    k_att: float = _F.k_att
    k_rep: float = _F.k_rep
    d0: float = _F.d0
    lam: float = _F.lam
    k_add: float = _F.k_add
    d_a: float = _F.d_a
    c: float = 2.0
    delta_min: float = 0.1

    def __post_init__(self) -> None:
        super().__post_init__()
        self.field()
        _check(self.c > 0, f"c must be > 0 (got {self.c})")
        _check(0 <= self.delta_min <= 1, f"delta_min must be in [0, 1] (got {self.delta_min})")

    def field(self) -> apf_mod.FieldParams:
        names = {f.name for f in fields(apf_mod.FieldParams)}
        return apf_mod.FieldParams(**{n: getattr(self, n) for n in names})


@dataclass(frozen=True)
class APFACO(AntSystem):
    """``apf-aco``: ``aco`` whose heuristic 1/d_ij is multiplied by c^(F cos phi) of the
    classic field, Eqs. (8)-(10)."""

    k_att: float = _F.k_att
    k_rep: float = _F.k_rep
    d0: float = _F.d0
    c: float = 2.0

    def __post_init__(self) -> None:
        super().__post_init__()
        self.field()
        _check(self.c > 0, f"c must be > 0 (got {self.c})")

    def field(self) -> apf_mod.FieldParams:
        return apf_mod.FieldParams(k_att=self.k_att, k_rep=self.k_rep, d0=self.d0)


# -- the colony ---------------------------------------------------------------------------------
class _Pheromone:
    """Node pheromone stored as x = tau^alpha / scale with a lower bound tau_min.

    Evaporation multiplies ``scale`` by (1 - rho)^alpha instead of touching every node; a
    stored value below tau_min^alpha reads as the bound, which is exactly Eq. (4)'s clamp at
    every evaporation as long as the bound never decreases. Deposits read, add, clamp, store.
    """

    def __init__(self, tau: np.ndarray, alpha: float, tau_min: float, tau_max: float) -> None:
        self.alpha, self.tau_min, self.tau_max = alpha, tau_min, tau_max
        self.x = np.clip(tau, tau_min, tau_max) ** alpha
        self.scale = 1.0
        self.inert = alpha == 0  # tau^0 = 1: pheromone cannot change any choice

    @property
    def floor(self) -> float:
        return self.tau_min ** self.alpha

    def evaporate(self, rho: float) -> None:
        if self.inert:
            return
        self.scale *= (1.0 - rho) ** self.alpha
        if self.scale < 1e-150:  # fold the scale in before it underflows
            self.x *= self.scale
            self.scale = 1.0

    def values(self) -> np.ndarray:
        """tau at every node (with alpha = 0: the stored tau^0 = 1)."""
        if self.inert:
            return self.x.copy()
        return np.maximum(self.x * self.scale, self.floor) ** (1.0 / self.alpha)

    def rebound(self, tau_min: float, tau_max: float) -> None:
        """New bounds (MMAS after a new best): every node clamped to them."""
        if self.inert:
            return
        self.tau_min, self.tau_max = tau_min, tau_max
        self.x = np.clip(self.values(), tau_min, tau_max) ** self.alpha
        self.scale = 1.0

    def deposit(self, nodes: np.ndarray, amount: float) -> None:
        from planner import ants

        if self.inert:
            return
        ants.deposit(self.x, self.scale, self.floor, self.alpha, self.tau_min, self.tau_max,
                     nodes, float(amount))

    def deposit_all(self, paths: np.ndarray, plen: np.ndarray, amounts: np.ndarray) -> None:
        from planner import ants

        if self.inert:
            return
        ants.deposit_all(self.x, self.scale, self.floor, self.alpha, self.tau_min,
                         self.tau_max, paths, plen, amounts)


def _threads(requested: int) -> int:
    import numba

    return max(1, min(requested or numba.config.NUMBA_NUM_THREADS,
                      numba.config.NUMBA_NUM_THREADS))


def turn_table(offsets: np.ndarray) -> np.ndarray:
    """Eq. (5)'s s for every (previous move, next move) pair, (M + 1, M); row M (no previous
    move, at the start) is 0."""
    o = np.asarray(offsets, dtype=float)
    s = direction_factor(o[:, None, :], o[None, :, :])
    return np.vstack([s, np.zeros((1, len(o)))])


def _colony(lattice: Lattice, start: tuple[int, ...], goal: tuple[int, ...],
            seed: int, progress, p: AntSystem) -> Search:
    import numba

    from planner import ants

    if tuple(start) == tuple(goal):  # nothing to search (and d(s, e) = 0 scales everything)
        return Search(path=np.array([start]), history=[0.0] * p.iterations,
                      converged_iteration=1)
    world = lattice.world
    res = world.resolution
    nd = lattice.ndim
    shape = lattice.shape
    n_nodes = int(np.prod(shape))
    mask = np.ascontiguousarray(lattice.move_mask.ravel())
    strides = lattice.strides.astype(np.int64)
    offsets = lattice.offsets
    n_moves = len(offsets)
    mlen = np.linalg.norm(offsets, axis=1)  # spacings
    unit = apf_mod.unit_moves(offsets)
    s_flat, g_flat = lattice.flat(start), lattice.flat(goal)
    d_se = float(np.linalg.norm(np.subtract(goal, start)))
    free = float(ants.free_length(np.array(start, dtype=np.int64),
                                  np.array(goal, dtype=np.int64)))
    Q = (p.Q / res) if p.Q is not None else d_se  # in spacings, like the lengths
    improved = isinstance(p, ImprovedACO)

    # heuristic inputs
    hmode = ants.H_INV_D
    if improved:
        hmode = ants.H_DETOUR if p.heuristic == "detour" else ants.H_PAPER
    # distance to the goal: Eq. 6's d_je, and the lower bound used to drop hopeless ants
    goal_dist = np.ascontiguousarray(apf_mod.goal_distance(shape, goal).ravel(),
                                     dtype=np.float32)
    prune = p.prune if improved else math.inf
    stab = turn_table(offsets)
    gmode, lut, codes = ants.G_NONE, np.ones(2), np.zeros(1, dtype=np.uint8)
    if isinstance(p, ACOAPF | APFACO):
        F = apf_mod.force_field(world.occupied, goal, p.field(), improved=isinstance(p, ACOAPF))
        F = F.reshape(-1, nd)
        field = np.ascontiguousarray(apf_mod.normalised(F, p.k_att * d_se), dtype=np.float32)
        del F
        gmode, lut = ants.G_CODES, force_lut(p.c)
        codes = force_codes(field, unit, len(lut))
        del field

    # pheromone
    if isinstance(p, MaxMinAntSystem):
        t_max = Q / (p.rho * d_se)  # Q / (rho L) with the straight-line length for L
        tau = _Pheromone(np.full(n_nodes, t_max), p.alpha, t_max * p.tau_ratio, t_max)
    elif improved:
        grids = np.meshgrid(*[np.arange(n) for n in shape], indexing="ij", sparse=True)
        t0 = np.sqrt(sum((g - s) ** 2.0 for g, s in zip(grids, start, strict=True)))
        t0 += np.sqrt(sum((g - e) ** 2.0 for g, e in zip(grids, goal, strict=True)))
        M = d_se if p.M is None else p.M
        t0 = p.tau0 * (1.0 + M / t0)  # Eq. 3 on the whole lattice: d_si + d_ie above
        bits = lattice.move_mask[lattice.traversable]
        avg = 0.5 * float(sum(((bits >> np.uint32(m)) & 1).sum() for m in range(n_moves))
                          / max(1, len(bits)))

        def floor_for(n_nodes_path: float) -> float:
            if p.tau_min is not None:
                return p.tau_min
            return min_pheromone(p.tau_max, n_nodes_path, avg, p.p_best, p.alpha)

        tau = _Pheromone(t0.ravel(), p.alpha, floor_for(max(2.0, free)), p.tau_max)
        del t0
    else:
        tau = _Pheromone(np.full(n_nodes, p.tau0), p.alpha, 0.0, math.inf)

    n_trav = int(lattice.traversable.sum())
    cap_open = 2 * n_trav + 1  # a backtracking ant always ends within this many steps
    cap = p.step_cap or min(cap_open, max(1000, int(10 * free)))

    row_max = max(min(cap, n_trav), WALK_BUFFER // p.ants)

    def row(cap: int) -> int:
        return min(cap, n_trav, row_max) + 1  # a walk holds distinct nodes

    def buffer(cap: int) -> np.ndarray:
        return np.zeros((p.ants, row(cap)), dtype=np.int32)

    paths = buffer(cap)
    plen = np.zeros(p.ants, dtype=np.int64)
    lengths = np.zeros(p.ants)
    counters = np.zeros((p.ants, 3), dtype=np.int64)
    threads = _threads(p.threads)
    stamps = np.zeros((threads, n_nodes), dtype=np.int32)
    fp = np.zeros(ants.N_FP)
    fp[ants.FP_A], fp[ants.FP_B] = (p.a, p.b) if improved else (0.0, 0.0)
    fp[ants.FP_EPS] = p.eps if improved else 0.0
    fp[ants.FP_BETA] = p.beta
    cstrides = np.array([int(np.prod(shape[i + 1:])) for i in range(nd)], dtype=np.int64)
    seed64 = int(seed) & 0xFFFFFFFFFFFFFFFF
    local_id = np.full(n_nodes if p.erase else 1, -1, dtype=np.int32)

    best_len, best_path, best_raw = math.inf, None, math.inf
    history: list[float] = []
    totals = {"ant_steps": 0, "backtracks": 0, "reached": 0, "capped": 0, "exhausted": 0,
              "pruned": 0}
    memo = None  # the last shortcut pass: (in, out, length)
    walk_s = 0.0
    old_threads = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        for it in range(p.iterations):
            delta = 0.0
            if isinstance(p, ACOAPF):
                delta = regulation_factor(it, p.iterations, p.delta_min)
            elif isinstance(p, APFACO):
                delta = 1.0
            fp[ants.FP_DELTA], fp[ants.FP_SCALE], fp[ants.FP_FLOOR] = delta, tau.scale, tau.floor
            fp[ants.FP_BOUND] = prune * best_len
            t0 = time.perf_counter()
            args = (it, seed64, s_flat, g_flat, cap, stamps, mask, strides, mlen, tau.x,
                    goal_dist, stab, lut, codes, hmode, gmode, fp, paths, plen, lengths,
                    counters)
            if threads == 1:
                ants.walk_colony_serial(*args)
            else:
                with numba.parallel_chunksize(1):
                    ants.walk_colony(*args)
            walk_s += time.perf_counter() - t0
            totals["ant_steps"] += int(counters[:, 0].sum())
            totals["backtracks"] += int(counters[:, 1].sum())
            outcome = counters[:, 2]
            totals["reached"] += int((outcome == ants.REACHED).sum())
            totals["capped"] += int((outcome == ants.CAPPED).sum())
            totals["exhausted"] += int((outcome == ants.EXHAUSTED).sum())
            totals["pruned"] += int((outcome == ants.PRUNED).sum())

            k = int(np.argmin(lengths))
            it_len = float(lengths[k])
            it_path = paths[k, :plen[k]].copy() if math.isfinite(it_len) else None
            if it_path is not None:
                best_raw = min(best_raw, it_len)
            if p.erase:
                # every walk of this iteration, arrived or not, and the best-so-far path
                extra = np.array([g_flat], dtype=np.int32)
                if best_path is not None:
                    extra = np.concatenate([best_path, extra])
                joined = ants.join_walks(paths, plen, extra, mask, strides, mlen, local_id)
                it_path = joined if len(joined) else None
            if it_path is not None and (p.erase or p.shortcut):
                if memo is None or not np.array_equal(memo[0], it_path):
                    memo = (it_path, *_shortcut(lattice, it_path, mask, cstrides, p,
                                                best_len))
                it_path, it_len = memo[1], memo[2]
            new_best = it_path is not None and it_len < best_len - 1e-9
            if new_best:
                best_len, best_path = it_len, it_path
                if improved:
                    tau.tau_min = max(tau.tau_min, floor_for(len(best_path)))

            # Eq. 2 (evaporation, deposit) and Eq. 4 (bounds)
            rho = (adaptive_rho(it, p.iterations, p.rho, p.rho_min, p.rho_max) if improved
                   else p.rho)
            tau.evaporate(rho)
            if isinstance(p, MaxMinAntSystem):
                if new_best:
                    t_max = Q / (p.rho * best_len)
                    tau.rebound(t_max * p.tau_ratio, t_max)
                use_best = (it + 1) % p.global_every == 0 or it_path is None
                path, length = (best_path, best_len) if use_best else (it_path, it_len)
                if path is not None:
                    tau.deposit(path, Q / length)
            elif improved:
                if it_path is not None:
                    tau.deposit(it_path, 2.0 * Q / it_len)
                if best_path is not None:
                    tau.deposit(best_path, Q / best_len)
            else:
                amounts = np.where(np.isfinite(lengths), Q / lengths, 0.0)
                tau.deposit_all(paths, plen, amounts)
                if isinstance(p, ElitistAntSystem) and best_path is not None:
                    tau.deposit(best_path, p.elite * Q / best_len)

            if not p.step_cap:
                if best_path is not None:
                    cap = min(cap_open, max(4 * len(best_path), int(4 * free) + 4))
                elif (outcome == ants.CAPPED).any():
                    cap = min(cap_open, 2 * cap)  # nobody arrived yet: let them walk farther
                want = row(cap)
                if want > paths.shape[1] or 4 * want < paths.shape[1]:
                    paths = None
                    paths = buffer(cap)
            history.append(best_len * res)
            if progress:
                progress(it + 1, p.iterations)
    finally:
        numba.set_num_threads(old_threads)

    stats = {**totals, "step_cap": int(cap), "threads": threads,
             "walk_s": round(walk_s, 6), "colony_length_m": best_raw * res,
             "erase": bool(p.erase), "shortcut": bool(p.shortcut)}
    if improved:
        stats["heuristic"] = p.heuristic
    if best_path is None:
        return Search(history=history, stats=stats,
                      message=f"no path: no ant reached the goal in {p.iterations} iterations "
                              f"of {p.ants} ants")
    final = history[-1]
    conv = next(i for i, h in enumerate(history, start=1) if h <= final + 1e-9)
    return Search(path=lattice.unflat(best_path), history=history, converged_iteration=conv,
                  stats=stats)


def _shortcut(lattice: Lattice, flat_path: np.ndarray, mask: np.ndarray, cstrides: np.ndarray,
              p: AntSystem, best: float) -> tuple[np.ndarray, float]:
    """A path after the shortcut pass (when on) and its length in spacings. The pass is
    skipped for a path that does not beat ``best`` by recombination alone: the best-so-far
    had the pass already, and ties gain nothing from it."""
    from planner import ants

    out = np.ascontiguousarray(lattice.unflat(flat_path).astype(np.int64))
    if p.shortcut and (not p.erase or _length(out) < best - 1e-9):
        out = ants.shortcut(out, mask, cstrides, p.shortcut_window, 50)
    return (out @ cstrides).astype(np.int32), _length(out)


def _length(nodes: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(nodes, axis=0), axis=1).sum())


def _entry(kind: str, default: type):
    def run(lattice: Lattice, start: tuple[int, ...], goal: tuple[int, ...], *, seed: int = 1,
            progress=None, params=None) -> Search:
        return _colony(lattice, start, goal, seed, progress, params or default())

    run.__name__ = run.__qualname__ = kind.replace("-", "_")
    run.__doc__ = (default.__doc__ or "").split("\n")[0]
    return run


aco = register("aco", params=AntSystem)(_entry("aco", AntSystem))
eaco = register("eaco", params=ElitistAntSystem)(_entry("eaco", ElitistAntSystem))
mmas = register("mmas", params=MaxMinAntSystem)(_entry("mmas", MaxMinAntSystem))
aco_improved = register("aco-improved", params=ImprovedACO)(_entry("aco-improved", ImprovedACO))
apf_aco = register("apf-aco", params=APFACO)(_entry("apf-aco", APFACO))
aco_apf = register("aco-apf", params=ACOAPF)(_entry("aco-apf", ACOAPF))
