"""Compiled repairs of an ant colony's paths (numba): loop elimination over the walks of an
iteration (:func:`join_walks`) and the local shortcut pass (:func:`shortcut`).

Conventions as in :mod:`planner.ants`: nodes are flat C-order indices, move ``m`` is row ``m``
of :func:`planner.lattice.move_offsets` (``strides[m]`` its flat offset, ``mlen[m]`` its length
in spacings), legal from node ``i`` when bit ``m`` of ``mask[i]`` is set. The shortcut pass
works on node coordinates instead ((L, ndim) arrays, ``cstrides`` the C-order strides).
"""

from __future__ import annotations

import numpy as np
from numba import njit


# -- loop elimination over the colony's walks -------------------------------------------------
@njit(cache=True)
def join_walks(walks, lengths, extra, mask, strides, mlen, local_id):
    """The shortest chain of legal moves from ``walks[0, 0]`` to ``extra[-1]`` that uses only
    nodes of the walks (rows of ``walks``, the first ``lengths[r]`` of each) and of
    ``extra`` (flat indices; repeats allowed). Empty when the two are not joined so.

    Dijkstra on the induced subgraph of the distinct nodes, with a bucket queue (Dial's
    algorithm, :func:`_dial`). (A* toward the target finds paths as short, but its ties fall
    the same way every time, and measured: a colony fed those stalled at its first path on
    maze_100.) ``local_id`` is an int32 scratch array over all nodes, -1 everywhere on entry
    and on return.
    """
    nodes = _distinct_nodes(walks, lengths, extra, local_id)
    source = np.int64(local_id[walks[0, 0]])
    target = np.int64(local_id[extra[extra.shape[0] - 1]])
    dist, prev = _dial(nodes, source, target, mask, strides, mlen, local_id)
    for t in range(nodes.shape[0]):
        local_id[nodes[t]] = -1
    if not np.isfinite(dist[target]):
        return np.empty(0, dtype=np.int32)
    return _chain_back(nodes, prev, source, target)


@njit(cache=True)
def _distinct_nodes(walks, lengths, extra, local_id):
    """The distinct nodes of the walks and of ``extra`` in order of first appearance;
    ``local_id`` of each becomes its index in the result."""
    nodes = np.empty(min(local_id.shape[0], lengths.sum() + extra.shape[0]), dtype=np.int32)
    k = 0
    for r in range(walks.shape[0]):
        for t in range(lengths[r]):
            if local_id[walks[r, t]] < 0:
                local_id[walks[r, t]] = k
                nodes[k] = walks[r, t]
                k += 1
    for t in range(extra.shape[0]):
        if local_id[extra[t]] < 0:
            local_id[extra[t]] = k
            nodes[k] = extra[t]
            k += 1
    return nodes[:k]


@njit(cache=True)
def _dial(nodes, source, target, mask, strides, mlen, local_id):
    """Distances (spacings) and predecessors from ``source`` over the legal moves between
    ``nodes`` (local indices by ``local_id``), until ``target`` is settled.

    A bucket queue of three rotating buckets one spacing wide (the shortest move), first in,
    first out within a bucket: a node is final when its bucket comes up, and a move of at
    most sqrt(3) spacings never reaches past the next two buckets.
    """
    k = nodes.shape[0]
    dist = np.full(k, np.inf)
    prev = np.full(k, -1, dtype=np.int32)
    cap = k * strides.shape[0] + 1  # every entry strictly lowers a distance
    e_node = np.empty(cap, dtype=np.int32)
    e_next = np.empty(cap, dtype=np.int32)
    head = np.full(3, -1, dtype=np.int64)
    tail = np.full(3, -1, dtype=np.int64)
    dist[source] = 0.0
    e_node[0], e_next[0] = source, -1
    head[0] = tail[0] = 0
    ne = 1
    popped = 0
    b = 0
    while ne > popped:
        slot = b % 3
        while head[slot] >= 0:
            e = head[slot]
            head[slot] = e_next[e]
            if head[slot] < 0:
                tail[slot] = -1
            popped += 1
            u = np.int64(e_node[e])
            if int(dist[u]) != b:
                continue  # stale: settled in an earlier bucket
            if u == target:
                return dist, prev
            d = dist[u]
            node = nodes[u]
            bits = mask[node]
            for m in range(strides.shape[0]):
                if (bits >> np.uint32(m)) & np.uint32(1) == 0:
                    continue
                v = np.int64(local_id[node + strides[m]])
                if v < 0:
                    continue
                nd = d + mlen[m]
                if nd < dist[v] - 1e-12:
                    dist[v] = nd
                    prev[v] = u
                    ts = int(nd) % 3
                    e_node[ne] = v
                    e_next[ne] = -1
                    if tail[ts] >= 0:
                        e_next[tail[ts]] = ne
                    else:
                        head[ts] = ne
                    tail[ts] = ne
                    ne += 1
        b += 1
    return dist, prev


