"""Planner performance: ``bench.perf_planner``'s ACO-APF measurements, and the ACO of a peer
library timed against ours on the same maps with the same ant and iteration budget.

    uavtp bench perf [--runs N] [--json FILE] [--plot FILE]

1. **Our planner** (:mod:`bench.perf_planner`, unchanged): wall time, peak RSS, ant steps per
   second of walking and fitness of the ACO-APF variants on maze_30, maze_100, maze_500 and
   paper_3d, each (map, variant) in a fresh interpreter, with Dijkstra's time as the baseline
   of the same run and numba's cold and warm compile times. Seeds 1..min(--runs, 5).
2. **The peer**: ``python-motion-planning==1.1.1`` (the ``bench`` extra; its ACO exists only in
   the 1.x series), ``ACO(start, goal, Grid, n_ants, alpha=1, beta=5, rho=0.1, Q=1,
   max_iter)``, on each maze's traversable mask (our d_min clearance applied; its Grid adds a
   ring of border cells, so our node (i, j) is its (i + 1, j + 1); both forbid cutting a
   blocked corner, so the graphs are the same). Its random numbers come from Python's
   ``random``, seeded with the run's seed. Beside it our ``aco`` (Dorigo's ant system, as the
   peer) with the peer's alpha, beta, rho *and heuristic* 1/d(j, goal) (``heuristic="goal"``),
   our ACO-APF colony and its blind-walk ablation (alpha = beta = 0), with the same ants and
   iterations: 80 x 400 on maze_30 and maze_100, 80 x 40 on maze_500 (the peer needs ~1 s per
   iteration there only to evaporate its edge dictionary). An ant step is one move decision
   (the peer: one neighbour expansion, counted by wrapping its ``getNeighbor`` and leaving out
   the one call per free cell of its pheromone set-up; ours: moves plus backtracks, from the
   planner's stats). ``us/step`` is the whole plan's wall time over its ant steps, and
   ``ratio`` is the peer's us/step over the row's. The peer takes ~30-75 s per run, so it
   runs min(--runs, 3) seeds per map; ours --runs.

If the peer is not installed the bench says so and measures ours alone.
"""

from __future__ import annotations

import os
import random
import time
from pathlib import Path
from typing import Any

from bench import measure as bm
from bench import perf_planner
from bench.report import Column, Counter, markdown, row, seeds_text
from bench.seeds import map_runs
from bench.variants import get

NAME = "perf"
TITLE = "Planner performance, and the ACO of python-motion-planning on the same maps"
PEER = "python-motion-planning==1.1.1"
PEER_CAP = 3
PLANNER_CAP = 5
PEER_PARAMS = {"alpha": 1.0, "beta": 5.0, "rho": 0.1}
BUDGETS = {"maze_30": (80, 400), "maze_100": (80, 400), "maze_500": (80, 40)}
QUICK_BUDGETS = {"maze_30": (10, 5)}
PLANNER_VARIANTS = ("aco-apf", "1-thread", "merge", "blind", "blind-merge")
QUICK_PLANNER = (["maze_30"], ["aco-apf", "blind"])
CURVES = ("aco-apf", "merge", "blind")  # the convergence figure's variants

COLUMNS = (Column("time_s", "time s", ".3f", paper=False),
           Column("ant_steps", "ant steps", ".4g", paper=False),
           Column("us_per_step", "us/step", ".3g", paper=False),
           Column("ratio", "peer us/step ÷ this", ".3g", paper=False),
           Column("fitness", "fitness", ".3f", paper=False),
           Column("found", "found", ".2f", paper=False))
PLANNER_COLUMNS = (Column("time_s", "time s", ".3f"),
                   Column("peak_rss_mb", "peak MB", ".0f", paper=False),
                   Column("msteps_per_s", "Msteps/s per core", ".3g", paper=False),
                   Column("fitness", "fitness", ".4f", paper=False),
                   Column("converged_iteration", "best at iteration", ".1f", paper=False),
                   Column("x_dijkstra", "x Dijkstra time", ".3g", paper=False))


