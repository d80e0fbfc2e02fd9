"""The report of a flight (``uavtp fly --json``, ``uavtp replay --json``): the fields of
docs/formats.md §3 and the flown samples."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from sim.monitor import NCOL


@dataclass
class FlightReport:
    """The outcome of a flight: the fields of docs/formats.md §3 (:meth:`to_json`) plus the
    flown samples."""

    vehicle: str
    link: str
    completed: bool
    crashed: bool
    items_reached: int
    items_total: int
    sim_time_s: float
    wall_time_s: float
    speedup: float
    min_clearance_m: float | None
    max_altitude_m: float
    min_altitude_m: float
    max_ground_speed_mps: float
    track_rms_m: float
    track_max_m: float
    violations: list[dict] = field(default_factory=list)
    crash_reason: str | None = None
    reached: list[tuple[int, float]] = field(default_factory=list)  # (seq, t)
    samples: np.ndarray = field(default_factory=lambda: np.zeros((0, NCOL)))  # monitor columns
    planned: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # ENU polyline
    final: tuple[float, float, float] = (0.0, 0.0, 0.0)  # ENU position at the end
    min_moving_clearance_m: float | None = None  # to the moving obstacles (None: none)
    replans: list[dict] = field(default_factory=list)  # sim.companion's, in order

    JSON_FIELDS = ("vehicle", "link", "completed", "crashed", "items_reached", "items_total",
                   "sim_time_s", "wall_time_s", "speedup", "min_clearance_m", "max_altitude_m",
                   "min_altitude_m", "max_ground_speed_mps", "track_rms_m", "track_max_m",
                   "violations", "min_moving_clearance_m", "replans")

    def to_json(self) -> dict:
        return {k: getattr(self, k) for k in self.JSON_FIELDS}

    @property
    def ok(self) -> bool:
        """Completed, not crashed, and no constraint violated."""
        return self.completed and not self.crashed and not self.violations
