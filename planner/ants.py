"""Compiled walks on the lattice (numba): ant tours, the local shortcut pass, field descent.

Why compiled: every step of every ant draws a random successor from weights that depend on
that ant's own tabu list and previous move, so steps cannot be vectorised across ants. numba
runs the walk at native speed and spreads the ants over the cores (``prange``).

Reproducibility: each ant draws from its own splitmix64 stream seeded from (seed, iteration,
ant) and only reads shared state while it walks, so a run does not depend on the number of
threads or on the order in which the ants run.

Conventions shared with :mod:`planner.aco`: nodes are flat C-order indices; move ``m`` is row
``m`` of :func:`planner.lattice.move_offsets` (``strides[m]`` its flat offset, ``mlen[m]`` its
length in lattice spacings) and is legal from node ``i`` when bit ``m`` of ``mask[i]`` is set.
Pheromone lives on nodes and is stored as ``tau**alpha / scale`` (see :mod:`planner.aco`).
"""

from __future__ import annotations

import numpy as np
from numba import get_thread_id, njit, prange

# float parameters of a step, packed so that the kernels keep a short signature
FP_A, FP_B, FP_EPS, FP_BETA, FP_DELTA, FP_SCALE, FP_FLOOR, FP_BOUND = range(8)
N_FP = 8
H_INV_D, H_PAPER, H_DETOUR = 0, 1, 2  # heuristic: 1/d_ij (Eq. 1), Eq. 6, detour form
G_NONE, G_CODES = 0, 1  # force factor: none, or from per-move codes into a table of c^x
# outcome of one ant (column 2 of ``counters``)
REACHED, CAPPED, EXHAUSTED, PRUNED = 1, 2, 3, 4
# outcome of a field descent
AT_GOAL, NO_DESCENT, CYCLE, STEP_CAP = 0, 1, 2, 3

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)


@njit(cache=True)
def _mix(z):
    """splitmix64's finaliser: a bijective scramble of a 64-bit word."""
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@njit(cache=True)
def ant_seed(seed, iteration, ant):
    """The first state of an ant's random stream, from (seed, iteration, ant)."""
    z = _mix(np.uint64(seed) + _GOLDEN)
    z = _mix(z ^ (np.uint64(iteration) * np.uint64(0xD1B54A32D192ED03)))
    return _mix(z ^ (np.uint64(ant) * np.uint64(0xABC98388FB8FAC03)))


