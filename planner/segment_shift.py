"""Segment shifts: a local search of one path on the flight cost (numba).

The shortcut pass (:mod:`planner.path_repair`) makes a path straighter and shorter, which
pulls it against the walls it runs beside; it never moves a path away from an obstacle,
which is what the flight cost's exposure term asks for. A segment shift does: a run of
consecutive nodes ``p[i..j]`` (at most ``window`` of them) moves by one lattice move ``o``,
when every moved node is reached from its old place by a legal move, the run's own moves
stay legal from the moved nodes, ``p[i-1] -> p[i] + o`` and ``p[j] + o -> p[j+1]`` are legal
moves, and no moved node lands on the rest of the path. Per start ``i`` the shift that
lowers the path's cost most is made; passes repeat until none lowers it (first-order local
search, as ACO's local searches are). The path keeps its nodes' count, its ends and its
route; only the flight cost's terms decide (:func:`planner.flight_cost.walk_terms`).

Nodes are coordinates ``(L, ndim)`` with ``cstrides`` the C-order strides; ``mask``,
``strides``, ``mlen`` as in :mod:`planner.ants`; ``stab``, ``mcl``, ``expo``, ``w`` the
arrays of :class:`planner.flight_cost.CostModel`.
"""

from __future__ import annotations

from functools import cache

import numpy as np
from numba import njit

from planner.flight_cost import W_CLEAR, W_TURN, CostModel
from planner.lattice import move_offsets


@cache
def offset_codes(ndim: int) -> np.ndarray:
    """The index in :func:`planner.lattice.move_offsets` of each offset in {-1, 0, 1}^ndim,
    by its base-3 code (axis 0 most significant); -1 for the zero offset. Read-only."""
    table = np.full(3 ** ndim, -1, dtype=np.int64)
    for m, d in enumerate(move_offsets(ndim)):
        table[int(np.dot(d + 1, 3 ** np.arange(ndim - 1, -1, -1)))] = m
    table.flags.writeable = False
    return table


@njit(cache=True)
def _move_between(p, a, b, offsets, q, sign, codes):
    """The move from node ``p[a]`` to node ``p[b] + sign * offsets[q]`` (``sign`` 0: to
    ``p[b]``), -1 when they are not neighbours."""
    c = 0
    for k in range(p.shape[1]):
        v = p[b, k] + sign * offsets[q, k] - p[a, k]
        if v < -1 or v > 1:
            return -1
        c = 3 * c + v + 1
    return codes[c]


@njit(cache=True)
def _legal(mask, node, m):
    return m >= 0 and (mask[node] >> m) & 1 == 1


@njit(cache=True)
def _enter(m, node, mlen, mcl, expo, w):
    """The cost of move ``m`` entering ``node``, without its turn."""
    c = mlen[m] + mcl[m]
    if w[W_CLEAR] > 0.0:
        c += w[W_CLEAR] * expo[node] * mlen[m]
    return c


@njit(cache=True)
def _turn(a, b, stab, w):
    """Eq. (5)'s weighted turn between moves ``a`` and ``b``; 0 where either is missing."""
    if a < 0 or b < 0:
        return 0.0
    return w[W_TURN] * stab[a, b]


@njit(cache=True)
def _recent(moved, lo, hi, since):
    """Whether a node in ``lo .. hi`` moved in pass ``since`` or later."""
    for t in range(max(lo, 0), min(hi, moved.shape[0] - 1) + 1):
        if moved[t] >= since:
            return True
    return False