# -- the peer -----------------------------------------------------------------------------------
def peer_available() -> str | None:
    """None if the peer imports, else why not."""
    os.environ.setdefault("MPLBACKEND", "Agg")
    try:
        import python_motion_planning  # noqa: F401
    except Exception as e:  # noqa: BLE001 (any import failure means: not usable)
        return f"{type(e).__name__}: {e}"
    return None


def peer_run(name: str, ants: int, iterations: int, seed: int) -> dict[str, Any]:
    """One run of the peer's ACO on scenario ``name``."""
    os.environ.setdefault("MPLBACKEND", "Agg")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from python_motion_planning.global_planner.evolutionary_search.aco import ACO
    from python_motion_planning.utils import Grid

    from planner.lattice import Lattice

    scn = bm.load(name)
    trav = Lattice(scn.world, scn.constraints).traversable
    nx, ny = trav.shape
    env = Grid(nx + 2, ny + 2)
    blocked = {(int(i) + 1, int(j) + 1) for i, j in zip(*np.nonzero(~trav), strict=True)}
    env.update(blocked | env.obstacles)
    start = tuple(int(v) + 1 for v in scn.start_node)
    goal = tuple(int(v) + 1 for v in scn.goal_node)
    free = (nx + 2) * (ny + 2) - len(env.obstacles)
    random.seed(seed)
    t0 = time.perf_counter()
    aco = ACO(start, goal, env, heuristic_type="euclidean", n_ants=ants, Q=1.0,
              max_iter=iterations, **PEER_PARAMS)
    calls = [0]
    expand = aco.getNeighbor

    def counted(node):
        calls[0] += 1
        return expand(node)

    aco.getNeighbor = counted
    cost, _path, _costs = aco.plan()
    wall = time.perf_counter() - t0
    plt.close("all")
    found = bool(cost)
    length = float(cost) * scn.world.resolution if found else None
    steps = max(0, calls[0] - free)
    return {"seed": seed, "found": 1.0 if found else 0.0, "length_m": length,
            "fitness": bm.optimum(name) / length if found else None, "time_s": wall,
            "ant_steps": steps, "us_per_step": 1e6 * wall / steps if steps else None}


def ours_run(name: str, key: str, ants: int, iterations: int, seed: int,
             options: dict | None = None) -> dict[str, Any]:
    r = bm.warm_run(name, key, seed, budget={"ants": ants, "iterations": iterations,
                                             **(options or {})})
    steps = r["ant_steps"] or 0
    return {"seed": seed, "found": 1.0 if r["found"] else 0.0, "length_m": r["length_m"],
            "fitness": r["fitness"], "time_s": r["time_s"], "ant_steps": steps,
            "us_per_step": 1e6 * r["time_s"] / steps if steps else None}


def _peer_rows(runs: int, quick: bool, counter: Counter, missing: str | None) -> list[dict]:
    budgets = QUICK_BUDGETS if quick else BUDGETS
    rows = []
    for name, (ants, its) in budgets.items():
        group = f"{name} ({ants} x {its})"
        for key in ("aco-peer", "aco-apf", "aco-apf-blind"):
            bm.warm(name, key)
        peer = []
        if missing is None:
            peer = map_runs([(peer_run, (name, ants, its, seed))
                             for seed in range(1, min(runs, PEER_CAP) + 1)], counter.step)
        keys = ("aco-peer", "aco-apf", "aco-apf-blind")
        done = iter(map_runs([(ours_run, (name, key, ants, its, s)) for key in keys
                              for s in range(1, runs + 1)], counter.step))
        ours = {key: [next(done) for _ in range(runs)] for key in keys}
        ref = _mean([r["us_per_step"] for r in peer])

        def ratio(r, ref=ref):
            return ref / r["us_per_step"] if ref and r["us_per_step"] else None

        getters = {"ratio": ratio}
        if missing is None:
            rows.append(row("peer", "python-motion-planning ACO", peer, COLUMNS, group=group,
                            values=getters, scenario=name))
        for key, out in ours.items():
            rows.append(row(key, get(key).label if key == "aco-peer"
                            else f"ours: {get(key).label}", out, COLUMNS, group=group,
                            values=getters, scenario=name))
    return rows


