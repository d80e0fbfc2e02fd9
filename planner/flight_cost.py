"""The flight cost: what a lattice shortest-path search does not optimise, and where an ant
colony with the paper's turn-aware heuristic (Eqs. 5-6) and potential field (Eqs. 11-14) can
earn its place (``docs/decisions.md`` D6).

For a path of lattice moves, in lattice spacings (reported in metres)::

    C = sum_moves d_ij                                    length
      + w_turn    sum_interior s_i                        Eq. (5): s = 1 - cos(theta) per inflection
      + w_climb   sum_moves max(dz, 0)                    climb energy
      + w_descent sum_moves max(-dz, 0)                   descent
      + w_clear   sum_moves e(j) d_ij                     clearance exposure

where e(j) is the improved potential of the node entered, U_rep of Eq. (11) plus U_add of
Eq. (13) (the potential whose negative gradient is the field of Eqs. 12-13), divided by
k_att d(s, e) as the field is (decisions P2): e = [1/2 k_rep (1/rho - 1/d0)^2 d_g^lam
(rho <= d0) + k_add / (2 rho^2) (rho <= d_a)] / (k_att d_se). Every term is >= 0, so the
cost is additive over moves given the incoming move, and :func:`flight_optimum` (Dijkstra over
(node, incoming move) states) is its exact optimum on the lattice.

``cost = "length"`` is the plain length; the breakdown is still reported.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy import ndimage

from planner import apf as apf_mod
from planner.api import register
from planner.costs import CostWeights
from planner.lattice import Lattice
from planner.path_repair import move_of
from planner.result import Search

# weights of the packed array the kernels read
W_TURN, W_CLIMB, W_DESCENT, W_CLEAR = range(4)
MAX_STATES = 80_000_000  # the exact reference's (node, move) states: ~1 GB of arrays at most


def exposure(lattice: Lattice, goal: tuple[int, ...],
             field: apf_mod.FieldParams | None = None) -> np.ndarray:
    """e at every node (flat float32, spacings): Eqs. (11) + (13)'s potential / (k_att d_se)
    with the colony's field gains, from the nearest occupied node's distance."""
    p = field or apf_mod.FieldParams()
    occ = lattice.world.occupied
    shape = lattice.shape
    if not occ.any():
        return np.zeros(int(np.prod(shape)), dtype=np.float32)
    rho = ndimage.distance_transform_edt(~occ)
    d_g = apf_mod.goal_distance(shape, goal)
    e = np.zeros(shape)
    with np.errstate(divide="ignore", invalid="ignore"):
        rep = (rho > 0) & (rho <= p.d0)
        e[rep] = 0.5 * p.k_rep * (1.0 / rho[rep] - 1.0 / p.d0) ** 2 * d_g[rep] ** p.lam
        add = (rho > 0) & (rho <= p.d_a)
        e[add] += p.k_add / (2.0 * rho[add] ** 2)
    return e.ravel().astype(np.float32)


def scale_exposure(e: np.ndarray, k_att: float, d_se: float) -> np.ndarray:
    """e / (k_att d_se): the potential in the units the field is normalised by (P2)."""
    return (e / np.float32(max(1e-12, k_att * d_se))).astype(np.float32)


def climb_costs(lattice: Lattice, w: np.ndarray) -> np.ndarray:
    """Per move, the weighted climb (w_climb dz) or descent (w_descent |dz|) in spacings;
    0 in 2-D."""
    if lattice.ndim < 3:
        return np.zeros(len(lattice.offsets))
    dz = lattice.offsets[:, 2].astype(np.float64)
    return np.where(dz > 0, w[W_CLIMB] * dz, -w[W_DESCENT] * dz)


# -- the cost of a path ------------------------------------------------------------------------
@njit(cache=True)
def step_cost(m_in, m, j, mlen, stab, mcl, expo, w):
    """Eq. (5)'s turn, the climb or descent (``mcl[m]``, weighted: :func:`climb_costs`) and
    the exposure of move ``m`` entering node ``j`` after move ``m_in`` (-1: none), without
    the length (spacings)."""
    c = mcl[m]
    if m_in >= 0:
        c += w[W_TURN] * stab[m_in, m]
    if w[W_CLEAR] > 0.0:
        c += w[W_CLEAR] * expo[j] * mlen[m]
    return c


@njit(cache=True)
def walk_terms(row, n, strides, mlen, stab, mcl, expo, w, out):
    """The terms of the walk ``row[0 .. n-1]`` (flat nodes) into ``out``: length, turn,
    climb + descent, exposure (spacings, each weighted); returns their sum."""
    for t in range(4):
        out[t] = 0.0
    prev = -1
    for d in range(1, n):
        m = move_of(strides, row[d] - row[d - 1])
        out[0] += mlen[m]
        if prev >= 0:
            out[1] += w[W_TURN] * stab[prev, m]
        out[2] += mcl[m]
        if w[W_CLEAR] > 0.0:
            out[3] += w[W_CLEAR] * expo[row[d]] * mlen[m]
        prev = m
    return out[0] + out[1] + out[2] + out[3]


@njit(cache=True, nogil=True)  # the colony's repairs run in threads
def walk_cost(row, n, strides, mlen, stab, mcl, expo, w):
    """:func:`walk_terms`' sum: the walk's cost (its length when every weight is 0)."""
    out = np.empty(4)
    return walk_terms(row, n, strides, mlen, stab, mcl, expo, w, out)


class CostModel:
    """The arrays every cost kernel reads for one query, and the cost of a path of nodes."""

    def __init__(self, lattice: Lattice, goal: tuple[int, ...], weights: CostWeights,
                 field: apf_mod.FieldParams | None = None, d_se: float = 1.0) -> None:
        from planner.aco import turn_table

        self.lattice, self.weights = lattice, weights
        self.w = weights.packed()
        self.strides = lattice.strides.astype(np.int64)
        self.mlen = np.linalg.norm(lattice.offsets, axis=1)
        self.stab = turn_table(lattice.offsets)
        self.mcl = climb_costs(lattice, self.w)
        if weights.flight and weights.w_clear > 0:
            f = field or apf_mod.FieldParams()
            self.expo = scale_exposure(exposure(lattice, goal, f), f.k_att, d_se)
        else:
            self.expo = np.zeros(1, dtype=np.float32)

    def terms(self, nodes: np.ndarray) -> np.ndarray:
        """(length, turn, climb, clearance, total) of a path of nodes (N, ndim), spacings."""
        nodes = np.asarray(nodes, dtype=np.int64)
        flat = np.ravel_multi_index(tuple(nodes.T), self.lattice.shape).astype(np.int64)
        out = np.empty(4)
        total = walk_terms(flat, len(flat), self.strides, self.mlen, self.stab, self.mcl,
                           self.expo, self.w, out)
        return np.append(out, total)

    def report(self, nodes: np.ndarray) -> dict[str, float | str]:
        """The plan JSON's ``cost`` (metres): the kind, the total and its terms."""
        res = self.lattice.world.resolution
        length, turn, climb, clear, total = self.terms(nodes) * res
        if not self.weights.flight:
            total = length
        return {"kind": self.weights.cost, "total_m": float(total), "length_m": float(length),
                "turn_m": float(turn), "climb_m": float(climb), "clearance_m": float(clear)}