@njit(cache=True)
def _best_shift(i, p, flat, mv, where, offsets, codes, mask, strides, mlen, stab, mcl,
                expo, w, window):
    """The shift of a run that starts at node ``i`` lowering the cost most, as (change,
    move q, last node j, entry move, exit move); q is -1 when none lowers it. ``mv[t]`` is
    the move from node t to t + 1, ``where[node]`` the path index of a node (-1: off it)."""
    n = p.shape[0]
    before = mv[i - 2] if i >= 2 else -1
    best, best_q, best_j, best_in, best_out = -1e-9, -1, -1, -1, -1
    last = min(i + window, n - 1) - 1  # the run's last node at most
    for q in range(offsets.shape[0]):
        if not _legal(mask, flat[i], q):
            continue
        m_in = _move_between(p, i - 1, i, offsets, q, 1, codes)
        if not _legal(mask, flat[i - 1], m_in):
            continue
        # the same for every j: the entry move and the turn before it
        head = (_enter(m_in, flat[i] + strides[q], mlen, mcl, expo, w)
                - _enter(mv[i - 1], flat[i], mlen, mcl, expo, w)
                + _turn(before, m_in, stab, w) - _turn(before, mv[i - 1], stab, w))
        inner = 0.0  # the exposure change of the run's own moves so far
        need = -1  # the run must reach this node: a moved node lands on it
        for j in range(i, last + 1):
            if not _legal(mask, flat[j], q):
                break
            new_j = flat[j] + strides[q]
            k = where[new_j]
            if 0 <= k < i or k > last:
                break  # lands on the path before the run, or beyond its reach
            need = max(need, k)
            if j > i:
                if not _legal(mask, flat[j - 1] + strides[q], mv[j - 1]):
                    break
                if w[W_CLEAR] > 0.0:
                    inner += w[W_CLEAR] * (expo[new_j] - expo[flat[j]]) * mlen[mv[j - 1]]
            if j < need:
                continue  # not closed here: node ``need`` has to move too
            m_out = _move_between(p, j, j + 1, offsets, q, -1, codes)
            if not _legal(mask, new_j, m_out):
                continue
            after = mv[j + 1] if j + 1 < n - 1 else -1
            d = head + inner
            d += (_enter(m_out, flat[j + 1], mlen, mcl, expo, w)
                  - _enter(mv[j], flat[j + 1], mlen, mcl, expo, w))
            d += _turn(m_out, after, stab, w) - _turn(mv[j], after, stab, w)
            if j > i:  # the turns at i and j, against the run's own moves
                d += _turn(m_in, mv[i], stab, w) - _turn(mv[i - 1], mv[i], stab, w)
                d += _turn(mv[j - 1], m_out, stab, w) - _turn(mv[j - 1], mv[j], stab, w)
            else:
                d += _turn(m_in, m_out, stab, w) - _turn(mv[i - 1], mv[i], stab, w)
            if d < best:
                best, best_q, best_j, best_in, best_out = d, q, j, m_in, m_out
    return best, best_q, best_j, best_in, best_out


@njit(cache=True, nogil=True)  # the colony's repairs run in threads
def shift_segments(coords, cstrides, offsets, codes, mask, strides, mlen, stab, mcl, expo,
                   w, where, window, max_passes):
    """The path ``coords`` after segment shifts (a new array; see the module). ``where`` is
    an int32 scratch array over all nodes, -1 everywhere on entry and on return."""
    p = coords.copy()
    n, nd = p.shape
    flat = np.zeros(n, dtype=np.int64)
    for t in range(n):
        for k in range(nd):
            flat[t] += p[t, k] * cstrides[k]
    mv = np.full(max(n - 1, 1), -1, dtype=np.int64)  # mv[t]: the move from node t to t + 1
    for t in range(n - 1):
        mv[t] = _move_between(p, t, t + 1, offsets, 0, 0, codes)
    for t in range(n):
        where[flat[t]] = t
    # a start i whose nodes i-2 .. i+window+1 did not change since its last look finds
    # nothing new (but a collision freed elsewhere): passes look only there, and a full pass
    # confirms the end
    moved = np.zeros(n, dtype=np.int64)  # the pass that last moved node t (or its moves)
    full = True
    for it in range(1, max_passes + 1):
        changed = False
        for i in range(1, n - 1):
            if not full and not _recent(moved, i - 2, i + window + 1, it - 1):
                continue
            _, q, j, m_in, m_out = _best_shift(i, p, flat, mv, where, offsets, codes,
                                               mask, strides, mlen, stab, mcl, expo, w,
                                               window)
            if q < 0:
                continue
            for t in range(i, j + 1):
                where[flat[t]] = -1
            for t in range(i, j + 1):
                for k in range(nd):
                    p[t, k] += offsets[q, k]
                flat[t] += strides[q]
                where[flat[t]] = t
            mv[i - 1], mv[j] = m_in, m_out
            moved[i - 1:j + 2] = it
            changed = True
        if not changed and full:
            break
        full = not changed
    for t in range(n):
        where[flat[t]] = -1
    return p


def shift_path(model: CostModel, nodes: np.ndarray, window: int = 32, max_passes: int = 50,
               where: np.ndarray | None = None) -> np.ndarray:
    """``nodes`` ((L, ndim) lattice nodes, a chain of legal moves) after the segment shifts
    that lower ``model``'s cost (see the module). ``where``: an int32 scratch array of the
    lattice's size, -1 everywhere (allocated when None; a colony passes its own)."""
    lat = model.lattice
    n_nodes = int(np.prod(lat.shape))
    if where is None:
        where = np.full(n_nodes, -1, dtype=np.int32)
    coords = np.ascontiguousarray(np.asarray(nodes, dtype=np.int64).reshape(-1, lat.ndim))
    if len(coords) < 3:
        return coords.copy()
    mask = np.ascontiguousarray(lat.move_mask.ravel())
    return shift_segments(coords, lat.cstrides, lat.offsets, offset_codes(lat.ndim), mask,
                          model.strides, model.mlen, model.stab, model.mcl, model.expo,
                          model.w, where, int(window), int(max_passes))
