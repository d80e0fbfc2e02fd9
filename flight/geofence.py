"""Geofence zones as plane geometry in the local ENU frame (metres, x east, y north).

A MAVLink geofence is two-dimensional: a polygon or circle that holds at every altitude. An
inclusion zone must contain the whole flight, an exclusion zone none of it. This module knows
only geometry; :mod:`flight.mission` turns zones into fence items and back.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from planner.obstacles import Box, Cylinder, Polygon, Sphere
from planner.world import World


@dataclass(frozen=True)
class Zone:
    """One fence zone: a polygon (``vertices``, counter-clockwise or not) or a circle."""

    inclusion: bool
    vertices: tuple[tuple[float, float], ...] = ()
    center: tuple[float, float] | None = None
    radius: float = 0.0
    name: str = ""
    first_item: int = -1  # seq of its first fence item when read from a mission

    @property
    def kind(self) -> str:
        return "circle" if self.center is not None else "polygon"

    @cached_property
    def bbox(self) -> tuple[float, float, float, float]:
        """(x_min, y_min, x_max, y_max) of the zone."""
        if self.center is not None:
            (x, y), r = self.center, self.radius
            return (x - r, y - r, x + r, y + r)
        v = np.asarray(self.vertices, dtype=float)
        return (float(v[:, 0].min()), float(v[:, 1].min()), float(v[:, 0].max()),
                float(v[:, 1].max()))

    def may_touch(self, a: np.ndarray, b: np.ndarray) -> bool:
        """Whether segment a-b (x, y) comes near the zone's bounding box (a cheap test that
        lets most zones be skipped)."""
        x0, y0, x1, y1 = self.bbox
        return not (max(a[0], b[0]) < x0 - 1e-6 or min(a[0], b[0]) > x1 + 1e-6 or
                    max(a[1], b[1]) < y0 - 1e-6 or min(a[1], b[1]) > y1 + 1e-6)

    @property
    def label(self) -> str:
        what = "inclusion" if self.inclusion else "exclusion"
        return f"{what} {self.kind}" + (f" ({self.name})" if self.name else "")

    def inside(self, p: np.ndarray) -> bool:
        """Whether point ``p`` (x, y) lies inside the zone (boundary counts as inside)."""
        x, y = float(p[0]), float(p[1])
        if self.center is not None:
            return math.hypot(x - self.center[0], y - self.center[1]) <= self.radius + 1e-9
        return _in_polygon(self.vertices, x, y)

    def breached_by(self, a: np.ndarray, b: np.ndarray) -> bool:
        """Whether flying the straight segment a-b (x, y) breaks this zone.

        Exclusion: some point of the segment is strictly inside. Inclusion: some point is
        outside. Touching a boundary is allowed either way.
        """
        a = np.asarray(a, dtype=float)[:2]
        b = np.asarray(b, dtype=float)[:2]
        if self.center is not None:
            c = np.asarray(self.center, dtype=float)
            if self.inclusion:  # a disc is convex: the ends decide
                return bool(max(np.linalg.norm(a - c), np.linalg.norm(b - c)) > self.radius
                            + 1e-9)
            return _point_segment_distance(c, a, b) < self.radius - 1e-9
        if self.inclusion:
            if not (self.inside(a) and self.inside(b)):
                return True
            return _crosses_edges(self.vertices, a, b)
        if _strictly_inside(self.vertices, a) or _strictly_inside(self.vertices, b):
            return True
        if _crosses_edges(self.vertices, a, b):
            return True
        # a chord between two boundary points can still run through the interior
        return _strictly_inside(self.vertices, (a + b) / 2)


def _in_polygon(v: tuple[tuple[float, float], ...], x: float, y: float) -> bool:
    if _on_boundary(v, x, y):
        return True
    inside = False
    for (x1, y1), (x2, y2) in zip(v, v[1:] + v[:1], strict=True):
        if (y1 > y) != (y2 > y) and x < x1 + (y - y1) * (x2 - x1) / (y2 - y1):
            inside = not inside
    return inside


def _strictly_inside(v: tuple[tuple[float, float], ...], p: np.ndarray) -> bool:
    x, y = float(p[0]), float(p[1])
    return _in_polygon(v, x, y) and not _on_boundary(v, x, y)


def _on_boundary(v: tuple[tuple[float, float], ...], x: float, y: float, tol: float = 1e-6
                 ) -> bool:
    p = np.array([x, y])
    return any(_point_segment_distance(p, np.array(e0), np.array(e1)) <= tol
               for e0, e1 in zip(v, v[1:] + v[:1], strict=True))


def _point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    ab = b - a
    ll = float(ab @ ab)
    t = 0.0 if ll == 0 else min(1.0, max(0.0, float((p - a) @ ab) / ll))
    return float(np.linalg.norm(a + t * ab - p))


def _crosses_edges(v: tuple[tuple[float, float], ...], a: np.ndarray, b: np.ndarray) -> bool:
    """Proper crossing of segment a-b with any polygon edge (touching does not count)."""
    def orient(p, q, r) -> float:
        return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])

    for e0, e1 in zip(v, v[1:] + v[:1], strict=True):
        d1, d2 = orient(e0, e1, a), orient(e0, e1, b)
        d3, d4 = orient(a, b, e0), orient(a, b, e1)
        if d1 * d2 < -1e-12 and d3 * d4 < -1e-12:
            return True
    return False


def self_intersecting(v: tuple[tuple[float, float], ...]) -> bool:
    """Whether two edges of polygon ``v`` that do not share a vertex cross or touch."""
    edges = list(zip(v, v[1:] + v[:1], strict=True))
    n = len(edges)
    for i in range(n):
        for j in range(i + 2, n):
            if i == 0 and j == n - 1:
                continue  # neighbours through the closing vertex
            a, b = np.asarray(edges[i][0]), np.asarray(edges[i][1])
            if _crosses_edges(edges[j], a, b) or \
                    _point_segment_distance(a, *map(np.asarray, edges[j])) < 1e-9:
                return True
    return False


def _boundary_params(zone: Zone, a: np.ndarray, b: np.ndarray) -> list[float]:
    """Parameters t in (0, 1) where a + t (b - a) meets the zone's boundary."""
    d = b - a
    out: list[float] = []
    if zone.center is not None:
        f = a - np.asarray(zone.center)
        qa, qb, qc = float(d @ d), 2 * float(f @ d), float(f @ f) - zone.radius ** 2
        disc = qb * qb - 4 * qa * qc
        if qa > 0 and disc >= 0:
            r = math.sqrt(disc)
            out += [(-qb - r) / (2 * qa), (-qb + r) / (2 * qa)]
    else:
        for e0, e1 in zip(zone.vertices, zone.vertices[1:] + zone.vertices[:1], strict=True):
            e = np.subtract(e1, e0)
            den = d[0] * e[1] - d[1] * e[0]
            if abs(den) < 1e-12:
                continue
            w = np.subtract(e0, a)
            t = (w[0] * e[1] - w[1] * e[0]) / den
            u = (w[0] * d[1] - w[1] * d[0]) / den
            if -1e-9 <= u <= 1 + 1e-9:
                out.append(t)
    return [t for t in out if 0.0 < t < 1.0]


