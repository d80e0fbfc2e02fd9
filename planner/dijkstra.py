"""Dijkstra's algorithm: the exact optimum on the lattice, the reference every benchmark uses.

The search runs over the implicit legal-move graph (``Lattice.move_mask``, ``strides``,
``step_lengths``) with a binary heap, compiled with numba (:mod:`planner.graph_search`): about
13 bytes per node plus the open list, where a sparse matrix of the 26-neighbour graph would
need hundreds.
"""

from __future__ import annotations

import numpy as np

from planner.api import register
from planner.graph_search import search, shortest_path
from planner.lattice import Lattice
from planner.result import Search


def distances(lattice: Lattice, source: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Shortest legal-path length (metres) from ``source`` to every node (shape of the
    lattice, ``inf`` where unreachable) and the flat predecessor of every node (-9999 for
    the source and unreached nodes, as scipy.sparse.csgraph)."""
    dist, pred, _ = search(lattice, lattice.flat(source), -1, use_h=False)
    return dist.reshape(lattice.shape), pred


@register("dijkstra")
def dijkstra(lattice: Lattice, start: tuple[int, ...], goal: tuple[int, ...], *, seed: int = 0,
             progress=None, params=None) -> Search:
    return shortest_path(lattice, start, goal, use_h=False, progress=progress)
