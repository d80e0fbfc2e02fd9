"""Table 3 and Fig. 7: ACO, MMAS and ACO-APF on the benchmark functions F1-F3 (Table 2).

    uavtp bench functions [--runs N] [--json FILE] [--plot FILE]

The path planner works on a lattice and does not apply to continuous functions, so the three
colonies are their continuous counterparts:

* **ACO** is ACO_R (Socha and Dorigo 2008, "Ant colony optimization for continuous domains"):
  an archive of k = 50 solutions sorted by value; rank l has weight
  w_l = exp(-(l - 1)^2 / (2 q^2 k^2)); each ant picks a guide l with probability w_l / sum w
  and draws every coordinate from N(s_l, sigma), sigma = xi sum_e |s_e - s_l| / (k - 1),
  xi = 0.85; the archive keeps the best k of old and new. Socha and Dorigo used q = 1e-4 with
  2 ants per iteration; with the paper's 80 ants per iteration q = 1e-4 sends every ant to
  the one best solution and the archive collapses at once (measured: F1 stalls at 10-270), so
  q = 0.1 spreads the guides over the top ranks.
* **MMAS** is ACO_R in the manner of Stuetzle and Hoos' MAX-MIN ant system: only the best
  solution deposits (the best rank carries tau_max, every other rank the lower bound
  tau_min = tau_ratio tau_max, tau_ratio = 1 / (2 k), so no rank's chance falls to zero), and
  the trails are re-initialised on stagnation: after ``restart`` = 50 iterations without a
  better best, every archive member but the best is drawn afresh in the box.
* **ACO-APF** carries the paper's improvements that have a continuous meaning into ACO_R:
  Eq. (4)'s bounds on the rank weights (as MMAS, without restarts); Eq. (7)'s adaptive
  evaporation schedule for xi: xi' = r exp(-(N_c - mu)^2 / (2 sigma^2)), mu = N_max / 2,
  sigma = N_max / 4, r = 0.85, clipped to [0.05, 0.9] (``planner.aco.adaptive_rho``); and a
  potential-like pull toward the archive best, the attraction of Eq. (8): every new point x
  moves to x + delta k_att (x_best - x), k_att = 0.5, weighted by Eq. (17)'s regulation factor
  delta = (N_max - N_c) / N_max, floored at 0.1 (``planner.aco.regulation_factor``), so the
  pull is strongest early and fades. The heuristic, the field's repulsion and the escape
  force have no counterpart without obstacles. Socha and Dorigo call xi the counterpart of
  the evaporation rate (the higher, the slower the convergence), so Eq. (7) sets xi: it starts
  and ends at 0.115 and peaks at 0.85 mid-run. Measured, that early small xi collapses the
  archive within the first iterations, so the table also shows **ACO-APF without Eq. 7**
  (bounds and pull only, xi = 0.85 throughout), which the paper does not have.

All three get Table 1's budget: 80 ants x 400 iterations (32,000 evaluations after the
archive's k initial points); points are clipped to the box. Run r uses
``numpy.random.default_rng(seed r)``, and each algorithm the same seeds.

Functions (Table 2, with the constants checked against their known optima in the tests):
F1 sphere, D = 30 on [-100, 100], minimum 0 at 0; F2 Schwefel 2.26, D = 30 on [-500, 500],
minimum -418.9829 D at x_i = 420.9687; F3 Kowalik, D = 4 on [-5, 5], minimum 3.0748599e-4
at about (0.19283, 0.19084, 0.12312, 0.13577).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bench.report import Column, Counter, markdown, row
from bench.seeds import map_runs

NAME = "functions"
TITLE = "Table 3 / Fig. 7: benchmark functions F1-F3"

KOWALIK_A = np.array([0.1957, 0.1947, 0.1735, 0.1600, 0.0844, 0.0627, 0.0456, 0.0342,
                      0.0323, 0.0235, 0.0246])
KOWALIK_B = 1.0 / np.array([0.25, 0.5, 1, 2, 4, 6, 8, 10, 12, 14, 16])


def sphere(x: np.ndarray) -> np.ndarray:
    """F1: sum x_i^2 over the last axis."""
    x = np.asarray(x, dtype=float)
    return np.sum(x * x, axis=-1)


def schwefel_226(x: np.ndarray) -> np.ndarray:
    """F2 (Schwefel 2.26): sum -x_i sin(sqrt|x_i|) over the last axis."""
    x = np.asarray(x, dtype=float)
    return np.sum(-x * np.sin(np.sqrt(np.abs(x))), axis=-1)


def kowalik(x: np.ndarray) -> np.ndarray:
    """F3 (Kowalik): sum_i [a_i - x1 (b_i^2 + b_i x2) / (b_i^2 + b_i x3 + x4)]^2."""
    x = np.asarray(x, dtype=float)
    x1, x2, x3, x4 = (x[..., j, None] for j in range(4))
    b = KOWALIK_B
    model = x1 * (b * b + b * x2) / (b * b + b * x3 + x4)
    return np.sum((KOWALIK_A - model) ** 2, axis=-1)


@dataclass(frozen=True)
class Function:
    key: str
    label: str
    f: Callable[[np.ndarray], np.ndarray]
    dim: int
    lo: float
    hi: float
    minimum: float
    minimiser: tuple[float, ...]


FUNCTIONS = {fn.key: fn for fn in (
    Function("F1", "F1 sphere (D 30)", sphere, 30, -100.0, 100.0, 0.0, (0.0,) * 30),
    Function("F2", "F2 Schwefel 2.26 (D 30)", schwefel_226, 30, -500.0, 500.0,
             -418.9829 * 30, (420.9687,) * 30),
    Function("F3", "F3 Kowalik (D 4)", kowalik, 4, -5.0, 5.0, 3.0748599e-4,
             (0.19283, 0.19084, 0.12312, 0.13577)),
)}

ALGORITHMS = {"aco": "ACO (ACO_R)", "mmas": "MMAS (MAX-MIN ACO_R)",
              "aco-apf": "ACO-APF (ACO_R + Eqs. 4, 7, 8, 17)",
              "aco-apf-no7": "ACO-APF without Eq. 7 (Eqs. 4, 8, 17)"}

SHORT = {"aco": "ACO", "mmas": "MMAS", "aco-apf": "ACO-APF", "aco-apf-no7": "no Eq. 7"}

# Table 3: (mean, standard deviation)
PAPER = {
    ("F1", "aco"): (4.89e-105, 2.70e-104), ("F1", "mmas"): (2.23e-42, 1.37e-41),
    ("F1", "aco-apf"): (0.0, 0.0),
    ("F2", "aco"): (-7856.27, 3.66e3), ("F2", "mmas"): (-5279.58, 4.83e2),
    ("F2", "aco-apf"): (-12569.48, 9.83e-3),
    ("F3", "aco"): (5.27e-4, 1.96e-4), ("F3", "mmas"): (4.99e-2, 3.85e-2),
    ("F3", "aco-apf"): (3.21e-4, 1.07e-19),
}  # the paper has no row without Eq. 7

COLUMNS = (Column("best", "best value", ".4g"), Column("gap", "best - minimum", ".4g"),
           Column("time_s", "time s", ".3f", paper=False))


@dataclass(frozen=True)
class ColonyParams:
    ants: int = 80
    iterations: int = 400
    archive: int = 50
    q: float = 0.1
    xi: float = 0.85
    xi_min: float = 0.05
    xi_max: float = 0.9
    restart: int = 50
    k_att: float = 0.5
    delta_min: float = 0.1


def rank_weights(k: int, q: float) -> np.ndarray:
    """ACO_R's weights of ranks 1..k: exp(-(l - 1)^2 / (2 q^2 k^2)) (unnormalised)."""
    l = np.arange(k, dtype=float)
    return np.exp(-(l * l) / (2.0 * (q * k) ** 2))