def fence_breach(zones: list[Zone], a: np.ndarray, b: np.ndarray | None = None) -> Zone | None:
    """The zone that flying from ``a`` to ``b`` (x, y; a point when ``b`` is None) breaks under
    PX4's rule, or None: every point must lie inside at least one inclusion zone (when there
    are any) and outside every exclusion zone. For the inclusion rule the segment is cut
    where it crosses any inclusion boundary and each piece is tested at its middle, so
    overlapping inclusion zones count as their union."""
    a = np.asarray(a, dtype=float)[:2]
    b = a if b is None else np.asarray(b, dtype=float)[:2]
    inc = [z for z in zones if z.inclusion]
    for z in zones:
        if not z.inclusion and z.may_touch(a, b) and z.breached_by(a, b):
            return z
    if not inc:
        return None
    ts = sorted({0.0, 1.0, *[t for z in inc for t in _boundary_params(z, a, b)]})
    probes = [a + t * (b - a) for t in ts]
    probes += [a + 0.5 * (t0 + t1) * (b - a) for t0, t1 in zip(ts[:-1], ts[1:], strict=True)]
    for p in probes:
        if not any(z.inside(p) for z in inc):
            return inc[0]
    return None


def swept_breach(zones: list[Zone], a: np.ndarray, b: np.ndarray, reach: float
                 ) -> Zone | None:
    """The zone that flying from ``a`` to ``b`` (x, y) may break when the vehicle may stray
    up to ``reach`` metres sideways: :func:`fence_breach` of the segment itself, or an
    exclusion zone nearer than ``reach`` to it, or (when there are inclusion zones) none of
    them holding it with ``reach`` to spare from its boundary. Conservative where inclusion
    zones overlap: the segment must fit in one of them."""
    a = np.asarray(a, dtype=float)[:2]
    b = np.asarray(b, dtype=float)[:2]
    z = fence_breach(zones, a, b)
    if z is not None or reach <= 0:
        return z
    for z in zones:
        if z.inclusion:
            continue
        if z.center is not None:
            if _point_segment_distance(np.asarray(z.center), a, b) < z.radius + reach - 1e-9:
                return z
        elif _edges_distance(z.vertices, a, b) < reach - 1e-9:  # not inside: fence_breach
            return z
    inc = [z for z in zones if z.inclusion]
    for z in inc:
        if z.center is not None:
            c = np.asarray(z.center)
            far = max(float(np.linalg.norm(a - c)), float(np.linalg.norm(b - c)))
            if far + reach <= z.radius + 1e-9:
                return None
        elif z.inside(a) and z.inside(b) and not _crosses_edges(z.vertices, a, b) and \
                _edges_distance(z.vertices, a, b) >= reach - 1e-9:
            return None  # no edge within reach of a segment inside: the strip is inside
    return inc[0] if inc else None


