"""The world in time: obstacles moving along fixed paths (``[[moving]]``, docs/formats.md §1).

A moving obstacle is a shape of :mod:`planner.obstacles` as given at t = 0 and a polyline
``path`` its reference point follows at a constant ``speed``. The arc length travelled is
s(t) = speed * t; ``repeat`` says what happens at the path's end: ``stop`` stays there, ``loop``
closes the path (last point back to the first) and goes round again, ``reverse`` goes back and
forth. The shape at time t is the t = 0 shape translated by ``point(s(t)) - path[0]``.

t = 0 is the moment the vehicle arms. Distances are in metres (ENU), times in seconds.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from planner.obstacles import Box, Cylinder, Hill, Obstacle, Polygon, Sphere, polygon_distance
from planner.world import World, node_grid

REPEATS = ("reverse", "loop", "stop")
ICAO_BASE = 0xF00000  # the scenario's n-th moving obstacle is ICAO_BASE + n: stable per file
MAX_SWEEP_SAMPLES = 4096  # positions per obstacle in one swept volume (one cycle at most)


@dataclass(frozen=True, eq=False)
class MovingObstacle:
    """One ``[[moving]]`` table: a shape carried along ``path`` at ``speed`` (see the module
    docstring); ``icao`` is the address its ADSB_VEHICLE reports carry."""

    shape: Obstacle  # as given: its position at t = 0
    path: np.ndarray  # (k, 2) or (k, 3): the reference point's track, path[0] at t = 0
    speed: float  # m/s along the path
    repeat: str = "reverse"
    known: bool = False  # the planner is given the motion in advance
    name: str = ""
    icao: int = ICAO_BASE

    def __post_init__(self) -> None:
        p = np.asarray(self.path, dtype=float)
        if p.ndim != 2 or p.shape[1] not in (2, 3) or len(p) < 1:
            raise ValueError("path must be (k, 2) or (k, 3) with k >= 1")
        if self.repeat not in REPEATS:
            raise ValueError(f"repeat must be one of {', '.join(REPEATS)}")
        object.__setattr__(self, "path", p)

    # -- kinematics -----------------------------------------------------------------------
    @cached_property
    def _track(self) -> tuple[np.ndarray, np.ndarray]:
        """(vertices (m, 3), cumulative arc length (m,)) of the track actually followed: the
        path, closed for ``loop``; zero-length legs dropped."""
        p = self.path
        if p.shape[1] == 2:
            p = np.column_stack([p, np.zeros(len(p))])
        if self.repeat == "loop" and len(p) > 1 and np.any(p[-1] != p[0]):
            p = np.vstack([p, p[:1]])
        keep = np.concatenate([[True], np.linalg.norm(np.diff(p, axis=0), axis=1) > 0])
        p = p[keep]
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
        return p, s

    @property
    def length(self) -> float:
        """Arc length of the followed track (the closed one for ``loop``), metres."""
        return float(self._track[1][-1])

    @property
    def period(self) -> float:
        """Seconds after which the motion repeats (inf for ``stop`` or a still obstacle)."""
        if self.speed <= 0 or self.length == 0 or self.repeat == "stop":
            return math.inf
        return (2 if self.repeat == "reverse" else 1) * self.length / self.speed

    def _arc(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(arc length along the track, direction sign +1/-1/0) at times t."""
        L = self.length
        s = self.speed * np.maximum(np.asarray(t, dtype=float), 0.0)
        if L == 0 or self.speed <= 0:
            return np.zeros_like(s), np.zeros_like(s)
        if self.repeat == "stop":
            return np.minimum(s, L), np.where(s < L, 1.0, 0.0)
        if self.repeat == "loop":
            return np.mod(s, L), np.ones_like(s)
        u = np.mod(s, 2 * L)
        return np.where(u <= L, u, 2 * L - u), np.where(u < L, 1.0, -1.0)

    def _leg(self, s: np.ndarray) -> np.ndarray:
        """Index of the track leg arc length s lies on (the leg ahead at a vertex)."""
        cum = self._track[1]
        return np.clip(np.searchsorted(cum, s, side="right") - 1, 0, max(len(cum) - 2, 0))

    def _point(self, s: np.ndarray) -> np.ndarray:
        p, cum = self._track
        if len(p) == 1:
            return np.broadcast_to(p[0], s.shape + (3,)).copy()
        i = self._leg(s)
        f = ((s - cum[i]) / (cum[i + 1] - cum[i]))[..., None]
        return p[i] + f * (p[i + 1] - p[i])

    def offset(self, t: float | np.ndarray) -> np.ndarray:
        """(..., 3) displacement of the shape from its t = 0 position (z 0 for a 2-D path)."""
        s, _ = self._arc(np.asarray(t, dtype=float))
        return self._point(s) - self._track[0][0]

    def position(self, t: float | np.ndarray) -> np.ndarray:
        """(..., 3) the reference point at t (z 0 for a 2-D path)."""
        return self.offset(t) + self._track[0][0]

    def velocity(self, t: float | np.ndarray) -> np.ndarray:
        """(..., 3) m/s: along the current leg, reversed on the way back, 0 once stopped."""
        s, sign = self._arc(np.asarray(t, dtype=float))
        p, cum = self._track
        if len(p) == 1:
            return np.zeros(s.shape + (3,))
        if self.repeat == "reverse":
            # on the way back the leg being run is the one behind s
            i = np.where(sign < 0, np.clip(np.searchsorted(cum, s, side="left") - 1, 0,
                                           len(cum) - 2), self._leg(s))
        else:
            i = self._leg(s)
        d = (p[i + 1] - p[i]) / (cum[i + 1] - cum[i])[..., None]
        return d * (self.speed * sign)[..., None]

    # -- geometry -------------------------------------------------------------------------
    def shape_at(self, t: float) -> Obstacle:
        """The shape moved to time t (a hill moves horizontally only)."""
        return translate(self.shape, self.offset(float(t)))

    def distance(self, points: np.ndarray, t: float | np.ndarray) -> np.ndarray:
        """(n,) distance from each point (n, 3) to the obstacle's surface at time t (a scalar or
        (n,) times), 0 inside. Exact for box, cylinder, sphere and polygon; for a hill a lower
        bound (the vertical gap divided by sqrt(1 + slope^2), the steepest slope of the hill),
        so that a clearance it reports is never larger than the true one."""
        p = np.atleast_2d(np.asarray(points, dtype=float))
        off = np.broadcast_to(self.offset(np.asarray(t, dtype=float)), p.shape)
        return shape_distance(self.shape, p - off)

    def label(self, index: int | None = None) -> str:
        """'moving #2 (cylinder, patrol)' for messages."""
        head = f"moving #{index}" if index is not None else "moving obstacle"
        nm = self.shape.name
        return f"{head} ({self.shape.kind}{', ' + nm if nm else ''})"