@njit(cache=True)
def _chain_back(nodes, prev, source, target):
    """The nodes (flat) from ``source`` to ``target`` along ``prev``."""
    count = 1
    u = target
    while u != source:
        u = prev[u]
        count += 1
    out = np.empty(count, dtype=np.int32)
    u = target
    for r in range(count - 1, -1, -1):
        out[r] = nodes[u]
        u = prev[u]
    return out


# -- local shortcut pass ----------------------------------------------------------------------
_SQRT2, _SQRT3 = np.sqrt(2.0), np.sqrt(3.0)


@njit(cache=True, inline='always')
def _ranked(v, hi, mid, lo):
    """(hi, mid, lo), the three largest axis distances so far, with ``v`` placed among them."""
    if v > hi:
        return v, hi, mid
    if v > mid:
        return hi, v, mid
    if v > lo:
        return hi, mid, v
    return hi, mid, lo


@njit(cache=True)
def free_length(a, b):
    """Shortest lattice-move length from a to b ignoring obstacles (octile, in 3-D too)."""
    hi, mid, lo = 0, 0, 0
    for ax in range(a.shape[0]):
        hi, mid, lo = _ranked(abs(b[ax] - a[ax]), hi, mid, lo)
    return _SQRT3 * lo + _SQRT2 * (mid - lo) + (hi - mid)


RAY_MAX = 255  # a ray table entry saturates here (one byte per node and move)


@njit(cache=True)
def ray_lengths(mask, strides):
    """(N, M) uint8: how many legal moves ``m`` in a row start at each node (saturating at
    :data:`RAY_MAX`), so that a straight run of k moves is legal iff its entry is >= k.
    Built once per plan in one sweep per move, each node after the node its move enters."""
    n, n_moves = mask.shape[0], strides.shape[0]
    rays = np.zeros((n, n_moves), dtype=np.uint8)
    for m in range(n_moves):
        s = strides[m]
        for t in range(n):
            u = n - 1 - t if s > 0 else t  # u + s is done before u
            if (mask[u] >> np.uint32(m)) & np.uint32(1):
                rays[u, m] = min(RAY_MAX, np.int64(rays[u + s, m]) + 1)
    return rays


@njit(cache=True, inline='always')
def _free_rows(p, i, j):
    """:func:`free_length` from row i to row j of the coordinates ``p`` (no row views: a
    view per call cost more than the octile sum)."""
    hi, mid, lo = 0, 0, 0
    for ax in range(p.shape[1]):
        hi, mid, lo = _ranked(abs(p[j, ax] - p[i, ax]), hi, mid, lo)
    return _SQRT3 * lo + _SQRT2 * (mid - lo) + (hi - mid)


@njit(cache=True, inline='always')
def _chain_ok_rays(p, i, j, rays, cstrides):
    """:func:`_chain_ok` from row i to row j of ``p`` (2-D or 3-D) by the ray table: the
    diagonal-first chain is at most ndim straight runs (every unfinished axis moves until the
    nearest is done), each checked by one lookup (one per 255 moves)."""
    nd = p.shape[1]
    r0 = p[j, 0] - p[i, 0]
    r1 = p[j, 1] - p[i, 1]
    r2 = p[j, 2] - p[i, 2] if nd == 3 else 0
    flat = p[i, 0] * cstrides[0] + p[i, 1] * cstrides[1]
    if nd == 3:
        flat += p[i, 2] * cstrides[2]
    centre = 13 if nd == 3 else 4
    while True:
        s0 = (r0 > 0) - (r0 < 0)
        s1 = (r1 > 0) - (r1 < 0)
        s2 = (r2 > 0) - (r2 < 0)
        k = 0
        for r in (abs(r0), abs(r1), abs(r2)):
            if r > 0 and (k == 0 or r < k):
                k = r
        if k == 0:
            return True
        code = (s0 + 1) * 3 + s1 + 1
        step = s0 * cstrides[0] + s1 * cstrides[1]
        if nd == 3:
            code = code * 3 + s2 + 1
            step += s2 * cstrides[2]
        m = code if code < centre else code - 1
        left = k
        while left > 0:
            c = min(left, RAY_MAX)
            if rays[flat, m] < c:
                return False
            flat += c * step
            left -= c
        r0 -= s0 * k
        r1 -= s1 * k
        r2 -= s2 * k


@njit(cache=True)
def _chain_ok(a, b, mask, cstrides, cur):
    """Whether the chain from a to b that moves every unfinished axis at once (diagonals
    first) is made of legal moves; ``cur`` is scratch space (ndim)."""
    nd = a.shape[0]
    centre = (3 ** nd - 1) // 2
    for ax in range(nd):
        cur[ax] = a[ax]
    while True:
        code = 0
        flat = 0
        done = True
        for ax in range(nd):
            d = (b[ax] > cur[ax]) - (b[ax] < cur[ax])
            if d != 0:
                done = False
            code = code * 3 + d + 1
            flat += cur[ax] * cstrides[ax]
        if done:
            return True
        m = code if code < centre else code - 1
        if (mask[flat] >> np.uint32(m)) & np.uint32(1) == 0:
            return False
        for ax in range(nd):
            cur[ax] += (b[ax] > cur[ax]) - (b[ax] < cur[ax])


