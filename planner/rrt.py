"""RRT and RRT* in continuous space (LaValle 1998; Karaman and Frazzoli 2011).

Samples are drawn uniformly in the world box cut to the altitude band (a 2-D world: its
plane), with a goal bias. A new vertex is the nearest vertex stepped at most ``step_m``
towards the sample; an edge is accepted when the straight segment passes
:func:`planner.graph_search.segment_clear` (the rule of ``Lattice.segment_ok``: at least d_min
from every occupied node along its whole length, exactly). RRT stops at the first vertex
that sees the goal; RRT* chooses the cheapest parent among the vertices within
r_n = min(step, gamma (log n / n)^(1/d)), rewires them through the new vertex, and keeps
going for all its samples, so its best length never grows from one sample to the next.

Where a lattice corridor is lined with nodes exactly d_min from the walls, the continuous
free space is a knife edge there (zero width): the lattice planners pass, sampling cannot.

All random numbers come from one ``numpy.random.default_rng(seed)`` draw of shape
(samples, ndim + 1) made up front: the same seed gives the same tree, and a longer run
repeats a shorter one before going on. OMPL (PyPI ``ompl``) installs cleanly, but its
seed is process-global and can be set only once, so runs in one process would not repeat.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from planner import graph_search as gs
from planner.api import register
from planner.errors import check_option
from planner.lattice import Lattice
from planner.result import Search

MIN_STEP_M = 1e-3  # the finest a world's nodes may be apart (planner.scenario.MIN_RESOLUTION)
CHUNK = 1000  # samples between progress reports


@dataclass(frozen=True)
class RRTParams:
    """``samples``: the budget; ``step_m``: longest new edge (default 4 x resolution);
    ``goal_bias``: share of samples replaced by the goal."""

    samples: int = 200_000
    step_m: float | None = None
    goal_bias: float = 0.05

    def __post_init__(self) -> None:
        check_option(isinstance(self.samples, int) and self.samples >= 1, "samples",
                     f"must be a positive integer, got {self.samples!r}")
        check_option(self.step_m is None or (MIN_STEP_M <= self.step_m
                                             and math.isfinite(self.step_m)),
                     "step_m", f"must be at least {MIN_STEP_M:g} m, got {self.step_m!r}")
        check_option(0.0 <= self.goal_bias <= 1.0, "goal_bias",
                     f"must be in [0, 1], got {self.goal_bias!r}")


@dataclass(frozen=True)
class RRTStarParams(RRTParams):
    """RRT* also rewires within gamma (log n / n)^(1/d) (``gamma_m``: default from the free
    volume, Karaman and Frazzoli's bound)."""

    samples: int = 20_000
    gamma_m: float | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        check_option(self.gamma_m is None or self.gamma_m > 0, "gamma_m",
                     f"must be > 0, got {self.gamma_m!r}")


@njit(cache=True)
def _clear(occ, clr, shape, res, d_min, V, a, b):
    return gs.segment_clear(occ, clr, shape, res, V[a, 0], V[a, 1], V[a, 2], V[b, 0], V[b, 1],
                            V[b, 2], d_min)


@njit(cache=True)
def _dist(V, a, b):
    return math.sqrt((V[a, 0] - V[b, 0]) ** 2 + (V[a, 1] - V[b, 1]) ** 2
                     + (V[a, 2] - V[b, 2]) ** 2)


@njit(cache=True)
def _reparent(parent, child, sibling, x, p):
    # unlink x from its old parent's child list, link it under p
    old = parent[x]
    if old >= 0:
        if child[old] == x:
            child[old] = sibling[x]
        else:
            c = child[old]
            while sibling[c] != x:
                c = sibling[c]
            sibling[c] = sibling[x]
    parent[x] = p
    sibling[x] = child[p]
    child[p] = x


@njit(cache=True)
def _propagate(cost, child, sibling, stack, x, delta):
    # subtract delta from the costs of every descendant of x
    top = 0
    c = child[x]
    while c >= 0:
        stack[top] = c
        top += 1
        c = sibling[c]
    while top > 0:
        top -= 1
        u = stack[top]
        cost[u] -= delta
        c = child[u]
        while c >= 0:
            stack[top] = c
            top += 1
            c = sibling[c]


@njit(cache=True)
def _cell(V, x, lo, cell, dims):
    c = 0
    for i in range(3):
        k = min(dims[i] - 1, max(0, int((V[x, i] - lo[i]) / cell)))
        c = c * dims[i] + k
    return c


@njit(cache=True)
def _cell_xyz(V, x, lo, cell, dims):
    out = np.empty(3, dtype=np.int64)
    for i in range(3):
        out[i] = min(dims[i] - 1, max(0, int((V[x, i] - lo[i]) / cell)))
    return out


@njit(cache=True)
def _nearest_brute(V, n, x):
    best, bd = 0, math.inf
    for v in range(n):
        if v != 1:
            d = _dist(V, v, x)
            if d < bd:
                best, bd = v, d
    return best, bd


@njit(cache=True)
def _nearest(V, n, x, lo, cell, dims, head, nxt):
    """Nearest tree vertex to V[x] (brute force while the tree is small, then rings of
    buckets of side ``cell``: after ring R every unseen vertex is at least R cells away)."""
    if n < 512:
        return _nearest_brute(V, n, x)
    best, bd = 0, math.inf
    c = _cell_xyz(V, x, lo, cell, dims)
    rmax = max(dims[0], max(dims[1], dims[2]))
    visited = 0
    for r in range(rmax + 1):
        if visited > n:  # a sparse tree far away: scanning it all is cheaper
            return _nearest_brute(V, n, x)
        for i in range(max(0, c[0] - r), min(dims[0], c[0] + r + 1)):
            for j in range(max(0, c[1] - r), min(dims[1], c[1] + r + 1)):
                for k in range(max(0, c[2] - r), min(dims[2], c[2] + r + 1)):
                    if max(abs(i - c[0]), max(abs(j - c[1]), abs(k - c[2]))) != r:
                        continue
                    visited += 1
                    v = head[(i * dims[1] + j) * dims[2] + k]
                    while v >= 0:
                        d = _dist(V, v, x)
                        if d < bd:
                            best, bd = v, d
                        v = nxt[v]
        if bd <= r * cell:
            break
    return best, bd


@njit(cache=True)
def _within(V, x, radius, lo, cell, dims, head, nxt, skip, out):
    """Tree vertices within ``radius`` (<= cell) of V[x], except ``skip``; their count."""
    c = _cell_xyz(V, x, lo, cell, dims)
    m = 0
    for i in range(max(0, c[0] - 1), min(dims[0], c[0] + 2)):
        for j in range(max(0, c[1] - 1), min(dims[1], c[1] + 2)):
            for k in range(max(0, c[2] - 1), min(dims[2], c[2] + 2)):
                v = head[(i * dims[1] + j) * dims[2] + k]
                while v >= 0:
                    if v != skip and _dist(V, v, x) <= radius:
                        out[m] = v
                        m += 1
                    v = nxt[v]
    return m


@njit(cache=True)
def rrt_kernel(occ, clr, shape, res, d_min, lo, span, draws, ndim, goal_bias, step, star,
               gamma, V, parent, cost, child, sibling, stack, seen, near, near_ok, state,
               history, it0, it1, cell, dims, head, nxt):
    """Run samples it0..it1-1. V[0] is the start, V[1] the goal (not a tree vertex).

    ``state`` = [vertex count, best goal parent, goal candidates count]; ``seen`` lists the
    vertices that see the goal within ``step``. ``history[i]``: best length after sample i.
    """
    n = state[0]
    for it in range(it0, it1):
        x = n
        _sample(V, x, draws, it, ndim, goal_bias, lo, span)
        # nearest vertex (index 1, the goal, is not in the tree)
        best, bd = _nearest(V, n, x, lo, cell, dims, head, nxt)
        if bd <= 1e-12:
            history[it] = history[it - 1] if it > 0 else math.inf
            continue
        if bd > step:
            f = step / bd
            for i in range(3):
                V[x, i] = V[best, i] + f * (V[x, i] - V[best, i])
        if not _clear(occ, clr, shape, res, d_min, V, best, x):
            history[it] = history[it - 1] if it > 0 else math.inf
            continue
        p, cx = best, cost[best] + _dist(V, best, x)
        m = 0
        if star:  # the cheapest parent among the vertices within the shrinking radius
            r = step
            if n > 2:
                r = min(step, gamma * (math.log(n - 1) / (n - 1)) ** (1.0 / ndim))
            m = _within(V, x, r, lo, cell, dims, head, nxt, best, near)
            for k in range(m):
                v = near[k]
                c = cost[v] + _dist(V, v, x)
                near_ok[k] = False
                if c < cx and _clear(occ, clr, shape, res, d_min, V, v, x):
                    near_ok[k] = True
                    p, cx = v, c
        parent[x], cost[x], child[x] = -1, cx, -1
        _reparent(parent, child, sibling, x, p)
        b = _cell(V, x, lo, cell, dims)
        nxt[x], head[b] = head[b], x
        n += 1
        if star:
            _rewire(occ, clr, shape, res, d_min, V, x, p, cx, m, near, near_ok, cost, parent,
                    child, sibling, stack)
        history[it] = _best_to_goal(occ, clr, shape, res, d_min, V, x, step, cost, seen, state)
        state[0] = n
        if not star and state[2] > 0:
            return it + 1
    state[0] = n
    return it1


@njit(cache=True)
def _sample(V, x, draws, it, ndim, goal_bias, lo, span):
    """Sample ``it`` into V[x]: the goal with probability goal_bias, else uniform in the box."""
    if draws[it, ndim] < goal_bias:
        V[x, 0], V[x, 1], V[x, 2] = V[1, 0], V[1, 1], V[1, 2]
    else:
        for i in range(3):
            u = draws[it, i] if i < ndim else 0.0
            V[x, i] = lo[i] + u * span[i]


@njit(cache=True)
def _rewire(occ, clr, shape, res, d_min, V, x, p, cx, m, near, near_ok, cost, parent, child,
            sibling, stack):
    """RRT*: the neighbours that are cheaper to reach through the new vertex x hang from it
    now, with their subtrees."""
    for k in range(m):
        v = near[k]
        if v == p:
            continue
        c = cx + _dist(V, x, v)
        if c < cost[v] and (near_ok[k] or _clear(occ, clr, shape, res, d_min, V, x, v)):
            delta = cost[v] - c
            _reparent(parent, child, sibling, v, x)
            cost[v] = c
            _propagate(cost, child, sibling, stack, v, delta)


@njit(cache=True)
def _best_to_goal(occ, clr, shape, res, d_min, V, x, step, cost, seen, state):
    """Whether the new vertex x sees the goal, then the best length to the goal so far
    (its last vertex in state[1])."""
    dg = _dist(V, x, 1)
    if dg <= step and _clear(occ, clr, shape, res, d_min, V, x, 1):
        seen[state[2]] = x
        state[2] += 1
    bestlen = math.inf
    for k in range(state[2]):
        v = seen[k]
        c = cost[v] + _dist(V, v, 1)
        if c < bestlen:
            bestlen, state[1] = c, v
    return bestlen


def _gamma(lattice: Lattice, span: np.ndarray, ndim: int) -> float:
    # Karaman & Frazzoli: gamma > (2 (1 + 1/d))^(1/d) (mu(X_free) / zeta_d)^(1/d); 1.1 x that
    free = float((~lattice.world.occupied).mean())
    vol = float(np.prod(span[:ndim])) * free
    zeta = math.pi if ndim == 2 else 4.0 / 3.0 * math.pi
    return 1.1 * (2.0 * (1.0 + 1.0 / ndim)) ** (1.0 / ndim) * (vol / zeta) ** (1.0 / ndim)


def _run(lattice: Lattice, start: tuple[int, ...], goal: tuple[int, ...], seed: int, progress,
         params: RRTParams, star: bool) -> Search:
    w = lattice.world
    nd = w.ndim
    res = float(w.resolution)
    lo, span = _box(lattice)
    step = float(params.step_m) if params.step_m is not None else 4.0 * res
    gamma = float(getattr(params, "gamma_m", None) or _gamma(lattice, span, nd))
    k = int(params.samples)
    draws = np.random.default_rng(seed).random((k, nd + 1))
    tree = _Tree(k, start, goal, res, nd)
    V, state, history = tree.V, tree.state, np.full(k, np.inf)
    cell, dims, head, nxt = _buckets(V, lo, span, step, k)
    c = lattice.constraints
    occ = w.occupied.ravel()
    clr = np.ascontiguousarray(w.clearance, dtype=float).ravel()
    sh = gs.shape3(lattice)
    # the start may see the goal straight away (plain RRT is then done)
    if np.linalg.norm(V[0] - V[1]) <= step and gs.SegmentChecker(lattice).ok(V[0, :nd],
                                                                             V[1, :nd]):
        tree.seen[0], state[1], state[2] = 0, 0, 1
    done = 0
    if star or state[2] == 0:
        while done < k:
            end = min(k, done + CHUNK)
            done = rrt_kernel(occ, clr, sh, res, float(c.d_min), lo, span, draws, nd,
                              params.goal_bias, step, star, gamma, V, tree.parent, tree.cost,
                              tree.child, tree.sibling, tree.stack, tree.seen, tree.near,
                              tree.near_ok, state, history, done, end, cell, dims, head, nxt)
            if progress is not None:
                progress(done, k)
            if not star and state[2] > 0:
                break
        history = history[:done]
    else:
        history = np.array([float(np.linalg.norm(V[0] - V[1]))])
    stats = {"vertices": int(state[0]) - 1, "samples_used": int(done), "step_m": step}
    if star:
        stats["gamma_m"] = gamma
    if state[2] == 0:
        return Search(history=list(history), stats=stats,
                      message=f"no path: {done} samples did not reach the goal")
    best = history[-1]
    conv = int(np.argmax(history <= best)) + 1 if len(history) else 0
    return Search(points=tree.path(nd), history=list(history), converged_iteration=conv,
                  stats=stats)


def _box(lattice: Lattice) -> tuple[np.ndarray, np.ndarray]:
    """The sampling box (lower corner and extent, metres, 3 values): the world, within the
    altitude band in 3-D."""
    w, c = lattice.world, lattice.constraints
    ext = np.zeros(3)
    ext[:w.ndim] = w.extent
    lo = np.zeros(3)
    hi = ext.copy()
    if w.ndim == 3:
        lo[2], hi[2] = max(0.0, c.h_min), min(ext[2], c.h_max)
    return lo, hi - lo


class _Tree:
    """The arrays of a tree of up to k samples: V[0] the start, V[1] the goal (not a vertex);
    ``state`` = [vertex count, best goal parent, goal candidates count]."""

    def __init__(self, k: int, start: tuple[int, ...], goal: tuple[int, ...], res: float,
                 nd: int) -> None:
        self.V = np.zeros((k + 2, 3))
        self.V[0, :nd] = np.asarray(start, dtype=float) * res
        self.V[1, :nd] = np.asarray(goal, dtype=float) * res
        self.parent = np.full(k + 2, -1, dtype=np.int64)
        self.child = np.full(k + 2, -1, dtype=np.int64)
        self.sibling = np.full(k + 2, -1, dtype=np.int64)
        self.cost = np.zeros(k + 2)
        self.stack = np.zeros(k + 2, dtype=np.int64)
        self.seen = np.zeros(k + 2, dtype=np.int64)
        self.near = np.zeros(k + 2, dtype=np.int64)
        self.near_ok = np.zeros(k + 2, dtype=np.bool_)
        self.state = np.array([2, -1, 0], dtype=np.int64)

    def path(self, nd: int) -> np.ndarray:
        """Start to goal through the best goal parent, without a repeated point (a goal sample
        within reach puts a vertex on the goal itself)."""
        chain = [1, int(self.state[1])]
        while chain[-1] != 0:
            chain.append(int(self.parent[chain[-1]]))
        pts = self.V[chain[::-1], :nd].copy()
        keep = np.ones(len(pts), dtype=bool)
        keep[1:] = np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-9
        return pts[keep]


def _buckets(V: np.ndarray, lo: np.ndarray, span: np.ndarray, step: float, k: int
             ) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """Buckets of side >= step (so the rewiring radius spans at most one bucket each way),
    at most ~4 M of them: (side, counts per axis, first vertex per bucket, next vertex), the
    start in its bucket."""
    cell = step
    while np.prod(np.floor(span / cell) + 1) > 4e6:
        cell *= 2.0
    dims = (np.floor(span / cell) + 1).astype(np.int64)
    head = np.full(int(np.prod(dims)), -1, dtype=np.int64)
    nxt = np.full(k + 2, -1, dtype=np.int64)
    head[_cell(V, 0, lo, cell, dims)] = 0
    return cell, dims, head, nxt


@register("rrt", params=RRTParams)
def rrt(lattice: Lattice, start: tuple[int, ...], goal: tuple[int, ...], *, seed: int = 1,
        progress=None, params: RRTParams | None = None) -> Search:
    return _run(lattice, start, goal, seed, progress, params or RRTParams(), star=False)


@register("rrt-star", params=RRTStarParams)
def rrt_star(lattice: Lattice, start: tuple[int, ...], goal: tuple[int, ...], *, seed: int = 1,
             progress=None, params: RRTStarParams | None = None) -> Search:
    return _run(lattice, start, goal, seed, progress, params or RRTStarParams(), star=True)
