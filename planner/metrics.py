"""Path metrics shared by every planner and benchmark (``uavtp plan --json``,
``docs/formats.md`` §3)."""

from __future__ import annotations

import re
import resource

import numpy as np

from planner.lattice import Lattice


def peak_rss_mb() -> float:
    """This process's peak resident memory (MB).

    Linux's VmHWM belongs to the address space and starts afresh at exec; getrusage's
    ru_maxrss survives exec, so a child spawned by a large parent would report the parent's
    peak. ru_maxrss is the fallback where /proc is missing.
    """
    try:
        with open("/proc/self/status") as f:
            m = re.search(r"^VmHWM:\s+(\d+)\s+kB", f.read(), re.M)
        if m:
            return int(m[1]) / 1024.0
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def polyline_length(points: np.ndarray) -> float:
    """Euclidean length of a polyline (N, d) in its own units."""
    p = np.asarray(points, dtype=float)
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()) if len(p) > 1 else 0.0


def turns(points: np.ndarray) -> int:
    """Interior points where the direction of travel changes (the paper's inflection points)."""
    p = np.asarray(points, dtype=float)
    if len(p) < 3:
        return 0
    d = np.diff(p, axis=0)
    d = d[np.linalg.norm(d, axis=1) > 0]  # a repeated point is no move, hence no turn
    if len(d) < 2:
        return 0
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    return int(np.sum(np.linalg.norm(d[1:] - d[:-1], axis=1) > 1e-9))


def unsafe_points(lattice: Lattice, path: np.ndarray) -> int:
    """Path nodes, or segments between safe nodes, closer than d_min to an occupied node.

    Legal lattice moves need no segment check (see :mod:`planner.lattice`); other segments
    (any-angle or sampling planners) are checked exactly.
    """
    path = np.asarray(path)
    if len(path) == 0:
        return 0
    w, d_min = lattice.world, lattice.constraints.d_min
    if np.issubdtype(path.dtype, np.integer):
        inside = np.all((path >= 0) & (path < np.array(w.shape)), axis=1)
        node_bad = ~inside
        node_bad[inside] = (w.occupied[tuple(path[inside].T)]
                            | (w.clearance[tuple(path[inside].T)] < d_min))
        pts = w.coords(path)
        legal = np.array([lattice.is_legal_move(tuple(a), tuple(b))
                          for a, b in zip(path[:-1], path[1:], strict=True)], dtype=bool)
    else:
        pts = path
        c = w.clearance_at(pts)
        node_bad = (c < d_min) | (c == 0) | ~w.in_bounds(pts)
        legal = np.zeros(len(pts) - 1, dtype=bool)
    count = int(node_bad.sum())
    for i in np.flatnonzero(~legal & ~node_bad[:-1] & ~node_bad[1:]):
        if not w.segment_is_clear(pts[i], pts[i + 1], d_min):
            count += 1
    return count
