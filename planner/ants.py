"""Compiled walks on the lattice (numba): the ants' tours, their pheromone deposits and the
potential-field descent of ``apf``; the per-step equations the tours use.

Why compiled: every step of every ant draws a random successor from weights that depend on
that ant's own tabu list and previous move, so steps cannot be vectorised across ants. numba
runs the walk at native speed and spreads the ants over the cores (``prange``).

Reproducibility: each ant draws from its own splitmix64 stream seeded from (seed, iteration,
ant) and only reads shared state while it walks, so a run does not depend on the number of
threads or on the order in which the ants run.

Conventions shared with :mod:`planner.colony`: nodes are flat C-order indices; move ``m`` is
row ``m`` of :func:`planner.lattice.move_offsets` (``strides[m]`` its flat offset, ``mlen[m]``
its length in lattice spacings) and is legal from node ``i`` when bit ``m`` of ``mask[i]`` is
set. Pheromone lives on nodes and is stored as ``tau**alpha / scale``
(:class:`planner.pheromone.Pheromone`).
"""

from __future__ import annotations

import numpy as np
from numba import get_thread_id, njit, prange

from planner.flight_cost import walk_cost
from planner.path_repair import erase_loops, move_of

# float parameters of a step, packed so that the kernels keep a short signature: the weights
# of d_je, d_ie and the exposure in eta's denominator (:func:`step_table`), beta, the
# pheromone's scale and floor, the prune bound, ACS's q0, loop elimination per ant (0 / 1)
# and the flight cost (0 / 1)
(FP_GA, FP_GC, FP_EC, FP_BETA, FP_SCALE, FP_FLOOR, FP_BOUND, FP_Q0, FP_LOOPS,
 FP_COST) = range(10)
N_FP = 10
H_INV_D, H_PAPER, H_DETOUR = 0, 1, 2  # heuristic: 1/d_ij (Eq. 1), Eq. 6, detour form
# the heuristic forms of :meth:`planner.aco_variants.AntSystem.heuristic_form`
HEURISTIC_MODES = {"distance": H_INV_D, "paper": H_PAPER, "detour": H_DETOUR}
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


# -- the per-step equations: the walk calls these, and so do the tests ------------------------
@njit(cache=True)
def _inverse(x):
    """1 / x, x floored at 1e-12: the goal itself under Eq. (6) with no turn has
    d_je = s = 0."""
    if x < 1e-12:
        x = 1e-12
    return 1.0 / x


@njit(cache=True)
def heuristic_distance(d_ij):
    """Eq. (1)'s heuristic: eta = 1 / d_ij."""
    return _inverse(d_ij)


@njit(cache=True)
def heuristic_paper(d_je, s, a, b):
    """Eq. (6): eta = 1 / (a d_je + b s), s of Eq. (5)."""
    return _inverse(a * d_je + b * s)


@njit(cache=True)
def heuristic_detour(d_ij, d_je, d_ie, s, a, b, eps):
    """The detour form of Eq. (6): eta = 1 / (eps + a (d_ij + d_je - d_ie) + b s)."""
    return _inverse(eps + a * (d_ij + d_je - d_ie) + b * s)


@njit(cache=True)
def force_factor(g, delta):
    """Eqs. (15)-(16), decided: eta_F = (1 - delta) + delta g for g = c^(F_t cos phi)
    (:func:`planner.aco.force_power`; the walk reads g from :func:`planner.aco.force_lut`).
    Scalars or arrays."""
    return (1.0 - delta) + delta * g


@njit(cache=True)
def choice_weight(tau_alpha, eta, beta):
    """Eqs. (1)/(18) numerator tau_j^alpha eta_j^beta, given tau_j^alpha (the walk stores
    pheromone raised to alpha). Scalars or arrays; :func:`planner.aco.probabilities`
    normalises it and :func:`roulette` draws from it."""
    if beta == 2.0:
        h = eta * eta
    elif beta != 1.0:
        h = eta ** beta
    else:
        h = eta
    return tau_alpha * h


@njit(cache=True)
def roulette(w, n, total, u):
    """Eqs. (1)/(18) drawn: the candidate q < n whose slice of the cumulative weights holds
    u * total (u uniform in [0, 1)), so P_q = w_q / total; uniform when every weight
    underflowed (a plain ant system far from any trail)."""
    if total > 0.0 and np.isfinite(total):
        r = u * total
        acc = 0.0
        for c in range(n):
            acc += w[c]
            if r < acc:
                return c
        return n - 1
    return min(n - 1, int(u * n))


