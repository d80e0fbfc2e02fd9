"""The predicted flight against the moving obstacles whose motion is known (``known = true``
``[[moving]]`` tables, :mod:`planner.moving`).

The prediction (:mod:`flight.flown`) says where the vehicle is and when: t = 0 at arming, each
piece flown in its ``duration_s``, at constant speed along its points. At every sampled time
the vehicle must keep d_min plus its tracking envelope at that piece's speed and turn (as for
the static world, :mod:`flight.flight_checks`; d_min alone on the takeoff climb and the final
descent) from each known obstacle where that obstacle is then. A breach is one error per
obstacle, at its first time, naming the item, the obstacle and the time.

Obstacles with ``known = false`` cannot be checked: their motion is not given in advance; the
vehicle meets them in flight, where only its sensor and re-planning can keep clear of them.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from flight.flight_checks import WHAT, FlightChecks
from flight.flown import Piece, Prediction
from flight.mission_rules import Finding
from planner.moving import MovingObstacle

CODE = "moving-clearance"
CONSTRAINT = "moving_clearance"  # the violation kind of the simulator's monitor
MAX_SAMPLES_PER_PIECE = 20_000


def timed_points(piece: Piece, t0: float, step: float, obstacle_speed: float
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Points of ``piece`` (m, 3) and their times (m,), the piece starting at ``t0``: at most
    ``step`` metres apart along it, and close enough in time that no obstacle moves more than
    ``step`` between two."""
    p = np.atleast_2d(np.asarray(piece.points, dtype=float))
    dur = max(float(piece.duration_s), 0.0)
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1) if len(p) > 1 else np.zeros(0)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    L = float(cum[-1])
    n = int(math.ceil(max(L, dur * obstacle_speed) / step)) + 1 if step > 0 else 2
    n = min(max(n, 2), MAX_SAMPLES_PER_PIECE)
    f = np.linspace(0.0, 1.0, n)
    if L > 0:
        s = f * L
        pts = np.column_stack([np.interp(s, cum, p[:, k]) for k in range(3)])
    else:  # a hold: standing at its point for its duration
        pts = np.repeat(p[:1], n, axis=0)
    return pts, t0 + f * dur


def check_moving(pred: Prediction, moving: Sequence[MovingObstacle], d_min: float,
                 resolution: float, emit: Callable[[Finding], None], vehicle: str, wind: float,
                 t_start: float = 0.0) -> None:
    """Emit a ``moving-clearance`` error per known obstacle the predicted flight comes closer
    to than d_min (+ the envelope) at the time it passes; ``t_start`` is the prediction's
    first instant in seconds after arming (0 from the ground)."""
    known = [(n, ob) for n, ob in enumerate(moving, start=1) if ob.known]
    if not known:
        return
    env = FlightChecks(pred, emit, vehicle, wind)
    v_obs = max(ob.speed for _, ob in known)
    step = max(resolution / 2, 1e-3)
    told: set[int] = set()
    t = t_start
    for pc in pred.pieces:
        if len(pc.points) == 0:
            continue
        pts, ts = timed_points(pc, t, step, v_obs)
        t += max(float(pc.duration_s), 0.0)
        extra = 0.0
        if pc.band:
            try:
                extra = env.envelope(pc)
            except ValueError:  # where no envelope was measured: the static check says so
                extra = 0.0
        need = d_min + extra
        for n, ob in known:
            if n in told:
                continue
            d = ob.distance(pts, ts)
            bad = np.flatnonzero(d < need)
            if not len(bad):
                continue
            told.add(n)
            i = int(bad[0])
            j = int(bad[0] + np.argmin(d[bad[0]:]))  # the closest of this stretch
            what = f"{WHAT.get(pc.kind, 'the flight of')} item {pc.seq}"
            env_note = f" + {extra:.1f} m tracking envelope" if extra > 0 else ""
            emit(Finding(pc.seq, "error", CODE,
                         f"item {pc.seq}: {what} passes {d[j]:.2f} m from {ob.label(n)} at "
                         f"t = {ts[j]:.1f} s after arming (its known motion; closer than "
                         f"{need:.2f} m from t = {ts[i]:.1f} s), d_min is {d_min:g} m"
                         f"{env_note}", CONSTRAINT, need - float(d[j])))
