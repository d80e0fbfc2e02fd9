"""The predicted flight (:mod:`flight.flown`) against the scenario and the geofence.

Every stretch the vehicle flies is tested, not only the waypoints and the lines between them:
the corner a multicopter cuts inside a large acceptance radius, a fixed-wing's turn arcs and
loiter circles, the return-to-launch climb and leg at RTL_RETURN_ALT. Where the mission
proper is flown (not the takeoff climb or the final descent, which must come down to the
ground) every point must keep d_min plus the vehicle's tracking envelope at that speed, turn
and wind (:func:`planner.tracking.envelope`) from every occupied node, so that the flown
track, not only the line, keeps d_min (and where a piece may swing sideways beyond the
envelope, its ``slack``, the leg swept by a horizontal disc of that radius keeps d_min plus
the envelope: a swing is horizontal, so it never adds to the clearance needed above or below
the leg); and it must stay inside [h_min, h_max]. The whole
flight and home must obey the geofence (inside some inclusion zone, outside every exclusion
zone).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from flight.flown import Piece, Prediction, Region
from flight.geofence import Zone, breach_point, fence_breach, swept_breach
from flight.mission_rules import Finding
from planner import tracking
from planner.world import World

POSITION_TOL = 0.02  # m: degE7 coordinates round positions by up to ~7 mm
WHAT = {"leg": "the leg to", "hold": "the hold at", "orbit": "the loiter circle of",
        "climb": "the climb of", "descent": "the descent of", "return": "the return of"}


class FlightChecks:
    """Checks one prediction; findings go to ``emit``."""

    def __init__(self, pred: Prediction, emit: Callable[[Finding], None], vehicle: str,
                 wind: float) -> None:
        self.pred, self.emit, self.vehicle, self.wind = pred, emit, vehicle, wind

    def err(self, n: int, code: str, msg: str, constraint: str, by: float | None = None
            ) -> None:
        self.emit(Finding(n, "error", code, msg, constraint, by))

    # -- envelope -------------------------------------------------------------------------
    def tracking_envelope(self, piece: Piece) -> float:
        """How far the vehicle may stray from the piece in every direction."""
        if piece.speed <= 0:  # holds, climbs and descents: as slow flight
            return tracking.envelope(self.vehicle, 0.0, 0.0, self.wind)
        return tracking.envelope(self.vehicle, piece.speed, piece.turn_deg, self.wind)

    def envelope(self, piece: Piece) -> float:
        """The tracking envelope plus the piece's horizontal swing, taken in every
        direction (a bound for checks that do not tell the horizontal from the vertical)."""
        return self.tracking_envelope(piece) + _swing(piece)

    # -- the world --------------------------------------------------------------------------
    def world(self, world: World, d_min: float, h_min: float, h_max: float) -> None:
        seen: set[tuple[int, str]] = set()
        for pc in self.pred.pieces:
            if pc.band:
                self._band(pc, h_min, h_max, seen)
            self._bounds(world, pc, seen)
            if not pc.band:
                continue
            try:
                need = d_min + self.tracking_envelope(pc)
            except ValueError as e:  # flown where the envelope was never measured
                if (pc.seq, "track") not in seen:
                    seen.add((pc.seq, "track"))
                    self.err(pc.seq, "untracked", f"item {pc.seq}: "
                             f"{WHAT.get(pc.kind, 'the flight of')} item {pc.seq}: {e}, so its "
                             "track cannot be vouched for", "track")
                continue
            self._clearance(world, pc, need, d_min, seen)
            if (pc.seq, "clearance") not in seen:  # the nodes are clear: now the shapes
                self._shapes(world, pc, need - d_min, seen)
        for rg in self.pred.regions:
            self._region(world, rg, d_min)

    def _bounds(self, world: World, pc: Piece, seen: set) -> None:
        nd = world.ndim
        p = pc.points[:, :nd]
        tol = world.resolution  # the flight monitor's rule: beyond the box by a node spacing
        out = np.any((p < -tol) | (p > world.extent + tol), axis=1)
        if out.any() and (pc.seq, "world") not in seen:
            seen.add((pc.seq, "world"))
            q = pc.points[int(np.argmax(out))]
            self.err(pc.seq, "outside-world", f"item {pc.seq}: {WHAT.get(pc.kind, 'the flight of')}"
                     f" item {pc.seq} leaves the scenario's world at ({_xy(q)})", "world")

    def _band(self, pc: Piece, h_min: float, h_max: float, seen: set) -> None:
        z = pc.points[:, 2]
        hi, lo = float(z.max()), float(z.min())
        what = f"{WHAT.get(pc.kind, 'the flight of')} item {pc.seq}"
        if hi > h_max + 1e-6 and (pc.seq, "high") not in seen:
            seen.add((pc.seq, "high"))
            self.err(pc.seq, "altitude-high", f"item {pc.seq}: {what} reaches {hi:g} m, above "
                     f"h_max {h_max:g} m", "altitude", hi - h_max)
        if lo < h_min - 1e-6 and (pc.seq, "low") not in seen:
            seen.add((pc.seq, "low"))
            self.err(pc.seq, "altitude-low", f"item {pc.seq}: {what} goes down to {lo:g} m, "
                     f"below h_min {h_min:g} m", "altitude", h_min - lo)

    def _clearance(self, world: World, pc: Piece, need: float, d_min: float,
                   seen: set) -> None:
        if (pc.seq, "clearance") in seen:
            return
        nd = world.ndim
        pts = pc.points[:, :nd]
        swing = _swing(pc)
        segs = [(pts[0], pts[0])] if len(pts) == 1 else list(zip(pts[:-1], pts[1:],
                                                                 strict=True))
        def nearest(a: np.ndarray, b: np.ndarray) -> tuple[float, tuple | None]:
            # the swing is horizontal: a segment clear of need + swing all round is clear;
            # one that is not gets the exact distance (from the segment swept by the swing's
            # disc); a segment found clear cannot be the nearest below need
            if world.segment_is_clear(a, b, need + swing):
                return math.inf, None
            return world.swept_clearance(a, b, swing, need) if swing > 0 else \
                world.segment_clearance(a, b)

        d, node = min((nearest(a, b) for a, b in segs), key=lambda r: r[0])
        if node is None or d >= need - 1e-9:
            return
        seen.add((pc.seq, "clearance"))
        code = {"leg": "segment-clearance", "orbit": "loiter-clearance",
                "return": "rtl-clearance"}.get(pc.kind, "clearance")
        if pc.kind == "leg" and len(pts) > 2:
            code = "turn-clearance"  # the leg holds a fixed-wing's turn arc
        how = "passes through" if d <= POSITION_TOL else f"passes {d:.1f} m from"
        if swing > 0:  # d is from the swept disc
            how = f"swinging up to {swing:.0f} m sideways, may {how.replace('passes', 'pass')}"
        env = need - d_min
        self.err(pc.seq, code, f"item {pc.seq}: {WHAT.get(pc.kind, 'the flight of')} item "
                 f"{pc.seq} {how} {world.obstacle_at(node)}; it needs d_min {d_min:g} m + "
                 f"{env:.1f} m tracking envelope at {pc.speed:g} m/s", "clearance", need - d)

    def _shapes(self, world: World, pc: Piece, env: float, seen: set) -> None:
        """The obstacles' own shapes, not only their nodes: a shape may reach up to a node
        spacing beyond its outermost occupied node (and one smaller than the spacing may
        hold none), and the simulator collides with the shape. No point of the piece, nor
        any point ``env`` (its tracking envelope) from it along the axes and diagonals, may
        lie inside one; with a swing, the same from the centre and 16 points of the rim of
        the swing's horizontal disc."""
        if not world.obstacles or (pc.seq, "shape") in seen:
            return
        p = _densify(pc.points, min(1.0, world.resolution / 4))
        if world.ndim == 2:
            p[:, 2] = world.altitude or 0.0
        swing = _swing(pc)
        dirs = _directions(world.ndim)
        if world.ndim == 2:  # every offset is horizontal: the swing widens the envelope
            env, swing = env + swing, 0.0
        # the swing's disc by its centre and a ring of 16 points, each with the envelope's
        # directions (one ring point at a time keeps the array small)
        ring = [np.zeros(3)] + ([np.array([math.cos(a), math.sin(a), 0.0]) for a in
                                 np.linspace(0.0, 2 * math.pi, 16, endpoint=False)]
                                if swing > 0 else [])
        for v in ring:
            q = (p[:, None, :] + swing * v + env * dirs[None]).reshape(-1, 3)
            lo, hi = q.min(axis=0), q.max(axis=0)
            for k, ob in enumerate(world.obstacles, start=1):
                b = ob.bounds()
                if any(hi[i] < b[i][0] or lo[i] > b[i][1] for i in range(len(b))):
                    continue
                inside = np.asarray(ob.contains(q[:, 0], q[:, 1], q[:, 2]), dtype=bool)
                if not inside.any():
                    continue
                seen.add((pc.seq, "shape"))
                at = p[int(np.flatnonzero(inside)[0]) // len(dirs)]
                name = f"obstacle #{k} ({ob.kind}" + (f", {ob.name})" if ob.name else ")")
                sway = f" (and its {swing:.1f} m swing sideways)" if swing > 0 else ""
                self.err(pc.seq, "shape-clearance", f"item {pc.seq}: "
                         f"{WHAT.get(pc.kind, 'the flight of')} item {pc.seq} comes within its "
                         f"{env:.1f} m tracking envelope{sway} of {name} near ({_xy(at)}), "
                         "between the grid's nodes: the vehicle may hit it", "clearance")
                return

    def _region(self, world: World, rg: Region, d_min: float) -> None:
        """The triangle a multicopter may cut: its open side (the chord) and its inside."""
        nd = world.ndim
        need = d_min + tracking.envelope(self.vehicle, 0.0, 0.0, self.wind)
        e, w, x = rg.points[:, :nd]
        d, node = world.segment_clearance(e, x)
        if d >= need:
            d, node = _interior_clearance(world, rg.points)
        if d < need - 1e-9 and node is not None:
            cut = float(np.linalg.norm(rg.points[0] - rg.points[1]))
            self.err(rg.seq, "corner-clearance", f"item {rg.seq}: with its {cut:.0f} m "
                     f"acceptance radius the vehicle may cut the corner and pass {d:.1f} m "
                     f"from {world.obstacle_at(node)}, d_min is {d_min:g} m", "clearance",
                     need - d)

    # -- the geofence -------------------------------------------------------------------------
    def fence(self, zones: list[Zone], home: np.ndarray) -> None:
        if not zones:
            return
        z = fence_breach(zones, home)
        if z is not None:
            where = "outside every inclusion zone" if z.inclusion else f"inside the {z.label}"
            self.err(-1, "geofence-home", f"home is {where}{_ref(z)}: the return to launch "
                     "would break the geofence", "geofence")
        seen: set[int] = set()
        for pc in self.pred.pieces:
            if pc.seq in seen:
                continue
            pts = pc.points
            pairs = [(pts[0], pts[0])] if len(pts) == 1 else zip(pts[:-1], pts[1:],
                                                                  strict=True)
            # a piece that may swing sideways keeps the swing and its envelope from the fence
            swing = _swing(pc)
            reach = swing + self._fence_envelope(pc) if swing > 0 else 0.0
            for a, b in pairs:
                z = fence_breach(zones, a, b)
                swept = z is None and reach > 0
                if swept:
                    z = swept_breach(zones, a, b, reach)
                if z is None:
                    continue
                seen.add(pc.seq)
                what = f"{WHAT.get(pc.kind, 'the flight of')} item {pc.seq}"
                where = f"into the {z.label}" if not z.inclusion else \
                    f"{'out of' if swept else 'outside'} every inclusion zone"
                how = (f", swinging up to {swing:.0f} m sideways (+ {reach - swing:.1f} m "
                       f"tracking envelope), may stray {where}{_ref(z)}") if swept else \
                    f" goes {where}{_ref(z)} at ({_xy(breach_point(z, a, b))})"
                self.err(pc.seq, "geofence", f"item {pc.seq}: {what}{how}", "geofence")
                break

    def _fence_envelope(self, pc: Piece) -> float:
        try:
            return self.tracking_envelope(pc)
        except ValueError:  # the world check reports the piece as untracked
            return 0.0


def _swing(pc: Piece) -> float:
    """How far sideways, in the horizontal plane, a moving piece may be flown beyond its
    tracking envelope (:attr:`flight.flown.Piece.slack`)."""
    return pc.slack if pc.speed > 0 else 0.0


def _densify(points: np.ndarray, step: float) -> np.ndarray:
    """The polyline's points with more in between, no two farther apart than ``step``."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    out = [pts[:1]]
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        n = max(1, int(math.ceil(np.linalg.norm(b - a) / step)))
        out.append(a + np.linspace(0.0, 1.0, n + 1)[1:, None] * (b - a))
    return np.vstack(out)


def _directions(ndim: int) -> np.ndarray:
    """The point itself and unit offsets along the axes and the diagonals (of the plane in
    2-D)."""
    g = [-1.0, 0.0, 1.0]
    d = np.array([(x, y, z) for x in g for y in g for z in (g if ndim == 3 else [0.0])])
    n = np.linalg.norm(d, axis=1)
    return np.where(n[:, None] > 0, d / np.where(n > 0, n, 1.0)[:, None], 0.0)


def _interior_clearance(world: World, tri: np.ndarray) -> tuple[float, tuple | None]:
    """Smallest clearance over points filling the triangle at half the node spacing (an
    occupied node inside it is then within that of a sample)."""
    nd = world.ndim
    e, w, x = tri
    h = world.resolution / 2
    n = max(2, int(math.ceil(max(np.linalg.norm(w - e), np.linalg.norm(x - w)) / h)) + 1)
    s, t = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n))
    keep = s + t <= 1.0
    p = w + s[keep, None] * (e - w) + t[keep, None] * (x - w)
    d = world.clearance_at(p[:, :nd])
    i = int(np.argmin(d))
    if not math.isfinite(d[i]):
        return math.inf, None
    return world.nearest_occupied(p[i, :nd])


def _ref(z: Zone) -> str:
    return f" (fence item {z.first_item})" if z.first_item >= 0 else ""


def _xy(p: np.ndarray) -> str:
    return ", ".join(f"{v:.1f}" for v in p)
