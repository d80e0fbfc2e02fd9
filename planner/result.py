"""The answer of a planner: :class:`Search` (what an algorithm returns) and :class:`PlanResult`."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass
class Search:
    """Raw outcome of one algorithm run, before metrics and post-processing.

    ``path`` holds lattice nodes (N, ndim) for graph planners; continuous planners (RRT) give
    ``points`` in metres instead. ``history`` is the best-so-far length (metres, ``inf`` before
    the first success) after each iteration, empty for non-iterative planners.
    """

    path: np.ndarray | None = None
    points: np.ndarray | None = None
    history: list[float] = field(default_factory=list)
    converged_iteration: int = 0
    message: str = ""
    stats: dict[str, Any] = field(default_factory=dict)


@dataclass
class PlanResult:
    """Every field of the ``uavtp plan --json`` object (``docs/formats.md`` §3), plus
    ``message`` and ``stats``."""

    algorithm: str
    seed: int
    found: bool
    grid_path: np.ndarray
    waypoints: np.ndarray
    length_m: float = 0.0
    waypoint_length_m: float = 0.0
    cells: int = 0
    turns: int = 0
    unsafe_points: int = 0
    converged_iteration: int = 0
    history: list[float] = field(default_factory=list)
    time_s: float = 0.0
    peak_rss_mb: float = 0.0
    message: str = ""
    stats: dict[str, Any] = field(default_factory=dict)
    cost: dict[str, Any] = field(default_factory=dict)  # kind, total_m and its terms

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict; lengths not yet found in ``history`` become ``null``."""
        return {
            "algorithm": self.algorithm,
            "seed": self.seed,
            "found": self.found,
            "grid_path": np.asarray(self.grid_path).tolist(),
            "waypoints": [[round(float(v), 6) for v in p] for p in self.waypoints],
            "length_m": _num(self.length_m),
            "waypoint_length_m": _num(self.waypoint_length_m),
            "cells": int(self.cells),
            "turns": int(self.turns),
            "unsafe_points": int(self.unsafe_points),
            "converged_iteration": int(self.converged_iteration),
            "history": [_num(h) for h in self.history],
            "time_s": round(float(self.time_s), 6),
            "peak_rss_mb": round(float(self.peak_rss_mb), 3),
            "message": self.message,
            "cost": {k: _jsonable(v) for k, v in self.cost.items()},
            "stats": {k: _jsonable(v) for k, v in self.stats.items()},
        }


def _num(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def _jsonable(v: Any) -> Any:
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v