def score(lattice: Lattice, start: tuple[int, ...], goal: tuple[int, ...], nodes: np.ndarray,
          weights: CostWeights, field: apf_mod.FieldParams | None = None) -> float:
    """The flight cost (metres) of a path of nodes under ``weights``, as the colony counts it
    (exposure scaled by k_att d(start, goal))."""
    d_se = float(np.linalg.norm(np.subtract(goal, start)))
    model = CostModel(lattice, goal, CostWeights(**{**weights.__dict__, "cost": "flight"}),
                      field, d_se)
    return float(model.terms(nodes)[4] * lattice.world.resolution)


# -- the exact reference: Dijkstra over (node, incoming move) ----------------------------------
@njit(cache=True)
def _push(hk, hs, size, key, s):
    i = size
    while i > 0:
        p = (i - 1) >> 1
        if hk[p] <= key:
            break
        hk[i], hs[i] = hk[p], hs[p]
        i = p
    hk[i], hs[i] = key, s
    return size + 1


@njit(cache=True)
def _pop(hk, hs, size):
    key, s = hk[0], hs[0]
    size -= 1
    if size > 0:
        k, v = hk[size], hs[size]
        i = 0
        while True:
            c = 2 * i + 1
            if c >= size:
                break
            if c + 1 < size and hk[c + 1] < hk[c]:
                c += 1
            if hk[c] >= k:
                break
            hk[i], hs[i] = hk[c], hs[c]
            i = c
        hk[i], hs[i] = k, v
    return key, s, size


