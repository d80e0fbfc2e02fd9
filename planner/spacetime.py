"""Planning around obstacles whose motion is known (``known = true`` ``[[moving]]`` tables).

The vehicle's time along a path comes from its speed profile (:class:`Timing`: it leaves the
start at ``depart_s`` after arming, then flies the waypoint polyline at ``speed``). The scheme
is plan -> time -> block -> plan again: plan on the static world, time the waypoints, find
where the timed path comes within the planning clearance of a known obstacle's predicted
position (a *conflict*), block the nodes that obstacle sweeps over the conflict's time window
(widened by the timing uncertainty, ``slack_s + slack_frac * t``) and plan again, for a few
rounds. Each round keeps what earlier ones blocked, so a detour that meets the obstacle
somewhere else is pushed off that too; the blocked volume only grows, which is what makes the
rounds end.

The search itself stays spatial: a mission cannot wait (it flies its legs at one speed), so a
route that needs the vehicle to stop for an obstacle to pass is not found here; the obstacle's
swept volume is avoided instead.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from planner import api
from planner.errors import PlanningError
from planner.lattice import Constraints, Lattice
from planner.moving import MovingObstacle, moving_clearance, swept_occupancy, with_occupied
from planner.result import PlanResult, Search
from planner.world import World

DEFAULT_ROUNDS = 8


@dataclass(frozen=True)
class Timing:
    """When the vehicle is where along a path: t = 0 at arming, ``depart_s`` leaving the start
    (the takeoff climb), then ``speed`` m/s along the waypoints. The prediction may be off by
    ``slack_s + slack_frac * t`` seconds (acceleration, corners, the wind)."""

    speed: float
    depart_s: float = 0.0
    slack_s: float = 2.0
    slack_frac: float = 0.1

    def __post_init__(self) -> None:
        if not (self.speed > 0 and math.isfinite(self.speed)):
            raise ValueError(f"speed must be > 0 m/s, got {self.speed}")
        if not (self.depart_s >= 0 and self.slack_s >= 0 and self.slack_frac >= 0):
            raise ValueError("depart_s, slack_s and slack_frac must be >= 0")

    def slack(self, t: np.ndarray | float) -> np.ndarray | float:
        return self.slack_s + self.slack_frac * np.asarray(t)


def timed_samples(points: np.ndarray, timing: Timing, step: float
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Points every ``step`` metres or less along the polyline (n, 3), every vertex included,
    and the time the vehicle is at each: (m, 3), (m,)."""
    p = np.asarray(points, dtype=float)
    if len(p) == 1:
        return p.copy(), np.array([timing.depart_s])
    pts, ts, s0 = [p[:1]], [np.array([0.0])], 0.0
    for a, b in zip(p[:-1], p[1:], strict=True):
        L = float(np.linalg.norm(b - a))
        n = max(1, int(math.ceil(L / step)))
        f = np.arange(1, n + 1) / n
        pts.append(a + f[:, None] * (b - a))
        ts.append(s0 + f * L)
        s0 += L
    return np.concatenate(pts), timing.depart_s + np.concatenate(ts) / timing.speed


@dataclass(frozen=True)
class Conflict:
    """A stretch of the timed path within ``need`` metres of obstacle ``index`` (0-based):
    from ``t0`` to ``t1`` seconds after arming, ``clearance`` its smallest distance."""

    index: int
    label: str
    t0: float
    t1: float
    clearance: float
    point: tuple[float, float, float]

    def to_json(self) -> dict[str, Any]:
        return {"obstacle": self.label, "t0_s": round(self.t0, 3), "t1_s": round(self.t1, 3),
                "clearance_m": round(self.clearance, 3),
                "point": [round(v, 3) for v in self.point]}


def conflicts(points: np.ndarray, timing: Timing, moving: Sequence[MovingObstacle],
              need: float, step: float) -> list[Conflict]:
    """Every stretch of the timed path closer than ``need`` to one of ``moving`` at some time
    within the timing's slack of the predicted one (so that a route clear of every conflict
    stays clear when the vehicle is that much early or late)."""
    pts, ts = timed_samples(points, timing, step)
    slack = np.asarray(timing.slack(ts), dtype=float)
    out = []
    for k, ob in enumerate(moving):
        # enough time samples in the slack window that the obstacle moves <= step between two
        n = 1 + 2 * int(math.ceil(float(slack.max()) * ob.speed / step)) if ob.speed > 0 else 1
        n = min(n, 41)
        d = np.min([ob.distance(pts, np.maximum(ts + f * slack, 0.0))
                    for f in np.linspace(-1.0, 1.0, n)] if n > 1 else [ob.distance(pts, ts)],
                   axis=0)
        bad = d < need
        if not bad.any():
            continue
        # contiguous runs of close samples
        edges = np.flatnonzero(np.diff(np.concatenate([[0], bad.astype(np.int8), [0]])))
        for a, b in zip(edges[::2], edges[1::2] - 1, strict=True):
            i = a + int(np.argmin(d[a:b + 1]))
            out.append(Conflict(k, ob.label(k + 1), float(ts[a]), float(ts[b]), float(d[i]),
                                tuple(float(v) for v in pts[i])))
    return out


