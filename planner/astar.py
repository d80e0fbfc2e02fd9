"""A*: best-first search with the octile (2-D) / 3-D octile heuristic and a binary heap.

The heuristic is the exact shortest-move length on an empty lattice, consistent for every
legal move, so A* returns Dijkstra's optimum while expanding fewer nodes; ties in f go to the
deeper node. The search itself is :func:`planner.graph_search.best_first` (numba).
"""

from __future__ import annotations

import numpy as np

from planner.api import register
from planner.graph_search import chain, search
from planner.lattice import Lattice
from planner.result import Search


@register("astar")
def astar(lattice: Lattice, start: tuple[int, ...], goal: tuple[int, ...], *, seed: int = 0,
          progress=None, params=None) -> Search:
    s, g = lattice.flat(start), lattice.flat(goal)
    dist, pred, expanded = search(lattice, s, g, use_h=True, progress=progress)
    if not np.isfinite(dist[g]):
        return Search(message="no path: the goal is not reachable from the start")
    return Search(path=lattice.unflat(chain(pred, s, g)), stats={"expanded": expanded})
