"""Table 4: the colonies on static mazes of three sizes (maze_30, maze_100, maze_500).

    uavtp bench scales [--runs N] [--json FILE] [--plot FILE]

For MMAS, EACO, ACO (the paper's SACO: Dorigo's ant system), APF-ACO and the three readings
of ACO-APF (:mod:`bench.variants`), 80 ants x 400 iterations each: the iteration at which the
final best was first reached, the fitness, the planning time and the peak memory.

* **fitness** = optimum length (Dijkstra on the same lattice) / found length: 1.0 is
  optimal. The paper does not define its fitness (docs/decisions.md P10); its values are
  printed beside ours on that understanding.
* **time** is the wall time of ``plan()`` (numba's kernels already loaded).
* **peak MB** is the peak RSS of a fresh interpreter that ran this one plan (every run is its
  own process, :func:`bench.measure.in_child`): the interpreter with numpy, scipy and numba
  is ~170 MB before any world, so ``plan MB`` also gives the growth during the run.

Runs: seed r for run r. maze_500 takes 30-110 s per run for the baselines, the paper's
ACO-APF and the blind walks, so those cells use n = min(--runs, SLOW_CAP = 5) seeds; the
table gives the n behind every mean. The paper's Optimized APF-ACO and Improved APF-ACO are not
implemented here; their reported numbers are listed under the table.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from bench import measure as bm
from bench.report import Column, Counter, markdown, row
from bench.seeds import map_runs
from bench.variants import ACO_APF, LEGEND, get

NAME = "scales"
TITLE = "Table 4: the colonies on 30x30, 100x100 and 500x500 mazes"
MAPS = {"maze_30": "30x30", "maze_100": "100x100", "maze_500": "500x500"}
QUICK_MAPS = {"maze_30": "30x30"}
ROWS = ("mmas", "eaco", "aco", "apf-aco", *ACO_APF)
QUICK_BUDGET = {"ants": 10, "iterations": 20}
SLOW_CAP = 5
FAST = ("aco-apf", "aco-apf-merge", "aco-apf-blind-merge")  # seconds on maze_500, not minutes
SLOW = {("maze_500", k) for k in ROWS if k not in FAST}

# (iterations, fitness, time s, memory MB) per scale
PAPER_ROWS = {
    "mmas": "MMAS [25]", "eaco": "EACO [26]", "aco": "SACO [27]", "apf-aco": "APF-ACO [28]",
    "optimized": "Optimized APF-ACO [29]", "improved": "Improved APF-ACO [30]",
    "proposed": "Proposed model",
}
PAPER = {
    "30x30": {"mmas": (148.2, 0.891, 6.03, 44.5), "eaco": (137.6, 0.913, 5.63, 46.9),
              "aco": (182.4, 0.875, 7.05, 49.3), "apf-aco": (129.5, 0.925, 5.25, 42.8),
              "optimized": (120.7, 0.946, 5.03, 41.6), "improved": (114.3, 0.958, 4.47, 40.3),
              "proposed": (115, 0.955, 4.85, 39.9)},
    "100x100": {"mmas": (297.8, 0.917, 12.18, 51.0), "eaco": (281.3, 0.931, 11.58, 52.6),
                "aco": (344.9, 0.887, 14.75, 54.9), "apf-aco": (267.5, 0.952, 10.56, 48.3),
                "optimized": (252.1, 0.961, 9.98, 46.8),
                "improved": (232.9, 0.973, 9.34, 46.0),
                "proposed": (235.4, 0.965, 9.40, 45.7)},
    "500x500": {"mmas": (497.6, 0.879, 25.48, 58.7), "eaco": (481.9, 0.908, 24.78, 60.9),
                "aco": (549.8, 0.862, 27.96, 64.8), "apf-aco": (463.4, 0.915, 22.34, 54.7),
                "optimized": (429.1, 0.937, 21.03, 52.8),
                "improved": (405.6, 0.948, 20.09, 50.4),
                "proposed": (410.6, 0.944, 20.38, 49.8)},
}

COLUMNS = (Column("converged_iteration", "iterations", ".1f"),
           Column("fitness", "fitness", ".3f"),
           Column("time_s", "time s", ".2f"),
           Column("peak_rss_mb", "peak MB", ".0f"),
           Column("plan_mb", "plan MB", ".1f", paper=False),
           Column("found", "found", ".2f", paper=False))


def runs_for(map_name: str, key: str, runs: int) -> int:
    """Seeds behind a cell: --runs, or at most SLOW_CAP for the slow maze_500 cells."""
    return min(runs, SLOW_CAP) if (map_name, key) in SLOW else runs


def _paper(scale: str, key: str) -> dict[str, float]:
    p = PAPER[scale]["proposed" if key in ACO_APF else key]
    return dict(zip(("converged_iteration", "fitness", "time_s", "peak_rss_mb"), p, strict=True))


def measure(runs: int, quick: bool, progress=None) -> dict[str, Any]:
    maps = QUICK_MAPS if quick else MAPS
    budget = QUICK_BUDGET if quick else None
    count = Counter(sum(runs_for(m, k, runs) for m in maps for k in ROWS), progress)
    rows, optima = [], {}
    done = iter(map_runs([(bm.in_child, (name, key, seed, budget)) for name in maps
                          for key in ROWS for seed in range(1, runs_for(name, key, runs) + 1)],
                         count.step))
    for name, scale in maps.items():
        optima[name] = bm.optimum(name)
        for key in ROWS:
            out = []
            for _ in range(runs_for(name, key, runs)):
                r = next(done)
                r["plan_mb"] = r["peak_rss_mb"] - r["rss_before_mb"]
                r["found"] = 1.0 if r["found"] else 0.0
                out.append(r)
            rows.append(row(key, get(key).label, out, COLUMNS, paper=_paper(scale, key),
                            group=scale, scenario=name,
                            capped=runs_for(name, key, runs) < runs))
    return {"columns": [c.key for c in COLUMNS], "rows": rows, "optimum_m": optima,
            "budget": budget or {"ants": 80, "iterations": 400}, "slow_cap": SLOW_CAP,
            "paper_only": {scale: {PAPER_ROWS[k]: PAPER[scale][k] for k in ("optimized",
                                                                           "improved")}
                           for scale in (maps[m] for m in maps)}}


def render(res: dict) -> str:
    b = res["budget"]
    lines = [markdown(res["rows"], COLUMNS, group="scale"), ""]
    capped = sorted({r["group"] for r in res["rows"] if r["capped"]})
    if capped:
        lines.append(f"Cells with n < --runs ({', '.join(capped)}): capped at "
                     f"{res['slow_cap']} seeds because a run takes 30-110 s.")
    lines += [
        f"{b['ants']} ants x {b['iterations']} iterations. fitness = optimum length / found "
        "length (1.0 = optimal; optimum by Dijkstra: "
        + ", ".join(f"{k} {v:.1f} m" for k, v in res["optimum_m"].items())
        + "). peak MB = peak RSS of a fresh interpreter running one plan (about 170 MB of "
        "it is Python, numpy, scipy and numba); plan MB = its growth during the plan. found = "
        "share of runs with a path. The paper's 'Proposed model' row is printed beside each "
        "of our ACO-APF readings and the blind walks, its SACO beside our ACO.",
        LEGEND,
        "Not implemented here (the paper's numbers: iterations, fitness, time s, MB): "
        + "; ".join(f"{scale} {name} {v}" for scale, d in res["paper_only"].items()
                    for name, v in d.items()) + "."]
    return "\n".join(lines)


def plot(res: dict, path: Path) -> None:
    """Fitness, time and peak memory per algorithm and scale (bars: mean, whiskers: sd)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    scales = list(dict.fromkeys(r["group"] for r in res["rows"]))
    keys = list(dict.fromkeys(r["key"] for r in res["rows"]))
    by = {(r["group"], r["key"]): r for r in res["rows"]}
    panels = (("fitness", "fitness (optimum / length)", False),
              ("time_s", "time (s)", True), ("peak_rss_mb", "peak RSS (MB)", False))
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.8))
    width = 0.8 / len(keys)
    x = np.arange(len(scales))
    for ax, (col, ylabel, log) in zip(axes, panels, strict=True):
        for i, k in enumerate(keys):
            m = [by[(s, k)]["values"][col]["mean"] for s in scales]
            e = [by[(s, k)]["values"][col]["sd"] for s in scales]
            m = [np.nan if v is None else v for v in m]
            e = [0.0 if v is None else v for v in e]
            ax.bar(x + (i - (len(keys) - 1) / 2) * width, m, width, yerr=e, capsize=2,
                   label=get(k).label)
        ax.set_xticks(x, scales)
        ax.set_ylabel(ylabel)
        if log:
            ax.set_yscale("log")
        ax.grid(alpha=0.3, axis="y")
    # below the panels: inside one it hid the 30 x 30 bars
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=5, fontsize=8, frameon=False)
    fig.suptitle("Table 4 with our measurements (n per cell in the table)")
    fig.tight_layout(rect=(0, 0.11, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)