@njit(cache=True)
def state_dijkstra(mask, strides, mlen, stab, mcl, expo, w, source, goal, dist, pred, hk, hs,
                   size):
    """Dijkstra over states s = node * (M + 1) + incoming move (M: none, the source) with the
    cost of :func:`step_cost`; a lazy binary heap (stale entries skipped). Resumable: returns
    (status, size, goal state): 1 found, 2 exhausted, 3 heap full (grow, call again)."""
    nm = strides.shape[0]
    ns = nm + 1
    while size > 0:
        if size + nm > hk.shape[0]:
            return 3, size, -1
        key, s, size = _pop(hk, hs, size)
        if key > dist[s]:
            continue
        u = s // ns
        m_in = s % ns
        if u == goal:
            return 1, size, s
        prev = m_in if m_in < nm else -1
        bits = mask[u]
        for m in range(nm):
            if (bits >> np.uint32(m)) & np.uint32(1) == 0:
                continue
            v = u + strides[m]
            c = key + mlen[m] + step_cost(prev, m, v, mlen, stab, mcl, expo, w)
            t = v * ns + m
            if c < dist[t]:
                dist[t] = c
                pred[t] = m_in
                size = _push(hk, hs, size, c, t)
    return 2, size, -1


def flight_optimum(model: CostModel, start: tuple[int, ...], goal: tuple[int, ...]
                   ) -> tuple[np.ndarray | None, float]:
    """The exact optimum of the model's cost from ``start`` to ``goal``: (nodes, cost in
    spacings), (None, inf) when unreachable. Raises MemoryError above MAX_STATES states."""
    lat = model.lattice
    nm = len(lat.offsets)
    n_states = int(np.prod(lat.shape)) * (nm + 1)
    if n_states > MAX_STATES:
        raise MemoryError(f"{n_states:,} states exceed {MAX_STATES:,}")
    s, g = lat.flat(start), lat.flat(goal)
    dist = np.full(n_states, np.inf)
    pred = np.full(n_states, -1, dtype=np.int8)
    hk, hs = np.empty(1 << 16), np.empty(1 << 16, dtype=np.int64)
    src = s * (nm + 1) + nm
    dist[src] = 0.0
    hk[0], hs[0], size = 0.0, src, 1
    mask = lat.move_mask.ravel()
    while True:
        status, size, t = state_dijkstra(mask, model.strides, model.mlen, model.stab,
                                         model.mcl, model.expo, model.w, s, g, dist, pred,
                                         hk, hs, size)
        if status != 3:
            break
        hk = np.concatenate([hk, np.empty_like(hk)])
        hs = np.concatenate([hs, np.empty_like(hs)])
    if status != 1:
        return None, math.inf
    return lat.unflat(_chain(t, pred, model.strides, nm)), float(dist[t])


def _chain(t: int, pred: np.ndarray, strides: np.ndarray, nm: int) -> np.ndarray:
    """Flat nodes from the source to state ``t`` along the incoming moves."""
    out = []
    while True:
        node, m = divmod(int(t), nm + 1)
        out.append(node)
        if m == nm:
            return np.array(out[::-1], dtype=np.int64)
        t = (node - int(strides[m])) * (nm + 1) + int(pred[t])


# -- the reference as a planner -----------------------------------------------------------------
@dataclass(frozen=True)
class FlightReferenceParams(apf_mod.FieldParams):
    """``dijkstra-flight``: the flight cost's weights (:class:`planner.costs.CostWeights`)
    and the field gains its exposure term is computed with (those of ``aco-apf``)."""

    w_turn: float = CostWeights.w_turn
    w_climb: float = CostWeights.w_climb
    w_descent: float = CostWeights.w_descent
    w_clear: float = CostWeights.w_clear

    def __post_init__(self) -> None:
        super().__post_init__()
        self.cost_weights()

    def cost_weights(self) -> CostWeights:
        return CostWeights("flight", self.w_turn, self.w_climb, self.w_descent, self.w_clear)

    def field(self) -> apf_mod.FieldParams:
        return apf_mod.FieldParams(self.k_att, self.k_rep, self.d0, self.lam, self.k_add,
                                   self.d_a)


@register("dijkstra-flight", params=FlightReferenceParams)
def dijkstra_flight(lattice: Lattice, start: tuple[int, ...], goal: tuple[int, ...], *,
                    seed: int = 0, progress=None,
                    params: FlightReferenceParams | None = None) -> Search:
    """The exact optimum of the flight cost: Dijkstra over (node, incoming move) states."""
    p = params or FlightReferenceParams()
    d_se = float(np.linalg.norm(np.subtract(goal, start)))
    model = CostModel(lattice, goal, p.cost_weights(), p.field(), d_se)
    try:
        nodes, cost = flight_optimum(model, start, goal)
    except MemoryError as e:
        return Search(message=f"no path: the exact flight reference does not fit ({e})")
    if progress:
        progress(1, 1)
    if nodes is None:
        return Search(message="no path: the goal is not reachable from the start")
    return Search(path=nodes, stats={"cost_m": cost * lattice.world.resolution,
                                     "states": int(np.prod(lattice.shape))
                                     * (len(lattice.offsets) + 1)})