@njit(cache=True)
def _chain(a, b, out, o, reverse):
    """Write the diagonal-first chain a -> b (without a) to ``out`` from row ``o``; with
    ``reverse`` write the chain b -> a backwards instead (straight moves first, seen from a).
    Returns the new row count."""
    src, dst = (b, a) if reverse else (a, b)
    cur = src.copy()
    n = 0
    buf = np.empty((np.max(np.abs(b - a)) + 1, a.shape[0]), dtype=a.dtype)
    buf[0] = cur
    while True:
        moved = False
        for ax in range(a.shape[0]):
            s = (dst[ax] > cur[ax]) - (dst[ax] < cur[ax])
            if s != 0:
                cur[ax] += s
                moved = True
        if not moved:
            break
        n += 1
        buf[n] = cur
    if reverse:  # buf runs b .. a: emit buf[n-1] .. buf[0]
        for r in range(n - 1, -1, -1):
            out[o] = buf[r]
            o += 1
    else:
        for r in range(1, n + 1):
            out[o] = buf[r]
            o += 1
    return o


@njit(cache=True)
def shortcut(path, mask, cstrides, window, max_passes):
    """Local shortcut pass: replace sub-paths of up to ``window`` moves by a shorter straight
    chain of legal moves (diagonal-first or straight-first), repeated until nothing shortens.

    ``path`` is (L, ndim) node coordinates; returns the new path (never longer). A chain
    between two nodes with the obstacle-free lattice length (:func:`free_length`) is a
    shortest move chain, so only chains strictly shorter than the sub-path are taken.
    """
    return _shortcut(path, mask, np.zeros((0, 1), dtype=np.uint8), cstrides, window,
                     max_passes)


@njit(cache=True, nogil=True)  # the colony's repairs run in threads
def shortcut_rays(path, rays, cstrides, window, max_passes):
    """:func:`shortcut` with each chain checked by the ray table (:func:`ray_lengths`) in
    O(ndim) lookups instead of one mask test per move: the same path, tens of times faster
    on the colony's long iteration bests (the chains of a window of 48 moves)."""
    return _shortcut(path, np.zeros(1, dtype=np.uint32), rays, cstrides, window, max_passes)


@njit(cache=True)
def _shortcut(path, mask, rays, cstrides, window, max_passes):
    """The pass of :func:`shortcut`: chains checked by the ray table when it has rows, else
    move by move on ``mask``."""
    use_rays = rays.shape[0] > 0
    cur = path.copy()
    scratch = np.empty(path.shape[1], dtype=path.dtype)
    for _ in range(max_passes):
        n = cur.shape[0]
        if n < 3:
            break
        cum = np.zeros(n)
        for i in range(1, n):
            s = 0.0
            for ax in range(cur.shape[1]):
                s += (cur[i, ax] - cur[i - 1, ax]) ** 2
            cum[i] = cum[i - 1] + np.sqrt(s)
        out = np.empty_like(cur)
        out[0] = cur[0]
        o = 1
        i = 0
        changed = False
        while i < n - 1:
            best, mode = i + 1, 0
            for j in range(min(n - 1, i + window), i + 1, -1):
                if _free_rows(cur, i, j) < cum[j] - cum[i] - 1e-9:
                    if (_chain_ok_rays(cur, i, j, rays, cstrides) if use_rays
                            else _chain_ok(cur[i], cur[j], mask, cstrides, scratch)):
                        best, mode = j, 1
                        break
                    if (_chain_ok_rays(cur, j, i, rays, cstrides) if use_rays
                            else _chain_ok(cur[j], cur[i], mask, cstrides, scratch)):
                        best, mode = j, 2
                        break
            if mode == 0:
                out[o] = cur[i + 1]
                o += 1
            else:
                o = _chain(cur[i], cur[best], out, o, mode == 2)
                changed = True
            i = best
        cur = out[:o].copy()
        if not changed:
            break
    return cur


# -- one ant's loops ---------------------------------------------------------------------------
@njit(cache=True)
def move_of(strides, step):
    """The move whose flat offset is ``step``."""
    for m in range(strides.shape[0]):
        if strides[m] == step:
            return m
    return -1


@njit(cache=True)
def erase_loops(row, n, stamp, mark, where, mask, strides):
    """Loop elimination of one walk ``row[0 .. n-1]`` (flat nodes), in place: from each kept
    node, jump to the latest node of the walk one legal move away. The walk's nodes are
    marked ``stamp[node] == mark`` with ``where[node]`` their index (the caller's scratch
    arrays, shared with the tabu list: ``mark`` is a value no tabu stamp takes). Returns the
    new node count; the result is a subsequence of the walk, so never longer."""
    for t in range(n):
        stamp[row[t]] = mark
        where[row[t]] = t
    i = 0
    o = 1
    while i < n - 1:
        best = i + 1
        u = row[i]
        bits = mask[u]
        for m in range(strides.shape[0]):
            if (bits >> np.uint32(m)) & np.uint32(1) == 0:
                continue
            v = u + strides[m]
            if stamp[v] == mark and where[v] > best:
                best = where[v]
        row[o] = row[best]
        o += 1
        i = best
    return o