def bounded_weights(w: np.ndarray, ratio: float) -> np.ndarray:
    """Eq. (4) on the rank weights: w / w_1 clipped to [ratio, 1] (tau_max = 1)."""
    return np.clip(w / w[0], ratio, 1.0)


def colony(fn: Function, kind: str, seed: int, p: ColonyParams = ColonyParams()
           ) -> tuple[float, list[float]]:
    """One run of ``kind`` (aco, mmas, aco-apf) on ``fn``: the best value and its history."""
    from planner.aco import adaptive_rho, regulation_factor

    rng = np.random.default_rng(seed)
    k, d = p.archive, fn.dim
    arch = rng.uniform(fn.lo, fn.hi, (k, d))
    val = fn.f(arch)
    order = np.argsort(val, kind="stable")
    arch, val = arch[order], val[order]
    ratio = 1.0 / (2 * k)
    w = rank_weights(k, p.q)
    if kind == "mmas":  # only the best deposits; the others keep tau_min
        w = np.full(k, ratio)
        w[0] = 1.0
    elif kind.startswith("aco-apf"):
        w = bounded_weights(w, ratio)
    prob = w / w.sum()
    history, stale = [], 0
    for it in range(p.iterations):
        xi = p.xi
        if kind == "aco-apf":  # Eq. 7 on xi, ACO_R's evaporation rate
            xi = adaptive_rho(it, p.iterations, p.xi, p.xi_min, p.xi_max)
        guide = rng.choice(k, size=p.ants, p=prob)
        # sigma_l = xi * mean distance of the archive to s_l, per coordinate
        spread = np.abs(arch[None, :, :] - arch[:, None, :]).sum(axis=1) / (k - 1)
        mean = arch[guide]
        if kind.startswith("aco-apf"):  # the pull moves the kernel's centre, not its width
            delta = regulation_factor(it, p.iterations, p.delta_min)
            mean = mean + delta * p.k_att * (arch[0] - mean)
        x = mean + xi * spread[guide] * rng.standard_normal((p.ants, d))
        np.clip(x, fn.lo, fn.hi, out=x)
        fx = fn.f(x)
        best_before = val[0]
        allx, allv = np.vstack([arch, x]), np.concatenate([val, fx])
        keep = np.argsort(allv, kind="stable")[:k]
        arch, val = allx[keep], allv[keep]
        stale = 0 if val[0] < best_before else stale + 1
        if kind == "mmas" and stale >= p.restart:
            arch[1:] = rng.uniform(fn.lo, fn.hi, (k - 1, d))
            val[1:] = fn.f(arch[1:])
            order = np.argsort(val, kind="stable")
            arch, val, stale = arch[order], val[order], 0
        history.append(float(val[0]))
    return float(val[0]), history


