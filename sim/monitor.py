"""In-flight checks against the scenario, shared by ``uavtp fly``, the endpoint and replay.

Samples (time, ENU position, velocity, attitude, whether the vehicle is flying the mission
proper, whether its track is measured) are buffered by :meth:`Monitor.sample` (a few scalar
stores: cheap in the flight loop) and checked in vectorised batches by :meth:`Monitor.flush`,
which returns the new violations, named as the feasibility check names its constraints:

* ``clearance``: closer than d_min to an occupied node (Eq. 19; ``World.clearance_at``);
* ``altitude``: outside [h_min, h_max] (Eq. 20) by more than the altitude acceptance;
* ``speed``: ground speed above v_max (Eq. 21) by more than ``speed_tol``;
* ``geofence``: outside every inclusion fence or inside an exclusion fence (PX4's rule);
* ``track``: farther from the nominal flown path (``flight.flown.predict``'s pieces) than
  the tracking envelope of the piece it is nearest to (:func:`planner.tracking.envelope` at
  that piece's speed and turn, in the flight's steady wind);
* ``collision``: inside an obstacle (its exact shape; for a map's blocked node, closer than
  half the node spacing) -> crash;
* ``world``: outside the world's box by more than one node spacing -> crash.

The clearance and altitude checks apply while the mission proper is flown (``band``), not in
the takeoff climb or the landing descent, which must come close to the ground; the track is
measured on the mission proper only (``track``: not the hold after its end either); the
others always apply. Each breach is reported once, when it starts, with its worst value
filled in when it ends. The summary's smallest clearance is the exact one of the flown path
(the vehicle taken to fly straight between samples; 0 after a collision), and its altitude
extremes include the sample of a crash.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flight import mission as fm
from flight.flown import Piece
from flight.geofence import Zone
from planner.errors import UserError
from planner.lattice import Constraints
from planner.obstacles import Hill
from planner.world import World
from sim.figures import Figures, exact_min_clearance
from sim.track import NominalPath, track_errors
from sim.vehicle import GeoFrame, Vec3

# sample columns
T, X, Y, Z, VE, VN, VU, ROLL, PITCH, YAW, BAND, TRACK = range(12)
NCOL = 12

CRASH_KINDS = ("crash", "collision", "world")  # the violations that end a flight


@dataclass(frozen=True)
class Fence:
    """A geofence zone with a vectorised membership test (ENU metres)."""

    zone: Zone

    @property
    def inclusion(self) -> bool:
        return self.zone.inclusion

    def contains(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        z = self.zone
        if z.center is not None:
            cx, cy = z.center
            return (x - cx) ** 2 + (y - cy) ** 2 <= z.radius ** 2 + 1e-9
        return point_in_polygon(x, y, np.asarray(z.vertices, dtype=float))


def point_in_polygon(x: np.ndarray, y: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Even-odd crossing test of points (x, y) against polygon vertices v (K, 2)."""
    inside = np.zeros(np.shape(x), dtype=bool)
    for (x1, y1), (x2, y2) in zip(v, np.roll(v, -1, axis=0), strict=True):
        straddles = (y1 > y) != (y2 > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            xc = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
        inside ^= straddles & (x < xc)
    return inside


def fences_from_items(items: tuple[fm.MissionItem, ...] | list[fm.MissionItem],
                      geo: GeoFrame) -> list[Fence]:
    """Geofence items -> :class:`Fence` zones (``flight.mission.fence_zones`` reads them);
    malformed fence items are a UserError."""
    def to_enu(lla: np.ndarray) -> np.ndarray:
        return np.array([geo.enu(a, b, geo.origin.alt) for a, b, _ in lla]).reshape(-1, 3)

    try:
        zones = fm.fence_zones(tuple(sorted(items, key=lambda i: i.seq)), to_enu)
    except ValueError as e:
        raise UserError(f"geofence: {e}") from None
    return [Fence(z) for z in zones]


class Monitor:
    """Checks a flight, sample by sample, against the world and the mission's constraints;
    with the nominal path's ``pieces`` and the ``vehicle`` (and the steady ``wind``, m/s), the
    track against the vehicle's tracking envelope too."""

    def __init__(self, world: World, constraints: Constraints, planned: list[Vec3] | np.ndarray,
                 fences: list[Fence] | None = None, *, alt_tol: float = 0.8,
                 speed_tol: float = 0.5, capacity: int = 4096,
                 pieces: list[Piece] | None = None, vehicle: str | None = None,
                 wind: float = 0.0, max_rows: int | None = None) -> None:
        self.world = world
        self.c = constraints
        self.planned = np.asarray(planned, dtype=float).reshape(-1, 3)
        self.fences = fences or []
        self.alt_tol = alt_tol
        self.speed_tol = speed_tol
        # max_rows bounds the memory of a flight of any length (a served vehicle's): once the
        # buffer holds that many, the oldest checked samples are folded into _past and dropped
        self.max_rows = max_rows
        self._buf = np.zeros((min(capacity, max_rows or capacity), NCOL))
        self._past = Figures()
        self.dropped = 0  # samples folded out of the buffer
        self.n = 0  # samples stored
        self._done = 0  # samples checked
        self.violations: list[dict] = []
        self._open: dict[str, tuple[int, float]] = {}  # breach -> (violation index, worst)
        self.crash: tuple[float, str] | None = None
        self.crash_kind: str | None = None
        self._occ_map = world.map_occupied
        self._shapes = world.obstacles
        self._ext = world.extent
        self._margin = world.resolution
        self.nominal: NominalPath | None = None
        if pieces is not None and vehicle is not None:
            self.nominal = NominalPath(vehicle, wind)
            self.nominal.add(pieces)

    def add_pieces(self, pieces: list[Piece]) -> None:
        """More of the nominal path (the flight from where a new plan took over)."""
        if self.nominal is not None:
            self.nominal.add(pieces)

    # -- collecting ---------------------------------------------------------------------
    def sample(self, t: float, x: float, y: float, z: float, ve: float, vn: float, vu: float,
               roll: float = 0.0, pitch: float = 0.0, yaw: float = 0.0,
               band: bool = True, track: bool | None = None) -> None:
        """Store one sample (scalars; no checks yet); ``track`` defaults to ``band``."""
        if self.crash is not None:
            return
        if self.n == len(self._buf):
            self._make_room(1)
            if self.crash is not None:  # the check that made room found the impact
                return
        r = self._buf[self.n]
        r[0], r[1], r[2], r[3], r[4], r[5], r[6] = t, x, y, z, ve, vn, vu
        r[7], r[8], r[9], r[10] = roll, pitch, yaw, band
        r[11] = band if track is None else track
        self.n += 1

    def extend(self, rows: np.ndarray) -> None:
        """Store many samples at once: rows (N, NCOL) in the column order of this module."""
        rows = np.asarray(rows, dtype=float).reshape(-1, NCOL)
        if self.n + len(rows) > len(self._buf):
            self._make_room(len(rows))
            if self.crash is not None:
                return
        self._buf[self.n:self.n + len(rows)] = rows
        self.n += len(rows)

    def bound(self, max_rows: int) -> None:
        """Keep at most ``max_rows`` samples from now on (the figures still cover all)."""
        self.max_rows = max(2, max_rows)
        if self.n > self.max_rows:
            self._make_room(0)

    @property
    def samples(self) -> np.ndarray:
        """The samples kept, (N, NCOL): all of them unless ``max_rows`` bounds the buffer,
        then the latest (a view: copy it to keep it)."""
        return self._buf[:self.n]

    def _make_room(self, need: int) -> None:
        """Room for ``need`` more samples: within ``max_rows``, the checked samples but the
        last (the next segment's start) are folded into the figures and dropped; the buffer
        doubles up to that bound."""
        if self.max_rows is not None and self.n + need > self.max_rows:
            self.flush()  # only checked samples can be folded
            k = self._done - 1
            if k > 0:
                rows = self._buf[:k + 1]
                self._past.add(self._figures(rows, rows[:, BAND] > 0.5, points=k))
                self._buf[:self.n - k] = self._buf[k:self.n]
                self.n -= k
                self._done -= k
                self.dropped += k
        if self.n + need > len(self._buf):
            size = 2 * len(self._buf)
            if self.max_rows is not None:
                size = min(size, self.max_rows)
            grown = np.zeros((max(size, self.n + need), NCOL))
            grown[:self.n] = self._buf[:self.n]
            self._buf = grown

    # -- checking -----------------------------------------------------------------------
    def flush(self) -> list[dict]:
        """Check the samples stored since the last flush; return the violations that began."""
        if self._done >= self.n:
            return []
        lo, hi = self._done, self.n
        s = self._buf[lo:hi]
        self._done = hi
        before = len(self.violations)
        w, c = self.world, self.c
        t, p, band = s[:, T], s[:, X:Z + 1], s[:, BAND] > 0.5
        q = p[:, :2] if w.ndim == 2 else p
        clear = w.clearance_at(q)
        crash = self._crash_index(p, q, clear)
        crash_at = None if crash is None else crash[0]
        if crash_at is not None:  # nothing after the crash counts, nor is kept
            k = crash_at + 1
            s, t, p, q, band, clear = s[:k], t[:k], p[:k], q[:k], band[:k], clear[:k]
            self.n = self._done = lo + k
        self._episodes("clearance", t, band & (clear < c.d_min), clear, low=True,
                       text=lambda i, v: self._clearance_text(q[i], v))
        z = p[:, 2]
        low = band & (z < c.h_min - self.alt_tol)
        high = band & (z > c.h_max + self.alt_tol)
        self._episodes("altitude low", t, low, z, low=True,
                       text=lambda i, v: f"altitude {v:.2f} m is below h_min {c.h_min:g} m",
                       kind="altitude")
        self._episodes("altitude high", t, high, z, low=False,
                       text=lambda i, v: f"altitude {v:.2f} m is above h_max {c.h_max:g} m",
                       kind="altitude")
        gs = np.hypot(s[:, VE], s[:, VN])
        self._episodes("speed", t, gs > c.v_max + self.speed_tol, gs, low=False,
                       text=lambda i, v: f"ground speed {v:.2f} m/s is above v_max "
                                         f"{c.v_max:g} m/s")
        if self.fences:
            bad, why = self._fence(p[:, 0], p[:, 1])
            self._episodes("geofence", t, bad, np.zeros(len(t)), low=False,
                           text=lambda i, v: f"{why[i]} at ({p[i, 0]:.1f}, {p[i, 1]:.1f})")
        if self.nominal is not None and len(self.nominal):
            self._track(t, p, s[:, TRACK] > 0.5)
        if crash is not None:
            self._close_all()
            self.crash_now(float(t[crash_at]), crash[1], crash[2])
        return self.violations[before:]

    def _crash_index(self, p: np.ndarray, q: np.ndarray,
                     clear: np.ndarray) -> tuple[int, str, str] | None:
        """First sample inside an obstacle or outside the world: (index, reason, kind).
        ``q`` is ``p`` in the world's dimensions, ``clear`` its clearance."""
        w = self.world
        ext, m = self._ext, self._margin
        out = np.any((q < -m) | (q > ext + m), axis=1)
        hit = np.zeros(len(p), dtype=bool)
        near = clear < w.resolution  # only samples near an occupied node can be inside one
        idx = np.flatnonzero(near & ~out)
        names: dict[int, str] = {}
        if len(idx):
            x, y, z = p[idx, 0], p[idx, 1], p[idx, 2]
            zz = np.full(len(idx), w.altitude or 0.0) if w.ndim == 2 else z
            for k, ob in enumerate(self._shapes, start=1):
                inside = np.asarray(ob.contains(x, y, zz), dtype=bool)
                for j in idx[inside]:
                    if j not in names:
                        names[int(j)] = f"obstacle #{k} ({ob.kind}" + \
                            (f", {ob.name})" if ob.name else ")")
                hit[idx[inside]] = True
            if self._occ_map is not None:
                # a map has no shapes, only blocked nodes: hitting one is coming closer to it
                # than half the node spacing (nearer to it than to any neighbour)
                node = np.rint(q[idx] / w.resolution).astype(np.int64)
                node = np.clip(node, 0, np.array(w.shape) - 1)
                blocked = self._occ_map[tuple(node.T)] & (clear[idx] < w.resolution / 2)
                for j in idx[blocked]:
                    names.setdefault(int(j), f"the map ({w.map_name})")
                hit[idx[blocked]] = True
        bad = np.flatnonzero(hit | out)
        if not len(bad):
            return None
        i = int(bad[0])
        x, y, z = p[i]
        where = f"({x:.1f}, {y:.1f}, {z:.1f})"
        if out[i]:
            reason = f"left the world at {where}"
            kind = "world"
        else:
            reason = f"collided with {names[i]} at {where}"
            kind = "collision"
        return i, reason, kind

    def _track(self, t: np.ndarray, p: np.ndarray, tracked: np.ndarray) -> None:
        """Samples farther from the nominal path than the envelope of its nearest piece."""
        nom = self.nominal
        d = np.zeros(len(t))
        env = np.full(len(t), math.inf)
        item = np.zeros(len(t), dtype=int)
        idx = np.flatnonzero(tracked)
        if len(idx):
            dd, seg = nom.distance(p[idx])
            d[idx], env[idx], item[idx] = dd, nom.env[seg], nom.item[seg]
        self._episodes("track", t, tracked & (d > env), d, low=False,
                       text=lambda i, v: f"{v:.1f} m from the nominal path (nearest: item "
                                         f"{item[i]}), beyond its {env[i]:.1f} m tracking "
                                         "envelope")

    def ground_contact(self, t: float, point: Vec3, reason: str) -> None:
        """The vehicle touched the ground at ``point`` (``reason`` as its model says it): on a
        hill's slope that is a collision with the hill, named as one (the report's clearance is
        then 0, not the grid's distance beside it); on the flat ground a crash."""
        x, y, z = (float(c) for c in point)
        for k, ob in enumerate(self._shapes, start=1):
            if not isinstance(ob, Hill):
                continue
            ground = float(ob.surface(np.array([x]), np.array([y]))[0])
            if ground > 1.0 and z - ground < 1.0:  # this hill's slope, not the plain
                what = f"obstacle #{k} (hill" + (f", {ob.name})" if ob.name else ")")
                self.crash_now(t, f"collided with {what} at ({x:.1f}, {y:.1f}, {z:.1f}): "
                                  f"{reason}", "collision")
                return
        self.crash_now(t, reason)

    def crash_now(self, t: float, reason: str, kind: str = "crash") -> None:
        """Record that the flight ended in a crash at ``t`` (a violation of ``kind``)."""
        if self.crash is None:
            self.crash = (t, reason)
            self.crash_kind = kind
            self.violations.append({"t": _r(t), "kind": kind, "detail": reason})

    def _clearance_text(self, point: np.ndarray, v: float) -> str:
        _, node = self.world.nearest_occupied(point)
        what = self.world.obstacle_at(node) if node is not None else "an occupied node"
        where = ", ".join(f"{c:.1f}" for c in point)
        return f"{v:.2f} m from {what} at ({where}), d_min is {self.c.d_min:g} m"

    def _fence(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, list[str]]:
        inc = [f for f in self.fences if f.inclusion]
        why = [""] * len(x)
        bad = np.zeros(len(x), dtype=bool)
        if inc:
            inside_any = np.zeros(len(x), dtype=bool)
            for f in inc:
                inside_any |= f.contains(x, y)
            for i in np.flatnonzero(~inside_any):
                why[i] = "outside the inclusion geofence"
            bad |= ~inside_any
        for f in self.fences:
            if f.inclusion:
                continue
            inside = f.contains(x, y) & ~bad
            for i in np.flatnonzero(inside):
                why[i] = f"inside the {f.zone.label} fence"
            bad |= inside
        return bad, why

    def _episodes(self, key: str, t: np.ndarray, bad: np.ndarray, value: np.ndarray, *,
                  low: bool, text, kind: str | None = None) -> None:
        """One violation per breach (a run of bad samples, also across flushes), dated at its
        start, its detail describing the worst sample so far."""
        prev = key in self._open
        if not bad.any():
            if prev:
                del self._open[key]
            return
        b = bad.astype(np.int8)
        d = np.diff(np.concatenate([[1 if prev else 0], b]))
        starts = list(np.flatnonzero(d == 1))
        ends = list(np.flatnonzero(d == -1))
        runs = []
        if prev and ends and ends[0] == 0:  # the open breach ended with the last batch
            ends.pop(0)
            del self._open[key]
        elif prev:
            runs.append((0, ends.pop(0) if ends else len(b), True))
        for s0 in starts:
            e = next((e for e in ends if e > s0), len(b))
            runs.append((s0, e, False))
        pick = np.argmin if low else np.argmax
        for s0, s1, cont in runs:
            i = s0 + int(pick(value[s0:s1]))
            v = float(value[i])
            if cont:
                j, worst = self._open[key]
                if (v < worst) if low else (v > worst):
                    self.violations[j]["detail"] = text(i, v)
                    self._open[key] = (j, v)
            else:
                self.violations.append({"t": _r(float(t[s0])), "kind": kind or key,
                                        "detail": text(i, v)})
                self._open[key] = (len(self.violations) - 1, v)
            if s1 < len(b):
                del self._open[key]

    def _close_all(self) -> None:
        self._open.clear()

    # -- summary ------------------------------------------------------------------------
    def summary(self) -> dict:
        """Metrics over the samples up to the end (or the crash): the numbers of
        docs/formats.md §3 (see the module docstring); the samples folded out of a bounded
        buffer count as if they were still there."""
        self.flush()
        s = self.samples
        if self.crash is not None:
            s = s[s[:, T] <= self.crash[0]]
        if not len(s) and not self._past.points:
            return {"min_clearance_m": None, "max_altitude_m": 0.0, "min_altitude_m": 0.0,
                    "max_ground_speed_mps": 0.0, "track_rms_m": 0.0, "track_max_m": 0.0}
        band = s[:, BAND] > 0.5
        if self.crash is not None and len(s):  # the impact itself belongs to the flight's numbers
            band = band.copy()
            band[-1] = True
        f = Figures()
        f.add(self._past)
        f.add(self._figures(s, band, points=len(s)))
        if self.crash_kind == "collision":
            clear = 0.0
        else:
            clear = f.clear_band if f.band_any else f.clear_all
        z_lo, z_hi = f.z_band if f.band_any else f.z_all
        return {
            "min_clearance_m": _r(clear) if math.isfinite(clear) else None,
            "max_altitude_m": _r(z_hi),
            "min_altitude_m": _r(z_lo),
            "max_ground_speed_mps": _r(f.gs_max),
            "track_rms_m": _r(math.sqrt(f.err_sq / f.err_n)) if f.err_n else 0.0,
            "track_max_m": _r(f.err_max) if f.err_n else 0.0,
        }

    def _figures(self, s: np.ndarray, band: np.ndarray, points: int) -> Figures:
        """The summary's figures of samples ``s``: the clearance over all of them (the exact
        one between consecutive band samples), the rest over the first ``points``."""
        f = Figures(points=points)
        if not len(s):
            return f
        w = self.world
        q = s[:, X:X + w.ndim]
        c = w.clearance_at(q)
        f.clear_all = float(np.min(c))
        f.band_any = bool(band[:points].any())
        if band.any():
            f.clear_band = exact_min_clearance(w, q, c, band)
        p, b = s[:points], band[:points]
        if points:
            f.z_all = (float(p[:, Z].min()), float(p[:, Z].max()))
            if b.any():
                f.z_band = (float(p[b, Z].min()), float(p[b, Z].max()))
            f.gs_max = float(np.hypot(p[:, VE], p[:, VN]).max())
            err = self._track_errors(p)
            if len(err):
                f.err_sq, f.err_n, f.err_max = float(err @ err), len(err), float(err.max())
        return f

    def _track_errors(self, s: np.ndarray) -> np.ndarray:
        """The distance of every tracked sample to the nominal path (to the planned polyline
        when the monitor has no pieces)."""
        p = s[s[:, TRACK] > 0.5, X:Z + 1]
        if not len(p):
            return np.zeros(0)
        if self.nominal is not None and len(self.nominal):
            return self.nominal.nearest(p)
        if not len(self.planned):
            return np.zeros(0)
        return track_errors(p, self.planned)[0]


def _r(v: float) -> float:
    return round(float(v), 6)