def _mean(xs: list[float | None]) -> float | None:
    v = [x for x in xs if x is not None]
    return sum(v) / len(v) if v else None


# -- our planner (bench.perf_planner) -----------------------------------------------------------
def _planner_measure(maps: list[str], variants: list[str], seeds: list[int],
                     compile_times: bool) -> dict:
    """``perf_planner.measure``; without compile times (a cold numba compile) for --quick."""
    if compile_times:
        return perf_planner.measure(maps, variants, seeds)
    import json

    out: dict[str, Any] = {"compile": None, "maps": {}}
    for name in maps:
        optimum, t_dijkstra = perf_planner._baseline(name)
        entry = {"optimum_m": optimum, "dijkstra_s": t_dijkstra, "variants": {}}
        for v in variants:
            code = (f"import json; from bench.perf_planner import _child; "
                    f"print(json.dumps(_child({name!r}, {perf_planner.VARIANTS[v]!r}, "
                    f"{seeds!r}, {optimum!r})))")
            _, text = perf_planner._python(code)
            entry["variants"][v] = json.loads(text.strip().splitlines()[-1])
        out["maps"][name] = entry
    return out


def _planner_rows(res: dict) -> list[dict]:
    rows = []
    for name, e in res["maps"].items():
        for v, d in e["variants"].items():
            runs = [{"seed": r["seed"], "time_s": r["wall_s"], "peak_rss_mb": d["peak_rss_mb"],
                     "msteps_per_s": (r["ant_steps"] / (r["walk_s"] * r.get("threads", 1))
                                      / 1e6 if r["walk_s"] else None),
                     "fitness": 1.0 / r["ratio"] if r["ratio"] else None,
                     "converged_iteration": r["converged_iteration"],
                     "x_dijkstra": r["wall_s"] / e["dijkstra_s"]} for r in d["runs"]]
            paper = {}
            if v == "aco-apf" and name in perf_planner.PAPER_TIME_S:
                paper = {"time_s": perf_planner.PAPER_TIME_S[name]}
            rows.append(row(v, v, runs, PLANNER_COLUMNS, paper=paper, group=name,
                            dijkstra_s=e["dijkstra_s"], optimum_m=e["optimum_m"],
                            peak_rss_all_mb=d["peak_rss_all_mb"],
                            curve=_mean_curve([r.get("curve") or [] for r in d["runs"]]),
                            speedup=perf_planner.speedup(e) if v == "aco-apf" else None))
    return rows


def _mean_curve(curves: list[list[float | None]]) -> list[float | None]:
    """Per iteration, the mean best-so-far / optimum over the seeds (None until every seed
    has a path, so the curve never rises)."""
    n = max((len(c) for c in curves), default=0)
    out: list[float | None] = []
    for i in range(n):
        xs = [c[i] if i < len(c) else None for c in curves]
        out.append(sum(xs) / len(xs) if all(x is not None for x in xs) else None)
    return out


def measure(runs: int, quick: bool, progress=None) -> dict[str, Any]:
    missing = peer_available()
    budgets = QUICK_BUDGETS if quick else BUDGETS
    n_peer = 0 if missing else min(runs, PEER_CAP)
    counter = Counter(len(budgets) * (n_peer + 3 * runs) + 1, progress)
    if quick:
        maps, variants = QUICK_PLANNER
    else:
        maps, variants = list(perf_planner.MAPS), list(PLANNER_VARIANTS)
    seeds = list(range(1, min(runs, PLANNER_CAP) + 1))
    planner = _planner_measure(maps, variants, seeds, compile_times=not quick)
    counter.step()
    rows = _peer_rows(runs, quick, counter, missing)
    return {"columns": [c.key for c in COLUMNS], "rows": rows,
            "planner_columns": [c.key for c in PLANNER_COLUMNS],
            "planner_rows": _planner_rows(planner), "planner_seeds": seeds,
            "compile": planner["compile"], "peer": PEER, "peer_missing": missing,
            "verdict": perf_planner.verdict(planner),
            "peer_runs": n_peer, "peer_params": PEER_PARAMS,
            "budgets": {k: list(v) for k, v in budgets.items()}}


