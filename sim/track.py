"""How far a flight is from its nominal path: distances to segments and polylines, and the
nominal path as segments that carry the tracking envelope of the piece they belong to
(:func:`planner.tracking.envelope`), for :mod:`sim.monitor` and :mod:`sim.replay`."""

from __future__ import annotations

import math

import numpy as np

from flight.flown import Piece
from planner import tracking


def nearest_segment(points: np.ndarray, a: np.ndarray, b: np.ndarray, chunk: int = 2048,
                    allowance: np.ndarray | None = None
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distance from each point (N, 3) to the nearest of the segments a-b (S, 3; a point
    where a == b): (distance, index of that segment, position along it as a fraction 0..1).
    With ``allowance`` (S,), the segment chosen is the one whose distance least exceeds its
    allowance (a point inside any segment's tube is inside the tube of the one chosen)."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    ab = b - a
    ll = np.einsum("ij,ij->i", ab, ab)
    ll = np.where(ll > 0, ll, 1.0)
    dist = np.empty(len(p))
    seg = np.empty(len(p), dtype=int)
    frac = np.empty(len(p))
    for s in range(0, len(p), chunk):
        q = p[s:s + chunk]
        t = np.clip(np.einsum("nij,ij->ni", q[:, None, :] - a[None], ab) / ll, 0.0, 1.0)
        d = np.linalg.norm(a[None] + t[..., None] * ab[None] - q[:, None, :], axis=2)
        k = np.argmin(d if allowance is None else d - allowance[None], axis=1)
        r = np.arange(len(q))
        dist[s:s + chunk], seg[s:s + chunk], frac[s:s + chunk] = d[r, k], k, t[r, k]
    return dist, seg, frac


def track_errors(points: np.ndarray, polyline: np.ndarray,
                 chunk: int = 4096) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distance from each point (N, 3) to a polyline (M, 3): (distance, index of the nearest
    segment, position along that segment as a fraction 0..1)."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    w = np.asarray(polyline, dtype=float).reshape(-1, 3)
    if len(w) == 1:
        return np.linalg.norm(p - w[0], axis=1), np.zeros(len(p), int), np.zeros(len(p))
    return nearest_segment(p, w[:-1], w[1:], chunk)


def envelope_of(vehicle: str, speed: float, turn_deg: float, wind: float) -> float:
    """The tracking envelope of a piece flown at ``speed`` (0: a hold, a climb or a descent,
    taken as slow flight, as the check takes it) with corners of ``turn_deg``, in ``wind``;
    beyond the measured table, at its edge (the check refuses such flights); inf where the
    table has no measurement (nothing to hold the track to)."""
    t = tracking.table()["vehicles"][vehicle]
    v = 0.0 if speed <= 0 else min(speed, t["speeds"][-1])
    turn = 0.0 if speed <= 0 else min(max(turn_deg, 0.0), t["turns"][-1])
    w = min(max(wind, 0.0), t["winds"][-1])
    try:
        return tracking.envelope(vehicle, v, turn, w)
    except ValueError:
        return math.inf


class NominalPath:
    """The nominal path as segments, each with the tracking envelope and the item of the
    piece it belongs to (a piece that is one point is a segment of length 0)."""

    def __init__(self, vehicle: str, wind: float) -> None:
        self.vehicle, self.wind = vehicle, wind
        self.a = np.zeros((0, 3))
        self.b = np.zeros((0, 3))
        self.env = np.zeros(0)
        self.item = np.zeros(0, dtype=int)

    def add(self, pieces: list[Piece]) -> None:
        a, b, env, item = [self.a], [self.b], [self.env], [self.item]
        for pc in pieces:
            pts = np.asarray(pc.points, dtype=float).reshape(-1, 3)
            if not len(pts):
                continue
            lo, hi = (pts, pts) if len(pts) == 1 else (pts[:-1], pts[1:])
            a.append(lo)
            b.append(hi)
            env.append(np.full(len(lo), envelope_of(self.vehicle, pc.speed, pc.turn_deg,
                                                    self.wind) + pc.slack + pc.cut))
            item.append(np.full(len(lo), pc.seq))
        rows = np.column_stack([np.concatenate(a), np.concatenate(b), np.concatenate(env),
                                np.concatenate(item)])
        # a DO_JUMP loop flies the same pieces again: one copy of each segment is enough
        _, keep = np.unique(np.round(rows, 6), axis=0, return_index=True)
        rows = rows[np.sort(keep)]
        self.a, self.b, self.env = rows[:, 0:3], rows[:, 3:6], rows[:, 6]
        self.item = rows[:, 7].astype(int)

    def __len__(self) -> int:
        return len(self.a)

    def nearest(self, points: np.ndarray) -> np.ndarray:
        """Distance of each point to the nominal path (its nearest segment)."""
        return nearest_segment(points, self.a, self.b)[0]

    def distance(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distance of each point to the segment it is least beyond the envelope of (the
        nearest, where they are alike), and that segment's index."""
        d, seg, _ = nearest_segment(points, self.a, self.b, allowance=self.env)
        return d, seg