def step_table(hmode: int, a: float, b: float, eps: float, stab: np.ndarray,
               mlen: np.ndarray, mcl: np.ndarray, cw: np.ndarray) -> tuple[np.ndarray, float,
                                                                            float, float]:
    """What a step's eta needs besides the nodes, computed once per plan: eta = 1 / den with
    den = ga d_je - gc d_ie + T[prev, m] + ec e(j) d_ij, where T holds every term of a
    (previous move, move) pair (Eq. 5's s by b, the flight cost's turn and climb, the detour's
    eps + a d_ij, or Eq. 1's d_ij). Returns (T, ga, gc, ec); T's last row is the start (no
    turn). Written out, the three forms of :func:`heuristic_distance`, :func:`heuristic_paper`
    and :func:`heuristic_detour` with ``extra`` = w_turn s + climb + w_clear e(j) d_ij."""
    s = np.asarray(stab, dtype=np.float64)  # its last row, the start, is 0: no turn
    extra = cw[0] * s + np.asarray(mcl, dtype=np.float64)[None, :]  # (M + 1, M)
    if hmode == H_INV_D:
        return mlen[None, :] + extra, 0.0, 0.0, float(cw[3])
    if hmode == H_PAPER:
        return a * extra + b * s, a, 0.0, a * float(cw[3])
    return eps + a * (mlen[None, :] + extra) + b * s, a, a, a * float(cw[3])


@njit(cache=True, inline='always')
def step_weights(cur, prev, goal_dist, stamp, sv, mask, strides, mlen, tau_x, ttab, blut,
                 codes, gmode, fp, cand, cmove, w, expo, nbr, nnb):
    """Eqs. (1)/(18) numerators [tau_j]^alpha [eta]^beta of the moves open to an ant at ``cur``.

    ``prev`` is the move that led to ``cur`` (-1 at the start: no turn). The moves weighed
    are the node's candidate list (:func:`candidate_lists`: its legal moves, or the
    ``candidates`` of them nearest the goal); where the list was cut and all of it is
    closed, every legal move (ACO's candidate-list rule, Dorigo and Stuetzle 2004, Sec.
    3.7.1). A move is open when its target is not on the ant's tabu list
    (``stamp[j] == sv``), which holds ``cur`` itself. Fills ``cand`` (targets), ``cmove``
    (moves) and ``w`` (weights) of the open moves; returns (count, sum).

    eta = 1 / den by :func:`step_table` (``ttab`` and ``fp``'s GA, GC, EC: every term that
    depends on the moves only is summed once per plan, not per step), times the force factor
    (Eqs. 15-17, ``gmode``) ``blut[codes[cur * M + m]]``: :func:`force_factor` of c**x for
    x = F cos phi rounded to the nearest table point (``planner.aco.force_codes``), the
    table blended by the iteration's delta once per iteration.
    """
    n_moves = strides.shape[0]
    ga, ec, beta = fp[FP_GA], fp[FP_EC], fp[FP_BETA]
    scale, floor = fp[FP_SCALE], fp[FP_FLOOR]
    base = -fp[FP_GC] * goal_dist[cur]
    row = prev if prev >= 0 else n_moves  # the last row of ``ttab``: no turn yet
    clear = ec > 0.0
    cbase = np.uint64(cur * n_moves)
    square = beta == 2.0
    code = nnb[cur]
    count = np.int64(code & np.uint8(0x7F))
    cut = (code & np.uint8(0x80)) != 0
    bits = mask[cur]
    n = 0
    total = 0.0
    full = False
    # one loop for the list and, if need be, every move: a second copy of the loop (inlined
    # or called) measured 1.3-3x slower per step, the hot loop's registers spilling
    while True:
        for q in range(n_moves if full else count):
            if full:
                # branch-free: an illegal move is computed at ``cur`` itself (always tabu,
                # so closed), weighs 0 and is overwritten by the next open move
                m = q
                j = cur + strides[m] * np.int64((bits >> np.uint32(m)) & np.uint32(1))
            else:
                m = np.int64(nbr[cur, q])
                j = cur + strides[m]
            ju = np.uint64(j)  # an unsigned index skips numba's negative-index wraparound
            is_open = stamp[ju] != sv
            t = max(tau_x[ju] * scale, floor)
            den = ga * goal_dist[ju] + base + ttab[row, m]
            if clear:
                den += ec * expo[ju] * mlen[m]
            h = 1.0 / max(den, 1e-12)  # :func:`_inverse`
            if gmode == G_CODES:
                h *= blut[codes[cbase + np.uint64(m)]]
            wt = t * (h * h) if square else choice_weight(t, h, beta)
            wt = wt if is_open else 0.0  # tabu data: a select, not a branch
            cand[n] = j
            cmove[n] = m
            w[n] = wt
            total += wt
            n += np.int64(is_open)
        if n > 0 or full or not cut:
            return n, total
        full = True


