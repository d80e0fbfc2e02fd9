"""Theta*: any-angle A* on the lattice (Nash, Daniel, Koenig and Felner, 2007).

Like A*, but a node may take its parent's parent as its own parent when the straight segment
between them is flyable: inside the world and the band, and at least d_min from every
occupied node along its whole length, checked exactly
(:func:`planner.graph_search.segment_clear`, the rule of ``Lattice.segment_ok``).

Taking the grandparent never costs more than the grid edge (triangle inequality), and the
Euclidean heuristic is consistent, so the length found is at most the lattice optimum (A*'s).
``path`` is the node list; consecutive nodes are joined by straight segments.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from planner import graph_search as gs
from planner.api import register
from planner.lattice import Lattice
from planner.result import Search


@njit(cache=True)
def _sight(occ, clr, shape, res, d_min, a, b):
    ai, aj, ak = gs.unflat3(a, shape)
    bi, bj, bk = gs.unflat3(b, shape)
    return gs.segment_clear(occ, clr, shape, res, ai * res, aj * res, ak * res, bi * res,
                         bj * res, bk * res, d_min)


@njit(cache=True)
def theta_kernel(mask, strides, steps, shape, res, occ, clr, d_min, target, g, par, pos,
                 hf, hg, hv, size, budget, checks):
    """Expand up to ``budget`` nodes; (status, size, expanded) as ``best_first``."""
    nm = strides.size
    expanded = 0
    cap = hf.size
    while size > 0:
        if size + nm > cap:
            return gs.HEAP_FULL, size, expanded
        u, size = gs.iheap_pop(hf, hg, hv, pos, size)
        expanded += 1
        if u == target:
            return gs.FOUND, size, expanded
        pu = par[u]
        bits = mask[u]
        for m in range(nm):
            if not (bits >> m) & 1:
                continue
            v = u + strides[m]
            if pos[v] == gs.OPEN_CLOSED:
                continue
            ng, pv = g[u] + steps[m], u
            if pu != u:
                via = g[pu] + gs.euclid(pu, v, shape, res)
                # the grandparent is never worse than the grid edge; if it cannot improve v,
                # neither can the edge, and the costly sight check is skipped
                if via >= g[v]:
                    continue
                checks[0] += 1
                if _sight(occ, clr, shape, res, d_min, pu, v):
                    ng, pv = via, pu
            if ng < g[v]:
                g[v] = ng
                par[v] = pv
                size = gs.iheap_set(hf, hg, hv, pos, size, v, ng + gs.euclid(v, target, shape, res),
                                 ng)
        if expanded >= budget:
            return gs.RUNNING, size, expanded
    return gs.EXHAUSTED, size, expanded


@register("theta")
def theta(lattice: Lattice, start: tuple[int, ...], goal: tuple[int, ...], *, seed: int = 0,
          progress=None, params=None) -> Search:
    w = lattice.world
    mask, g, par, pos = gs.node_arrays(lattice)
    s, t = lattice.flat(start), lattice.flat(goal)
    hf, hg, hv = gs.new_heap(1024)
    res = float(w.resolution)
    sh = gs.shape3(lattice)
    g[s], par[s] = 0.0, s
    size = gs.iheap_set(hf, hg, hv, pos, 0, s, float(gs.euclid(s, t, sh, res)), 0.0)
    checks = np.zeros(1, dtype=np.int64)
    args = (mask, lattice.strides.astype(np.int64), lattice.step_lengths.astype(np.float64), sh,
            res, w.occupied.ravel(), np.ascontiguousarray(w.clearance, dtype=float).ravel(),
            float(lattice.constraints.d_min), t, g, par, pos)
    status, expanded = gs.drive(theta_kernel, args, (hf, hg, hv), size, (checks,), progress,
                                int(lattice.traversable.sum()))
    if status != gs.FOUND:
        return Search(message="no path: the goal is not reachable from the start")
    return Search(path=lattice.unflat(gs.chain(par, s, t)),
                  stats={"expanded": expanded, "sight_checks": int(checks[0])})
