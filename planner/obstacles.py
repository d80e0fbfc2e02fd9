"""Obstacle shapes of the scenario format (``docs/formats.md`` §1) as point-membership tests.

Every shape answers ``contains(x, y, z)`` on broadcastable coordinate arrays (metres, ENU), with
"inside or on the boundary" counting as inside. ``EPS`` absorbs the float error of ``i * r``
(``3 * 0.05 == 0.15000000000000002``) so that a node lying on a face is on it, as the format says.
In a 2-D world the nodes sit on the horizontal plane ``z = altitude``; a shape given without a
vertical extent (a 2-D box, a cylinder or polygon without ``z``) is an infinitely tall prism.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

EPS = 1e-9  # metres

Bounds = tuple[tuple[float, float], ...]  # per axis (lo, hi) in metres; infinite where unbounded


def _within(v: np.ndarray, lo: float, hi: float) -> np.ndarray:
    return (v >= lo - EPS) & (v <= hi + EPS)


@dataclass(frozen=True)
class Box:
    min: tuple[float, ...]
    max: tuple[float, ...]
    name: str = ""
    kind = "box"

    def contains(self, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        m = _within(x, self.min[0], self.max[0]) & _within(y, self.min[1], self.max[1])
        if len(self.min) == 3:
            m = m & _within(z, self.min[2], self.max[2])
        return m

    def bounds(self) -> Bounds:
        lo = list(self.min) + [-math.inf] * (3 - len(self.min))
        hi = list(self.max) + [math.inf] * (3 - len(self.max))
        return tuple(zip(lo, hi, strict=True))


@dataclass(frozen=True)
class Cylinder:
    center: tuple[float, float]
    radius: float
    z: tuple[float, float] | None = None
    name: str = ""
    kind = "cylinder"

    def contains(self, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        cx, cy = self.center
        m = (x - cx) ** 2 + (y - cy) ** 2 <= (self.radius + EPS) ** 2
        if self.z is not None:
            m = m & _within(z, *self.z)
        return m

    def bounds(self) -> Bounds:
        (cx, cy), r = self.center, self.radius
        zb = self.z if self.z is not None else (-math.inf, math.inf)
        return ((cx - r, cx + r), (cy - r, cy + r), zb)


@dataclass(frozen=True)
class Sphere:
    center: tuple[float, ...]  # 3 values; 2 in a 2-D world means a vertical cylinder-like disc
    radius: float
    name: str = ""
    kind = "sphere"

    def contains(self, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        d2 = (x - self.center[0]) ** 2 + (y - self.center[1]) ** 2
        if len(self.center) == 3:
            d2 = d2 + (z - self.center[2]) ** 2
        return d2 <= (self.radius + EPS) ** 2

    def bounds(self) -> Bounds:
        r = self.radius
        b = [(c - r, c + r) for c in self.center]
        return tuple(b + [(-math.inf, math.inf)] * (3 - len(b)))


def polygon_distance(vertices: tuple[tuple[float, float], ...], x: np.ndarray,
                     y: np.ndarray) -> np.ndarray:
    """Horizontal distance from each point to a polygon, 0 inside (even-odd crossings of a
    ray toward +x) or on it."""
    inside = np.zeros(x.shape, dtype=bool)
    d2 = np.full(x.shape, np.inf)
    for (x1, y1), (x2, y2) in zip(vertices, vertices[1:] + vertices[:1], strict=True):
        straddles = (y1 > y) != (y2 > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            x_cross = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
        inside ^= straddles & (x < x_cross)
        ex, ey = x2 - x1, y2 - y1
        ll = ex * ex + ey * ey
        f = np.clip(((x - x1) * ex + (y - y1) * ey) / ll, 0.0, 1.0) if ll > 0 else 0.0
        d2 = np.minimum(d2, (x - x1 - f * ex) ** 2 + (y - y1 - f * ey) ** 2)
    return np.where(inside, 0.0, np.sqrt(d2))


@dataclass(frozen=True)
class Polygon:
    vertices: tuple[tuple[float, float], ...]
    z: tuple[float, float] | None = None
    name: str = ""
    kind = "polygon"

    def contains(self, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        m = polygon_distance(self.vertices, *np.broadcast_arrays(x, y)) <= EPS
        if self.z is not None:
            m = m & _within(z, *self.z)
        return m

    def bounds(self) -> Bounds:
        xs = [p[0] for p in self.vertices]
        ys = [p[1] for p in self.vertices]
        zb = self.z if self.z is not None else (-math.inf, math.inf)
        return ((min(xs), max(xs)), (min(ys), max(ys)), zb)


@dataclass(frozen=True)
class Hill:
    """Terrain: occupied where z <= height * exp(-((x-cx)^2 + (y-cy)^2) / (2 sigma^2)).

    Taken literally, the surface never reaches zero, so every node at z = 0 lies under a hill:
    a world with a hill has solid ground.
    """

    center: tuple[float, float]
    height: float
    sigma: float
    name: str = ""
    kind = "hill"

    def surface(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        cx, cy = self.center
        return self.height * np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / (2.0 * self.sigma**2))

    def contains(self, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        return z <= self.surface(x, y) + EPS

    def bounds(self) -> Bounds:
        return ((-math.inf, math.inf), (-math.inf, math.inf), (-math.inf, self.height))


Obstacle = Box | Cylinder | Sphere | Polygon | Hill
KINDS: dict[str, type] = {c.kind: c for c in (Box, Cylinder, Sphere, Polygon, Hill)}