# -- shapes ----------------------------------------------------------------------------------
def translate(shape: Obstacle, off: np.ndarray) -> Obstacle:
    """``shape`` moved by ``off`` (3 values, metres)."""
    dx, dy, dz = (float(v) for v in off)

    def zr(z: tuple[float, float] | None) -> tuple[float, float] | None:
        return None if z is None else (z[0] + dz, z[1] + dz)

    if isinstance(shape, Box):
        d = (dx, dy, dz)[:len(shape.min)]
        return dataclasses.replace(shape, min=tuple(np.add(shape.min, d).tolist()),
                                   max=tuple(np.add(shape.max, d).tolist()))
    if isinstance(shape, Cylinder):
        return dataclasses.replace(shape, center=(shape.center[0] + dx, shape.center[1] + dy),
                                   z=zr(shape.z))
    if isinstance(shape, Sphere):
        d = (dx, dy, dz)[:len(shape.center)]
        return dataclasses.replace(shape, center=tuple(a + b for a, b in
                                                       zip(shape.center, d, strict=True)))
    if isinstance(shape, Polygon):
        return dataclasses.replace(shape, vertices=tuple((x + dx, y + dy) for x, y in
                                                         shape.vertices), z=zr(shape.z))
    return dataclasses.replace(shape, center=(shape.center[0] + dx, shape.center[1] + dy))


def _excess(v: np.ndarray, lo: float, hi: float) -> np.ndarray:
    return np.maximum(np.maximum(lo - v, v - hi), 0.0)


def _z_excess(z: np.ndarray, zr: tuple[float, float] | None) -> np.ndarray:
    return np.zeros_like(z) if zr is None else _excess(z, *zr)


def shape_distance(shape: Obstacle, p: np.ndarray) -> np.ndarray:
    """(n,) distance from points (n, 3) to a static shape, 0 inside (see
    :meth:`MovingObstacle.distance` for which are exact)."""
    x, y, z = p[:, 0], p[:, 1], p[:, 2]
    if isinstance(shape, Box):
        e = [_excess(v, lo, hi) for v, lo, hi in zip((x, y, z), shape.min, shape.max,
                                                              strict=False)]
        return np.sqrt(sum(v * v for v in e))
    if isinstance(shape, Cylinder):
        dr = np.maximum(np.hypot(x - shape.center[0], y - shape.center[1]) - shape.radius, 0.0)
        return np.hypot(dr, _z_excess(z, shape.z))
    if isinstance(shape, Sphere):
        d2 = sum((v - c) ** 2 for v, c in zip((x, y, z), shape.center, strict=False))
        return np.maximum(np.sqrt(d2) - shape.radius, 0.0)
    if isinstance(shape, Polygon):
        return np.hypot(polygon_distance(shape.vertices, x, y), _z_excess(z, shape.z))
    assert isinstance(shape, Hill)
    slope = shape.height / shape.sigma * math.exp(-0.5)  # steepest slope of the Gaussian
    return np.maximum(z - shape.surface(x, y), 0.0) / math.sqrt(1.0 + slope * slope)


