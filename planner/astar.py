"""A*: best-first search with the octile (2-D) / 3-D octile heuristic and a binary heap.

The heuristic is the exact shortest-move length on an empty lattice, consistent for every
legal move, so A* returns Dijkstra's optimum while expanding fewer nodes; ties in f go to the
deeper node. The search itself is :func:`planner.graph_search.best_first` (numba).
"""

from __future__ import annotations

from planner.api import register
from planner.graph_search import shortest_path
from planner.lattice import Lattice
from planner.result import Search


@register("astar")
def astar(lattice: Lattice, start: tuple[int, ...], goal: tuple[int, ...], *, seed: int = 0,
          progress=None, params=None) -> Search:
    return shortest_path(lattice, start, goal, use_h=True, progress=progress)
