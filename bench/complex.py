"""Fig. 10: ACO, MMAS and ACO-APF in the complex 3-D environment (paper_3d), 20 runs each.

    uavtp bench complex [--runs N] [--json FILE] [--plot FILE]

Per planner over seeds 1..N (80 ants x 400 iterations): the mean best length, the mean
number of corners (interior nodes where the direction changes; the pruned waypoint path's
corners beside them) and the unsafe points, with the paper's statistics of its 20 runs beside
them. The paper gives lengths in km (27.59 / 38.57 / 32.92) for a 25 x 25 x 15 grid; ours are
metres on 20 m nodes. Its goal (25, 7, 1) is outside a 25-node axis: paper_3d uses (24, 7, 1).
The figure draws the shortest path of each planner's runs in 3-D.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from bench.report import Column, markdown
from bench.simple import best_paths_figure, notes, path_rows
from bench.variants import ACO_APF, LEGEND

NAME = "complex"
TITLE = "Fig. 10: the complex 3-D environment (paper_3d)"
SCENARIO = "paper_3d"
KEYS = ("aco", "mmas", *ACO_APF)

COLUMNS = (Column("length_m", "mean length m", ".1f"),
           Column("turns", "corners", ".1f"),
           Column("waypoint_turns", "waypoint corners", ".1f", paper=False),
           Column("unsafe_points", "unsafe points", ".2f"),
           Column("converged_iteration", "best at iteration", ".1f", paper=False),
           Column("time_s", "time s", ".2f", paper=False))

PAPER = {"aco": {"length_m": 38.57, "turns": 15, "unsafe_points": 5},
         "mmas": {"length_m": 32.92, "turns": 11, "unsafe_points": 3},
         "aco-apf": {"length_m": 27.59, "turns": 7, "unsafe_points": 0}}


def measure(runs: int, quick: bool, progress=None) -> dict[str, Any]:
    return path_rows(SCENARIO, KEYS, runs, quick, progress, COLUMNS, PAPER)


def render(res: dict) -> str:
    return "\n".join([markdown(res["rows"], COLUMNS), "", *notes(res),
                      "The paper's lengths are km on a 25 x 25 x 15 grid, ours metres on 20 m "
                      "nodes; its unsafe points are totals over 20 runs (5 / 3 / 0), ours "
                      "means per run. Waypoint corners: after line-of-sight pruning (the "
                      "mission's waypoints).", LEGEND])


def plot(res: dict, path: Path) -> None:
    """Fig. 10: the shortest path of each planner in 3-D, with the mean convergence."""
    best_paths_figure(res, path, optimum=False, history=True)
