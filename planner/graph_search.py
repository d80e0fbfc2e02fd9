"""Numba kernels shared by the lattice planners: a binary heap, the octile heuristic, best-first
search (Dijkstra / A*) over the implicit move graph, and an exact segment clearance test.

The graph is never built: a node's legal moves are the set bits of ``Lattice.move_mask`` and
move m goes to ``node + strides[m]`` (flat C-order index) at cost ``step_lengths[m]``. So the
memory of a search is a few arrays of one entry per node, instead of one per edge.

Every kernel works on flat indices and a 3-D shape; a 2-D world is the 3-D one with one
z layer (``shape3`` gives (nx, ny, 1), which has the same flat indices).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numba import njit

from planner.lattice import Lattice
from planner.result import Search

NO_PRED = -9999  # predecessor of the source and of unreached nodes (as scipy.sparse.csgraph)
CHUNK = 1 << 17  # expansions between progress reports
SQ2, SQ3 = math.sqrt(2.0), math.sqrt(3.0)


def shape3(lattice: Lattice) -> np.ndarray:
    """The lattice shape as three int64 values (a 2-D world gets a single z layer)."""
    s = list(lattice.shape) + [1] * (3 - lattice.ndim)
    return np.array(s, dtype=np.int64)


@njit(cache=True, inline='always')
def _before(f1: float, g1: float, f2: float, g2: float) -> bool:
    # heap order: smaller f first, then the larger g (the deeper node) on ties
    return f1 < f2 or (f1 == f2 and g1 > g2)


# -- coordinates and heuristics ---------------------------------------------------------------
@njit(cache=True, inline='always')
def unflat3(f, shape):
    nyz = shape[1] * shape[2]
    return f // nyz, (f // shape[2]) % shape[1], f % shape[2]


@njit(cache=True, inline='always')
def octile(a, b, shape, res):
    """Shortest 8/26-move length between flat nodes a and b on an empty lattice (metres).

    With sorted |dx| >= |dy| >= |dz|: dz cube diagonals, dy - dz face diagonals, dx - dy axis
    moves. Consistent for every legal move, so A* with it returns the optimum.
    """
    ai, aj, ak = unflat3(a, shape)
    bi, bj, bk = unflat3(b, shape)
    x, y, z = abs(ai - bi), abs(aj - bj), abs(ak - bk)
    if x < y:
        x, y = y, x
    if y < z:
        y, z = z, y
    if x < y:
        x, y = y, x
    return res * ((x - y) + SQ2 * (y - z) + SQ3 * z)


@njit(cache=True, inline='always')
def euclid(a, b, shape, res):
    ai, aj, ak = unflat3(a, shape)
    bi, bj, bk = unflat3(b, shape)
    return res * math.sqrt((ai - bi) ** 2 + (aj - bj) ** 2 + (ak - bk) ** 2)


# -- indexed heap (decrease-key): holds only the open nodes, ordered by f then larger g ------
OPEN_NONE, OPEN_CLOSED = -1, -2  # pos[] of a node never opened / already expanded


@njit(cache=True, inline='always')
def _put(hf, hg, hv, pos, i, f, g, v):
    """Heap slot i holds node v with key (f, g)."""
    hf[i], hg[i], hv[i] = f, g, v
    pos[v] = i


@njit(cache=True, inline='always')
def iheap_up(hf, hg, hv, pos, i):
    f, g, v = hf[i], hg[i], hv[i]
    while i > 0:
        p = (i - 1) >> 1
        if not _before(f, g, hf[p], hg[p]):
            break
        _put(hf, hg, hv, pos, i, hf[p], hg[p], hv[p])
        i = p
    _put(hf, hg, hv, pos, i, f, g, v)


@njit(cache=True, inline='always')
def iheap_pop(hf, hg, hv, pos, size):
    """Remove the top node (marked closed in ``pos``); returns (node, new size)."""
    u = hv[0]
    pos[u] = OPEN_CLOSED
    size -= 1
    if size > 0:
        f, g, v = hf[size], hg[size], hv[size]
        i = 0
        while True:
            c = 2 * i + 1
            if c >= size:
                break
            if c + 1 < size and _before(hf[c + 1], hg[c + 1], hf[c], hg[c]):
                c += 1
            if not _before(hf[c], hg[c], f, g):
                break
            _put(hf, hg, hv, pos, i, hf[c], hg[c], hv[c])
            i = c
        _put(hf, hg, hv, pos, i, f, g, v)
    return u, size


def new_heap(cap: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Empty heap arrays (f, g, node) for ``cap`` open nodes."""
    return np.empty(cap), np.empty(cap), np.empty(cap, dtype=np.int64)


