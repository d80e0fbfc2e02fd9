"""Seeded random worlds for planner tests: small 2-D and 3-D lattices with blocks and noise,
a mission band and clearance, and a start and goal that are joined by some legal path."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from planner.lattice import Constraints, Lattice
from planner.world import World


@dataclass(frozen=True)
class Case:
    """One random planning problem."""

    seed: int
    world: World
    constraints: Constraints
    start: tuple[int, ...]
    goal: tuple[int, ...]

    @property
    def lattice(self) -> Lattice:
        return Lattice(self.world, self.constraints)


def occupancy(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    """Random axis-aligned blocks plus scattered single nodes."""
    occ = rng.random(shape) < rng.uniform(0.0, 0.18)
    for _ in range(int(rng.integers(0, 2 + np.prod(shape) // 40))):
        lo = [int(rng.integers(0, n)) for n in shape]
        hi = [min(n, a + int(rng.integers(1, max(2, n // 2)))) for a, n in zip(lo, shape,
                                                                             strict=True)]
        occ[tuple(slice(a, b) for a, b in zip(lo, hi, strict=True))] = True
    return occ


def random_case(seed: int, ndim: int, max_tries: int = 50) -> Case:
    """A solvable problem: start and goal in one face-connected traversable component."""
    rng = np.random.default_rng(seed)
    for _ in range(max_tries):
        if ndim == 2:
            shape = (int(rng.integers(5, 26)), int(rng.integers(5, 26)))
        else:
            shape = tuple(int(rng.integers(3, 11)) for _ in range(3))
        res = float(rng.choice([1.0, 2.5, 10.0]))
        occ = occupancy(rng, shape)
        altitude = 20.0 if ndim == 2 else None
        world = World(occupied=occ, resolution=res, altitude=altitude)
        d_min = float(rng.choice([0.0, 0.0, res, 1.5 * res]))
        if ndim == 3:
            top = (shape[2] - 1) * res
            h_min = float(rng.choice([0.0, res]))
            h_max = float(rng.choice([top, max(h_min, top - res)]))
        else:
            h_min, h_max = 0.0, 120.0
        c = Constraints(h_min=h_min, h_max=h_max, d_min=d_min, v_max=12.0)
        trav = Lattice(world, c).traversable
        labels, n = ndimage.label(trav)
        if n == 0:
            continue
        sizes = np.bincount(labels.ravel())[1:]
        big = int(np.argmax(sizes)) + 1
        if sizes[big - 1] < 2:
            continue
        nodes = np.argwhere(labels == big)
        a, b = rng.choice(len(nodes), size=2, replace=False)
        return Case(seed, world, c, tuple(int(v) for v in nodes[a]),
                    tuple(int(v) for v in nodes[b]))
    raise RuntimeError(f"seed {seed}: no solvable world in {max_tries} tries")


def cases(n: int, ndim: int, first_seed: int = 0) -> list[Case]:
    return [random_case(first_seed + i, ndim) for i in range(n)]