def _edges_distance(v: tuple[tuple[float, float], ...], a: np.ndarray, b: np.ndarray
                    ) -> float:
    """Smallest distance between segment a-b and an edge of polygon ``v``."""
    return min(_segments_distance(a, b, np.asarray(e0, dtype=float), np.asarray(e1, dtype=float))
               for e0, e1 in zip(v, v[1:] + v[:1], strict=True))


def _segments_distance(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> float:
    """Distance between plane segments a-b and c-d (0 where they cross or touch)."""
    def orient(p, q, r) -> float:
        return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])

    if orient(a, b, c) * orient(a, b, d) < 0 and orient(c, d, a) * orient(c, d, b) < 0:
        return 0.0
    return min(_point_segment_distance(c, a, b), _point_segment_distance(d, a, b),
               _point_segment_distance(a, c, d), _point_segment_distance(b, c, d))


def breach_point(zone: Zone, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Where flying from ``a`` to ``b`` (2-D or 3-D; the fence is 2-D) first breaks
    ``zone``: ``a`` itself when it already does, else the first crossing of the zone's
    boundary."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if zone.inside(a[:2]) != zone.inclusion:
        return a
    ts = _boundary_params(zone, a[:2], b[:2])
    return a + min(ts) * (b - a) if ts else b


def track_breaches(zone: Zone, track: np.ndarray) -> bool:
    """Whether any segment of the polyline ``track`` (N, >=2) breaks ``zone``."""
    t = np.asarray(track, dtype=float)
    if len(t) == 1:
        return zone.breached_by(t[0], t[0])
    return any(zone.breached_by(t[i], t[i + 1]) for i in range(len(t) - 1))


def world_zones(world: World, track: np.ndarray, margin: float) -> tuple[list[Zone], list[str]]:
    """The fence a world implies: its bounds (grown by ``margin``) as the inclusion polygon and
    every box, polygon, cylinder and sphere footprint as an exclusion zone; hills are terrain.

    A fence zone is a column from the ground to the sky, so an obstacle the planned ``track``
    (ENU, N x 2+) flies over cannot be fenced: such obstacles are left out and named in the
    returned notes.
    """
    ex, ey = (float(v) for v in world.extent[:2])
    m = float(margin)
    rect = (-m, -m, ex + m, ey + m)
    zones = [Zone(True, ((-m, -m), (ex + m, -m), (ex + m, ey + m), (-m, ey + m)),
                  name="world bounds")]
    notes = []
    for n, ob in enumerate(world.obstacles, start=1):
        name = f"obstacle #{n} ({ob.kind}{', ' + ob.name if ob.name else ''})"
        if world.ndim == 2 and not _in_plane(ob, world.altitude or 0.0):
            continue  # not an obstacle at this flight altitude
        # an exclusion zone only matters inside the inclusion polygon: footprints are clipped
        # to it (an obstacle may reach far beyond the world) and those outside left out
        if isinstance(ob, Box):
            (x0, y0), (x1, y1) = ob.min[:2], ob.max[:2]
            v = _clip_polygon(((x0, y0), (x1, y0), (x1, y1), (x0, y1)), rect)
            z = Zone(False, v, name=name) if v else None
        elif isinstance(ob, Polygon):
            v = _clip_polygon(tuple((float(x), float(y)) for x, y in ob.vertices), rect)
            z = Zone(False, v, name=name) if v else None
        elif isinstance(ob, Cylinder | Sphere):
            c, r = (float(ob.center[0]), float(ob.center[1])), float(ob.radius)
            near = (min(max(c[0], rect[0]), rect[2]), min(max(c[1], rect[1]), rect[3]))
            z = Zone(False, center=c, radius=r, name=name) \
                if math.dist(c, near) < r else None
        else:
            continue  # hills are terrain, not fence
        if z is None:
            continue
        if len(track) and track_breaches(z, np.asarray(track, dtype=float)[:, :2]):
            notes.append(f"{name} is not fenced: the planned path flies over it")
            continue
        zones.append(z)
    return zones, notes


def _clip_polygon(v: tuple[tuple[float, float], ...], rect: tuple[float, float, float, float]
                  ) -> tuple[tuple[float, float], ...]:
    """Polygon ``v`` clipped to the rectangle (x0, y0, x1, y1) (Sutherland-Hodgman); () when
    nothing of it, or only a line, is left."""
    pts = list(v)
    for axis, bound, keep_above in ((0, rect[0], True), (0, rect[2], False),
                                    (1, rect[1], True), (1, rect[3], False)):
        def inside(p, axis=axis, bound=bound, keep_above=keep_above):
            return p[axis] >= bound if keep_above else p[axis] <= bound

        out = []
        for k, p in enumerate(pts):
            q = pts[k - 1]
            if inside(p) != inside(q):  # the edge q-p crosses the bound
                t = (bound - q[axis]) / (p[axis] - q[axis])
                cut = [q[0] + t * (p[0] - q[0]), q[1] + t * (p[1] - q[1])]
                cut[axis] = bound
                out.append((cut[0], cut[1]))
            if inside(p):
                out.append(p)
        pts = out
        if not pts:
            return ()
    area = sum(a[0] * b[1] - b[0] * a[1] for a, b in zip(pts, pts[1:] + pts[:1], strict=True))
    return tuple(pts) if len(pts) >= 3 and abs(area) > 1e-9 else ()


def _in_plane(ob, z: float) -> bool:
    lo, hi = ob.bounds()[2]
    return lo - 1e-9 <= z <= hi + 1e-9
