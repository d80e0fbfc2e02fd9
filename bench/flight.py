"""The flight cost (planner.flight_cost): where the colony and the field earn their place.

    uavtp bench flight [--runs N] [--json FILE] [--plot FILE]

On plain length an exact lattice search wins and always will. The flight cost adds what it
does not optimise: Eq. (5)'s turn s per inflection, climb and descent energy, and the
exposure of the improved potential (Eqs. 11-13) near obstacles. On every bundled world where
the exact reference (Dijkstra over (node, incoming move) states, ``dijkstra-flight``) fits in
memory, per world over seeds 1..N (80 ants x 400 iterations, default weights):

* the exact optimum of the flight cost, and the plain-lattice A* path scored on the same
  cost (its length is the optimum, its flight cost is not);
* ``aco-apf`` with ``cost = "flight"`` (the field on), ``aco-improved`` with the same options
  (the same colony without the field: the ablation of the field), the colony without its
  local search (``shift = false``: the ablation of planner.segment_shift), the colony that
  repairs only its iteration's best walk, not its four best (``repairs = 1``), and the blind
  walks (alpha = beta = 0, the segment shifts on);
* the same colony with ``merge = "exact"`` (construct-merge-solve on length, kept only when
  it lowers the flight cost).

``x ref`` = the row's flight cost / the exact optimum (1.0 = optimal); ``x A*`` = the row's
flight cost / the A* path's. Targets (issue 17): the colony <= 1.02 x ref on every world and
strictly below the A* path. ``time s`` is plan()'s wall time (kernels loaded).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from bench import measure as bm
from bench.report import Column, Counter, markdown, row
from bench.seeds import map_runs

NAME = "flight"
TITLE = "The flight cost: exact reference, A* scored on it, the colony with and without its field"
WORLDS = ("paper_grid_30", "maze_30", "maze_100", "paper_3d", "ros_5m", "maze_500",
          "fixed_wing_valley", "city_3d")
QUICK_WORLDS = ("paper_grid_30",)
QUICK_BUDGET = {"ants": 10, "iterations": 20}
FLIGHT = {"cost": "flight"}
ROWS = {  # key: (algorithm, label, options)
    "field": ("aco-apf", "ACO-APF colony, cost = flight (field on)", FLIGHT),
    "no-field": ("aco-improved", "the same colony without the field (aco-improved)", FLIGHT),
    "no-shift": ("aco-apf", "the colony without the segment shifts (shift = false)",
                 {**FLIGHT, "shift": False}),
    "one-repair": ("aco-apf", "the colony repairing only its best walk (repairs = 1)",
                   {**FLIGHT, "repairs": 1}),
    "blind": ("aco-apf", "blind walks (alpha = beta = 0)", {**FLIGHT, "alpha": 0.0,
                                                            "beta": 0.0}),
    "merge": ("aco-apf", "ACO-APF + exact merge (CMSA)", {**FLIGHT, "merge": "exact"}),
}
SLOW_CAP = 3  # seeds of the city_3d and maze_500 cells (10-60 s a run)
SLOW = ("maze_500", "city_3d")

COLUMNS = (Column("cost_m", "flight cost m", ".1f", paper=False),
           Column("x_ref", "x ref", ".4f", paper=False),
           Column("x_astar", "x A*", ".4f", paper=False),
           Column("length_m", "length m", ".1f", paper=False),
           Column("turn_m", "turn m", ".1f", paper=False),
           Column("clearance_m", "exposure m", ".1f", paper=False),
           Column("converged_iteration", "best at iteration", ".0f", paper=False),
           Column("time_s", "time s", ".2f", paper=False))


def _run(name: str, algorithm: str, options: dict, seed: int, budget: dict | None,
         ref: float, astar: float) -> dict[str, Any]:
    import time

    from planner import option_names

    bm.warm_algorithm(name, algorithm, options)  # once a process (a seed job's worker)
    scn = bm.load(name)
    names = option_names(algorithm)
    opts = {**{k: v for k, v in (budget or {}).items() if k in names}, **options}
    t0 = time.perf_counter()
    r = plan_unmargined(scn, algorithm, seed=seed, **opts)
    wall = time.perf_counter() - t0
    c = r.cost
    total = c.get("total_m") if r.found else None
    return {"seed": seed, "found": r.found, "cost_m": total,
            "x_ref": total / ref if total and ref else None,
            "x_astar": total / astar if total and astar else None,
            "length_m": c.get("length_m"), "turn_m": c.get("turn_m"),
            "clearance_m": c.get("clearance_m"),
            "converged_iteration": r.converged_iteration or None, "time_s": wall}


def plan_unmargined(scn, algorithm: str, **opts):
    """plan_scenario on the scenario's own d_min, without the flown-mission margin: every
    row and both references search the same lattice (the margin binds on the cities)."""
    from planner import plan_scenario

    return plan_scenario(scn, algorithm, margin=False, **opts)


def references(name: str) -> dict[str, Any]:
    """The exact flight optimum and the A* path scored on the flight cost (metres)."""
    import time

    from planner.aco_variants import ACOAPF
    from planner.flight_cost import score
    from planner.lattice import Lattice

    scn = bm.load(name)
    t0 = time.perf_counter()
    ref = plan_unmargined(scn, "dijkstra-flight")
    t_ref = time.perf_counter() - t0
    astar = plan_unmargined(scn, "astar")
    p = ACOAPF(cost="flight")
    lat = Lattice(scn.world, scn.constraints)
    a_cost = score(lat, scn.start_node, scn.goal_node, astar.grid_path, p.cost_weights(),
                   p.field())
    return {"ref_m": ref.cost.get("total_m") if ref.found else None, "ref_s": t_ref,
            "ref_message": ref.message, "astar_m": a_cost, "astar_length_m": astar.length_m,
            "ref_cost": ref.cost, "astar_turns": astar.turns}


def measure(runs: int, quick: bool, progress=None, worlds: Sequence[str] | None = None,
            slow: Sequence[str] = SLOW) -> dict[str, Any]:
    """Every row on ``worlds`` (bundled names or scenario paths; default: the bundled
    worlds), seeds 1..runs, at most :data:`SLOW_CAP` on the ``slow`` ones."""
    worlds = tuple(worlds or (QUICK_WORLDS if quick else WORLDS))
    budget = QUICK_BUDGET if quick else None
    n_of = {w: min(runs, SLOW_CAP) if w in slow else runs for w in worlds}
    count = Counter(sum(n_of[w] * len(ROWS) + 1 for w in worlds), progress)
    rows, refs = [], {}
    for name in worlds:
        group = Path(name).stem  # a path's file name, or the bundled name itself
        ref = refs[group] = references(name)
        count.step()
        r_m, a_m = ref["ref_m"], ref["astar_m"]
        rows.append(row("reference", "exact reference (dijkstra-flight)",
                        [{"seed": 0, "cost_m": r_m, "x_ref": 1.0,
                          "x_astar": r_m / a_m if r_m else None, "time_s": ref["ref_s"],
                          **{k: ref["ref_cost"].get(k) for k in ("length_m", "turn_m",
                                                                 "clearance_m")}}],
                        COLUMNS, group=group))
        rows.append(row("astar", "A* (plain lattice) scored on the flight cost",
                        [{"seed": 0, "cost_m": a_m, "x_ref": a_m / r_m if r_m else None,
                          "x_astar": 1.0, "length_m": ref["astar_length_m"]}],
                        COLUMNS, group=group))
        done = iter(map_runs([(_run, (name, alg, opts, seed, budget, r_m, a_m))
                              for alg, _, opts in ROWS.values()
                              for seed in range(1, n_of[name] + 1)], count.step))
        for key, (_, label, _) in ROWS.items():
            out = [next(done) for _ in range(n_of[name])]
            rows.append(row(key, label, out, COLUMNS, group=group))
    return {"columns": [c.key for c in COLUMNS], "rows": rows, "references": refs,
            "budget": budget or {"ants": 80, "iterations": 400}, "slow_cap": SLOW_CAP,
            "slow": [Path(w).stem for w in worlds if w in slow], "weights": _weights()}


def _weights() -> dict[str, float]:
    from planner.costs import CostWeights

    w = CostWeights("flight")
    return {"w_turn": w.w_turn, "w_climb": w.w_climb, "w_descent": w.w_descent,
            "w_clear": w.w_clear}


def verdict(res: dict) -> list[str]:
    """Per world: the default colony against the targets, and what the field did."""
    out = []
    by = {(r["group"], r["key"]): r for r in res["rows"]}
    for g in dict.fromkeys(r["group"] for r in res["rows"]):
        f, nf, ns, n1 = (by.get((g, k)) for k in ("field", "no-field", "no-shift",
                                                  "one-repair"))
        if not f or f["values"]["x_ref"]["mean"] is None:
            continue
        xr, xa = f["values"]["x_ref"]["mean"], f["values"]["x_astar"]["mean"]
        worst_a = max((r["x_astar"] for r in f["runs"] if r["x_astar"]), default=None)
        line = (f"{g}: colony {xr:.4f} x ref (target 1.02: {'met' if xr <= 1.02 else 'MISSED'})"
                f", {xa:.4f} x A* (worst seed {worst_a:.4f}; target < 1: "
                f"{'met' if worst_a is not None and worst_a < 1 else 'MISSED'})")
        for label, other in (("the field", nf), ("the shifts", ns),
                             ("the repairs of the 2nd-4th best walks", n1)):
            if other and other["values"]["x_ref"]["mean"] is not None:
                line += f"; without {label} {other['values']['x_ref']['mean']:.4f} x ref"
        out.append(line)
    return out


def render(res: dict) -> str:
    w = res["weights"]
    b = res["budget"]
    lines = [markdown(res["rows"], COLUMNS, group="world", paper=False), "",
             f"{b['ants']} ants x {b['iterations']} iterations; weights w_turn {w['w_turn']:g}, "
             f"w_climb {w['w_climb']:g}, w_descent {w['w_descent']:g}, w_clear "
             f"{w['w_clear']:g} (planner/flight_cost.py; costs in metres)." + _slow(res),
             *verdict(res)]
    for name, ref in res["references"].items():
        if ref["ref_m"] is None:
            lines.append(f"{name}: no exact reference ({ref['ref_message']})")
    return "\n".join(lines)


def _slow(res: dict) -> str:
    slow = res.get("slow", list(SLOW))  # results saved before the key
    if not slow:
        return ""
    return f" {' and '.join(slow)}: n = min(--runs, {res['slow_cap']})."


def plot(res: dict, path: Path) -> None:
    """Flight cost / exact optimum per world and row (bars: mean, whiskers: sd)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    groups = list(dict.fromkeys(r["group"] for r in res["rows"]))
    keys = list(dict.fromkeys(r["key"] for r in res["rows"]))
    labels = {r["key"]: r["label"] for r in res["rows"]}
    by = {(r["group"], r["key"]): r for r in res["rows"]}
    fig, ax = plt.subplots(figsize=(12, 4.8))
    width = 0.8 / len(keys)
    x = np.arange(len(groups))
    for i, k in enumerate(keys):
        m = [by[(g, k)]["values"]["x_ref"]["mean"] if (g, k) in by else None for g in groups]
        e = [by[(g, k)]["values"]["x_ref"]["sd"] if (g, k) in by else None for g in groups]
        ax.bar(x + (i - (len(keys) - 1) / 2) * width, [np.nan if v is None else v for v in m],
               width, yerr=[0.0 if v is None else v for v in e], capsize=2, label=labels[k])
    ax.axhline(1.02, color="k", lw=0.8, ls="--")
    ax.set_xticks(x, groups, fontsize=8)
    ax.set_ylabel("flight cost / exact optimum")
    ax.set_ylim(0.95, None)
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=7)
    ax.set_title("The flight cost (dashed: the 1.02 target)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