def moving_clearance(moving: Sequence[MovingObstacle], points: np.ndarray,
                     t: float | np.ndarray) -> np.ndarray:
    """(n,) smallest distance from each point (n, 3) at time t (scalar or (n,)) to any of the
    moving obstacles (inf when there are none)."""
    p = np.atleast_2d(np.asarray(points, dtype=float))
    out = np.full(len(p), np.inf)
    for ob in moving:
        out = np.minimum(out, ob.distance(p, t))
    return out


# -- swept volumes ---------------------------------------------------------------------------
def sweep_times(ob: MovingObstacle, t0: float, t1: float, dt: float) -> np.ndarray:
    """Sample times t0, t0 + dt, ..., t1 over the window, limited to one cycle of the motion
    (after a cycle the positions repeat; after a stop they stay) and MAX_SWEEP_SAMPLES."""
    if t1 < t0:
        raise ValueError("t1 must be >= t0")
    span = t1 - t0
    if ob.repeat == "stop" and ob.speed > 0:
        span = min(span, max(ob.length / ob.speed - t0, 0.0))
    span = min(span, ob.period)
    if ob.speed <= 0 or ob.length == 0:
        span = 0.0
    n = min(MAX_SWEEP_SAMPLES, int(math.ceil(span / dt)) + 1) if dt > 0 and span > 0 else 1
    ts = t0 + np.linspace(0.0, span, n) if n > 1 else np.array([t0])
    if span < t1 - t0 and ob.repeat == "stop":
        ts = np.append(ts, t1)  # its resting place
    return ts


def swept_shapes(ob: MovingObstacle, t0: float, t1: float, dt: float) -> list[Obstacle]:
    """The obstacle's shapes at the sample times of [t0, t1] every dt seconds (see
    :func:`sweep_times`); between two samples it moves at most speed * dt."""
    return [ob.shape_at(float(t)) for t in sweep_times(ob, t0, t1, dt)]


def _index_slice(lo: float, hi: float, n: int, r: float) -> slice:
    i0 = 0 if lo == -math.inf else max(0, int(math.floor(lo / r)))
    i1 = n if hi == math.inf else min(n, int(math.ceil(hi / r)) + 1)
    return slice(i0, max(i0, i1))


def swept_occupancy(world: World, moving: Sequence[MovingObstacle], t0: float, t1: float,
                    inflate: float = 0.0) -> np.ndarray:
    """Bool grid of ``world.shape``: the nodes within ``inflate`` metres of any obstacle at some
    time of [t0, t1]. Positions are sampled at most one node spacing apart along the track, and
    each sample is grown by half that spacing, so no position in between is missed."""
    occ = np.zeros(world.shape, dtype=bool)
    r = world.resolution
    for ob in moving:
        dt = r / ob.speed if ob.speed > 0 else 1.0
        ts = sweep_times(ob, t0, t1, dt)
        step = ob.speed * (ts[1] - ts[0]) if len(ts) > 1 else 0.0
        grow = inflate + step / 2
        for t in ts:
            shape = ob.shape_at(float(t))
            b = shape.bounds()
            axes = b[:world.ndim]
            sl = tuple(_index_slice(lo - grow, hi + grow, n, r)
                       for (lo, hi), n in zip(axes, world.shape, strict=True))
            if any(s.stop <= s.start for s in sl):
                continue
            x, y, z = node_grid(world.shape, r, sl, world.altitude)
            x, y, z = np.broadcast_arrays(x, y, z)
            pts = np.column_stack([x.ravel(), y.ravel(), z.ravel()])
            near = shape_distance(shape, pts) <= grow + 1e-9
            occ[sl] |= near.reshape(x.shape)
    return occ


def with_occupied(world: World, occupied: np.ndarray) -> World:
    """A copy of ``world`` with the ``occupied`` nodes blocked too (for re-planning)."""
    if occupied.shape != world.shape:
        raise ValueError(f"occupied grid {occupied.shape} does not match the world {world.shape}")
    return World(world.occupied | occupied, world.resolution, world.origin, world.obstacles,
                 world.altitude, world.map_name, world.map_occupied)
