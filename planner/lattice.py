"""What a mission asks of the world, and the move rules every planner shares
(``docs/formats.md`` §1).

A node is *traversable* when it is not occupied, its clearance is >= d_min and
h_min <= z <= h_max. Moves go to the 8 (2-D) or 26 (3-D) neighbours at Euclidean cost; a
diagonal move is legal only when every node of the unit square/cube it crosses is traversable
(no corner cutting).

Why that rule also makes every legal move safe along its whole length: for an occupied node o
outside a unit cell C, the point of C nearest to o is C's corner nearest to o (clamping integer
coordinates gives integers), so every point of C is at least clearance(corner) >= d_min from o.
Grid paths therefore need no extra segment check.
"""

from __future__ import annotations

import itertools
import math
import threading
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from planner.world import World

KEPT = 4  # lattices of one world kept for later queries (Lattice.of)
_KEEPING = threading.Lock()


@dataclass(frozen=True)
class Constraints:
    """Eqs. (19)-(21): clearance d_min, altitude band [h_min, h_max] (above home), speed v_max."""

    h_min: float = -math.inf
    h_max: float = math.inf
    d_min: float = 0.0
    v_max: float = math.inf


def move_offsets(ndim: int) -> np.ndarray:
    """The 8 / 26 neighbour offsets, lexicographic, shape (M, ndim), int64."""
    return np.array([d for d in itertools.product((-1, 0, 1), repeat=ndim) if any(d)],
                    dtype=np.int64)


def traversable_mask(world: World, c: Constraints) -> np.ndarray:
    """Nodes that are free, at least ``d_min`` from any occupied node, inside the band."""
    free = ~world.occupied & (world.clearance >= c.d_min)
    if world.ndim == 3:
        z = np.arange(world.shape[2]) * world.resolution
        band = (z >= c.h_min - 1e-9) & (z <= c.h_max + 1e-9)
        return free & band[None, None, :]
    z = world.altitude if world.altitude is not None else 0.0
    return free if c.h_min - 1e-9 <= z <= c.h_max + 1e-9 else np.zeros_like(free)


def legal_move_mask(traversable: np.ndarray) -> np.ndarray:
    """uint32 per node: bit m set when move ``move_offsets(ndim)[m]`` from there is legal.

    A move d from node a is legal when a + e is traversable for every e with e_i in {0, d_i}
    (the cell it crosses, its target included).
    """
    nd = traversable.ndim
    pad = np.pad(traversable, 1, constant_values=False)
    inner = tuple(slice(1, n + 1) for n in traversable.shape)

    def shifted(e: tuple[int, ...]) -> np.ndarray:
        return pad[tuple(slice(1 + k, n + 1 + k) for k, n in zip(e, traversable.shape,
                                                                 strict=True))]

    mask = np.zeros(traversable.shape, dtype=np.uint32)
    for m, d in enumerate(move_offsets(nd)):
        ok = pad[inner].copy()
        for e in itertools.product(*[(0, int(v)) if v else (0,) for v in d]):
            if any(e):
                ok &= shifted(e)
        mask |= ok.astype(np.uint32) << np.uint32(m)
    return mask


class Lattice:
    """The search space of one query: world + constraints -> traversable nodes and legal moves."""

    def __init__(self, world: World, constraints: Constraints) -> None:
        self.world = world
        self.constraints = constraints
        self.shape = world.shape
        self.ndim = world.ndim
        self.offsets = move_offsets(self.ndim)
        self.step_lengths = np.linalg.norm(self.offsets, axis=1) * world.resolution

    @classmethod
    def of(cls, world: World, constraints: Constraints) -> Lattice:
        """The lattice of ``world`` under ``constraints``, the same object for the same
        constraints on the same world (the last :data:`KEPT` kept in ``world.memo``), so that
        queries after the first reuse its masks and tables. Nothing mutates them."""
        with _KEEPING:  # a campaign's worker threads may plan on one world at once
            kept = world.memo.setdefault("lattices", {})
            lat = kept.pop(constraints, None) or cls(world, constraints)
            kept[constraints] = lat  # the most recent last
            while len(kept) > KEPT:
                del kept[next(iter(kept))]
        return lat

    @cached_property
    def traversable(self) -> np.ndarray:
        return traversable_mask(self.world, self.constraints)

    @cached_property
    def move_mask(self) -> np.ndarray:
        return legal_move_mask(self.traversable)

    @cached_property
    def rays(self) -> np.ndarray:
        """:func:`planner.path_repair.ray_lengths` of the flat move mask: (N, M) uint8."""
        from planner.path_repair import ray_lengths  # numba: not for every user of a lattice

        return ray_lengths(np.ascontiguousarray(self.move_mask.ravel()),
                           self.strides.astype(np.int64))

    @cached_property
    def cstrides(self) -> np.ndarray:
        """Flat-index offset of one step along each axis (C order), int64."""
        return np.array([int(np.prod(self.shape[i + 1:])) for i in range(self.ndim)],
                        dtype=np.int64)

    @cached_property
    def strides(self) -> np.ndarray:
        """Flat-index offset of each move (C order)."""
        return self.offsets @ self.cstrides

    def flat(self, node: tuple[int, ...]) -> int:
        return int(np.ravel_multi_index(node, self.shape))

    def unflat(self, index: int | np.ndarray) -> np.ndarray:
        return np.stack(np.unravel_index(index, self.shape), axis=-1)

    def is_traversable(self, node: tuple[int, ...]) -> bool:
        return self.world.contains_node(node) and bool(self.traversable[node])

    def neighbours(self, node: tuple[int, ...]) -> list[tuple[tuple[int, ...], float]]:
        """Legal successors of ``node`` with their step lengths in metres."""
        bits = int(self.move_mask[node])
        return [(tuple(int(v) for v in np.add(node, self.offsets[m])), float(self.step_lengths[m]))
                for m in range(len(self.offsets)) if bits >> m & 1]

    def is_legal_move(self, a: tuple[int, ...], b: tuple[int, ...]) -> bool:
        d = np.subtract(b, a)
        if not self.world.contains_node(a) or np.any(np.abs(d) > 1) or not d.any():
            return False
        m = int(np.flatnonzero(np.all(self.offsets == d, axis=1))[0])
        return bool(int(self.move_mask[a]) >> m & 1)

    def check_path(self, path: np.ndarray) -> str | None:
        """None when ``path`` (N, ndim nodes) is a chain of legal moves, else the reason."""
        path = np.asarray(path)
        if len(path) == 0:
            return "empty path"
        if not self.is_traversable(tuple(path[0])):
            return f"node {tuple(int(v) for v in path[0])} is not traversable"
        for a, b in zip(path[:-1], path[1:], strict=True):
            if not self.is_legal_move(tuple(a), tuple(b)):
                return f"move {tuple(int(v) for v in a)} -> {tuple(int(v) for v in b)} is not legal"
        return None

    def in_band(self, z: np.ndarray) -> np.ndarray:
        c = self.constraints
        return (np.asarray(z) >= c.h_min - 1e-9) & (np.asarray(z) <= c.h_max + 1e-9)

    def segment_ok(self, a: np.ndarray, b: np.ndarray) -> bool:
        """A straight segment (metres, ndim) inside the world, the band, and >= d_min clear."""
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        if not self.world.in_bounds(np.stack([a, b])).all():
            return False
        if self.ndim == 3 and not self.in_band(np.array([a[2], b[2]])).all():
            return False  # the band is convex: both ends inside means the whole segment is
        if self.ndim == 2 and not self.traversable.any():
            return False
        return self.world.segment_is_clear(a, b, self.constraints.d_min)