@njit(cache=True, parallel=True)
def move_codes(field, unit, size, mask):
    """:func:`planner.aco.force_codes`: per (node, move) the table point nearest to
    x = field[node] . unit[move], summed axis by axis in float64, flat uint8 (N * M); the
    nodes on all cores (each entry is computed alone, so the result does not depend on it).
    Where ``mask`` (empty: none) is 0 every move gets x = 0's point. (2-D or 3-D.)"""
    n, nd = field.shape
    n_moves = unit.shape[0]
    half = 0.5 * (size - 1)
    top = size - 1.0
    neutral = np.uint8(min(max(np.floor(half + 0.5), 0.0), top))
    ut = np.ascontiguousarray(unit.T)  # one row per axis: the move loop reads them in a row
    out = np.empty(n * n_moves, dtype=np.uint8)
    for i in prange(n):
        o = out[i * n_moves:(i + 1) * n_moves]
        if mask.shape[0] and mask[i] == 0:
            o[:] = neutral
            continue
        # the node's field once, the axes unrolled: 3x the speed of a loop over them, the
        # same sums in the same order
        f0, f1 = np.float64(field[i, 0]), np.float64(field[i, 1])
        if nd == 3:
            f2 = np.float64(field[i, 2])
            for m in range(n_moves):
                x = f0 * ut[0, m] + f1 * ut[1, m] + f2 * ut[2, m]
                o[m] = min(max(np.floor((x + 1.0) * half + 0.5), 0.0), top)
        else:
            for m in range(n_moves):
                x = f0 * ut[0, m] + f1 * ut[1, m]
                o[m] = min(max(np.floor((x + 1.0) * half + 0.5), 0.0), top)
    return out


