"""The campaign summed up: pass rate per scenario and algorithm, the worst clearance flown,
the slowest cell, what is missing; as JSON, as printed lines and as a figure."""

from __future__ import annotations

import statistics
from pathlib import Path
from typing import Any

from uavtp.campaign.grid import Cell

CLEARANCE = ("replay_min_clearance_m", "fly_min_clearance_m")  # the replay's is the record's


def summarize(cells: list[Cell], rows: dict[int, dict[str, Any]], *, ran: int = 0,
              wall_s: float = 0.0, engine: str = "") -> dict[str, Any]:
    """The summary of the rows stored so far (``rows`` by cell index); ``ran`` cells were
    run in ``wall_s`` seconds by this invocation on ``engine``."""
    done = [rows[c.index] for c in cells if c.index in rows]
    pairs: dict[tuple[str, str], dict[str, Any]] = {}
    for c in cells:
        p = pairs.setdefault((c.scenario_name, c.algorithm), {
            "scenario": c.scenario_name, "algorithm": c.algorithm, "cells": 0, "done": 0,
            "passed": 0})
        p["cells"] += 1
        if c.index in rows:
            p["done"] += 1
            p["passed"] += rows[c.index]["status"] == "passed"
    for p in pairs.values():
        p["pass_rate"] = round(p["passed"] / p["done"], 4) if p["done"] else None
    worst = None
    for r in done:
        v = next((r[k] for k in CLEARANCE if r.get(k) is not None), None)
        if v is not None and (worst is None or v < worst["min_clearance_m"]):
            worst = {"cell": r["cell"], "min_clearance_m": v}
    timed = [r for r in done if r.get("cell_time_s") is not None]
    slowest = max(timed, key=lambda r: r["cell_time_s"], default=None)
    status = [r["status"] for r in done]
    return {
        "cells": len(cells), "done": len(done), "missing": len(cells) - len(done),
        "passed": status.count("passed"), "failed": len(done) - status.count("passed"),
        "lost": status.count("lost"), "errors": status.count("error"),
        "pass_rate": [pairs[k] for k in pairs],
        "worst_clearance": worst,
        "slowest_cell": None if slowest is None else
        {"cell": slowest["cell"], "cell_time_s": slowest["cell_time_s"]},
        "median_cell_s": round(statistics.median(r["cell_time_s"] for r in timed), 6)
        if timed else None,
        "this_run": {"engine": engine, "cells_run": ran, "wall_s": round(wall_s, 3),
                     "cells_per_minute": round(60 * ran / wall_s, 3) if wall_s > 0 and ran
                     else None},
    }


def text(name: str, s: dict[str, Any], folder: str | Path) -> str:
    """The printed summary."""
    run = s["this_run"]
    lines = [f"campaign {name}: {s['done']} of {s['cells']} cells stored in {folder} "
             f"({s['passed']} passed, {s['failed']} failed"
             + (f", of which {s['lost']} lost" if s["lost"] else "")
             + (f", {s['errors']} errors" if s["errors"] else "") + ")"]
    if run["cells_run"]:
        lines.append(f"  this run: {run['cells_run']} cells in {run['wall_s']:.1f} s on "
                     f"{run['engine']} ({run['cells_per_minute']:.1f} cells/min)")
    else:
        lines.append("  this run: nothing to run, every cell was stored before")
    width = max((len(p["scenario"]) for p in s["pass_rate"]), default=8)
    lines.append(f"  {'scenario':<{width}}  {'algorithm':<12} passed")
    for p in s["pass_rate"]:
        rate = "-" if p["pass_rate"] is None else f"{100 * p['pass_rate']:.0f} %"
        lines.append(f"  {p['scenario']:<{width}}  {p['algorithm']:<12} {p['passed']}/"
                     f"{p['done']} ({rate})" + (f", {p['cells'] - p['done']} missing"
                                                if p["done"] < p["cells"] else ""))
    if s["worst_clearance"]:
        w = s["worst_clearance"]
        lines.append(f"  worst clearance flown: {w['min_clearance_m']:.2f} m ({w['cell']})")
    if s["slowest_cell"]:
        w = s["slowest_cell"]
        lines.append(f"  slowest cell: {w['cell_time_s']:.1f} s ({w['cell']}); median "
                     f"{s['median_cell_s']:.1f} s")
    if s["missing"]:
        lines.append(f"  {s['missing']} cells missing: run the same command again to run them")
    return "\n".join(lines)


def figure(cells: list[Cell], rows: dict[int, dict[str, Any]], s: dict[str, Any],
           target: str | Path, title: str) -> None:
    """Pass rate per scenario and algorithm (left); per wind, the smallest clearance each
    cell flew, by algorithm (right)."""
    from planner.files import write_figure
    from planner.plot import _pyplot

    plt = _pyplot()
    fig, (a, b) = plt.subplots(1, 2, figsize=(13, 5))
    labels = [f"{Path(p['scenario']).stem}\n{p['algorithm']}" for p in s["pass_rate"]]
    rates = [100 * (p["pass_rate"] or 0) for p in s["pass_rate"]]
    a.bar(range(len(rates)), rates, color="tab:green")
    a.set_xticks(range(len(rates)), labels, fontsize=7, rotation=45, ha="right")
    a.set_ylabel("cells passed (%)")
    a.set_ylim(0, 105)
    a.set_title("pass rate per scenario and algorithm")
    winds = list(dict.fromkeys(c.wind for c in cells))
    algorithms = list(dict.fromkeys(c.algorithm for c in cells))
    for k, alg in enumerate(algorithms):
        xs, ys = [], []
        for c in cells:
            r = rows.get(c.index)
            v = None if r is None else next((r[x] for x in CLEARANCE if r.get(x) is not None),
                                            None)
            if c.algorithm == alg and v is not None:
                xs.append(winds.index(c.wind) + (k - (len(algorithms) - 1) / 2) * 0.12)
                ys.append(v)
        b.scatter(xs, ys, s=14, label=alg, alpha=0.7)
    b.set_xticks(range(len(winds)), [f"wind {w}" for w in winds])
    b.set_ylabel("smallest clearance flown (m)")
    b.set_title("clearance per wind")
    if algorithms:
        b.legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    write_figure(fig, target, dpi=110)
    plt.close(fig)
