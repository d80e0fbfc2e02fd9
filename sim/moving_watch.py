"""The in-flight check against moving obstacles, shared by the flight, the endpoint and replay.

The vehicle's samples (time since arming, ENU position) are buffered by
:meth:`MovingWatch.sample` and checked in batches by :meth:`MovingWatch.flush` against the
obstacles' true positions at the samples' times (:class:`sim.traffic.Traffic`). Between two
samples the vehicle is taken to fly straight at constant speed and the obstacles move as they
do; the segment is checked at sub-steps of at most ``SUB_DT_S``, so the smallest clearance
does not depend on the sampling rate (the flight's 20 Hz and a tlog's rate give the same
minimum within the vehicle's motion in a sub-step). Violations:

* ``moving_clearance``: closer than d_min to a moving obstacle (one per breach, dated at its
  start, its detail the worst distance of the breach);
* a collision (distance 0) is returned by :meth:`flush` as the flight's crash: the caller
  records it as a ``collision`` (``collided with moving obstacle NAME at (x, y, z)``).

The check applies to every sample from arming (takeoff and landing included: a moving
obstacle is no reason to come close to the ground).
"""

from __future__ import annotations

import math

import numpy as np

from sim.traffic import Traffic

SUB_DT_S = 0.02  # seconds between the checked points of a segment


class MovingWatch:
    """Clearance to moving obstacles along the flown path (see the module docstring).
    ``t_offset`` is added to the samples' times to get the obstacles' time."""

    def __init__(self, traffic: Traffic, d_min: float, t_offset: float = 0.0) -> None:
        self.traffic = traffic
        self.d_min = float(d_min)
        self.t_offset = t_offset
        self._rows: list[tuple[float, float, float, float]] = []
        self._last: tuple[float, float, float, float] | None = None
        self.min_clearance = math.inf
        self.violations: list[dict] = []
        self._open: int | None = None  # the breach going on (index in violations)
        self._worst = math.inf
        self.crash: tuple[float, str] | None = None

    def sample(self, t: float, x: float, y: float, z: float) -> None:
        if self.crash is None:
            self._rows.append((t, x, y, z))

    def flush(self) -> tuple[float, str] | None:
        """Check the samples since the last flush; the crash (obstacle time, reason) if the
        vehicle hit an obstacle now."""
        if not self._rows or self.crash is not None:
            self._rows.clear()
            return None
        rows = np.array(self._rows, dtype=float)
        rows[:, 0] += self.t_offset  # set by then: the endpoint dates a flight after its start
        self._rows.clear()
        had = self._last is not None
        if had:
            rows = np.vstack([np.array(self._last), rows])
        self._last = tuple(rows[-1])
        t, p = _substeps(rows)
        if had:  # the first point was checked with the last batch
            t, p = t[1:], p[1:]
        if not len(t):
            return None
        clear = self.traffic.clearance(p, t)
        hit = np.flatnonzero(clear <= 0.0)
        if len(hit):
            k = int(hit[0])
            t, p, clear = t[:k + 1], p[:k + 1], clear[:k + 1]
        self.min_clearance = min(self.min_clearance, float(clear.min()))
        self._episodes(t, p, clear)
        if len(hit):
            _, name = self.traffic.nearest(p[-1], float(t[-1]))
            x, y, z = p[-1]
            self.crash = (float(t[-1]), f"collided with moving obstacle {name} at "
                                        f"({x:.1f}, {y:.1f}, {z:.1f})")
            return self.crash
        return None

    def _episodes(self, t: np.ndarray, p: np.ndarray, clear: np.ndarray) -> None:
        bad = clear < self.d_min
        if not bad.any():  # the usual batch: no breach, none left open
            self._open = None
            return
        for i in range(len(t)):  # breaches are rare and short: a plain loop over this batch
            if not bad[i]:
                self._open = None
                continue
            v = float(clear[i])
            if self._open is None:
                self.violations.append({"t": round(float(t[i]) - self.t_offset, 6),
                                        "kind": "moving_clearance", "detail": ""})
                self._open, self._worst = len(self.violations) - 1, math.inf
            if v < self._worst:
                self._worst = v
                _, name = self.traffic.nearest(p[i], float(t[i]))
                where = ", ".join(f"{c:.1f}" for c in p[i])
                self.violations[self._open]["detail"] = (
                    f"{v:.2f} m from moving obstacle {name} at ({where}), d_min is "
                    f"{self.d_min:g} m")

    @property
    def min_clearance_m(self) -> float | None:
        """The smallest clearance so far (None before any sample)."""
        self.flush()
        return None if not math.isfinite(self.min_clearance) else round(self.min_clearance, 6)


def _substeps(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Times and positions along the samples ``rows`` (t, x, y, z), with points added so that
    no two are more than SUB_DT_S apart (straight lines between samples)."""
    if len(rows) == 1:
        return rows[:, 0], rows[:, 1:4]
    dt = np.diff(rows[:, 0])
    n = np.maximum(1, np.ceil(np.maximum(dt, 0.0) / SUB_DT_S).astype(int))
    seg = np.repeat(np.arange(len(dt)), n)
    frac = (np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)) / np.repeat(n, n)
    a, b = rows[seg], rows[seg + 1]
    pts = a + (b - a) * frac[:, None]
    pts = np.vstack([pts, rows[-1:]])
    return pts[:, 0], pts[:, 1:4]