def grow(hf: np.ndarray, hg: np.ndarray, hv: np.ndarray,
         size: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The heap arrays with twice the room. Kernels never reallocate (an array variable that
    is reassigned inside a numba loop costs reference counting on every use, 4x slower here);
    they return HEAP_FULL and the caller grows the heap and resumes."""
    cap = 2 * hf.size
    nf, ng, nv = np.empty(cap), np.empty(cap), np.empty(cap, dtype=hv.dtype)
    nf[:size], ng[:size], nv[:size] = hf[:size], hg[:size], hv[:size]
    return nf, ng, nv


@njit(cache=True, inline='always')
def iheap_set(hf, hg, hv, pos, size, v, f, g):
    """Insert node v or lower its key to (f, g); returns the new size. The caller makes room
    (``size < hf.size``) with :func:`grow` first."""
    i = pos[v]
    if i < 0:
        i = size
        size += 1
        hv[i] = v
    hf[i], hg[i] = f, g
    iheap_up(hf, hg, hv, pos, i)
    return size


# -- best-first search (Dijkstra when use_h is False, A* with the octile heuristic otherwise) --
RUNNING, FOUND, EXHAUSTED, HEAP_FULL = 0, 1, 2, 3


@njit(cache=True)
def best_first(mask, strides, steps, shape, res, target, use_h, dist, pred, pos,
               hf, hg, hv, size, budget):
    """Expand up to ``budget`` nodes; resumable. Returns (status, size, expanded): RUNNING
    (budget used up), FOUND (target closed), EXHAUSTED (nothing left) or HEAP_FULL (grow the
    heap arrays and call again; the kernel never reallocates, which keeps it fast).

    ``target`` < 0 searches the whole component (Dijkstra's distances to every node).
    """
    nm = strides.size
    expanded = 0
    cap = hf.size
    while size > 0:
        if size + nm > cap:
            return HEAP_FULL, size, expanded
        u, size = iheap_pop(hf, hg, hv, pos, size)
        expanded += 1
        if u == target:
            return FOUND, size, expanded
        gu = dist[u]
        bits = mask[u]
        for m in range(nm):
            if (bits >> m) & 1:
                v = u + strides[m]
                if pos[v] == OPEN_CLOSED:
                    continue
                ng = gu + steps[m]
                if ng < dist[v]:
                    dist[v] = ng
                    pred[v] = u
                    h = octile(v, target, shape, res) if use_h else 0.0
                    size = iheap_set(hf, hg, hv, pos, size, v, ng + h, ng)
        if expanded >= budget:
            return RUNNING, size, expanded
    return EXHAUSTED, size, expanded


def search(lattice: Lattice, source: int, target: int, use_h: bool,
           progress: Callable[[int, int], None] | None = None
           ) -> tuple[np.ndarray, np.ndarray, int]:
    """Run :func:`best_first` from flat ``source``; returns (dist, pred, expanded), flat.

    Memory: 8 (dist) + 4 (pred) + 4 (heap position) bytes per node, plus the open list.
    """
    mask, dist, pred, pos = node_arrays(lattice, NO_PRED)
    hf, hg, hv = new_heap(1 << 12)
    res = float(lattice.world.resolution)
    dist[source] = 0.0
    h0 = float(octile(source, target, shape3(lattice), res)) if use_h else 0.0
    size = iheap_set(hf, hg, hv, pos, 0, source, h0, 0.0)
    args = (mask, lattice.strides.astype(np.int64), lattice.step_lengths.astype(np.float64),
            shape3(lattice), res, int(target), bool(use_h), dist, pred, pos)
    _, expanded = drive(best_first, args, (hf, hg, hv), size, (), progress,
                        int(lattice.traversable.sum()))
    return dist, pred, expanded


def node_arrays(lattice: Lattice, no_parent: int = -1
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A search's arrays of one entry per node: the move masks (flat), the costs (inf), the
    parents (``no_parent``) and the heap positions (OPEN_NONE), indices as narrow as the
    node count allows."""
    mask = lattice.move_mask.ravel()
    n = mask.size
    itype = np.int32 if n < 2**31 else np.int64
    return (mask, np.full(n, np.inf), np.full(n, no_parent, dtype=itype),
            np.full(n, OPEN_NONE, dtype=itype))


def drive(kernel: Callable, args: tuple, heap: tuple[np.ndarray, np.ndarray, np.ndarray],
          size: int, extra: tuple, progress: Callable[[int, int], None] | None,
          total: int) -> tuple[int, int]:
    """Run a resumable best-first kernel, ``kernel(*args, hf, hg, hv, size, budget, *extra)``
    returning (status, size, expanded), to its end: the heap grows when it is full and
    ``progress`` hears (expanded, total) after every chunk. Returns (status, expanded)."""
    hf, hg, hv = heap
    expanded = 0
    while True:
        status, size, done = kernel(*args, hf, hg, hv, size, CHUNK, *extra)
        expanded += done
        if status == HEAP_FULL:
            hf, hg, hv = grow(hf, hg, hv, size)
            continue
        if progress is not None:
            progress(min(expanded, total), total)
        if status != RUNNING:
            return status, expanded


def shortest_path(lattice: Lattice, start: tuple[int, ...], goal: tuple[int, ...],
                  use_h: bool, progress: Callable[[int, int], None] | None) -> Search:
    """Dijkstra (``use_h`` False) or A* from ``start`` to ``goal`` as a :class:`Search`."""
    s, g = lattice.flat(start), lattice.flat(goal)
    dist, pred, expanded = search(lattice, s, g, use_h=use_h, progress=progress)
    if not np.isfinite(dist[g]):
        return Search(message="no path: the goal is not reachable from the start")
    return Search(path=lattice.unflat(chain(pred, s, g)), stats={"expanded": expanded})


def chain(pred: np.ndarray, source: int, target: int) -> np.ndarray:
    """Flat node indices from ``source`` to ``target`` along ``pred``."""
    out = [target]
    while out[-1] != source:
        out.append(int(pred[out[-1]]))
    return np.array(out[::-1], dtype=np.int64)


# -- exact segment clearance ------------------------------------------------------------------
@njit(cache=True, inline='always')
def _point_segment(ox, oy, oz, ax, ay, az, dx, dy, dz, ll):
    t = 0.0
    if ll > 0.0:
        t = ((ox - ax) * dx + (oy - ay) * dy + (oz - az) * dz) / ll
        t = min(1.0, max(0.0, t))
    ex, ey, ez = ax + t * dx - ox, ay + t * dy - oy, az + t * dz - oz
    return math.sqrt(ex * ex + ey * ey + ez * ez)


@njit(cache=True, inline='always')
def _node_near(arc, length, ax, ay, az, dx, dy, dz, res, nx, ny, nz):
    """The node nearest to the point ``arc`` metres along segment a + t d (clipped to the
    world), and that point's distance from it."""
    t = arc / length if length > 0.0 else 0.0
    qx, qy, qz = ax + t * dx, ay + t * dy, az + t * dz
    ci = min(nx - 1, max(0, int(round(qx / res))))
    cj = min(ny - 1, max(0, int(round(qy / res))))
    ck = min(nz - 1, max(0, int(round(qz / res))))
    off = math.sqrt((qx - ci * res) ** 2 + (qy - cj * res) ** 2 + (qz - ck * res) ** 2)
    return ci, cj, ck, off


@njit(cache=True)
def margin_of(d_min):
    """How much more than ``d_min`` a segment must clear here: 1e-9 relative, so that float
    rounding can never make a segment pass here and fail ``Lattice.segment_ok``."""
    return 1e-9 * (1.0 + d_min)


@njit(cache=True)
def segment_clear(occ, clr, shape, res, ax, ay, az, bx, by, bz, d_min):
    """Whether every point of segment a-b (metres) is at least thr = d_min + margin from every
    occupied node: exact, not sampled.

    Sphere tracing on the clearance field (EDT at the nodes, 1-Lipschitz): a point q with
    nearest node c is at least clr[c] - |q - c| from every occupied node, so the stretch of
    the segment within clr[c] - |q - c| - thr of q is safe and is skipped. Where that radius
    is small (near obstacles) a stretch of res/2 is checked exactly instead: every occupied
    node that could come within thr of it is measured against the segment.
    """
    thr = d_min + margin_of(d_min)
    dx, dy, dz = bx - ax, by - ay, bz - az
    ll = dx * dx + dy * dy + dz * dz
    length = math.sqrt(ll)
    nx, ny, nz = shape[0], shape[1], shape[2]
    h = 0.5 * res
    done = 0.0  # arc length up to which the segment is verified
    while True:
        # try to certify a ball around the first unverified point
        ci, cj, ck, off = _node_near(done, length, ax, ay, az, dx, dy, dz, res, nx, ny, nz)
        radius = clr[(ci * ny + cj) * nz + ck] - off - thr
        if radius >= 0.25 * res:
            done += radius
        else:
            # exact check of the stretch [done, done + h] around its midpoint
            s1 = min(length, done + h)
            half = 0.5 * (s1 - done)
            ci, cj, ck, off = _node_near(done + half, length, ax, ay, az, dx, dy, dz, res, nx,
                                         ny, nz)
            reach = thr + off + half
            w = int(math.ceil(reach / res))
            for i in range(max(0, ci - w), min(nx, ci + w + 1)):
                for j in range(max(0, cj - w), min(ny, cj + w + 1)):
                    for k in range(max(0, ck - w), min(nz, ck + w + 1)):
                        if not occ[(i * ny + j) * nz + k]:
                            continue
                        d = _point_segment(i * res, j * res, k * res, ax, ay, az, dx, dy, dz, ll)
                        if d < thr:
                            return False
            done = s1 if s1 > done else done + h
        if done >= length:
            return True


class SegmentChecker:
    """``ok(a, b)``: Lattice.segment_ok's rule (world box, altitude band, d_min exactly), fast.

    It accepts a segment only when it clears d_min by the tiny margin of :func:`margin_of`,
    so whatever it accepts ``Lattice.segment_ok`` accepts too.
    """

    def __init__(self, lattice: Lattice) -> None:
        w = lattice.world
        self.lattice = lattice
        self.occ = w.occupied.ravel()
        self.clr = np.ascontiguousarray(w.clearance, dtype=np.float64).ravel()
        self.shape = shape3(lattice)
        self.res = float(w.resolution)
        self.d_min = float(lattice.constraints.d_min)
        self.extent = np.append(w.extent, 0.0)[:3] if w.ndim == 2 else w.extent.astype(float)
        c = lattice.constraints
        if w.ndim == 3:
            self.zlo, self.zhi = max(0.0, c.h_min), min(float(w.extent[2]), c.h_max)
        else:
            self.zlo, self.zhi = 0.0, 0.0
        # Lattice.segment_ok refuses every segment of a 2-D world flown outside the band
        self.usable = w.ndim == 3 or bool(lattice.traversable.any())

    def inside(self, p: np.ndarray) -> bool:
        q = np.zeros(3)
        q[:len(p)] = p
        return bool(np.all(q >= -1e-9) and np.all(q <= self.extent + 1e-9)
                    and self.zlo - 1e-9 <= q[2] <= self.zhi + 1e-9)

    def ok(self, a: np.ndarray, b: np.ndarray) -> bool:
        if not (self.usable and self.inside(a) and self.inside(b)):
            return False
        a3, b3 = np.zeros(3), np.zeros(3)
        a3[:len(a)], b3[:len(b)] = a, b
        return bool(segment_clear(self.occ, self.clr, self.shape, self.res, a3[0], a3[1], a3[2],
                                  b3[0], b3[1], b3[2], self.d_min))
