"""The world: a lattice of nodes, their occupancy and their clearance (``docs/formats.md`` §1).

Node (i, j[, k]) sits at (i*r, j*r[, k*r]) metres in the local ENU frame whose origin is home.
A node is occupied when it lies inside (or on) any obstacle or is blocked in the map.
Clearance is the Euclidean distance in metres from a point to the nearest occupied node.

The world holds what is *free* of any mission: occupancy and clearance. What a mission asks
(altitude band, d_min) lives in :mod:`planner.lattice`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import pymap3d
from scipy import ndimage
from scipy.spatial import cKDTree

from planner.obstacles import Obstacle

BYTES_PER_NODE = 40  # occupancy, clearance, EDT work arrays, traversable, move mask, planner state


@dataclass(frozen=True)
class Origin:
    """Home: geodetic latitude/longitude in degrees and altitude AMSL in metres."""

    lat: float = 47.397742
    lon: float = 8.545594
    alt: float = 488.0


def nearest_occupied_indices(occupied: np.ndarray) -> np.ndarray:
    """scipy's feature transform of ``~occupied``: per node the indices of its nearest
    occupied node, (ndim,) + shape int32 (some node must be occupied)."""
    return ndimage.distance_transform_edt(~occupied, return_distances=False,
                                          return_indices=True)


@dataclass(frozen=True, eq=False)
class World:
    """Occupancy on the lattice plus everything derived from it.

    ``altitude`` is the height of the node plane of a 2-D world (``None`` in 3-D).
    """

    occupied: np.ndarray
    resolution: float
    origin: Origin = field(default_factory=Origin)
    obstacles: tuple[Obstacle, ...] = ()
    altitude: float | None = None
    map_name: str | None = None
    map_occupied: np.ndarray | None = None
    # what is derived from the world for a query's constraints and kept for the next query
    # on it (planner.lattice.Lattice.of): never pickled, a copy of the world starts afresh
    memo: dict = field(default_factory=dict, init=False, repr=False)

    def __getstate__(self) -> dict:
        return {k: v for k, v in self.__dict__.items() if k != "memo"}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state, memo={})

    # -- shape and coordinates ------------------------------------------------------------
    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(self.occupied.shape)

    @property
    def ndim(self) -> int:
        return self.occupied.ndim

    @property
    def extent(self) -> np.ndarray:
        """Largest coordinate per axis, metres ((n - 1) * r)."""
        return (np.array(self.shape) - 1) * self.resolution

    def coords(self, nodes: np.ndarray) -> np.ndarray:
        """Node indices (N, ndim) -> metres (N, ndim)."""
        return np.asarray(nodes, dtype=float) * self.resolution

    def xyz(self, nodes: np.ndarray) -> np.ndarray:
        """Node indices (N, ndim) -> ENU metres (N, 3); 2-D nodes get z = altitude."""
        p = self.coords(np.atleast_2d(nodes))
        if self.ndim == 2:
            p = np.column_stack([p, np.full(len(p), self.altitude or 0.0)])
        return p

    def node_of(self, point: np.ndarray, tol: float = 1e-6) -> tuple[int, ...] | None:
        """The node at ``point`` (metres, ndim values), or None if it is not on a node."""
        q = np.asarray(point, dtype=float) / self.resolution
        n = np.rint(q)
        if np.any(np.abs(q - n) * self.resolution > tol):
            return None
        return tuple(int(v) for v in n)

    def contains_node(self, node: tuple[int, ...]) -> bool:
        return all(0 <= v < n for v, n in zip(node, self.shape, strict=True))

    def in_bounds(self, points: np.ndarray) -> np.ndarray:
        """Which points (N, ndim metres) lie inside the world's box."""
        p = np.atleast_2d(points)
        return np.all((p >= -1e-9) & (p <= self.extent + 1e-9), axis=1)

    # -- clearance ------------------------------------------------------------------------
    @cached_property
    def clearance(self) -> np.ndarray:
        """Per node: distance in metres to the nearest occupied node (0 on one; inf if none)."""
        if not self.occupied.any():
            return np.full(self.shape, np.inf)
        return ndimage.distance_transform_edt(~self.occupied, sampling=self.resolution)

    @cached_property
    def nearest_occupied_index(self) -> np.ndarray | None:
        """Per node, the indices of its nearest occupied node, (ndim,) + shape int32 (scipy's
        feature transform in lattice spacings; None if nothing is occupied). The field of
        :func:`planner.apf.force_field` reads its repulsion's directions from it."""
        return nearest_occupied_indices(self.occupied) if self.occupied.any() else None

    @cached_property
    def _surface(self) -> tuple[np.ndarray, cKDTree | None]:
        # The nearest occupied node to a point p is p's own nearest node when that one is
        # occupied; otherwise it is always a surface node (an occupied node with a free face
        # neighbour), because stepping an interior node toward p gets closer to p. So a
        # KD-tree over surface nodes alone gives exact clearances at a fraction of the size.
        occ = self.occupied
        if not occ.any():
            return np.zeros((0, self.ndim)), None
        interior = ndimage.binary_erosion(occ, border_value=1)
        nodes = np.argwhere(occ & ~interior)
        pts = nodes * self.resolution
        return pts, cKDTree(pts)

    def _nearest_index(self, p: np.ndarray) -> np.ndarray:
        # nearest node indices; a point far outside the world maps just outside the lattice
        # (no overflowing cast, and no RuntimeWarning on the user's terminal)
        q = np.clip(np.rint(p / self.resolution), -1, np.array(self.shape))
        return q.astype(np.int64)

    def clearance_at(self, points: np.ndarray) -> np.ndarray:
        """Exact distance (metres) from each point (N, ndim) to the nearest occupied node."""
        p = np.atleast_2d(np.asarray(points, dtype=float))
        pts, tree = self._surface
        if tree is None:
            return np.full(len(p), np.inf)
        d, _ = tree.query(p)
        near = self._nearest_index(p)
        inside = np.all((near >= 0) & (near < np.array(self.shape)), axis=1)
        hit = np.zeros(len(p), dtype=bool)
        hit[inside] = self.occupied[tuple(near[inside].T)]
        if hit.any():
            d[hit] = np.linalg.norm(p[hit] - near[hit] * self.resolution, axis=1)
        return d

    def nearest_occupied(self, point: np.ndarray) -> tuple[float, tuple[int, ...] | None]:
        """(distance, node) of the occupied node nearest to ``point``."""
        p = np.asarray(point, dtype=float)
        pts, tree = self._surface
        if tree is None:
            return math.inf, None
        near = self._nearest_index(p)
        if self.contains_node(tuple(near)) and self.occupied[tuple(near)]:
            return float(np.linalg.norm(p - near * self.resolution)), tuple(int(v) for v in near)
        d, i = tree.query(p)
        return float(d), tuple(int(v) for v in np.rint(pts[i] / self.resolution))

    def _segment_min(self, a: np.ndarray, b: np.ndarray,
                     radius: float) -> tuple[float, tuple[int, ...] | None]:
        # exact smallest distance from segment a-b to an occupied node, among those closer
        # than ``radius`` to it; (inf, None) when there is none
        pts, tree = self._surface
        if tree is None:
            return math.inf, None
        ab = b - a
        L = float(np.linalg.norm(ab))
        cand = pts[tree.query_ball_point((a + b) / 2, L / 2 + radius)]
        # interior occupied nodes only matter where the segment runs through solid
        near = self._nodes_along(a, ab, L)
        solid = near[self.occupied[tuple(near.T)]] * self.resolution
        c = np.concatenate([cand.reshape(-1, self.ndim), solid])
        if not len(c):
            return math.inf, None
        t = np.clip(((c - a) @ ab) / (L * L), 0.0, 1.0) if L > 0 else np.zeros(len(c))
        d = np.linalg.norm(a + t[:, None] * ab - c, axis=1)
        i = int(np.argmin(d))
        if d[i] >= radius:
            return math.inf, None
        return float(d[i]), tuple(int(v) for v in np.rint(c[i] / self.resolution))

    def _nodes_along(self, a: np.ndarray, ab: np.ndarray, L: float, step: float = 0.25
                     ) -> np.ndarray:
        # nearest nodes of points sampled every ``step`` cells along the part of the segment
        # inside the world (a leg to a point far outside must not sample its whole length)
        span = self._span_inside(a, ab, self.resolution)
        if span is None:
            return np.zeros((0, self.ndim), dtype=np.int64)
        n = max(2, int(math.ceil(L * (span[1] - span[0]) / (step * self.resolution))) + 1)
        p = a + np.linspace(span[0], span[1], n)[:, None] * ab
        near = np.rint(p / self.resolution).astype(np.int64)
        return np.clip(near, 0, np.array(self.shape) - 1)

    def _span_inside(self, a: np.ndarray, ab: np.ndarray, margin: float
                     ) -> tuple[float, float] | None:
        """[t0, t1] of the points a + t ab (0 <= t <= 1) inside the world's box grown by
        ``margin`` metres, or None when the segment misses it (Liang-Barsky clipping)."""
        hi = self.extent + margin
        t0, t1 = 0.0, 1.0
        for k in range(self.ndim):
            if ab[k] == 0:
                if not -margin <= a[k] <= hi[k]:
                    return None
                continue
            u, v = (-margin - a[k]) / ab[k], (hi[k] - a[k]) / ab[k]
            t0, t1 = max(t0, min(u, v)), min(t1, max(u, v))
            if t0 > t1:
                return None
        return t0, t1

    def segment_clearance(self, a: np.ndarray,
                          b: np.ndarray) -> tuple[float, tuple[int, ...] | None]:
        """Smallest distance (metres) from segment a-b to an occupied node, and that node."""
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        ends = self.clearance_at(np.stack([a, b]))
        if not np.isfinite(ends).any():
            return math.inf, None
        return self._segment_min(a, b, float(ends.min()) * (1 + 1e-12) + 1e-9)

    def segment_is_clear(self, a: np.ndarray, b: np.ndarray, d_min: float) -> bool:
        """True when every point of segment a-b is at least ``d_min`` (and more than 0) from
        every occupied node."""
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        if self._surface[1] is None:
            return True
        # Fast certificate from the node clearances: clearance is 1-Lipschitz, so a sample p
        # with nearest node m guarantees clearance >= clearance(m) - |p - m| - h/2 within h/2
        # of p. Only segments it cannot certify get the exact search.
        ab = b - a
        # points farther than d_min + r outside the box are farther than d_min from any node
        span = self._span_inside(a, ab, max(d_min, 0.0) + self.resolution)
        if span is None:
            return True
        L = float(np.linalg.norm(ab)) * (span[1] - span[0])
        n = max(2, int(math.ceil(2 * L / self.resolution)) + 1)
        if n <= 4 * sum(self.shape) + 2:  # else (a huge d_min) the exact search is cheaper
            h = L / (n - 1)
            p = a + np.linspace(span[0], span[1], n)[:, None] * ab
            m = np.clip(np.rint(p / self.resolution).astype(np.int64), 0,
                        np.array(self.shape) - 1)
            bound = self.clearance[tuple(m.T)] - np.linalg.norm(p - m * self.resolution,
                                                                axis=1)
            if bound.min() - h / 2 > d_min:
                return True
        d = self._segment_min(a, b, max(d_min, 1e-9))[0]
        return d >= d_min and d > 0

    def swept_clearance(self, a: np.ndarray, b: np.ndarray, swing: float,
                        radius: float) -> tuple[float, tuple[int, ...] | None]:
        """Smallest distance (metres) from an occupied node to the points a vehicle flying
        segment a-b may reach when it may also stray up to ``swing`` metres sideways in the
        horizontal plane (a course turned onto in flight, a fixed-wing's acceptance radius):
        the segment swept by a horizontal disc of that radius. Only nodes nearer than
        ``radius`` count: (inf, None) when there is none. On a 2-D world every offset is
        horizontal, so it is the segment's clearance less the swing."""
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        s = max(float(swing), 0.0)
        if self.ndim == 2:
            d, node = self.segment_clearance(a, b)
            d = max(d - s, 0.0)
            return (d, node) if d < radius else (math.inf, None)
        # the occupied nodes in the box around the swept set, grown by ``radius``
        grow = np.array([s + radius, s + radius, radius])
        lo = np.floor((np.minimum(a, b) - grow) / self.resolution).astype(np.int64)
        hi = np.ceil((np.maximum(a, b) + grow) / self.resolution).astype(np.int64) + 1
        lo, hi = np.clip(lo, 0, self.shape), np.clip(hi, 0, self.shape)
        sl = tuple(slice(int(i), int(j)) for i, j in zip(lo, hi, strict=True))
        c = (np.argwhere(self.occupied[sl]) + lo) * self.resolution
        if not len(c):
            return math.inf, None
        ab = b - a
        ll = float(ab @ ab)
        # a node farther than radius + swing from the segment is farther than radius from
        # the swept set
        t = np.clip(((c - a) @ ab) / ll, 0.0, 1.0) if ll > 0 else np.zeros(len(c))
        c = c[np.linalg.norm(a + t[:, None] * ab - c, axis=1) < radius + s]
        if not len(c):
            return math.inf, None

        def f(t: np.ndarray) -> np.ndarray:  # squared distance from c to the disc at t
            q = a + t[:, None] * ab - c
            h = np.maximum(np.hypot(q[:, 0], q[:, 1]) - s, 0.0)
            return h * h + q[:, 2] * q[:, 2]

        # f is convex in t (the square of a non-negative convex function plus a square), so
        # a ternary search finds its minimum; (2/3)^60 of the segment is below a micrometre
        t0, t1 = np.zeros(len(c)), np.ones(len(c))
        for _ in range(60 if ll > 0 else 0):
            m1, m2 = t0 + (t1 - t0) / 3, t1 - (t1 - t0) / 3
            left = f(m1) <= f(m2)
            t1, t0 = np.where(left, m2, t1), np.where(left, t0, m1)
        d = np.sqrt(f((t0 + t1) / 2))
        i = int(np.argmin(d))
        if d[i] >= radius:
            return math.inf, None
        return float(d[i]), tuple(int(v) for v in np.rint(c[i] / self.resolution))

    # -- naming ---------------------------------------------------------------------------
    def obstacle_at(self, node: tuple[int, ...]) -> str:
        """Which obstacle makes ``node`` occupied, for messages: 'obstacle #3 (box)'."""
        x, y, z = self.xyz(np.array([node]))[0]
        for n, ob in enumerate(self.obstacles, start=1):
            if bool(ob.contains(np.float64(x), np.float64(y), np.float64(z))):
                return f"obstacle #{n} ({ob.kind}{', ' + ob.name if ob.name else ''})"
        if self.map_occupied is not None and self.map_occupied[node]:
            return f"the map ({self.map_name})"
        return "an occupied node"

    # -- geodesy --------------------------------------------------------------------------
    def to_geodetic(self, enu: np.ndarray) -> np.ndarray:
        """ENU metres (N, 3) -> (N, 3) [lat deg, lon deg, alt AMSL m].

        x, y are east/north on the tangent plane at home; z is height above home, so that
        altitude above home equals z everywhere (as MAVLink's relative-altitude frame).
        """
        p = np.atleast_2d(np.asarray(enu, dtype=float))
        o = self.origin
        lat, lon, _ = pymap3d.enu2geodetic(p[:, 0], p[:, 1], 0.0, o.lat, o.lon, o.alt)
        return np.column_stack([lat, lon, o.alt + p[:, 2]])

    def from_geodetic(self, lla: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`to_geodetic`: (N, 3) [lat, lon, alt AMSL] -> ENU metres (N, 3)."""
        q = np.atleast_2d(np.asarray(lla, dtype=float))
        o = self.origin
        e, n, _ = pymap3d.geodetic2enu(q[:, 0], q[:, 1], o.alt, o.lat, o.lon, o.alt)
        # The tangent-plane point (e, n, 0) is slightly above the ellipsoid at home altitude;
        # one correction with its true height makes the round trip exact to micrometres.
        _, _, h = pymap3d.enu2geodetic(e, n, 0.0, o.lat, o.lon, o.alt)
        e, n, _ = pymap3d.geodetic2enu(q[:, 0], q[:, 1], h, o.lat, o.lon, o.alt)
        return np.column_stack([e, n, q[:, 2] - o.alt])


def node_grid(shape: tuple[int, ...], resolution: float, sl: tuple[slice, ...] | None = None,
              altitude: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Broadcastable x, y, z coordinate arrays (metres) of the nodes in ``sl``."""
    sl = sl or tuple(slice(0, n) for n in shape)
    axes = [np.arange(s.start, s.stop, dtype=float) * resolution for s in sl]
    if len(shape) == 2:
        x, y = np.ix_(axes[0], axes[1])
        return x, y, np.full((1, 1), altitude if altitude is not None else 0.0)
    x, y, z = np.ix_(axes[0], axes[1], axes[2])
    return x, y, z


def _index_range(lo: float, hi: float, n: int, r: float) -> slice:
    i0 = 0 if lo == -math.inf else max(0, int(math.floor(lo / r - 1e-6)))
    i1 = n if hi == math.inf else min(n, int(math.ceil(hi / r + 1e-6)) + 1)
    return slice(i0, max(i0, i1))


def rasterise(shape: tuple[int, ...], resolution: float, obstacles: tuple[Obstacle, ...],
              altitude: float | None = None) -> np.ndarray:
    """Boolean occupancy of ``shape`` nodes: True where a node is inside or on any obstacle.

    Each obstacle is evaluated only on the nodes of its bounding box, vectorised.
    """
    occ = np.zeros(shape, dtype=bool)
    r = resolution
    for ob in obstacles:
        b = ob.bounds()
        if len(shape) == 2:
            z = altitude or 0.0
            if not (b[2][0] - 1e-9 <= z <= b[2][1] + 1e-9):
                continue
            sl = tuple(_index_range(lo, hi, n, r) for (lo, hi), n in zip(b[:2], shape, strict=True))
        else:
            sl = tuple(_index_range(lo, hi, n, r) for (lo, hi), n in zip(b, shape, strict=True))
        if any(s.stop <= s.start for s in sl):
            continue
        x, y, z = node_grid(shape, r, sl, altitude)
        occ[sl] |= ob.contains(x, y, z)
    return occ
