"""The six ant colonies of :mod:`planner.aco` as frozen parameter classes: each one's options,
their limits, and the rules in which the variant differs from Dorigo's ant system.

The loop every variant runs (:func:`planner.colony.run_colony`) asks its parameters
=============================== ==============================================================
``heuristic_form()``             which eta the ants use, and Eq. (6)'s a, b and eps
``prune_factor()``               drop an ant beyond this multiple of the best length
``field()``, ``improved_field``  the potential field in the heuristic (None: none)
``delta(it)``                    Eq. (17)'s weight of the field at iteration ``it``
``initial_trails(query)``        the pheromone every node starts with, and its bounds
``choice_rule()``                ACS's q0 (0: Eq. 1's roulette only)
``local_update(trails, rnd)``    ACS's local update of the nodes the ants entered
``evaporation(it)``              rho at iteration ``it`` (Eq. 2; Eq. 7 for ``aco-improved``)
``rebound(trails, query, ...)``  Eq. (4)'s bounds after a new best path
``deposit(trails, rnd)``         who deposits how much (Eq. 2)
``should_restart(since)``       MMAS's restart: the trails start again (stagnation)
``should_stop(idle)``            the run ends after that many fruitless restarts (opt-in)
``cost_weights()``               the cost the colony minimises (:mod:`planner.flight_cost`)
``extra_stats()``                what the variant adds to ``Search.stats``
=============================== ==============================================================

This module imports no numba: a scenario file's ``[planner]`` options are checked against these
classes when it is read. The algorithms register here and import the colony on first use.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from functools import cached_property
from typing import Any, ClassVar, Protocol

import numpy as np

from planner import apf as apf_mod
from planner.aco import (
    EXPONENT_MAX,
    adaptive_rho,
    initial_pheromone,
    min_pheromone,
    regulation_factor,
)
from planner.api import register
from planner.costs import CostWeights
from planner.errors import check_option
from planner.lattice import Lattice
from planner.result import Search

# tau is stored as tau^alpha with alpha up to EXPONENT_MAX: 1e15^20 = 1e300 still a float
PHEROMONE_MAX = 1e15
C_MAX = 1e6  # Eq. 15's base c: c^(F cos phi) for F cos phi in [-1, 1] stays in [1/c, c]

HEURISTICS = ("detour", "paper")
BASE_HEURISTICS = ("distance", "goal")  # Eq. 1's 1/d_ij; the peer's 1/d(j, goal)
MERGES = ("none", "exact")


# -- what the rules read ----------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Query:
    """The start-goal problem as the rules see it; distances in lattice spacings."""

    lattice: Lattice
    start: tuple[int, ...]
    goal: tuple[int, ...]
    d_se: float  # straight-line start-goal distance
    free: float  # obstacle-free lattice length from start to goal
    Q: float  # Eq. (2)'s deposit constant

    @cached_property
    def n_nodes(self) -> int:
        return int(np.prod(self.lattice.shape))

    @cached_property
    def mean_choices(self) -> float:
        """Half the mean number of legal moves of a traversable node (the MAX-MIN rule's avg)."""
        bits = self.lattice.move_mask[self.lattice.traversable]
        n_moves = len(self.lattice.offsets)
        return 0.5 * float(sum(((bits >> np.uint32(m)) & 1).sum() for m in range(n_moves))
                           / max(1, len(bits)))


@dataclass(frozen=True, eq=False)
class Round:
    """One iteration's outcome as the deposit rules read it (flat node paths, lengths in
    spacings)."""

    iteration: int
    paths: np.ndarray  # every ant's walk: row k, the first plen[k] entries
    plen: np.ndarray
    lengths: np.ndarray  # inf for an ant that did not arrive
    path: np.ndarray | None  # the iteration's best after loops / merge / shortcut
    length: float
    best_path: np.ndarray | None  # the best so far, this iteration's included
    best_len: float
    Q: float


class Trails(Protocol):
    """What the rules may do to the colony's pheromone (:class:`planner.pheromone.Pheromone`)."""

    tau_min: float

    def rebound(self, tau_min: float, tau_max: float) -> None: ...

    def deposit(self, nodes: np.ndarray, amount: float) -> None: ...

    def deposit_all(self, paths: np.ndarray, plen: np.ndarray,
                    amounts: np.ndarray) -> None: ...

    def local_update(self, paths: np.ndarray, plen: np.ndarray, xi: float,
                     tau0: float) -> None: ...

    def reset(self) -> None: ...


# -- the variants -----------------------------------------------------------------------------
@dataclass(frozen=True)
class AntSystem:
    """``aco``: Dorigo's ant system. Table 1's choice: 80 ants, 400 iterations, rho 0.5,
    alpha 1.5 on tau, beta 2.0 on eta (Eq. 1's meaning; the Table swaps the names).

    ``tau0`` initial pheromone; ``Q`` deposit constant in metres (None: the straight-line
    start-goal distance); ``step_cap`` moves per ant (0: automatic, see :mod:`planner.aco`);
    ``heuristic`` "distance" (Eq. 1's 1/d_ij) or "goal" (1/d(j, goal), python-motion-
    planning's); ``cap_factor`` the automatic cap once a path is known, in multiples of its
    nodes; ``candidates`` the moves an ant weighs at a node, nearest the goal first (0: every
    legal move; the others only when all of those are closed); ``merge`` "exact" joins the
    walks of each iteration by an exact shortest-path search (Blum's construct-merge-solve,
    not ant colony optimisation; "none" by default);
    ``loops`` loop elimination of each ant's walk; ``shortcut`` / ``shortcut_window`` the
    local shortcut pass of each iteration's best path; ``shift`` the segment shifts of each
    iteration's best under the flight cost (:mod:`planner.segment_shift`); ``q0`` ACS's
    pseudo-random proportional rule and ``xi`` its local update; ``restart`` MMAS's restart
    after that many iterations without a better path (0: never); ``stop`` ends the run
    after that many restarts in a row found no better path (0: never, the default: the
    full budget; the iteration it stopped at is ``stats["stopped_at"]``); ``cost``
    "length" or "flight" with the weights ``w_turn``, ``w_climb``, ``w_descent``,
    ``w_clear`` (:mod:`planner.flight_cost`); ``threads`` ants walk on this many cores
    (0 = all; the answer is the same).
    """

    ants: int = 80
    iterations: int = 400
    alpha: float = 1.5
    beta: float = 2.0
    rho: float = 0.5
    tau0: float = 1.0
    Q: float | None = None
    step_cap: int = 0
    cap_factor: float = 4.0
    candidates: int = 0
    heuristic: str = "distance"
    merge: str = "none"
    loops: bool = False
    shortcut: bool = False
    shortcut_window: int = 16
    shift: bool = False
    repairs: int = 1
    q0: float = 0.0
    xi: float = 0.0
    restart: int = 0
    stop: int = 0
    cost: str = "length"
    w_turn: float = CostWeights.w_turn
    w_climb: float = CostWeights.w_climb
    w_descent: float = CostWeights.w_descent
    w_clear: float = CostWeights.w_clear
    threads: int = 1

    improved_field: ClassVar[bool] = False  # with a field(): Eq. (14)'s, else Eq. (10)'s

    def __post_init__(self) -> None:
        check_option(self.ants >= 1, "ants", f"must be >= 1 (got {self.ants})")
        check_option(self.iterations >= 1, "iterations",
                     f"must be >= 1 (got {self.iterations})")
        check_option(self.ants * self.iterations < 2**31 - 1, "iterations", "",
                     "ants x iterations must be < 2^31")
        for name in ("alpha", "beta"):
            v = getattr(self, name)
            check_option(0 <= v <= EXPONENT_MAX, name,
                         f"must be in [0, {EXPONENT_MAX:g}] (got {v})")
        check_option(0 < self.rho <= 1, "rho", f"must be in (0, 1] (got {self.rho})")
        check_option(0 < self.tau0 <= PHEROMONE_MAX, "tau0",
                     f"must be in (0, {PHEROMONE_MAX:g}] (got {self.tau0})")
        check_option(self.Q is None or 0 < self.Q <= PHEROMONE_MAX, "Q",
                     f"must be in (0, {PHEROMONE_MAX:g}] (got {self.Q})")
        check_option(self.step_cap >= 0, "step_cap", f"must be >= 0 (got {self.step_cap})")
        check_option(1 <= self.cap_factor <= 1000, "cap_factor",
                     f"must be in [1, 1000] (got {self.cap_factor})")
        check_option(0 <= self.candidates <= 26, "candidates",
                     f"must be in [0, 26] (got {self.candidates})")
        check_option(self.shortcut_window >= 2, "shortcut_window",
                     f"must be >= 2 (got {self.shortcut_window})")
        check_option(self.threads >= 0, "threads", f"must be >= 0 (got {self.threads})")
        check_option(self.repairs >= 1, "repairs", f"must be >= 1 (got {self.repairs})")
        check_option(self.merge in MERGES, "merge",
                     f"must be one of {', '.join(MERGES)} (got {self.merge!r})")
        check_option(0 <= self.q0 <= 1, "q0", f"must be in [0, 1] (got {self.q0})")
        check_option(0 <= self.xi <= 1, "xi", f"must be in [0, 1] (got {self.xi})")
        check_option(self.restart >= 0, "restart", f"must be >= 0 (got {self.restart})")
        check_option(self.stop >= 0, "stop", f"must be >= 0 (got {self.stop})")
        check_option(self.stop == 0 or self.restart > 0, "stop", "",
                     "stop counts restarts: it needs restart > 0")
        self.cost_weights()
        self._check_heuristic(BASE_HEURISTICS)

    def _check_heuristic(self, allowed: tuple[str, ...]) -> None:
        check_option(self.heuristic in allowed, "heuristic",
                     f"must be one of {', '.join(allowed)} (got {self.heuristic!r})")

    # -- the rules (see the module) -----------------------------------------------------------
    def heuristic_form(self) -> tuple[str, float, float, float]:
        """(form, a, b, eps): Eq. (1)'s eta = 1/d_ij, or the peer's 1/d(j, goal) (Eq. 6's
        form with a = 1, b = 0)."""
        if self.heuristic == "goal":
            return "paper", 1.0, 0.0, 0.0
        return "distance", 0.0, 0.0, 0.0

    def cost_weights(self) -> CostWeights:
        return CostWeights(self.cost, self.w_turn, self.w_climb, self.w_descent, self.w_clear)

    def choice_rule(self) -> float:
        """ACS's q0: the share of steps that take the best candidate outright."""
        return self.q0

    def local_update(self, trails: Trails, r: Round) -> None:
        """ACS's local update on every node the iteration's ants entered, toward the lower
        bound (ACS's tau0 is the level of an unvisited edge; decisions D5)."""
        if self.xi > 0:
            trails.local_update(r.paths, r.plen, self.xi, trails.tau_min)

    def should_restart(self, since_best: int) -> bool:
        """MMAS's restart: the trails start again after ``restart`` iterations without a
        better path (the best-so-far path is kept)."""
        return self.restart > 0 and since_best >= self.restart

    def should_stop(self, idle_restarts: int) -> bool:
        """A stagnation stop: ``stop`` restarts in a row brought no better path."""
        return self.stop > 0 and idle_restarts >= self.stop

    def prune_factor(self) -> float:
        return math.inf

    def field(self) -> apf_mod.FieldParams | None:
        return None

    def delta(self, iteration: int) -> float:
        return 0.0

    def initial_trails(self, q: Query) -> tuple[np.ndarray, float, float]:
        """(tau at every node, tau_min, tau_max): ``tau0`` everywhere, unbounded."""
        return np.full(q.n_nodes, self.tau0), 0.0, math.inf

    def evaporation(self, iteration: int) -> float:
        return self.rho

    def rebound(self, trails: Trails, q: Query, best_len: float, best_nodes: int) -> None:
        """Eq. (4)'s bounds after a new best path of ``best_len`` spacings: none here."""

    def deposit(self, trails: Trails, r: Round) -> None:
        """Eq. (2): every ant that arrived deposits Q / L_k on its walk."""
        amounts = np.where(np.isfinite(r.lengths), r.Q / r.lengths, 0.0)
        trails.deposit_all(r.paths, r.plen, amounts)

    def extra_stats(self) -> dict[str, Any]:
        return {}


@dataclass(frozen=True)
class ElitistAntSystem(AntSystem):
    """``eaco``: the best-so-far path gets ``elite`` extra ant deposits every iteration."""

    elite: float = 8.0

    def __post_init__(self) -> None:
        super().__post_init__()
        check_option(self.elite >= 0, "elite", f"must be >= 0 (got {self.elite})")

    def deposit(self, trails: Trails, r: Round) -> None:
        super().deposit(trails, r)
        if r.best_path is not None:
            trails.deposit(r.best_path, self.elite * r.Q / r.best_len)


@dataclass(frozen=True)
class MaxMinAntSystem(AntSystem):
    """``mmas``: the iteration-best ant deposits (the best-so-far every ``global_every``-th
    iteration); tau in [tau_ratio tau_max, tau_max] with tau_max = Q / (rho L_best), and
    tau starts at tau_max estimated from the straight-line length."""

    tau_ratio: float = 0.01
    global_every: int = 5

    def __post_init__(self) -> None:
        super().__post_init__()
        check_option(0 < self.tau_ratio < 1, "tau_ratio",
                     f"must be in (0, 1) (got {self.tau_ratio})")
        check_option(self.global_every >= 1, "global_every",
                     f"must be >= 1 (got {self.global_every})")

    def initial_trails(self, q: Query) -> tuple[np.ndarray, float, float]:
        t_max = q.Q / (self.rho * q.d_se)  # Q / (rho L) with the straight-line length for L
        return np.full(q.n_nodes, t_max), t_max * self.tau_ratio, t_max

    def rebound(self, trails: Trails, q: Query, best_len: float, best_nodes: int) -> None:
        t_max = q.Q / (self.rho * best_len)
        trails.rebound(t_max * self.tau_ratio, t_max)

    def deposit(self, trails: Trails, r: Round) -> None:
        use_best = (r.iteration + 1) % self.global_every == 0 or r.path is None
        path, length = (r.best_path, r.best_len) if use_best else (r.path, r.length)
        if path is not None:
            trails.deposit(path, r.Q / length)


@dataclass(frozen=True)
class ImprovedACO(AntSystem):
    """``aco-improved`` (Sec. 3.1). ``rho`` is Eq. (7)'s peak r; ``rho_min``/``rho_max`` its
    clip; ``a``/``b`` Eq. (6)'s weights (a + b = 1); ``M`` Eq. (3) (None: d(s, e) in
    spacings); ``tau0`` Eq. (3)'s tau0'; ``tau_min``/``tau_max`` Eq. (4) (``tau_min`` None:
    the MAX-MIN rule with ``p_best``, see :mod:`planner.aco`); ``heuristic`` "paper"
    (default, Eq. 6) or "detour"; ``eps`` the detour form's floor; ``prune`` drops an ant
    beyond that multiple of the best length (inf: never). The defaults make it an ant colony
    whose own walks give the answer (decisions D5): ACS's ``q0`` and ``xi``, ``loops``,
    ``shortcut``, ``restart``, all cores (see :mod:`planner.aco`)."""

    rho_min: float = 0.05
    rho_max: float = 0.9
    a: float = 0.6
    b: float = 0.4
    M: float | None = None
    tau_min: float | None = None
    tau_max: float = 2.0
    p_best: float = 0.05
    heuristic: str = "paper"
    eps: float = 0.2
    prune: float = math.inf
    loops: bool = True
    shortcut: bool = True
    shortcut_window: int = 48  # 16 left maze_500 at 1.05 x the optimum, 48 at 1.01-1.03
    shift: bool = True
    # the shifts change a walk's flight cost more than the walks differ: the raw best is a
    # poor guess of the repaired best (decisions D6c)
    repairs: int = 4
    # 2 instead of 4: 24-35 % fewer ant steps on maze_100, maze_500 and city_3d at the same
    # lengths; 10 of 26 moves: 1.3-1.6x the steps per second in 3-D, the same lengths
    # (bench/results/colony.md, decisions P14b and P16)
    cap_factor: float = 2.0
    candidates: int = 10
    q0: float = 0.5
    xi: float = 0.1
    restart: int = 100
    threads: int = 0

    def __post_init__(self) -> None:
        super().__post_init__()
        check_option(0 < self.rho_min <= self.rho_max <= 1, "rho_min", "",
                     f"need 0 < rho_min <= rho_max <= 1 (got {self.rho_min}, {self.rho_max})")
        check_option(self.a >= 0 and self.b >= 0 and abs(self.a + self.b - 1) < 1e-9, "a", "",
                     f"a and b must be >= 0 with a + b = 1 (got {self.a} + {self.b})")
        check_option(self.M is None or self.M >= 0, "M", f"must be >= 0 (got {self.M})")
        check_option(0 < self.tau_max <= PHEROMONE_MAX, "tau_max",
                     f"must be in (0, {PHEROMONE_MAX:g}] (got {self.tau_max})")
        check_option(self.tau_min is None or 0 < self.tau_min < self.tau_max, "tau_min", "",
                     f"need 0 < tau_min < tau_max (got {self.tau_min}, {self.tau_max})")
        check_option(0 < self.p_best < 1, "p_best", f"must be in (0, 1) (got {self.p_best})")
        check_option(self.eps > 0, "eps", f"must be > 0 (got {self.eps})")
        check_option(self.prune >= 1, "prune", f"must be >= 1 (got {self.prune})")

    def _check_heuristic(self, allowed: tuple[str, ...]) -> None:
        super()._check_heuristic(HEURISTICS)

    def heuristic_form(self) -> tuple[str, float, float, float]:
        return self.heuristic, self.a, self.b, self.eps

    def prune_factor(self) -> float:
        return self.prune

    def initial_trails(self, q: Query) -> tuple[np.ndarray, float, float]:
        """Eq. (3) on the whole lattice, tau0' (1 + M / (d_si + d_ie)); tau_min by
        :meth:`tau_floor` for the obstacle-free length."""
        shape = q.lattice.shape
        grids = np.meshgrid(*[np.arange(n) for n in shape], indexing="ij", sparse=True)
        M = q.d_se if self.M is None else self.M
        tau = initial_pheromone(grids, q.start, q.goal, self.tau0, M)
        return tau.ravel(), self.tau_floor(max(2.0, q.free), q), self.tau_max

    def tau_floor(self, n_nodes: float, q: Query) -> float:
        """Eq. (4)'s tau_min for a best path of ``n_nodes`` nodes (see :mod:`planner.aco`)."""
        if self.tau_min is not None:
            return self.tau_min
        return min_pheromone(self.tau_max, n_nodes, q.mean_choices, self.p_best, self.alpha)

    def evaporation(self, iteration: int) -> float:
        return adaptive_rho(iteration, self.iterations, self.rho, self.rho_min, self.rho_max)

    def rebound(self, trails: Trails, q: Query, best_len: float, best_nodes: int) -> None:
        """The lower bound only rises as the best path shortens."""
        trails.tau_min = max(trails.tau_min, self.tau_floor(best_nodes, q))

    def deposit(self, trails: Trails, r: Round) -> None:
        """The iteration-best path (weight 2) and the best-so-far (weight 1)."""
        if r.path is not None:
            trails.deposit(r.path, 2.0 * r.Q / r.length)
        if r.best_path is not None:
            trails.deposit(r.best_path, r.Q / r.best_len)

    def extra_stats(self) -> dict[str, Any]:
        return {"heuristic": self.heuristic}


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

    improved_field: ClassVar[bool] = True

    def __post_init__(self) -> None:
        super().__post_init__()
        self.field()
        check_option(1 / C_MAX <= self.c <= C_MAX, "c",
                     f"must be in [{1 / C_MAX:g}, {C_MAX:g}] (got {self.c})")
        check_option(0 <= self.delta_min <= 1, "delta_min",
                     f"must be in [0, 1] (got {self.delta_min})")

    def field(self) -> apf_mod.FieldParams:
        names = {f.name for f in fields(apf_mod.FieldParams)}
        return apf_mod.FieldParams(**{n: getattr(self, n) for n in names})

    def delta(self, iteration: int) -> float:
        return regulation_factor(iteration, self.iterations, self.delta_min)


@dataclass(frozen=True)
class APFACO(AntSystem):
    """``apf-aco``: ``aco`` whose heuristic 1/d_ij is multiplied by c^(F cos phi) of the
    classic field, Eqs. (8)-(10), at full weight (delta = 1)."""

    k_att: float = _F.k_att
    k_rep: float = _F.k_rep
    d0: float = _F.d0
    c: float = 2.0

    def __post_init__(self) -> None:
        super().__post_init__()
        self.field()
        check_option(1 / C_MAX <= self.c <= C_MAX, "c",
                     f"must be in [{1 / C_MAX:g}, {C_MAX:g}] (got {self.c})")

    def field(self) -> apf_mod.FieldParams:
        return apf_mod.FieldParams(k_att=self.k_att, k_rep=self.k_rep, d0=self.d0)

    def delta(self, iteration: int) -> float:
        return 1.0


# -- registration -----------------------------------------------------------------------------
def _entry(kind: str, default: type[AntSystem]):
    def run(lattice: Lattice, start: tuple[int, ...], goal: tuple[int, ...], *, seed: int = 1,
            progress=None, params: AntSystem | None = None) -> Search:
        from planner.colony import run_colony  # compiled: imported when a colony runs

        return run_colony(lattice, start, goal, seed, progress, params or default())

    run.__name__ = run.__qualname__ = kind.replace("-", "_")
    run.__doc__ = (default.__doc__ or "").split("\n")[0]
    return register(kind, params=default)(run)


aco = _entry("aco", AntSystem)
eaco = _entry("eaco", ElitistAntSystem)
mmas = _entry("mmas", MaxMinAntSystem)
aco_improved = _entry("aco-improved", ImprovedACO)
apf_aco = _entry("apf-aco", APFACO)
aco_apf = _entry("aco-apf", ACOAPF)