@njit(cache=True)
def _uniform(state):
    """(new state, uniform float in [0, 1)) of a splitmix64 stream."""
    state = state + _GOLDEN
    return state, float(_mix(state) >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@njit(cache=True)
def step_weights(cur, prev, goal_dist, stamp, sv, mask, strides, mlen, tau_x, stab, lut,
                 codes, hmode, gmode, fp, cand, cmove, w):
    """Eqs. (1)/(18) numerators [tau_j]^alpha [eta]^beta of the moves open to an ant at ``cur``.

    ``prev`` is the move that led to ``cur`` (-1 at the start: no turn). A move is open when
    it is legal and its target is not on the ant's tabu list (``stamp[j] == sv``). Fills
    ``cand`` (targets), ``cmove`` (moves) and ``w`` (weights) of the open moves; returns
    (count, sum).

    eta by ``hmode``: ``1 / d_ij`` (Eq. 1); ``1 / (a d_je + b s)`` (Eq. 6, s of Eq. 5 from
    ``stab[prev, m]``, whose row M is all 0); ``1 / (eps + a (d_ij + d_je - d_ie) + b s)``
    (the detour form). The force factor (Eqs. 15-17, ``gmode``) multiplies eta:
    ``(1 - delta) + delta * g``, ``g = lut[codes[cur * M + m]]`` = c**x for x = F cos phi
    rounded to the nearest table point (``planner.aco.force_codes``). (Computing x here from
    the field instead measured a third slower even when unused: it costs the loop its
    optimisation.)
    """
    n_moves = strides.shape[0]
    bits = mask[cur]
    a, b, eps, beta = fp[FP_A], fp[FP_B], fp[FP_EPS], fp[FP_BETA]
    delta, scale, floor = fp[FP_DELTA], fp[FP_SCALE], fp[FP_FLOOR]
    d_cur = goal_dist[cur]
    row = prev if prev >= 0 else n_moves  # the last row of ``stab`` is 0: no turn yet
    n = 0
    total = 0.0
    for m in range(n_moves):
        if (bits >> np.uint32(m)) & np.uint32(1) == 0:
            continue
        j = cur + strides[m]
        ju = np.uint64(j)  # an unsigned index skips numba's negative-index wraparound
        if stamp[ju] == sv:
            continue
        t = tau_x[ju] * scale
        if t < floor:
            t = floor
        s = stab[row, m]
        if hmode == H_INV_D:
            x = mlen[m]
        elif hmode == H_PAPER:
            x = a * goal_dist[ju] + b * s
        else:
            x = eps + a * (mlen[m] + goal_dist[ju] - d_cur) + b * s
        if x < 1e-12:
            x = 1e-12  # the goal itself under Eq. 6 with no turn (d_je = s = 0)
        h = 1.0 / x
        if gmode == G_CODES:
            h *= (1.0 - delta) + delta * lut[codes[np.uint64(cur * n_moves + m)]]
        if beta == 2.0:
            h = h * h
        elif beta != 1.0:
            h = h ** beta
        wt = t * h
        cand[n] = j
        cmove[n] = m
        w[n] = wt
        total += wt
        n += 1
    return n, total


@njit(cache=True)
def _move_of(strides, step):
    """The move whose flat offset is ``step``."""
    for m in range(strides.shape[0]):
        if strides[m] == step:
            return m
    return -1


@njit(cache=True)
def _walk_one(k, it, seed, start, goal, cap, stamp, mask, strides, mlen, tau_x, goal_dist,
              stab, lut, codes, hmode, gmode, fp, paths, plen, lengths, counters):
    """One ant from ``start``: roulette steps, backtracking out of dead ends, at most ``cap``
    steps (moves and backtracks) and a path that fits its row of ``paths``. The ant is
    dropped once its length plus ``goal_dist`` (a lower bound of the rest) exceeds
    ``fp[FP_BOUND]``. Writes its path, length (spacings, inf if not reached) and counters
    [steps, backtracks, outcome]."""
    n_moves = strides.shape[0]
    cand = np.empty(n_moves, dtype=np.int64)
    cmove = np.empty(n_moves, dtype=np.int64)
    w = np.empty(n_moves, dtype=np.float64)
    sv = np.int32(it * paths.shape[0] + k + 1)
    state = ant_seed(seed, it, k)
    cur = start
    stamp[cur] = sv
    paths[k, 0] = cur
    prev = -1  # the move that entered ``cur``
    depth = 0
    steps = 0
    back = 0
    outcome = CAPPED
    length = 0.0
    bound = fp[FP_BOUND]
    while True:
        if cur == goal:
            outcome = REACHED
            break
        if steps >= cap or depth + 1 >= paths.shape[1]:
            break
        n, total = step_weights(cur, prev, goal_dist, stamp, sv, mask, strides, mlen, tau_x,
                                stab, lut, codes, hmode, gmode, fp, cand, cmove, w)
        steps += 1
        if n == 0:
            # dead end: step back; the dead node stays tabu so it is never entered again
            if depth == 0:
                outcome = EXHAUSTED
                break
            length -= mlen[prev]
            depth -= 1
            cur = paths[k, depth]
            prev = _move_of(strides, cur - paths[k, depth - 1]) if depth > 0 else -1
            back += 1
            continue
        state, u = _uniform(state)
        q = n - 1
        if total > 0.0 and np.isfinite(total):
            r = u * total
            acc = 0.0
            for c in range(n):
                acc += w[c]
                if r < acc:
                    q = c
                    break
        else:  # every weight underflowed (plain ant system far from any trail): uniform
            q = min(n - 1, int(u * n))
        depth += 1
        cur = cand[q]
        prev = cmove[q]
        paths[k, depth] = cur
        stamp[cur] = sv
        length += mlen[prev]
        if length + goal_dist[cur] > bound:
            outcome = PRUNED
            break
    plen[k] = depth + 1
    counters[k, 0] = steps
    counters[k, 1] = back
    counters[k, 2] = outcome
    if outcome == REACHED:
        length = 0.0  # summed afresh: backtracking added and took away
        for d in range(1, depth + 1):
            length += mlen[_move_of(strides, paths[k, d] - paths[k, d - 1])]
        lengths[k] = length
    else:
        lengths[k] = np.inf


@njit(cache=True, parallel=True)
def walk_colony(it, seed, start, goal, cap, stamps, mask, strides, mlen, tau_x, goal_dist,
                stab, lut, codes, hmode, gmode, fp, paths, plen, lengths, counters):
    """Every ant of one iteration; ant k writes row k of ``paths`` (its nodes), ``plen``,
    ``lengths`` and ``counters``. ``stamps`` holds one tabu array per worker thread (row),
    reused across ants through distinct stamp values. Call it with a small parallel chunk
    size so that a worker slowed by other processes does not hold up the iteration."""
    for k in prange(paths.shape[0]):
        _walk_one(k, it, seed, start, goal, cap, stamps[get_thread_id()], mask, strides,
                  mlen, tau_x, goal_dist, stab, lut, codes, hmode, gmode, fp, paths, plen,
                  lengths, counters)


@njit(cache=True)
def walk_colony_serial(it, seed, start, goal, cap, stamps, mask, strides, mlen, tau_x,
                       goal_dist, stab, lut, codes, hmode, gmode, fp, paths, plen, lengths,
                       counters):
    """:func:`walk_colony` on one thread (same results: each ant has its own stream)."""
    for k in range(paths.shape[0]):
        _walk_one(k, it, seed, start, goal, cap, stamps[0], mask, strides, mlen, tau_x,
                  goal_dist, stab, lut, codes, hmode, gmode, fp, paths, plen, lengths,
                  counters)


@njit(cache=True)
def deposit(tau_x, scale, floor, alpha, tau_min, tau_max, nodes, amount):
    """Eq. (2)'s deposit ``amount`` on ``nodes`` (repeats deposit twice), then Eq. (4)'s clamp.

    Stored values are ``tau**alpha / scale``; a stored value below ``floor`` (``tau_min**alpha``)
    reads as the floor, exactly as if it had been clamped at every evaporation.
    """
    inv = 1.0 / alpha
    for j in nodes:
        t = tau_x[j] * scale
        if t < floor:
            t = floor
        tau = t ** inv + amount
        if tau > tau_max:
            tau = tau_max
        elif tau < tau_min:
            tau = tau_min
        tau_x[j] = tau ** alpha / scale


@njit(cache=True)
def deposit_all(tau_x, scale, floor, alpha, tau_min, tau_max, paths, plen, amounts):
    """:func:`deposit` of ``amounts[k]`` on path ``k`` for every ant with a positive amount."""
    for k in range(paths.shape[0]):
        if amounts[k] > 0.0:
            deposit(tau_x, scale, floor, alpha, tau_min, tau_max, paths[k, :plen[k]],
                    amounts[k])


# -- local shortcut pass -----------------------------------------------------------------------
@njit(cache=True)
def join_walks(walks, lengths, extra, mask, strides, mlen, local_id):
    """The shortest chain of legal moves from ``walks[0, 0]`` to ``extra[-1]`` that uses only
    nodes of the walks (rows of ``walks``, the first ``lengths[r]`` of each) and of
    ``extra`` (flat indices; repeats allowed). Empty when the two are not joined so.

    Dijkstra on the induced subgraph of the distinct nodes, with a bucket queue (Dial's
    algorithm; buckets one spacing wide, the shortest move, so a node is final when its
    bucket comes up; first in, first out within a bucket). (A* toward the target finds
    paths as short, but its ties fall the same way every time, and measured: a colony fed
    those stalled at its first path on maze_100.) ``local_id`` is an int32 scratch array
    over all nodes, -1 everywhere on entry and on return.
    """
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
    source = np.int64(local_id[walks[0, 0]])
    target = np.int64(local_id[extra[extra.shape[0] - 1]])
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
    live = 1
    b = 0
    done = False
    while live > 0 and not done:
        slot = b % 3
        while head[slot] >= 0:
            e = head[slot]
            head[slot] = e_next[e]
            if head[slot] < 0:
                tail[slot] = -1
            live -= 1
            u = np.int64(e_node[e])
            if int(dist[u]) != b:
                continue  # stale: settled in an earlier bucket
            if u == target:
                done = True
                break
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
                    live += 1
        b += 1
    for t in range(k):
        local_id[nodes[t]] = -1
    if not np.isfinite(dist[target]):
        return np.empty(0, dtype=np.int32)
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


@njit(cache=True)
def erase_detours(path, mask, strides, mlen, local_id):
    """:func:`join_walks` of one walk: its loops and space-filling snakes collapse to the
    shortest way through its own nodes from its first to its last node."""
    lengths = np.full(1, path.shape[0], dtype=np.int64)
    return join_walks(path.reshape(1, -1), lengths, path[-1:], mask, strides, mlen, local_id)


@njit(cache=True)
def free_length(a, b):
    """Shortest lattice-move length from a to b ignoring obstacles (octile, in 3-D too)."""
    hi, mid, lo = 0, 0, 0
    for ax in range(a.shape[0]):
        v = abs(b[ax] - a[ax])
        if v > hi:
            hi, mid, lo = v, hi, mid
        elif v > mid:
            mid, lo = v, mid
        elif v > lo:
            lo = v
    return np.sqrt(3.0) * lo + np.sqrt(2.0) * (mid - lo) + (hi - mid)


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
                if free_length(cur[i], cur[j]) < cum[j] - cum[i] - 1e-9:
                    if _chain_ok(cur[i], cur[j], mask, cstrides, scratch):
                        best, mode = j, 1
                        break
                    if _chain_ok(cur[j], cur[i], mask, cstrides, scratch):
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


# -- potential-field descent -------------------------------------------------------------------
@njit(cache=True)
def descend(start, goal, max_steps, mask, strides, unit, field, path):
    """Follow the force field: from each node take the legal move best aligned with the force
    there. Stops at the goal, where no move has a positive component along the force (a local
    minimum of the potential), where the best move returns to a visited node (a cycle around a
    minimum), or after ``max_steps``. Returns (nodes written to ``path``, outcome)."""
    visited = np.zeros(mask.shape[0], dtype=np.bool_)
    cur = start
    visited[cur] = True
    path[0] = cur
    n = 1
    while True:
        if cur == goal:
            return n, AT_GOAL
        if n > max_steps:
            return n, STEP_CAP
        bits = mask[cur]
        best, best_m = -np.inf, -1
        for m in range(strides.shape[0]):
            if (bits >> np.uint32(m)) & np.uint32(1) == 0:
                continue
            fc = 0.0
            for ax in range(unit.shape[1]):
                fc += field[cur, ax] * unit[m, ax]
            if fc > best:
                best, best_m = fc, m
        if best_m < 0 or best <= 0.0:
            return n, NO_DESCENT
        cur = cur + strides[best_m]
        if visited[cur]:
            return n, CYCLE
        visited[cur] = True
        path[n] = cur
        n += 1