@njit(cache=True, parallel=True)
def candidate_lists(mask, strides, goal_dist, size):
    """Per node, its legal moves in move order, at most ``size`` of them: where there are
    more, the ``size`` whose targets are nearest the goal (ties to the lower move). Returns
    (N, size) uint8 moves and (N,) uint8 counts, bit 7 set where the list was cut. Blocks of
    nodes on all cores (each node's list depends on that node alone)."""
    n_nodes, n_moves = mask.shape[0], strides.shape[0]
    nbr = np.zeros((n_nodes, size), dtype=np.uint8)
    nnb = np.zeros(n_nodes, dtype=np.uint8)
    block = 4096
    for b in prange((n_nodes + block - 1) // block):
        d = np.empty(n_moves)
        top_d = np.empty(size)
        top_m = np.zeros(size, dtype=np.int64)
        for u in range(b * block, min(n_nodes, (b + 1) * block)):
            bits = mask[u]
            if bits == 0:  # no legal move: an empty list (nnb and nbr are 0 already)
                continue
            c = 0
            for m in range(n_moves):
                if (bits >> np.uint32(m)) & np.uint32(1):
                    d[m] = goal_dist[u + strides[m]]
                    c += 1
                else:
                    d[m] = np.inf
            if c <= size:
                k = 0
                for m in range(n_moves):
                    if d[m] < np.inf:
                        nbr[u, k] = m
                        k += 1
                nnb[u] = c
                continue
            # the ``size`` nearest by insertion into a sorted top list (a strict < keeps the
            # lower move first among ties), then back in move order
            top_d[:] = np.inf
            for m in range(n_moves):
                v = d[m]
                if v < top_d[size - 1]:
                    r = size - 1
                    while r > 0 and v < top_d[r - 1]:
                        top_d[r] = top_d[r - 1]
                        top_m[r] = top_m[r - 1]
                        r -= 1
                    top_d[r] = v
                    top_m[r] = m
            for k in range(size):  # the kept moves back in move order, in place
                v = top_m[k]
                r = k
                while r > 0 and nbr[u, r - 1] > v:
                    nbr[u, r] = nbr[u, r - 1]
                    r -= 1
                nbr[u, r] = v
            nnb[u] = size | 0x80
    return nbr, nnb


@njit(cache=True)
def choose(w, n, total, u, q0):
    """ACS's pseudo-random proportional rule (Dorigo and Gambardella 1997): with probability
    ``q0`` the candidate of the largest weight, otherwise the roulette of Eqs. (1)/(18). One
    uniform ``u`` decides both: below q0 it picks the best, above it is rescaled to [0, 1)
    for the roulette (uniform again, given u >= q0)."""
    if u < q0:
        best = 0
        for c in range(1, n):
            if w[c] > w[best]:
                best = c
        return best
    return roulette(w, n, total, (u - q0) / (1.0 - q0))


@njit(cache=True)
def _walk_one(k, it, seed, start, goal, cap, stamp, where, mask, strides, mlen, tau_x,
              goal_dist, stab, ttab, blut, codes, gmode, fp, paths, plen, lengths,
              counters, mcl, expo, cw, nbr, nnb):
    """One ant from ``start``: steps by :func:`choose`, backtracking out of dead ends, at most
    ``cap`` steps (moves and backtracks) and a path that fits its row of ``paths``. The ant is
    dropped once its length plus ``goal_dist`` (a lower bound of the rest, and of the rest's
    flight cost) exceeds ``fp[FP_BOUND]``. An ant that arrives erases its loops
    (:func:`planner.path_repair.erase_loops`, when ``fp[FP_LOOPS]``; kept only if it lowers
    the cost). Writes its path, cost (spacings: the length, or the flight cost; inf if not
    reached) and counters [steps, backtracks, outcome]."""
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
    bound, q0 = fp[FP_BOUND], fp[FP_Q0]
    while True:
        if cur == goal:
            outcome = REACHED
            break
        if steps >= cap or depth + 1 >= paths.shape[1]:
            break
        n, total = step_weights(cur, prev, goal_dist, stamp, sv, mask, strides, mlen, tau_x,
                                ttab, blut, codes, gmode, fp, cand, cmove, w, expo, nbr, nnb)
        steps += 1
        if n == 0:
            # dead end: step back; the dead node stays tabu so it is never entered again
            if depth == 0:
                outcome = EXHAUSTED
                break
            length -= mlen[prev]
            depth -= 1
            cur = paths[k, depth]
            prev = move_of(strides, cur - paths[k, depth - 1]) if depth > 0 else -1
            back += 1
            continue
        state, u = _uniform(state)
        q = choose(w, n, total, u, q0)
        depth += 1
        cur = cand[q]
        prev = cmove[q]
        paths[k, depth] = cur
        stamp[cur] = sv
        length += mlen[prev]
        if length + goal_dist[cur] > bound:
            outcome = PRUNED
            break
    counters[k, 0] = steps
    counters[k, 1] = back
    counters[k, 2] = outcome
    plen[k] = depth + 1
    lengths[k] = np.inf
    if outcome == REACHED:
        # the cost summed afresh: backtracking added and took away
        row = paths[k]
        if fp[FP_LOOPS] > 0.0 and fp[FP_COST] == 0.0:
            # under the length cost an erased loop always shortens (one move of at most
            # sqrt(3) replaces two or more of at least 1): no copy, no comparison
            plen[k], lengths[k] = erase_loops_length(row, depth + 1, stamp, -sv, where, mask,
                                                     strides, mlen)
            return
        cost = walk_cost(row, depth + 1, strides, mlen, stab, mcl, expo, cw)
        if fp[FP_LOOPS] > 0.0:
            keep = row[:depth + 1].copy()
            n_new = erase_loops(row, depth + 1, stamp, -sv, where, mask, strides)
            erased = walk_cost(row, n_new, strides, mlen, stab, mcl, expo, cw)
            if erased < cost - 1e-12:
                plen[k], cost = n_new, erased
            else:
                row[:depth + 1] = keep
        lengths[k] = cost


@njit(cache=True)
def erase_loops_length(row, n, stamp, mark, where, mask, strides, mlen):
    """:func:`planner.path_repair.erase_loops` that also sums the kept moves' lengths as it
    jumps (the move found is the jump's), so that no second pass looks every move up:
    (new node count, length in spacings, summed in path order as
    :func:`planner.flight_cost.walk_cost` sums it)."""
    for t in range(n):
        stamp[row[t]] = mark
        where[row[t]] = t
    i = 0
    o = 1
    length = 0.0
    while i < n - 1:
        best = i  # the walk's next node row[i + 1] is one of the neighbours found
        best_m = 0
        u = row[i]
        bits = mask[u]
        for m in range(strides.shape[0]):
            if (bits >> np.uint32(m)) & np.uint32(1) == 0:
                continue
            v = u + strides[m]
            if stamp[v] == mark and where[v] > best:
                best = where[v]
                best_m = m
        row[o] = row[best]
        o += 1
        length += mlen[best_m]
        i = best
    return o, length


@njit(cache=True, parallel=True)
def walk_colony(it, seed, start, goal, cap, stamps, wheres, mask, strides, mlen, tau_x,
                goal_dist, stab, ttab, blut, codes, gmode, fp, paths, plen, lengths, counters,
                mcl, expo, cw, nbr, nnb):
    """Every ant of one iteration; ant k writes row k of ``paths`` (its nodes), ``plen``,
    ``lengths`` and ``counters``. ``stamps`` and ``wheres`` hold one tabu array and one
    index array per worker thread (row), reused across ants through distinct stamp values.
    Call it with a small parallel chunk size so that a worker slowed by other processes does
    not hold up the iteration."""
    for k in prange(paths.shape[0]):
        t = get_thread_id()
        _walk_one(k, it, seed, start, goal, cap, stamps[t], wheres[t], mask, strides, mlen,
                  tau_x, goal_dist, stab, ttab, blut, codes, gmode, fp, paths, plen, lengths,
                  counters, mcl, expo, cw, nbr, nnb)


@njit(cache=True)
def walk_colony_serial(it, seed, start, goal, cap, stamps, wheres, mask, strides, mlen, tau_x,
                       goal_dist, stab, ttab, blut, codes, gmode, fp, paths, plen, lengths,
                       counters, mcl, expo, cw, nbr, nnb):
    """:func:`walk_colony` on one thread (same results: each ant has its own stream)."""
    for k in range(paths.shape[0]):
        _walk_one(k, it, seed, start, goal, cap, stamps[0], wheres[0], mask, strides, mlen,
                  tau_x, goal_dist, stab, ttab, blut, codes, gmode, fp, paths, plen, lengths,
                  counters, mcl, expo, cw, nbr, nnb)


@njit(cache=True, inline='always')
def _power(tau, alpha):
    """tau ** alpha, by a square root for the paper's alpha = 1.5 (a tenth of pow's time)."""
    return tau * np.sqrt(tau) if alpha == 1.5 else tau ** alpha


@njit(cache=True)
def local_update(tau_x, scale, floor, alpha, tau_min, tau_max, paths, plen, xi, tau0, visits):
    """ACS's local update, tau <- (1 - xi) tau + xi tau0, once for every entry of a node in
    the iteration's walks (each walk's first ``plen`` nodes): c entries make
    tau <- (1 - xi)^c tau + (1 - (1 - xi)^c) tau0, one power per distinct node, clamped by
    Eq. (4). Applied after the walks, not during them: ants walking at once must not see
    each other's updates, or the answer would depend on the thread count (decisions D5).
    ``visits`` is an int32 scratch array over all nodes, 0 on entry and on return."""
    inv = 1.0 / alpha
    touched = np.empty(plen.sum(), dtype=np.int64)
    n = 0
    for k in range(paths.shape[0]):
        for t in range(1, plen[k]):
            j = paths[k, t]
            if visits[j] == 0:
                touched[n] = j
                n += 1
            visits[j] += 1
    # a walk enters a node at most once (its tabu list), so c is at most the walks' count:
    # one power per count, not per node
    keeps = (1.0 - xi) ** np.arange(paths.shape[0] + 1).astype(np.float64)
    for r in range(n):
        j = touched[r]
        c = visits[j]
        keep = keeps[c] if c < keeps.shape[0] else (1.0 - xi) ** c
        visits[j] = 0
        v = tau_x[j] * scale
        if v < floor:
            v = floor
        tau = keep * v ** inv + (1.0 - keep) * tau0
        if tau > tau_max:
            tau = tau_max
        elif tau < tau_min:
            tau = tau_min
        tau_x[j] = _power(tau, alpha) / scale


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
        tau_x[j] = _power(tau, alpha) / scale


@njit(cache=True)
def deposit_all(tau_x, scale, floor, alpha, tau_min, tau_max, paths, plen, amounts):
    """:func:`deposit` of ``amounts[k]`` on path ``k`` for every ant with a positive amount."""
    for k in range(paths.shape[0]):
        if amounts[k] > 0.0:
            deposit(tau_x, scale, floor, alpha, tau_min, tau_max, paths[k, :plen[k]],
                    amounts[k])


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
