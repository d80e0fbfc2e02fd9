"""Fig. 11 (the ROS test): RRT, A*, JPS and ACO-APF in a 5 m x 5 m room at 0.05 m.

    uavtp bench classic [--runs N] [--json FILE] [--plot FILE]

``missions/ros_5m.toml`` stands for the paper's Gazebo site: 101 x 101 nodes, a robot with
0.15 m clearance crossing from the west wall to the east wall between two pillars, a shelf, a
crate, a partition and a wedge (static: the paper's obstacles move along fixed paths, and its
planners ran inside the ROS navigation stack on a TurtleBot3). Per planner over seeds 1..N:
the path length, its turning points (interior nodes where the direction changes; the pruned
waypoint path's beside them), unsafe points and the planning time (``plan()``'s wall time,
kernels loaded). A* and JPS are deterministic: their n runs differ only in time. The figure
draws each planner's shortest path.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from bench.report import Column, markdown
from bench.simple import best_paths_figure, notes, path_rows
from bench.variants import ACO_APF, LEGEND

NAME = "classic"
TITLE = "Fig. 11: RRT, A*, JPS and ACO-APF in a 5 m x 5 m room (ros_5m)"
SCENARIO = "ros_5m"
KEYS = ("rrt", "astar", "jps", *ACO_APF)

COLUMNS = (Column("length_m", "length m", ".2f"),
           Column("turns", "turning points", ".1f"),
           Column("waypoint_turns", "waypoint corners", ".1f", paper=False),
           Column("unsafe_points", "unsafe points", ".1f", paper=False),
           Column("time_s", "time s", ".3f"))

PAPER = {"rrt": {"length_m": 7.8, "turns": 10, "time_s": 1.34},
         "astar": {"length_m": 6.2, "turns": 9, "time_s": 1.67},
         "jps": {"length_m": 5.7, "turns": 7, "time_s": 1.52},
         "aco-apf": {"length_m": 5.3, "turns": 5, "time_s": 1.42}}


def measure(runs: int, quick: bool, progress=None) -> dict[str, Any]:
    return path_rows(SCENARIO, KEYS, runs, quick, progress, COLUMNS, PAPER)


def render(res: dict) -> str:
    return "\n".join([
        markdown(res["rows"], COLUMNS), "", *notes(res),
        "A*, JPS and Dijkstra find the lattice optimum, so no lattice planner can be shorter; "
        "RRT's path is continuous (not on the lattice). The paper's times are for planners "
        "inside ROS on its PC, ours for plan() alone.", LEGEND])


def plot(res: dict, path: Path) -> None:
    """Fig. 11(b): every planner's shortest path in the room."""
    best_paths_figure(res, path, optimum=False, history=False)
