"""What is done to an answer: line-of-sight pruning of a path into mission waypoints."""

from __future__ import annotations

import numpy as np

from planner.lattice import Lattice


def prune_line_of_sight(lattice: Lattice, points: np.ndarray) -> np.ndarray:
    """Indices of the points kept when every straight shortcut that stays legal is taken.

    Greedy string pulling: from each kept point, extend to the farthest later point whose
    straight segment stays inside the world and the band and at least d_min from every
    occupied node (checked exactly along the segment, :meth:`Lattice.segment_ok`). The first
    and last points are always kept; consecutive path points are always mutually visible for
    a legal lattice path, so the result is never worse than the input.
    """
    p = np.asarray(points, dtype=float)
    n = len(p)
    if n <= 2:
        return np.arange(n)
    keep = [0]
    i = 0
    while i < n - 1:
        j = i + 1
        while j + 1 < n and lattice.segment_ok(p[i], p[j + 1]):
            j += 1
        keep.append(j)
        i = j
    return np.array(keep)
