"""The loop every ant colony of :mod:`planner.aco_variants` runs: walk, update locally,
improve the iteration's best path, evaporate, bound, deposit, restart on stagnation, adapt
the step cap.

The variant's parameters decide everything in which the colonies differ (their rules, listed
in :mod:`planner.aco_variants`); the decisions shared by all are in :mod:`planner.aco`.
"""

from __future__ import annotations

import contextlib
import math
import queue
import time
from concurrent.futures import ThreadPoolExecutor

import numba
import numpy as np

from planner import ants
from planner import apf as apf_mod
from planner.aco import force_codes, force_lut
from planner.aco_variants import AntSystem, Query, Round
from planner.cores import CoreChooser
from planner.flight_cost import CostModel, walk_cost
from planner.lattice import Lattice
from planner.path_repair import free_length, join_walks, shortcut_rays
from planner.pheromone import Pheromone
from planner.result import Search
from planner.segment_shift import shift_path

SHIFT_WINDOW, SHIFT_PASSES = 32, 50  # nodes a segment shift moves at most; passes at most
MEMO = 64  # repairs (shortcut, shifts) remembered: two int32 paths each, a few MB at most
WALK_BUFFER = 1 << 21  # nodes of all walks of an iteration kept at most (8 MB), see the cap
OUTCOMES = {"reached": ants.REACHED, "capped": ants.CAPPED, "exhausted": ants.EXHAUSTED,
            "pruned": ants.PRUNED}


def run_colony(lattice: Lattice, start: tuple[int, ...], goal: tuple[int, ...], seed: int,
               progress, p: AntSystem) -> Search:
    """Run the colony ``p`` describes from ``start`` to ``goal``."""
    if tuple(start) == tuple(goal):  # nothing to search (and d(s, e) = 0 scales everything)
        return Search(path=np.array([start]), history=[0.0] * p.iterations,
                      converged_iteration=1)
    c = Colony(lattice, start, goal, seed, p)
    history: list[float] = []
    since_best = idle = 0  # iterations without a better path; restarts without one
    with _numba_threads(c.threads), contextlib.closing(c):
        for it in range(p.iterations):
            c.walk(it)
            path, length = c.iteration_best()
            new_best = c.offer(path, length)
            r = Round(it, c.paths, c.plen, c.lengths, path, length, c.best_path, c.best_len,
                      c.query.Q)
            p.local_update(c.trails, r)
            # Eq. 2 (evaporation, deposit) and Eq. 4 (bounds), by the variant's rules
            c.trails.evaporate(p.evaporation(it))
            if new_best:
                p.rebound(c.trails, c.query, c.best_len, len(c.best_path))
            p.deposit(c.trails, r)
            since_best = 0 if new_best else since_best + 1
            idle = 0 if new_best else idle
            if p.should_restart(since_best):
                c.trails.reset()
                c.totals["restarts"] += 1
                since_best = 0
                idle += 1
            c.adapt_cap()
            history.append(c.best_len * lattice.world.resolution)
            if progress:
                progress(it + 1, p.iterations)
            if p.should_stop(idle):
                c.stopped_at = it + 1
                break
    return c.result(history)


@contextlib.contextmanager
def _numba_threads(n: int):
    old = numba.get_num_threads()
    numba.set_num_threads(n)
    try:
        yield
    finally:
        numba.set_num_threads(old)


def _threads(requested: int) -> int:
    return max(1, min(requested or numba.config.NUMBA_NUM_THREADS,
                      numba.config.NUMBA_NUM_THREADS))


