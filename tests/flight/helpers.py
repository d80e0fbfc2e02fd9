"""Shared builders for the flight tests: small scenarios, known paths, files."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from planner.result import PlanResult
from planner.scenario import load_scenario, parse_scenario

ROOT = Path(__file__).resolve().parents[2]
QGC = ROOT / "tests" / "data" / "qgc"
PAPER_3D = ROOT / "missions" / "paper_3d.toml"
PAPER_2D = ROOT / "missions" / "paper_grid_30.toml"

# the path Dijkstra finds on paper_3d after line-of-sight pruning (ENU metres)
PAPER_3D_PATH = [[0, 300, 20], [60, 220, 80], [120, 180, 80], [260, 140, 120], [380, 140, 120],
                 [480, 140, 20]]


def known_result(waypoints, algorithm: str = "known") -> PlanResult:
    wp = np.asarray(waypoints, dtype=float)
    return PlanResult(algorithm=algorithm, seed=0, found=True,
                      grid_path=np.zeros((0, 3), dtype=np.int64), waypoints=wp)


def paper_3d():
    return load_scenario(PAPER_3D)


def paper_2d():
    return load_scenario(PAPER_2D)


def box_scenario(d_min: float = 5.0, vehicle: str = "multirotor", v_max: float = 12.0,
                 cruise: float = 10.0, obstacles: list | None = None):
    """A 3-D world 110 m x 110 m x 50 m at 10 m with one box, nodes 40..60 x 40..60 x 0..50."""
    obs = obstacles if obstacles is not None else [
        {"kind": "box", "min": [40, 40, 0], "max": [60, 60, 50]}]
    return parse_scenario({
        "world": {"origin": {"lat": 47.397742, "lon": 8.545594, "alt": 488.0},
                  "size": [11, 11, 6], "resolution": 10.0},
        "obstacle": obs,
        "mission": {"start": [0.0, 0.0, 20.0], "goal": [100.0, 100.0, 20.0], "h_min": 5.0,
                    "h_max": 50.0, "v_max": v_max, "d_min": d_min, "vehicle": vehicle,
                    "cruise_speed": cruise},
    }, "box.toml")
