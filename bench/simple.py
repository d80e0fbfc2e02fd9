"""Table 5 and Figs. 8-9: ACO, MMAS and ACO-APF in the simple 2-D environment (paper_grid_30).

    uavtp bench simple [--runs N] [--json FILE] [--plot FILE]

Per planner over seeds 1..N (80 ants x 400 iterations): the best path's length ("optimal
path length"), the nodes it passes ("grids passed"), its inflection points (interior nodes
where the direction changes), its unsafe points (nodes or segments closer than d_min to an
obstacle), the iteration at which it was first reached, and the mean of the best-so-far
history over the iterations (the paper's "average value of the historical paths"; iterations
before the first path are left out). Dijkstra's optimum on the same lattice is the reference
row. The figure draws the shortest path of each planner's runs (Fig. 8) and the mean
convergence curve (Fig. 9).

The paper's lengths (38.57 / 32.92 / 27.59 m) are the same numbers as its 3-D study's km
figures (docs/decisions.md P11) and cannot describe a 30 x 30 grid of any one cell size together
with its 38-60 grids passed; they are printed beside ours as published. Our cells are 10 m.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from bench import measure as bm
from bench import trials
from bench.report import Column, Counter, markdown, row
from bench.variants import ACO_APF, LEGEND, get, paper_key

NAME = "simple"
TITLE = "Table 5 / Figs. 8-9: the simple 2-D environment (paper_grid_30)"
SCENARIO = "paper_grid_30"
KEYS = ("aco", "mmas", *ACO_APF)
QUICK_BUDGET = {"ants": 10, "iterations": 20}

COLUMNS = (Column("length_m", "length m", ".1f"),
           Column("cells", "nodes passed", ".1f"),
           Column("turns", "inflection points", ".1f"),
           Column("unsafe_points", "unsafe points", ".1f"),
           Column("converged_iteration", "best at iteration", ".1f"),
           Column("history_mean_m", "history mean m", ".1f"),
           Column("time_s", "time s", ".2f", paper=False))

_P = ("length_m", "cells", "turns", "unsafe_points", "converged_iteration", "history_mean_m")
PAPER = {"aco": dict(zip(_P, (38.57, 60, 19, 5, 39, 83.57), strict=True)),
         "mmas": dict(zip(_P, (32.92, 46, 17, 3, 22, 57.9), strict=True)),
         "aco-apf": dict(zip(_P, (27.59, 38, 16, 0, 13, 46.78), strict=True))}


def path_rows(scenario: str, keys: tuple[str, ...], runs: int, quick: bool, progress,
              columns: tuple[Column, ...], paper: dict[str, dict[str, float]]
              ) -> dict[str, Any]:
    """The runs, rows, best paths and mean histories of ``keys`` on ``scenario``, with the
    paper's values (``paper`` by :func:`bench.variants.paper_key`) beside ours."""
    budget = QUICK_BUDGET if quick else None
    counter = Counter(len(keys) * runs + 1, progress)
    res = trials.collect(scenario, keys, {k: runs for k in keys}, budget, counter)
    ref = bm.run_once(scenario, "dijkstra", 1, paths=True)
    counter.step()
    rows = [row(k, get(k).label, trials.strip(rs), columns, paper=paper.get(paper_key(k), {}),
                found=sum(r["found"] for r in rs)) for k, rs in res.items()]
    rows.append(row("dijkstra", "Dijkstra (optimum)", trials.strip([ref]), columns,
                    found=int(ref["found"])))
    best = {k: trials.best_run(rs) for k, rs in res.items()}
    return {"columns": [c.key for c in columns], "rows": rows, "scenario": scenario,
            "optimum_m": bm.optimum(scenario),
            "budget": budget or {"ants": 80, "iterations": 400},
            "best_paths": {k: {"seed": b["seed"], "length_m": b["length_m"],
                               "points": b["points"]} for k, b in best.items() if b},
            "optimum_path": ref.get("points"),
            "mean_history": {k: trials.mean_history(rs) for k, rs in res.items()}}


def measure(runs: int, quick: bool, progress=None) -> dict[str, Any]:
    return path_rows(SCENARIO, KEYS, runs, quick, progress, COLUMNS, PAPER)


def notes(res: dict) -> list[str]:
    b = res["budget"]
    out = [f"{res['scenario']}: {b['ants']} ants x {b['iterations']} iterations; optimum "
           f"{res['optimum_m']:.2f} m (Dijkstra). Each planner's figure path: the shortest of "
           "its runs, "
           + ", ".join(f"{get(k).label} seed {v['seed']} ({v['length_m']:.1f} m)"
                       for k, v in res["best_paths"].items()) + "."]
    missing = [r for r in res["rows"] if r["found"] < r["n"]]
    out += [f"{r['label']}: a path in {r['found']} of {r['n']} runs (means over those)"
            for r in missing]
    return out


def render(res: dict) -> str:
    return "\n".join([markdown(res["rows"], COLUMNS), "", *notes(res),
                      "The paper's lengths are its 3-D study's km figures reused (see "
                      "bench/simple.py); its ACO-APF values are printed beside each of our "
                      "ACO-APF readings and the blind walks.", LEGEND])


def plot(res: dict, path: Path) -> None:
    """Fig. 8 (the best paths on the map) and Fig. 9 (mean convergence curves)."""
    best_paths_figure(res, path, optimum=True, history=True)


def best_paths_figure(res: dict, path: Path, *, optimum: bool, history: bool) -> None:
    """Each planner's shortest path of a :func:`path_rows` result over its world, with
    Dijkstra's path (``optimum``) and the mean convergence curves (``history``)."""
    import numpy as np

    from planner.plot import world_figure

    scn = bm.load(res["scenario"])
    paths = {get(k).label: v["points"] for k, v in res["best_paths"].items()}
    if optimum and res.get("optimum_path"):
        paths["Dijkstra (optimum)"] = res["optimum_path"]
    world_figure(scn.world, path, start=scn.mission.start, goal=scn.mission.goal,
                 paths={k: np.asarray(v, dtype=float) for k, v in paths.items()},
                 history={get(k).label: h for k, h in res["mean_history"].items()}
                 if history else None,
                 title=f"{res['scenario']}: shortest path of {res['rows'][0]['n']} runs")