class Colony:
    """One run's arrays and what it has found so far. Lengths are in lattice spacings."""

    def __init__(self, lattice: Lattice, start: tuple[int, ...], goal: tuple[int, ...],
                 seed: int, p: AntSystem) -> None:
        self.lattice, self.p = lattice, p
        d_se = float(np.linalg.norm(np.subtract(goal, start)))
        free = float(free_length(np.array(start, dtype=np.int64),
                                 np.array(goal, dtype=np.int64)))
        Q = (p.Q / lattice.world.resolution) if p.Q is not None else d_se
        self.query = Query(lattice, tuple(start), tuple(goal), d_se, free, Q)
        self.s_flat, self.g_flat = lattice.flat(start), lattice.flat(goal)
        self.seed64 = int(seed) & 0xFFFFFFFFFFFFFFFF
        self.mask = np.ascontiguousarray(lattice.move_mask.ravel())
        self.strides = lattice.strides.astype(np.int64)
        self.mlen = np.linalg.norm(lattice.offsets, axis=1)  # spacings
        self.cstrides = lattice.cstrides
        self.cost = CostModel(lattice, goal, p.cost_weights(), p.field(), d_se)
        self._heuristic(goal)
        self._field(goal, d_se)
        # the segment shifts (planner.segment_shift) serve the flight cost's terms; on the
        # length the shortcut pass already does what a shift could
        self.shift = bool(p.shift and self.cost.weights.flight)
        self.repairs = min(p.repairs, p.ants) if self.shift else 1
        self.where = np.full(self.query.n_nodes if self.shift else 1, -1, dtype=np.int32)
        # made here, before the repairs' threads share it
        self.rays = lattice.rays if p.shortcut else None
        self.pool: ThreadPoolExecutor | None = None  # the repairs' threads, made when needed
        self.scratch: queue.SimpleQueue[np.ndarray] = queue.SimpleQueue()  # their ``where``s
        tau, tau_min, tau_max = p.initial_trails(self.query)
        self.trails = Pheromone(tau, p.alpha, tau_min, tau_max)
        del tau
        if p.restart:
            self.trails.keep_initial()
        self._buffers(free)
        self.best_len, self.best_path, self.best_raw = math.inf, None, math.inf
        self.totals = {"ant_steps": 0, "backtracks": 0, "restarts": 0,
                       **{k: 0 for k in OUTCOMES}}
        # the repairs of recent iterations' best walks: walk bytes -> (out, cost)
        self.memo: dict[bytes, tuple[np.ndarray, float]] = {}
        self.walk_s = 0.0
        self.stopped_at: int | None = None  # the iteration a stagnation stop ended the run

    # -- set-up ---------------------------------------------------------------------------------
    def _heuristic(self, goal: tuple[int, ...]) -> None:
        """Eq. 6's inputs: d_je at every node (also the lower bound that drops hopeless
        ants), Eq. 5's turn table, the form and weights."""
        p = self.p
        form, a, b, eps = p.heuristic_form()
        self.goal_dist = np.ascontiguousarray(
            apf_mod.goal_distance(self.lattice.shape, goal).ravel(), dtype=np.float32)
        self.stab = self.cost.stab
        self.prune = p.prune_factor()
        self.fp = np.zeros(ants.N_FP)
        cm = self.cost
        self.ttab, ga, gc, ec = ants.step_table(ants.HEURISTIC_MODES[form], a, b, eps,
                                                self.stab, self.mlen, cm.mcl, cm.w)
        self.fp[ants.FP_GA], self.fp[ants.FP_GC], self.fp[ants.FP_EC] = ga, gc, ec
        self.fp[ants.FP_BETA] = p.beta
        self.fp[ants.FP_Q0] = p.choice_rule()
        self.fp[ants.FP_LOOPS] = 1.0 if p.loops else 0.0
        self.fp[ants.FP_COST] = 1.0 if self.cost.weights.flight else 0.0
        size = p.candidates or len(self.strides)
        self.nbr, self.nnb = ants.candidate_lists(self.mask, self.strides, self.goal_dist,
                                                  min(size, len(self.strides)))

    def _field(self, goal: tuple[int, ...], d_se: float) -> None:
        """The force factor's table and per-(node, move) codes (Eqs. 15-16), if any."""
        self.gmode, self.lut, self.codes = ants.G_NONE, np.ones(2), np.zeros(1, dtype=np.uint8)
        self.blut = (math.nan, self.lut)  # (delta, the table blended by it)
        params = self.p.field()
        if params is None:
            return
        world, nd = self.lattice.world, self.lattice.ndim
        F = apf_mod.force_field(world.occupied, goal, params, improved=self.p.improved_field,
                                nearest=world.nearest_occupied_index)
        F = F.reshape(-1, nd)
        field = np.ascontiguousarray(apf_mod.normalised(F, params.k_att * d_se),
                                     dtype=np.float32)
        del F
        self.gmode, self.lut = ants.G_CODES, force_lut(self.p.c)
        self.codes = force_codes(field, apf_mod.unit_moves(self.lattice.offsets), len(self.lut),
                                 self.mask)

    def _buffers(self, free: float) -> None:
        """The walks' rows, the step cap (see :mod:`planner.aco`) and the scratch arrays."""
        p, n_nodes = self.p, self.query.n_nodes
        self.n_trav = int(self.lattice.traversable.sum())
        self.cap_open = 2 * self.n_trav + 1  # a backtracking ant always ends within this
        self.cap = p.step_cap or min(self.cap_open, max(1000, int(10 * free)))
        self.row_max = max(min(self.cap, self.n_trav), WALK_BUFFER // p.ants)
        self.paths = self._rows(self.cap)
        self.plen = np.zeros(p.ants, dtype=np.int64)
        self.lengths = np.zeros(p.ants)
        self.counters = np.zeros((p.ants, 3), dtype=np.int64)
        self.threads = _threads(p.threads)
        self.cores = CoreChooser(self.threads)
        self.stamps = np.zeros((self.threads, n_nodes), dtype=np.int32)
        self.wheres = np.zeros((self.threads, n_nodes if p.loops else 1), dtype=np.int32)
        self.local_id = np.full(n_nodes if p.merge == "exact" else 1, -1, dtype=np.int32)

    def _row(self, cap: int) -> int:
        return min(cap, self.n_trav, self.row_max) + 1  # a walk holds distinct nodes

    def _rows(self, cap: int) -> np.ndarray:
        return np.zeros((self.p.ants, self._row(cap)), dtype=np.int32)

    # -- one iteration ----------------------------------------------------------------------------
    def walk(self, it: int) -> None:
        """Every ant of iteration ``it``, then the counts."""
        fp, tau = self.fp, self.trails
        fp[ants.FP_SCALE], fp[ants.FP_FLOOR] = tau.scale, tau.floor
        delta = self.p.delta(it)
        if self.blut[0] != delta:  # Eq. 16 blended once per iteration (force_factor's sum)
            self.blut = (delta, (1.0 - delta) + delta * self.lut)
        blut = self.blut[1]
        fp[ants.FP_BOUND] = self.prune * self.best_len
        t0 = time.perf_counter()
        cm = self.cost
        args = (it, self.seed64, self.s_flat, self.g_flat, self.cap, self.stamps, self.wheres,
                self.mask, self.strides, self.mlen, tau.x, self.goal_dist, self.stab, self.ttab,
                blut, self.codes, self.gmode, fp, self.paths, self.plen, self.lengths,
                self.counters, cm.mcl, cm.expo, cm.w, self.nbr, self.nnb)
        parallel = self.cores.parallel()
        if parallel:
            with numba.parallel_chunksize(1):
                ants.walk_colony(*args)
        else:
            ants.walk_colony_serial(*args)
        dt = time.perf_counter() - t0
        self.walk_s += dt
        steps, back, _ = (int(v) for v in self.counters.sum(axis=0))
        self.cores.record(parallel, dt, steps)
        self.totals["ant_steps"] += steps
        self.totals["backtracks"] += back
        counts = np.bincount(self.counters[:, 2], minlength=len(OUTCOMES) + 1)
        for name, code in OUTCOMES.items():
            self.totals[name] += int(counts[code])

    def iteration_best(self) -> tuple[np.ndarray | None, float]:
        """The iteration's best path (flat nodes, cost): its best walk after ``merge``, then
        the cheapest of the ``repairs`` best distinct walks after ``shortcut`` and the
        shifts."""
        p = self.p
        picks = self._best_walks()
        path, length = picks[0] if picks else (None, math.inf)
        if path is not None:
            self.best_raw = min(self.best_raw, length)
        if p.merge == "exact":
            path, length = self._merge(path, length)
        if path is None or not (p.shortcut or self.shift):
            return path, length
        return min(self._repaired([(path, length), *picks[1:]]), key=lambda pc: pc[1])

    def _best_walks(self) -> list[tuple[np.ndarray, float]]:
        """The ``repairs`` cheapest distinct walks that arrived (flat nodes, cost), cheapest
        first, ties in ant order."""
        out: list[tuple[np.ndarray, float]] = []
        seen: set[bytes] = set()
        for k in np.argsort(self.lengths, kind="stable"):
            cost = float(self.lengths[k])
            if len(out) == self.repairs or not math.isfinite(cost):
                break
            walk = self.paths[k, :self.plen[k]].copy()
            key = walk.tobytes()
            if key not in seen:
                seen.add(key)
                out.append((walk, cost))
        return out

    def _repaired(self, walks: list[tuple[np.ndarray, float]]
                  ) -> list[tuple[np.ndarray, float]]:
        """:meth:`_repair` of each walk, remembered (a converging colony's best walks often
        return after an iteration or two); those not remembered on the colony's cores."""
        keys = [w.tobytes() for w, _ in walks]
        todo = {k: wc for k, wc in zip(keys, walks, strict=True) if k not in self.memo}
        new = dict(zip(todo, self._repair_all(list(todo.values())), strict=True))
        out = [new[k] if k in new else self.memo[k] for k in keys]
        for k, v in new.items():
            if len(self.memo) >= MEMO:
                del self.memo[next(iter(self.memo))]  # the oldest
            self.memo[k] = v
        return out

    def _repair_all(self, walks: list[tuple[np.ndarray, float]]
                    ) -> list[tuple[np.ndarray, float]]:
        """The repairs of several walks at once: one thread each, up to ``threads`` (the
        kernels release the GIL; each thread takes a ``where`` of its own)."""
        if self.threads < 2 or len(walks) < 2:
            return [self._repair(w, c, self.where) for w, c in walks]
        if self.pool is None:
            self.pool = ThreadPoolExecutor(self.threads, thread_name_prefix="repair")
            self.scratch.put(self.where)
            for _ in range(self.threads - 1):
                self.scratch.put(np.full_like(self.where, -1))

        def one(walk: tuple[np.ndarray, float]) -> tuple[np.ndarray, float]:
            where = self.scratch.get()
            try:
                return self._repair(*walk, where)
            finally:
                self.scratch.put(where)

        return list(self.pool.map(one, walks))

    def close(self) -> None:
        """Let the repairs' threads go."""
        if self.pool is not None:
            self.pool.shutdown()
            self.pool = None

    def _merge(self, path: np.ndarray | None, cost: float) -> tuple[np.ndarray | None, float]:
        """CMSA's merge: the shortest chain through the nodes of every walk of this iteration
        (arrived or not) and of the best-so-far path; under the flight cost, kept only when
        it costs less than the iteration's best walk."""
        extra = np.array([self.g_flat], dtype=np.int32)
        if self.best_path is not None:
            extra = np.concatenate([self.best_path, extra])
        joined = join_walks(self.paths, self.plen, extra, self.mask, self.strides, self.mlen,
                            self.local_id)
        if not len(joined):
            return path, cost
        c = self.path_cost(joined)
        return (joined, c) if path is None or c < cost else (path, cost)

    def path_cost(self, flat_path: np.ndarray) -> float:
        """The cost (spacings) the colony minimises of a path of flat nodes."""
        cm = self.cost
        row = np.ascontiguousarray(flat_path, dtype=np.int64)
        return float(walk_cost(row, len(row), self.strides, self.mlen, cm.stab, cm.mcl,
                               cm.expo, cm.w))

    def _repair(self, flat_path: np.ndarray, cost: float,
                where: np.ndarray) -> tuple[np.ndarray, float]:
        """A path after the shortcut pass, then the segment shifts, and its cost. The
        shortcut is kept only when it lowers the cost (it always shortens; under the flight
        cost a straight chain may turn more); a shift is made only when it does. Every
        iteration's best gets them: a raw walk rarely beats a best path that had them."""
        if self.p.shortcut:
            out = np.ascontiguousarray(self.lattice.unflat(flat_path).astype(np.int64))
            out = shortcut_rays(out, self.rays, self.cstrides, self.p.shortcut_window,
                                50)
            flat = (out @ self.cstrides).astype(np.int32)
            c = self.path_cost(flat)
            if c < cost:
                flat_path, cost = flat, c
        if self.shift:
            out = shift_path(self.cost, self.lattice.unflat(flat_path), SHIFT_WINDOW,
                             SHIFT_PASSES, where)
            flat = (out @ self.cstrides).astype(np.int32)
            c = self.path_cost(flat)
            if c < cost:
                flat_path, cost = flat, c
        return flat_path, cost

    def offer(self, path: np.ndarray | None, length: float) -> bool:
        """Whether ``path`` is a new best (and keep it if so)."""
        if path is None or not length < self.best_len - 1e-9:
            return False
        self.best_len, self.best_path = length, path
        return True

    def adapt_cap(self) -> None:
        """The automatic step cap after an iteration: from the best path once there is one,
        doubled while ants hit it and none arrived; the walk rows follow it."""
        if self.p.step_cap:
            return
        if self.best_path is not None:
            f = self.p.cap_factor
            self.cap = min(self.cap_open, max(int(f * len(self.best_path)),
                                              int(f * self.query.free) + 4))
        elif (self.counters[:, 2] == ants.CAPPED).any():
            self.cap = min(self.cap_open, 2 * self.cap)  # let them walk farther
        want = self._row(self.cap)
        if want > self.paths.shape[1] or 4 * want < self.paths.shape[1]:
            self.paths = None
            self.paths = self._rows(self.cap)

    # -- the answer -------------------------------------------------------------------------------
    def result(self, history: list[float]) -> Search:
        p, res = self.p, self.lattice.world.resolution
        stats = {**self.totals, "step_cap": int(self.cap), "threads": self.threads,
                 "parallel_iterations": self.cores.used[True],
                 "walk_parallel_s": round(self.cores.seconds[True], 6),
                 "walk_s": round(self.walk_s, 6), "stopped_at": self.stopped_at,
                 # None when no ant arrived (the merge alone found the path)
                 "colony_length_m": (self.best_raw * res if math.isfinite(self.best_raw)
                                     else None),
                 "merge": p.merge, "loops": bool(p.loops), "shortcut": bool(p.shortcut),
                 "shift": self.shift, "repairs": self.repairs,
                 "q0": p.q0, "cost": self.cost.weights.cost, **p.extra_stats()}
        if self.best_path is None:
            return Search(history=history, stats=stats,
                          message=f"no path: no ant reached the goal in {len(history)} "
                                  f"iterations of {p.ants} ants")
        final = history[-1]
        conv = next(i for i, h in enumerate(history, start=1) if h <= final + 1e-9)
        return Search(path=self.lattice.unflat(self.best_path), history=history,
                      converged_iteration=conv, stats=stats)

