"""Jump point search (JPS) on the 8/26-neighbour lattice without corner cutting, 2-D and 3-D.

A* over *jump points*: from a node reached by move d, only the *natural* moves (those whose
non-zero components are a subset of d's, same signs) and the *forced* ones are tried, and
each is followed as a ray until a node where something can happen. It returns A*'s length.

Why it is exact (the rules are derived, not copied from the 2-D tables). Among the optimal
paths take one, P*, that minimises mu = sum_i i * |supp(move_i)| (bigger moves early). Let P*
enter node z by move d from p = z - d and leave by move e, not natural for d. Then e is
*prunable* at (z, d) if

  (a) a legal path p -> z + e of at most two moves is strictly shorter than |d| + |e|, which
      would shorten P* (impossible), or
  (b) |supp(e)| > |supp(d)| and the swapped pair p -> p + e -> z + e is legal: same length,
      smaller mu (impossible too).

So P* only ever takes natural moves or *forced* ones (legal, not natural, not prunable).
A node whose 3x3(x3) block is all traversable (its move mask is full) has no forced move:
checked for every d in the tests (the alternatives above stay inside the block). Rays walk
through such nodes; a ray along d stops at the goal, at a node with a forced move, or, for
a diagonal d, at a node from which a ray along one of d's natural sub-moves stops somewhere.
P* is a chain of such rays, so the search finds its length. A node reached again at the same
cost by another move keeps both arrival moves (and is expanded again for the new one): the
moves tried from it depend on how it was entered.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from numba import njit

from planner import graph_search as gs
from planner.api import register
from planner.lattice import Lattice, move_offsets
from planner.result import Search

TIE = 1e-11  # relative: costs this close count as equal (float sums of the same moves)


@lru_cache(maxsize=2)
def tables(ndim: int) -> tuple[np.ndarray, ...]:
    """Per (arrival move d, move e): natural masks, sub-moves, the swap rule and the strictly
    shorter alternatives of rule (a), as arrays for the kernel."""
    off = move_offsets(ndim)
    nm = len(off)
    index = {tuple(int(v) for v in o): m for m, o in enumerate(off)}
    length = np.linalg.norm(off, axis=1)
    supp = np.count_nonzero(off, axis=1).astype(np.int64)

    def natural(d: int, e: int) -> bool:
        return all(off[e][i] == 0 or off[e][i] == off[d][i] for i in range(ndim))

    natmask = np.zeros(nm + 1, dtype=np.uint32)
    cand = np.zeros(nm, dtype=np.uint32)  # non-natural moves worth testing (not straight back)
    subs = np.full((nm, 6), -1, dtype=np.int64)
    nsub = np.zeros(nm, dtype=np.int64)
    swap = np.zeros((nm, nm), dtype=np.bool_)
    alts: dict[tuple[int, int], list[tuple[int, int]]] = {}
    for d in range(nm):
        for e in range(nm):
            if natural(d, e):
                natmask[d] |= np.uint32(1 << e)
                if e != d:
                    subs[d, nsub[d]] = e
                    nsub[d] += 1
                continue
            disp = tuple(int(v) for v in off[d] + off[e])
            if not any(disp):
                continue
            cand[d] |= np.uint32(1 << e)
            swap[d, e] = supp[e] > supp[d]
            budget = length[d] + length[e] - 1e-12
            found = []
            if disp in index and length[index[disp]] < budget:
                found.append((index[disp], -1))
            for m1 in range(nm):
                rest = tuple(int(v) for v in np.array(disp) - off[m1])
                if rest in index and length[m1] + length[index[rest]] < budget:
                    found.append((m1, index[rest]))
            alts[d, e] = found
    natmask[nm] = np.uint32((1 << nm) - 1)
    k = max((len(v) for v in alts.values()), default=1)
    alt_n = np.zeros((nm, nm), dtype=np.int64)
    alt1 = np.full((nm, nm, k), -1, dtype=np.int64)
    alt2 = np.full((nm, nm, k), -1, dtype=np.int64)
    for (d, e), lst in alts.items():
        alt_n[d, e] = len(lst)
        for i, (m1, m2) in enumerate(lst):
            alt1[d, e, i], alt2[d, e, i] = m1, m2
    return natmask, cand, subs, nsub, swap, alt_n, alt1, alt2, supp


@njit(cache=True)
def forced(mask, strides, full, cand, swap, alt_n, alt1, alt2, z, d):
    """Bit set of the forced moves at node z entered by move d (see the module docstring)."""
    bits = mask[z]
    if bits == full:
        return np.uint32(0)
    p = z - strides[d]
    mp = mask[p]
    out = np.uint32(0)
    todo = bits & cand[d]
    for e in range(strides.size):
        if not (todo >> e) & 1:
            continue
        if swap[d, e] and (mp >> e) & 1 and (mask[p + strides[e]] >> d) & 1:
            continue
        pruned = False
        for k in range(alt_n[d, e]):
            m1 = alt1[d, e, k]
            if (mp >> m1) & 1:
                m2 = alt2[d, e, k]
                if m2 < 0 or (mask[p + strides[m1]] >> m2) & 1:
                    pruned = True
                    break
        if not pruned:
            out |= np.uint32(1 << e)
    return out


@njit(cache=True)
def _ray(mask, strides, full, cand, swap, alt_n, alt1, alt2, subs, nsub, z, e, target, visits):
    """The ray from z along move e: (the node where it stops, or -1 where it hits a wall; its
    steps). It stops at the target, at a node with a forced move, and, for a diagonal e, at a
    node from which the ray along one of e's natural sub-moves stops somewhere (an axis move
    has none). ``visits`` counts every step of every ray."""
    k = 0
    while (mask[z] >> e) & 1:
        z += strides[e]
        k += 1
        stop = z == target or (mask[z] != full and forced(mask, strides, full, cand, swap,
                                                          alt_n, alt1, alt2, z, e))
        s = 0
        while not stop and s < nsub[e]:
            stop = _ray(mask, strides, full, cand, swap, alt_n, alt1, alt2, subs, nsub, z,
                        subs[e, s], target, visits)[0] >= 0
            s += 1
        if stop:
            visits[0] += k
            return z, k
    visits[0] += k
    return -1, k


@njit(cache=True)
def jps_kernel(mask, strides, steps, shape, res, natmask, cand, subs, nsub, swap, alt_n, alt1,
               alt2, target, g, par, arrived, done, pos, hf, hg, hv, size, budget,
               visits):
    """Expand up to ``budget`` jump points; (status, size, expanded) as ``best_first``.

    ``arrived[u]`` holds the moves u was entered by at cost g[u] (bit nm: the start, which
    tries every move); ``done[u]`` those already expanded.
    """
    nm = strides.size
    full = np.uint32((1 << nm) - 1)
    start_bit = np.uint32(1 << nm)
    expanded = 0
    cap = hf.size
    while size > 0:
        if size + nm > cap:
            return gs.HEAP_FULL, size, expanded
        u, size = gs.iheap_pop(hf, hg, hv, pos, size)
        pend = arrived[u] & ~done[u]
        if pend == 0:
            continue
        done[u] |= pend
        expanded += 1
        if u == target:
            return gs.FOUND, size, expanded
        if pend & start_bit:
            succ = mask[u]
        else:
            succ = np.uint32(0)
            for d in range(nm):
                if (pend >> d) & 1:
                    succ |= natmask[d] | forced(mask, strides, full, cand, swap, alt_n, alt1,
                                                alt2, u, d)
            succ &= mask[u]
        gu = g[u]
        for e in range(nm):
            if not (succ >> e) & 1:
                continue
            y, k = _ray(mask, strides, full, cand, swap, alt_n, alt1, alt2, subs, nsub, u, e,
                        target, visits)
            if y < 0:
                continue
            ng = gu + k * steps[e]
            tol = TIE * (1.0 + ng)
            bit = np.uint32(1 << e)
            if ng < g[y] - tol:
                g[y] = ng
                par[y] = u
                arrived[y] = bit
                done[y] = 0
                f = ng + gs.octile(y, target, shape, res)
                size = gs.iheap_set(hf, hg, hv, pos, size, y, f, ng)
            elif ng <= g[y] + tol and not arrived[y] & bit:
                arrived[y] |= bit
                if pos[y] == gs.OPEN_CLOSED:
                    size = gs.iheap_set(hf, hg, hv, pos, size, y,
                                     g[y] + gs.octile(y, target, shape, res), g[y])
        if expanded >= budget:
            return gs.RUNNING, size, expanded
    return gs.EXHAUSTED, size, expanded


def _unfold(lattice: Lattice, jumps: np.ndarray) -> np.ndarray:
    """Jump points (flat) -> every node between them (each leg is one straight ray)."""
    pts = lattice.unflat(jumps)
    out = [pts[:1]]
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        k = int(np.abs(b - a).max())
        step = (b - a) // k
        out.append(a + step * np.arange(1, k + 1)[:, None])
    return np.concatenate(out)


@register("jps")
def jps(lattice: Lattice, start: tuple[int, ...], goal: tuple[int, ...], *, seed: int = 0,
        progress=None, params=None) -> Search:
    natmask, cand, subs, nsub, swap, alt_n, alt1, alt2, _ = tables(lattice.ndim)
    mask, g, par, pos = gs.node_arrays(lattice)
    s, t = lattice.flat(start), lattice.flat(goal)
    arrived = np.zeros(mask.size, dtype=np.uint32)
    done = np.zeros(mask.size, dtype=np.uint32)
    hf, hg, hv = gs.new_heap(1024)
    res = float(lattice.world.resolution)
    sh = gs.shape3(lattice)
    g[s] = 0.0
    arrived[s] = np.uint32(1 << len(lattice.offsets))
    size = gs.iheap_set(hf, hg, hv, pos, 0, s, float(gs.octile(s, t, sh, res)), 0.0)
    visits = np.zeros(1, dtype=np.int64)
    args = (mask, lattice.strides.astype(np.int64), lattice.step_lengths.astype(np.float64), sh,
            res, natmask, cand, subs, nsub, swap, alt_n, alt1, alt2, t, g, par, arrived,
            done, pos)
    status, expanded = gs.drive(jps_kernel, args, (hf, hg, hv), size, (visits,), progress,
                                int(lattice.traversable.sum()))
    if status != gs.FOUND or not math.isfinite(g[t]):
        return Search(message="no path: the goal is not reachable from the start")
    jumps = gs.chain(par, s, t)
    path = _unfold(lattice, jumps)
    return Search(path=path, stats={"expanded": expanded, "jump_points": len(jumps),
                                    "ray_steps": int(visits[0])})
