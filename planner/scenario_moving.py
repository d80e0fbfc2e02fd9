"""The ``[[moving]]`` tables of a scenario (``docs/formats.md`` §1): any obstacle kind plus
``path``, ``speed``, ``repeat`` and ``known``, read into :class:`planner.moving.MovingObstacle`.

Kept apart from :mod:`planner.scenario` (which reads the shapes with the same code as
``[[obstacle]]``) so that each module stays one job; the caller passes its reader and shape
reader in.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from planner.errors import ScenarioError
from planner.moving import ICAO_BASE, REPEATS, MovingObstacle
from planner.obstacles import Hill, Obstacle

MOTION_KEYS = frozenset({"path", "speed", "repeat", "known"})
MAX_PATH_POINTS = 10_000
MAX_MOVING = 4096  # ICAO_BASE + n stays a 24-bit address well below 0xFFFFFF

ShapeReader = Callable[..., Obstacle]


def parse_moving(rd: Any, raw: Any, ndim: int, shape_of: ShapeReader, max_speed: float
                 ) -> tuple[MovingObstacle, ...]:
    """Every ``[[moving]]`` table, in file order; ``rd`` is the scenario's reader and
    ``shape_of(rd, table, n, ndim, "moving", MOTION_KEYS)`` its shape reader."""
    if not isinstance(raw, list):
        raise rd.fail("moving", "must be an array of tables ([[moving]])")
    if len(raw) > MAX_MOVING:
        raise rd.fail("moving", f"{len(raw)} tables exceed the limit of {MAX_MOVING}")
    return tuple(_one(rd, t, n, ndim, shape_of, max_speed) for n, t in enumerate(raw, start=1))


def _one(rd: Any, t: Any, n: int, ndim: int, shape_of: ShapeReader, max_speed: float
         ) -> MovingObstacle:
    shape = shape_of(rd, t, n, ndim, "moving", MOTION_KEYS)
    pre = f"moving #{n} ({shape.kind})"
    path = _path(rd, t, pre, isinstance(shape, Hill))
    speed = rd.number(t, "speed", pre, lo=0, lo_open=True, hi=max_speed)
    repeat = rd.string(t, "repeat", pre, "reverse", REPEATS)
    known = t.get("known", False)
    if not isinstance(known, bool):
        raise rd.fail(f"{pre}.known", f"must be true or false, got {type(known).__name__}")
    name = shape.name or f"moving #{n}"
    return MovingObstacle(shape, path, speed, repeat, known, name, ICAO_BASE + n)


def _path(rd: Any, t: dict, pre: str, hill: bool) -> np.ndarray:
    key = f"{pre}.path"
    if "path" not in t:
        raise rd.fail(key, "missing key")
    v = t["path"]
    if not isinstance(v, list) or len(v) < 2:
        raise rd.fail(key, "must be an array of at least 2 points [x, y] or [x, y, z]")
    if len(v) > MAX_PATH_POINTS:
        raise rd.fail(key, f"{len(v)} points exceed the limit of {MAX_PATH_POINTS}")
    pts = [rd.vector({f"path[{i}]": p}, f"path[{i}]", pre, (2, 3)) for i, p in enumerate(v)]
    dims = {len(p) for p in pts}
    if len(dims) > 1:
        raise rd.fail(key, "points must all be [x, y] or all be [x, y, z]")
    if hill and dims == {3}:
        raise rd.fail(key, "a hill moves horizontally: give [x, y] points")
    arr = np.array(pts, dtype=float)
    if not np.any(np.linalg.norm(np.diff(arr, axis=0), axis=1) > 0):
        raise rd.fail(key, "all points are the same: a still obstacle is an [[obstacle]]")
    return arr


def check_start(source: str, moving: tuple[MovingObstacle, ...], start_xyz: np.ndarray,
                d_min: float) -> None:
    """A moving obstacle within d_min of the start at t = 0 is a one-line error on
    ``mission.start``."""
    for n, ob in enumerate(moving, start=1):
        d = float(ob.distance(start_xyz[None], 0.0)[0])
        if d == 0.0:
            raise ScenarioError(source, "mission.start", f"inside {ob.label(n)} at t = 0")
        if d < d_min:
            raise ScenarioError(source, "mission.start",
                                f"only {round(d, 3):g} m from {ob.label(n)} at t = 0, d_min is "
                                f"{d_min:g} m")
