"""Dijkstra's algorithm: the exact optimum on the lattice, the reference every benchmark uses.

The traversable graph (legal moves only, Euclidean step costs) is built from the lattice's move
mask as a sparse matrix and searched with ``scipy.sparse.csgraph.dijkstra``.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra as cs_dijkstra

from planner.api import register
from planner.lattice import Lattice
from planner.result import Search


def graph(lattice: Lattice) -> csr_matrix:
    """The legal-move graph as a CSR matrix over flat node indices (C order)."""
    mask = lattice.move_mask.ravel()
    n = mask.size
    rows, cols, w = [], [], []
    for m, (stride, length) in enumerate(zip(lattice.strides, lattice.step_lengths, strict=True)):
        src = np.flatnonzero(mask & np.uint32(1 << m))
        rows.append(src)
        cols.append(src + stride)
        w.append(np.full(len(src), length))
    r, c, d = np.concatenate(rows), np.concatenate(cols), np.concatenate(w)
    return csr_matrix((d, (r, c)), shape=(n, n))


def distances(lattice: Lattice, source: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Shortest legal-path length (metres) from ``source`` to every node, and predecessors."""
    dist, pred = cs_dijkstra(graph(lattice), directed=True, indices=lattice.flat(source),
                             return_predecessors=True)
    return dist.reshape(lattice.shape), pred


@register("dijkstra")
def dijkstra(lattice: Lattice, start: tuple[int, ...], goal: tuple[int, ...], *, seed: int = 0,
             progress=None, params=None) -> Search:
    s, g = lattice.flat(start), lattice.flat(goal)
    dist, pred = cs_dijkstra(graph(lattice), directed=True, indices=s, return_predecessors=True)
    if not np.isfinite(dist[g]):
        return Search(message="no path: the goal is not reachable from the start")
    chain = [g]
    while chain[-1] != s:
        chain.append(int(pred[chain[-1]]))
    path = lattice.unflat(np.array(chain[::-1]))
    return Search(path=path, stats={"expanded": int(np.isfinite(dist).sum())})