def render(res: dict) -> str:
    lines = [f"### Our planner (bench/perf_planner.py), seeds {seeds_text(res['planner_seeds'])}",
             ""]
    c = res["compile"]
    if c:
        lines += [f"numba: cold compile {c['cold_s']:.1f} s, warm cache load "
                  f"{c['warm_s']:.2f} s (tiny plans in fresh interpreters; the runs start "
                  "warm)", ""]
    lines += [markdown(res["planner_rows"], PLANNER_COLUMNS, first="variant", group="map"), "",
              "Variants of bench/perf_planner.py: aco-apf = the defaults (the colony alone, "
              "both cores); 1-thread = the same on one core; merge = merge=\"exact\" "
              "(construct-merge-solve); blind = alpha = beta = 0; blind-merge = both. "
              "fitness = optimum / length; peak MB after the first seed in a fresh "
              "interpreter; Msteps/s per core = ant steps / (walk time x threads); paper = "
              "Table 4's time of the proposed model.", "",
              *[f"{r['group']}: the second core walks {r['speedup']:.2f}x faster "
                "(1-thread walk time / default's, same seeds)"
                for r in res["planner_rows"] if r.get("speedup")],
              res.get("verdict", ""), "",
              f"### {res['peer']} against ours, same maps and budgets", ""]
    if res["peer_missing"]:
        lines += [f"The peer is not installed ({res['peer_missing']}): install it with "
                  f"`pip install '{res['peer']}'` (or `pip install -e '.[bench]'`). "
                  "Only our rows are measured.", ""]
    lines += [markdown(res["rows"], COLUMNS, group="map (ants x iterations)"), "",
              f"The peer runs min(--runs, {PEER_CAP}) seeds per map (n above). us/step = "
              "whole plan's wall time / ant steps (moves and backtracks; the peer's are "
              "neighbour expansions); ratio = the peer's mean us/step / this row's: how many "
              "times faster per ant step. fitness = optimum / found length."]
    return "\n".join(lines)


def plot(res: dict, path: Path) -> None:
    """Left: microseconds per ant step on each map, the peer and ours (log scale). Right: the
    convergence curves of the runs (mean best-so-far / optimum per iteration) of the colony,
    the exact merge and the blind walks on every map."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    groups = list(dict.fromkeys(r["group"] for r in res["rows"]))
    keys = list(dict.fromkeys(r["key"] for r in res["rows"]))
    labels = {r["key"]: r["label"] for r in res["rows"]}
    by = {(r["group"], r["key"]): r for r in res["rows"]}
    fig, (ax, cx) = plt.subplots(1, 2, figsize=(15, 5))
    width = 0.8 / len(keys)
    x = np.arange(len(groups))
    for i, k in enumerate(keys):
        m = [by[(g, k)]["values"]["us_per_step"]["mean"] if (g, k) in by else None
             for g in groups]
        ax.bar(x + (i - (len(keys) - 1) / 2) * width,
               [np.nan if v is None else v for v in m], width, label=labels[k])
    ax.set_xticks(x, groups, fontsize=8)
    ax.set_yscale("log")
    ax.set_ylabel("microseconds per ant step (whole plan)")
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=7)
    ax.set_title("ACO speed per ant step: python-motion-planning and ours")
    styles = {"aco-apf": "-", "merge": "--", "blind": ":"}
    for r in res["planner_rows"]:
        if r["key"] not in CURVES or not r.get("curve"):
            continue
        y = np.array([np.nan if v is None else v for v in r["curve"]], dtype=float)
        cx.plot(np.arange(1, len(y) + 1), y, styles[r["key"]], lw=1.2,
                label=f"{r['group']} {r['key']}")
    cx.set_xscale("log")
    cx.set_xlabel("iteration")
    cx.set_ylabel("best so far / optimum (mean over seeds)")
    cx.grid(alpha=0.3)
    cx.legend(fontsize=6, ncol=2)
    cx.set_title("Convergence of the real runs (colony, exact merge, blind walks)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