def _params(quick: bool) -> ColonyParams:
    return ColonyParams(ants=20, iterations=40) if quick else ColonyParams()


def one_run(key: str, kind: str, seed: int, p: ColonyParams) -> dict[str, Any]:
    """One colony on function ``key``: a seed job (:func:`bench.seeds.map_runs`)."""
    import time

    fn = FUNCTIONS[key]
    t0 = time.perf_counter()
    best, _ = colony(fn, kind, seed, p)
    return {"seed": seed, "best": best, "gap": best - fn.minimum,
            "time_s": time.perf_counter() - t0}


def measure(runs: int, quick: bool, progress=None) -> dict[str, Any]:
    p = _params(quick)
    seeds = list(range(1, runs + 1))
    count = Counter(len(FUNCTIONS) * len(ALGORITHMS) * runs, progress)
    done = iter(map_runs([(one_run, (fn, kind, s, p)) for fn in FUNCTIONS
                          for kind in ALGORITHMS for s in seeds], count.step))
    rows = []
    for fn in FUNCTIONS.values():
        for kind, label in ALGORITHMS.items():
            runs_out = [next(done) for _ in seeds]
            mean, sd = PAPER.get((fn.key, kind), (None, None))
            r = row(kind, label, runs_out, COLUMNS, group=fn.label,
                    paper={"best": mean, "gap": None if mean is None else mean - fn.minimum})
            if sd is not None:
                r["values"]["best"]["paper_sd"] = sd
            rows.append(r)
    return {"columns": [c.key for c in COLUMNS], "rows": rows,
            "budget": {"ants": p.ants, "iterations": p.iterations, "archive": p.archive,
                       "q": p.q, "xi": p.xi},
            "minima": {fn.key: fn.minimum for fn in FUNCTIONS.values()}}


def render(res: dict) -> str:
    b = res["budget"]
    return "\n".join([
        markdown(res["rows"], COLUMNS, group="function"),
        "",
        f"{b['ants']} ants x {b['iterations']} iterations, archive k = {b['archive']}, "
        f"q = {b['q']:g}, xi = {b['xi']:g}; continuous counterparts of the colonies "
        "(bench/functions.py). 'paper' is Table 3's mean ± sd; minima: "
        + ", ".join(f"{k} {v:.8g}" for k, v in res["minima"].items()) + ".",
    ])


def plot(res: dict, path: Path) -> None:
    """Fig. 7: box plots of the best value per run, one panel per function."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups: dict[str, list[dict]] = {}
    for r in res["rows"]:
        groups.setdefault(r["group"], []).append(r)
    fig, axes = plt.subplots(1, len(groups), figsize=(5 * len(groups), 4.5))
    for ax, (label, rows) in zip(np.atleast_1d(axes), groups.items(), strict=True):
        data = [[x["best"] for x in r["runs"]] for r in rows]
        positive = all(v > 0 for d in data for v in d) or label.startswith("F1")
        if positive:
            data = [[max(v, 1e-300) for v in d] for d in data]
            ax.set_yscale("log")
        ax.boxplot(data, tick_labels=[SHORT[r["key"]] for r in rows])
        fmin = res["minima"][label.split()[0]]
        if fmin > 0 or not positive:
            ax.axhline(fmin, color="tab:green", linestyle="--", linewidth=1, label="minimum")
            ax.legend(fontsize=8)
        ax.set_title(label)
        ax.set_ylabel("best value")
        ax.grid(alpha=0.3)
    fig.suptitle(f"best value of {rows[0]['n']} runs (fixed seeds)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
