"""What is done to an answer: line-of-sight pruning of a path into mission waypoints, corner
smoothing that keeps d_min, and time parameterisation to v_max and an acceleration limit."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planner.errors import PlanningError
from planner.lattice import Lattice


def prune_line_of_sight(lattice: Lattice, points: np.ndarray) -> np.ndarray:
    """Indices of the points kept when every straight shortcut that stays legal is taken.

    Greedy string pulling: from each kept point, extend to the farthest later point whose
    straight segment stays inside the world and the band and at least d_min from every
    occupied node (checked exactly along the segment, :meth:`Lattice.segment_ok`). The first
    and last points are always kept; consecutive path points are always mutually visible for
    a legal lattice path, so the result is never worse than the input.
    """
    p = np.asarray(points, dtype=float)
    n = len(p)
    if n <= 2:
        return np.arange(n)
    keep = [0]
    i = 0
    while i < n - 1:
        j = i + 1
        while j + 1 < n and lattice.segment_ok(p[i], p[j + 1]):
            j += 1
        keep.append(j)
        i = j
    return np.array(keep)


# -- corner smoothing -------------------------------------------------------------------------
@dataclass(frozen=True)
class Fillet:
    """A circular arc that replaces corner ``corner`` (index into the input points)."""

    corner: int
    radius: float
    center: np.ndarray
    turn_rad: float  # the heading change, which is also the arc's angle


def fillet_arc(a: np.ndarray, p: np.ndarray, b: np.ndarray, radius: float,
               max_step_rad: float = math.radians(5.0)) -> tuple[np.ndarray, np.ndarray, float]:
    """The arc of ``radius`` tangent to legs a-p and p-b: (points from tangent point to tangent
    point, centre, turn angle). Works in 2-D and 3-D (the arc lies in the legs' plane)."""
    u1 = (p - a) / np.linalg.norm(p - a)
    u2 = (b - p) / np.linalg.norm(b - p)
    theta = math.acos(float(np.clip(u1 @ u2, -1.0, 1.0)))
    t = radius * math.tan(theta / 2)
    t1, t2 = p - t * u1, p + t * u2
    inward = u2 - u1
    centre = p + inward / np.linalg.norm(inward) * (radius / math.cos(theta / 2))
    va, vb = t1 - centre, t2 - centre
    n = max(2, int(math.ceil(theta / max_step_rad)))
    s = np.linspace(0.0, 1.0, n + 1)[:, None]
    arc = centre + (np.sin((1 - s) * theta) * va + np.sin(s * theta) * vb) / math.sin(theta)
    arc[0], arc[-1] = t1, t2
    return arc, centre, theta


@dataclass(frozen=True)
class Smoothed:
    points: np.ndarray
    fillets: tuple[Fillet, ...]


def smooth_corners(lattice: Lattice, points: np.ndarray, radius: float,
                   max_step_deg: float = 5.0, tries: int = 6) -> Smoothed:
    """Round every corner with a circular fillet of at most ``radius`` metres.

    A fillet may use at most half of each adjacent leg (all of the first and last one), so
    fillets never overlap. Each arc is flown as chords of at most ``max_step_deg``; every chord
    must pass :meth:`Lattice.segment_ok` (inside the band and >= d_min from every occupied
    node, exactly), else the radius is halved (``tries`` times) and finally the corner is left
    sharp. The straight parts are pieces of the input legs, so the result is at least as
    clear as the input and never below d_min where the input was not.
    """
    p = np.asarray(points, dtype=float)
    n = len(p)
    if n < 3 or radius <= 0:
        return Smoothed(p.copy(), ())
    legs = np.linalg.norm(np.diff(p, axis=0), axis=1)
    out = [p[:1]]
    fillets = []
    for i in range(1, n - 1):
        u1, u2 = p[i] - p[i - 1], p[i + 1] - p[i]
        if legs[i - 1] <= 1e-9 or legs[i] <= 1e-9:
            out.append(p[i:i + 1])
            continue
        cos = float(np.clip(u1 @ u2 / (legs[i - 1] * legs[i]), -1.0, 1.0))
        theta = math.acos(cos)
        if theta < 1e-6 or theta > math.pi - 1e-6:
            out.append(p[i:i + 1])  # straight on, or straight back: nothing to round
            continue
        room = min(legs[i - 1] / (1 if i == 1 else 2), legs[i] / (1 if i == n - 2 else 2))
        r = min(radius, room / math.tan(theta / 2))
        for _ in range(tries + 1):
            arc, centre, turn = fillet_arc(p[i - 1], p[i], p[i + 1], r,
                                           math.radians(max_step_deg))
            if all(lattice.segment_ok(a, b) for a, b in zip(arc[:-1], arc[1:], strict=True)):
                out.append(arc)
                fillets.append(Fillet(i, r, centre, turn))
                break
            r /= 2
        else:
            out.append(p[i:i + 1])
    out.append(p[-1:])
    pts = np.concatenate(out)
    keep = np.ones(len(pts), dtype=bool)
    keep[1:] = np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-9
    return Smoothed(pts[keep], tuple(fillets))


# -- time parameterisation (Eq. 21) -----------------------------------------------------------
@dataclass(frozen=True)
class Timing:
    """A speed profile along a polyline: trapezoids per segment.

    ``speeds[i]`` is the speed at point i, ``times[i]`` when it is reached; ``peak[j]`` and
    ``mean[j]`` are segment j's top and average speed (both <= v_max: Eq. 21).
    """

    points: np.ndarray
    times: np.ndarray
    speeds: np.ndarray
    peak: np.ndarray
    mean: np.ndarray
    accel: float

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions (N, d) and speeds (N,) at times ``t`` (seconds, clipped to the profile)."""
        t = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), 0.0, self.duration)
        j = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, len(self.peak) - 1)
        tau = t - self.times[j]
        v0, v1, vp, a = self.speeds[j], self.speeds[j + 1], self.peak[j], self.accel
        t_acc = (vp - v0) / a
        t_dec = (vp - v1) / a
        seg_t = self.times[j + 1] - self.times[j]
        t_cruise = np.maximum(seg_t - t_acc - t_dec, 0.0)
        in_acc = tau < t_acc
        in_dec = tau > t_acc + t_cruise
        td = np.clip(tau - t_acc - t_cruise, 0.0, None)
        dist = np.where(in_acc, v0 * tau + 0.5 * a * tau ** 2,
                        v0 * t_acc + 0.5 * a * t_acc ** 2 + vp * np.minimum(tau - t_acc, t_cruise)
                        + np.where(in_dec, vp * td - 0.5 * a * td ** 2, 0.0))
        speed = np.where(in_acc, v0 + a * tau, np.where(in_dec, vp - a * td, vp))
        seg = self.points[j + 1] - self.points[j]
        length = np.linalg.norm(seg, axis=1)
        frac = np.clip(dist / np.where(length > 0, length, 1.0), 0.0, 1.0)
        return self.points[j] + frac[:, None] * seg, speed


def corner_radius(points: np.ndarray) -> np.ndarray:
    """Per point, the radius of the largest fillet that fits half of each adjacent leg,
    (min(l_in, l_out) / 2) / tan(turn / 2): inf at straight points and at both ends. On a
    polyline sampled along an arc of radius R with equal chords it gives about R."""
    p = np.asarray(points, dtype=float)
    rad = np.full(len(p), np.inf)
    if len(p) < 3:
        return rad
    d = np.diff(p, axis=0)
    legs = np.linalg.norm(d, axis=1)
    cos = np.einsum("ij,ij->i", d[:-1], d[1:]) / (legs[:-1] * legs[1:])
    turn = np.arccos(np.clip(cos, -1.0, 1.0))
    with np.errstate(divide="ignore"):
        rad[1:-1] = np.where(turn > 1e-9, np.minimum(legs[:-1], legs[1:]) / 2
                             / np.tan(np.minimum(turn, math.pi - 1e-12) / 2), np.inf)
    return rad


def time_parameterise(points: np.ndarray, v_max: float, a_max: float,
                      a_lat: float | None = None, v_start: float = 0.0,
                      v_end: float = 0.0) -> Timing:
    """Fastest speed profile along ``points`` with speed <= v_max everywhere (Eq. 21) and
    along-track acceleration <= a_max; at a corner the speed is also held to
    sqrt(a_lat * r), r from :func:`corner_radius` (a_lat defaults to a_max), so a sharp
    corner is flown slowly and a smoothed one fast. Starts and ends at ``v_start`` / ``v_end``.
    """
    if not (math.isfinite(v_max) and v_max > 0):
        raise PlanningError(f"time parameterisation: v_max must be a positive number, got {v_max}")
    if not (math.isfinite(a_max) and a_max > 0):
        raise PlanningError(f"time parameterisation: a_max must be a positive number, got {a_max}")
    p = np.asarray(points, dtype=float)
    keep = np.ones(len(p), dtype=bool)
    keep[1:] = np.linalg.norm(np.diff(p, axis=0), axis=1) > 1e-9
    p = p[keep]
    if len(p) < 2:
        raise PlanningError("time parameterisation: the path needs two distinct points")
    a = float(a_max)
    lat = float(a_lat) if a_lat is not None else a
    legs = np.linalg.norm(np.diff(p, axis=0), axis=1)
    cap = np.minimum(v_max, np.sqrt(lat * corner_radius(p)))
    cap[0], cap[-1] = min(v_start, v_max), min(v_end, v_max)
    v = cap.copy()
    for i in range(len(legs)):  # forward: what acceleration allows
        v[i + 1] = min(v[i + 1], math.sqrt(v[i] ** 2 + 2 * a * legs[i]))
    for i in range(len(legs) - 1, -1, -1):  # backward: what braking allows
        v[i] = min(v[i], math.sqrt(v[i + 1] ** 2 + 2 * a * legs[i]))
    v0, v1 = v[:-1], v[1:]
    peak = np.minimum(v_max, np.sqrt((2 * a * legs + v0 ** 2 + v1 ** 2) / 2))
    peak = np.maximum(peak, np.maximum(v0, v1))
    d_acc = (peak ** 2 - v0 ** 2) / (2 * a)
    d_dec = (peak ** 2 - v1 ** 2) / (2 * a)
    cruise = np.maximum(legs - d_acc - d_dec, 0.0)
    dt = (peak - v0) / a + (peak - v1) / a + cruise / peak
    times = np.concatenate([[0.0], np.cumsum(dt)])
    return Timing(p, times, v, peak, legs / dt, a)