def path_clearance(points: np.ndarray, timing: Timing, moving: Sequence[MovingObstacle],
                   step: float) -> float:
    """Smallest predicted distance from the timed path to any of ``moving`` (inf if none)."""
    if not moving or len(points) == 0:
        return math.inf
    pts, ts = timed_samples(points, timing, step)
    return float(moving_clearance(moving, pts, ts).min())


def plan_in_time(world: World, start: tuple[int, ...], goal: tuple[int, ...],
                 algorithm: str, moving: Sequence[MovingObstacle], timing: Timing, *,
                 constraints: Constraints | None = None, rounds: int = DEFAULT_ROUNDS,
                 seed: int = 1, progress: api.ProgressCallback | None = None,
                 **options: Any) -> PlanResult:
    """:func:`planner.api.plan` that also keeps ``constraints.d_min`` from the ``moving``
    obstacles at the times the vehicle passes them (see the module's docstring).

    ``stats["moving"]`` holds the rounds, the conflicts avoided (obstacle, window, clearance
    the earlier route had) and the predicted smallest clearance of the final route; a route
    that still meets one after ``rounds`` is returned with its conflicts in ``message``.
    """
    c = constraints or Constraints()
    need = c.d_min
    step = world.resolution / 2
    # Blocking every node within a cell diagonal of the swept shape makes the lattice's
    # clearance (to nodes) a bound on the clearance to the shape itself: a point p at D from
    # the shape has a blocked node within D - grow + r sqrt(ndim) of it.
    grow = world.resolution * math.sqrt(world.ndim)
    blocked = np.zeros(world.shape, dtype=bool)
    avoided: list[Conflict] = []
    t_start = time.perf_counter()
    result = None
    left: list[Conflict] = []
    n = 0  # the rounds run
    while n < rounds:
        n += 1
        w = with_occupied(world, blocked) if blocked.any() else world
        try:
            result = api.plan(w, start, goal, algorithm, constraints=c, seed=seed,
                              progress=progress, **options)
        except PlanningError as e:
            if not avoided:
                raise
            # the blocked sweep closed the start or the goal: no route around the traffic
            result = api.finish(Lattice(world, c), algorithm, seed, Search(
                message=f"no route keeps clear of the moving obstacles ({e})"))
            break
        if not result.found:
            if avoided:
                result.message = (f"no route keeps clear of the moving obstacles once "
                                  f"{len(avoided)} conflicts are blocked")
            break
        left = conflicts(result.waypoints, timing, moving, need, step)
        if not left:
            break
        avoided.extend(left)
        for cf in left:
            lo = max(0.0, cf.t0 - float(timing.slack(cf.t0)))
            hi = cf.t1 + float(timing.slack(cf.t1))
            blocked |= swept_occupancy(world, [moving[cf.index]], lo, hi, inflate=grow)
    assert result is not None
    if left and result.found:
        worst = min(left, key=lambda cf: cf.clearance)
        result.message = (f"after {n} rounds the route still passes {worst.clearance:.3g} m "
                          f"from {worst.label} at t = {worst.t0:.1f} s (needs {need:g} m)")
    resolved = [cf for cf in avoided if cf not in left]
    result.time_s = time.perf_counter() - t_start
    result.stats = {**result.stats, "moving": {
        "known": len(moving), "rounds": n, "speed_m_s": timing.speed,
        "depart_s": timing.depart_s,
        "avoided": [cf.to_json() for cf in resolved],
        "unresolved": [cf.to_json() for cf in left] if result.found else [],
        "min_clearance_m": (path_clearance(result.waypoints, timing, moving, step)
                            if result.found else None),
    }}
    return result


CLIMB_M_S = 3.0  # the takeoff climb flight.flown predicts (PX4's MPC_Z_VEL_MAX_UP default)


def scenario_timing(scenario: Any) -> Timing:
    """A scenario's :class:`Timing`: its cruise speed, leaving the start once the takeoff
    climbed to the start's height above the ground at CLIMB_M_S."""
    m = scenario.mission
    z = m.start[2] if len(m.start) == 3 else (m.altitude or 0.0)
    return Timing(m.cruise_speed, max(float(z), 0.0) / CLIMB_M_S)
