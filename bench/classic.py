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

Beside our ``rrt`` and ``rrt-star``: OMPL 2.0.1's RRT, RRTConnect, RRT*, Informed RRT* and
BIT* (:mod:`bench.ompl_peer`, the ``ompl`` extra) on the same room, the same clearance rule
and, per seed, the time our ``rrt-star`` took: length, success rate and unsafe points side by
side. Without OMPL installed the bench says so and measures ours alone.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from bench import ompl_peer
from bench.report import Column, Counter, markdown, row
from bench.simple import best_paths_figure, notes, path_rows
from bench.variants import ACO_APF, LEGEND

NAME = "classic"
TITLE = "Fig. 11: RRT, A*, JPS and ACO-APF in a 5 m x 5 m room (ros_5m)"
SCENARIO = "ros_5m"
KEYS = ("rrt", "rrt-star", "astar", "jps", *ACO_APF)
SAMPLING = ("rrt", "rrt-star")
SAMPLING_COLUMNS = (Column("length_m", "length m", ".2f", paper=False),
                    Column("found", "success", ".2f", paper=False),
                    Column("unsafe_points", "unsafe points", ".2f", paper=False),
                    Column("time_s", "time s", ".3f", paper=False))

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
    res = path_rows(SCENARIO, KEYS, runs, quick, progress, COLUMNS, PAPER)
    missing = ompl_peer.available()
    res["ompl_missing"] = missing
    ours = {r["key"]: r for r in res["rows"] if r["key"] in SAMPLING}
    budgets = [run["time_s"] for run in ours["rrt-star"]["runs"]]
    side = [row(k, r["label"], [{**run, "found": 1.0 if run["found"] else 0.0}
                                for run in r["runs"]], SAMPLING_COLUMNS)
            for k, r in ours.items()]
    if missing is None:
        counter = Counter(len(ompl_peer.PLANNERS) * len(budgets), progress)
        for key in ompl_peer.PLANNERS:
            out = []
            for seed, budget in enumerate(budgets, start=1):
                r = ompl_peer.run(SCENARIO, key, seed, budget)
                r.pop("points", None)
                r["found"] = 1.0 if r["found"] else 0.0
                out.append(r)
                counter.step()
            side.append(row(key, ompl_peer.LABELS[key], out, SAMPLING_COLUMNS))
    res["sampling_rows"] = side
    res["sampling_columns"] = [c.key for c in SAMPLING_COLUMNS]
    return res


def render(res: dict) -> str:
    lines = [markdown(res["rows"], COLUMNS), "", *notes(res),
             "A*, JPS and Dijkstra find the lattice optimum, so no lattice planner can be "
             "shorter; RRT's path is continuous (not on the lattice). The paper's times are "
             "for planners inside ROS on its PC, ours for plan() alone.", LEGEND, "",
             "### OMPL 2.0.1 beside our sampling planners (same room, clearance rule and time "
             "budgets)", ""]
    if res.get("ompl_missing"):
        lines += [f"OMPL is not installed ({res['ompl_missing']}): `pip install -e "
                  "'.[ompl]'`. Only our rows are measured.", ""]
    lines += [markdown(res.get("sampling_rows", []), SAMPLING_COLUMNS, paper=False), "",
              "Each OMPL run's budget is our rrt-star's wall time for the same seed; RRT and "
              "RRTConnect stop at their first solution. success = share of runs with a path; "
              "length over the successful runs; unsafe points checked exactly on OMPL's path "
              "(its motion check is discrete, every quarter spacing)."]
    return "\n".join(lines)


def plot(res: dict, path: Path) -> None:
    """Fig. 11(b): every planner's shortest path in the room."""
    best_paths_figure(res, path, optimum=False, history=False)
