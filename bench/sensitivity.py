"""Table 1: sensitivity of ACO-APF to population, iterations, rho, alpha and beta on paper_3d.

    uavtp bench sensitivity [--runs N] [--json FILE] [--plot FILE]

One parameter at a time takes Table 1's five values while the others keep the chosen ones
(80 ants, 400 iterations, rho 0.5, alpha 1.5, beta 2.0), for ACO-APF as published and ACO-APF
with our additions (:mod:`bench.variants`). alpha and beta keep Eq. (1)'s meaning (alpha on
the pheromone, beta on the heuristic; Table 1 swaps the names, docs/decisions.md P6). Per
setting, over seeds 1..N: the iteration at which the final best was first reached, the
standard deviation of the fitness (Table 1's "stability"), the mean fitness, the mean best
length and the time. Fitness is the optimum length (Dijkstra) / the found length, 1.0 =
optimal; the paper's "average fitness value" (-1535 .. -1922) is undefined and is printed
beside ours only for reference.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from bench import measure as bm
from bench.report import Column, Counter, markdown, row
from bench.seeds import map_runs
from bench.variants import LEGEND, get

NAME = "sensitivity"
TITLE = "Table 1: parameter sensitivity of ACO-APF on paper_3d"
SCENARIO = "paper_3d"
VARIANT_KEYS = ("aco-apf-paper", "aco-apf")
BASE = {"ants": 80, "iterations": 400, "rho": 0.5, "alpha": 1.5, "beta": 2.0}
QUICK_BASE = {"ants": 8, "iterations": 20, "rho": 0.5, "alpha": 1.5, "beta": 2.0}

# parameter -> label, [(value, (iterations, sd, average fitness))] as in Table 1
PAPER: dict[str, tuple[str, list[tuple[float, tuple[float, float, float]]]]] = {
    "ants": ("population M", [(20, (95, 0.031, -1535.45)), (40, (82, 0.043, -1611.34)),
                              (60, (90, 0.029, -1698.25)), (80, (75, 0.025, -1782.11)),
                              (100, (85, 0.017, -1856.43))]),
    "iterations": ("iterations T", [(100, (80, 0.027, -1621.67)), (200, (72, 0.033, -1655.21)),
                                    (300, (88, 0.015, -1723.14)), (400, (73, 0.041, -1825.43)),
                                    (500, (89, 0.019, -1922.54))]),
    "rho": ("rho", [(0.1, (86, 0.020, -1515.90)), (0.3, (77, 0.018, -1625.37)),
                    (0.5, (88, 0.014, -1725.64)), (0.7, (79, 0.032, -1801.89)),
                    (0.9, (68, 0.041, -1921.23))]),
    "alpha": ("alpha (on tau)", [(0.5, (84, 0.016, -1525.45)), (1.0, (78, 0.027, -1621.89)),
                                 (1.5, (91, 0.029, -1732.43)), (2.0, (87, 0.032, -1805.32)),
                                 (2.5, (81, 0.02, -1913.64))]),
    "beta": ("beta (on eta)", [(1.0, (90, 0.017, -1535.54)), (1.5, (79, 0.021, -1625.67)),
                               (2.0, (75, 0.036, -1727.55)), (2.5, (68, 0.03, -1825.42)),
                               (3.0, (82, 0.022, -1915.31))]),
}
# --quick divides the population and iteration values by these
QUICK_DIV = {"ants": 10, "iterations": 20}

COLUMNS = (Column("converged_iteration", "conv. iteration", ".1f"),
           Column("stability", "sd of fitness", ".3f"),
           Column("fitness", "mean fitness", ".3f"),
           Column("length_m", "best length m", ".1f", paper=False),
           Column("time_s", "time s", ".2f", paper=False))


def settings(quick: bool) -> list[tuple[str, float, dict[str, Any], tuple]]:
    """(parameter, value, options, the paper's numbers) for every row of Table 1."""
    base = QUICK_BASE if quick else BASE
    out = []
    for param, (_, values) in PAPER.items():
        for value, paper in values:
            v = value
            if quick and param in QUICK_DIV:
                v = max(1, int(value) // QUICK_DIV[param])
            out.append((param, v, {**base, param: v}, paper))
    return out


def measure(runs: int, quick: bool, progress=None) -> dict[str, Any]:
    seeds = list(range(1, runs + 1))
    todo = settings(quick)
    count = Counter(len(todo) * len(VARIANT_KEYS) * runs, progress)
    opt = bm.optimum(SCENARIO)
    done = iter(map_runs([(bm.warm_run, (SCENARIO, key, s, opts)) for key in VARIANT_KEYS
                          for _, _, opts, _ in todo for s in seeds], count.step))
    rows = []
    for key in VARIANT_KEYS:
        for param, value, opts, paper in todo:
            runs_out = [next(done) for _ in seeds]
            p_conv, p_sd, p_fit = paper
            r = row(f"{param}={value}", f"{value:g}", runs_out, COLUMNS,
                    group=PAPER[param][0], variant=key, parameter=param, value=value,
                    options=opts,
                    paper={"converged_iteration": p_conv, "stability": p_sd,
                           "fitness": p_fit})
            fit = r["values"]["fitness"]
            sd_fit = fit["sd"] if fit["mean"] is not None else None
            r["values"]["stability"] = {"mean": sd_fit, "sd": None, "paper": p_sd}
            r["found"] = sum(x["found"] for x in runs_out)
            rows.append(r)
    return {"columns": [c.key for c in COLUMNS], "rows": rows, "scenario": SCENARIO,
            "optimum_m": opt, "base": QUICK_BASE if quick else BASE,
            "variants": {k: {"label": get(k).label, "options": get(k).json_options()}
                         for k in VARIANT_KEYS}}


def render(res: dict) -> str:
    parts = []
    for key in VARIANT_KEYS:
        rows = [r for r in res["rows"] if r["variant"] == key]
        parts += [f"### {get(key).label}", "",
                  markdown(rows, COLUMNS, first="value", group="parameter"), ""]
        missing = [r for r in rows if r["found"] < r["n"]]
        for r in missing:
            parts.append(f"{r['group']} {r['label']}: a path in {r['found']} of {r['n']} runs")
    b = res["base"]
    parts += [f"{res['scenario']}, optimum {res['optimum_m']:.2f} m (Dijkstra); others fixed at "
              + ", ".join(f"{k} {v:g}" for k, v in b.items())
              + ". fitness = optimum / found length (1.0 = optimal); sd of fitness over the n "
              "runs is Table 1's stability; the paper's 'average fitness' is an undefined "
              "negative number, printed only for reference. alpha weights tau and beta eta "
              "(Eq. 1; Table 1 swaps the names).",
              LEGEND]
    return "\n".join(parts)


def plot(res: dict, path: Path) -> None:
    """Mean fitness (± sd) against each parameter's value, one panel per parameter."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    params = list(PAPER)
    fig, axes = plt.subplots(1, len(params), figsize=(4 * len(params), 3.8), sharey=True)
    for ax, param in zip(axes, params, strict=True):
        for key in VARIANT_KEYS:
            rows = [r for r in res["rows"] if r["variant"] == key and r["parameter"] == param]
            x = [r["value"] for r in rows]
            y = [r["values"]["fitness"]["mean"] for r in rows]
            e = [r["values"]["fitness"]["sd"] for r in rows]
            y = [float("nan") if v is None else v for v in y]
            e = [0.0 if v is None else v for v in e]
            ax.errorbar(x, y, yerr=e, marker="o", capsize=3, label=get(key).label)
        ax.set_title(PAPER[param][0])
        ax.set_xlabel("value")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("fitness (optimum / length)")
    axes[0].legend(fontsize=8)
    fig.suptitle(f"{res['scenario']}: mean fitness of {res['rows'][0]['n']} runs")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
