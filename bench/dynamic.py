"""Moving obstacles and re-planning in flight (issue 18).

    uavtp bench dynamic [--runs N] [--json FILE] [--plot FILE]

Per bundled scenario with moving obstacles and per re-planner (aco-apf, astar, jps, rrt, and
none: the static plan flown as it is): the success rate (the goal reached with no violation:
no collision, d_min kept from the moving obstacles and the static world), the runs that hit
a moving obstacle, the smallest clearance to the moving obstacles, the length flown, the
number of re-plans and the re-planning time (the planner's wall time, median and max over
every re-plan of the row).

* ``crossing_3d``: the simulated F450 (``sim.flight.fly``, JSBSim, ``--link none``) with the
  companion re-planner of :mod:`sim.companion`.
* ``ros_5m_moving``: the paper's room (Fig. 11) driven as the ground robot it is, with the
  same companion (:mod:`bench.robot_drive`): PX4's multicopter cannot fly a 0.2 m room.

Run r (1..N) plans the static route with the scenario's planner at seed r (the companions
plan at it too) and flies it at (1 - 0.1 (r - 1) / (N - 1)) of the cruise speed, so that the
runs meet the traffic at different moments (the static route meets it over that whole range).
The re-planning latency is the planner's measured wall time charged as simulated time: the
numbers depend on the machine's load, which the report gives.
"""

from __future__ import annotations

import dataclasses
import math
import statistics
from pathlib import Path
from typing import Any

import numpy as np

from bench.report import Counter, cell

NAME = "dynamic"
TITLE = "Moving obstacles: re-planning in flight (crossing_3d, ros_5m_moving)"
ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ("crossing_3d", "ros_5m_moving")
REPLANNERS = ("aco-apf", "astar", "jps", "rrt", "none")
QUICK_REPLANNERS = ("astar", "none")
QUICK_COLONY = {"ants": 8, "iterations": 10}  # --quick: the static plan's colony budget
# the robot's route may start off the lattice (at the position where a re-plan was decided):
# its first leg may pass a few millimetres closer to the static world than the plan's nodes
STATIC_TOL_M = 0.005


def speed_factor(run: int, runs: int) -> float:
    return 1.0 - 0.1 * (run - 1) / (runs - 1) if runs > 1 else 1.0


def _scenario(name: str, run: int, runs: int):
    from planner import load_scenario

    s = load_scenario(ROOT / "missions" / f"{name}.toml")
    m = dataclasses.replace(s.mission, cruise_speed=s.mission.cruise_speed *
                            speed_factor(run, runs))
    return dataclasses.replace(s, mission=m,
                               planner=dataclasses.replace(s.planner, seed=run))


def _static_plan(s, quick: bool):
    from planner import plan_scenario

    opts = QUICK_COLONY if quick and s.planner.algorithm.startswith("aco") else {}
    return plan_scenario(s, **opts)


def _fly(s, result, replan: str) -> dict[str, Any]:
    """One run: the fields of a row's run."""
    if s.source.endswith("ros_5m_moving.toml"):
        from bench.robot_drive import drive

        d = drive(s, result.waypoints, replan)
        hit = d.collided and "moving" in (d.crash_reason or "")
        ok = d.completed and not d.collided and d.min_moving_clearance_m >= s.mission.d_min \
            and d.min_clearance_m >= s.mission.d_min - STATIC_TOL_M
        return {"success": ok, "collision": hit, "min_moving_clearance_m":
                d.min_moving_clearance_m, "min_clearance_m": d.min_clearance_m,
                "length_m": d.length_m, "replans": d.replans, "completed": d.completed,
                "violations": _robot_violations(d, s.mission.d_min)}
    from flight import mission as fm
    from sim.flight import fly

    r = fly(fm.from_plan(result, s), s, replan=replan)
    samples = np.asarray(r.samples)
    length = float(np.sum(np.linalg.norm(np.diff(samples[:, 1:4], axis=0), axis=1))) \
        if len(samples) > 1 else 0.0
    hit = r.crashed and "moving obstacle" in (r.crash_reason or "")
    return {"success": bool(r.completed and not r.violations), "collision": hit,
            "min_moving_clearance_m": r.min_moving_clearance_m,
            "min_clearance_m": r.min_clearance_m, "length_m": length,
            "replans": list(r.replans), "completed": bool(r.completed),
            "violations": sorted({v["kind"] for v in r.violations})}


def _robot_violations(d, d_min: float) -> list[str]:
    """The monitor's names for what went wrong in a drive."""
    out = []
    if d.collided:
        out.append("collision")
    if d.min_moving_clearance_m < d_min:
        out.append("moving_clearance")
    if d.min_clearance_m < d_min - STATIC_TOL_M:
        out.append("clearance")
    if not d.completed and not d.collided:
        out.append("incomplete")
    return out


def measure(runs: int, quick: bool, progress=None) -> dict[str, Any]:
    replanners = QUICK_REPLANNERS if quick else REPLANNERS
    counter = Counter(len(SCENARIOS) * runs * len(replanners), progress)
    per: dict[tuple[str, str], list[dict]] = {}
    for name in SCENARIOS:
        for run in range(1, runs + 1):
            s = _scenario(name, run, runs)
            static = _static_plan(s, quick)
            for rp in replanners:
                out = _fly(s, static, rp) if static.found else {
                    "success": False, "collision": False, "min_moving_clearance_m": None,
                    "min_clearance_m": None,
                    "length_m": None, "replans": [], "completed": False,
                    "violations": ["no static plan"]}
                out.update(seed=run, speed_m_s=s.mission.cruise_speed)
                per.setdefault((name, rp), []).append(out)
                counter.step()
    rows = [_row(name, rp, rs) for (name, rp), rs in per.items()]
    return {"columns": ["success", "collisions", "min_moving_clearance_m", "min_clearance_m",
                        "length_m", "replans", "replan_median_s", "replan_max_s"],
            "rows": rows, "scenarios": list(SCENARIOS), "replanners": list(replanners)}


def _finite(xs) -> list[float]:
    return [float(x) for x in xs if x is not None and math.isfinite(float(x))]


def _row(name: str, rp: str, rs: list[dict]) -> dict[str, Any]:
    """A row as :func:`bench.report.row` makes them (``values``: mean, sd, paper per column;
    success and collisions are the fractions of runs), plus the extremes."""
    times = [float(p["planner_time_s"]) for r in rs for p in r["replans"]]
    clear = _finite(r["min_moving_clearance_m"] for r in rs)
    static = _finite(r["min_clearance_m"] for r in rs)
    pooled = {"sd": None, "paper": None}
    values = {
        "success": cell(1.0 if r["success"] else 0.0 for r in rs),
        "collisions": cell(1.0 if r["collision"] else 0.0 for r in rs),
        "min_moving_clearance_m": cell(clear),
        "min_clearance_m": cell(static),
        "length_m": cell(r["length_m"] for r in rs),
        "replans": cell(float(len(r["replans"])) for r in rs),
        "replan_median_s": {"mean": statistics.median(times) if times else None, **pooled},
        "replan_max_s": {"mean": max(times) if times else None, **pooled},
    }
    return {
        "group": name, "key": rp, "label": rp, "n": len(rs), "seeds": [r["seed"] for r in rs],
        "values": values, "collided_runs": sum(r["collision"] for r in rs),
        "smallest_moving_clearance_m": min(clear) if clear else None,
        "smallest_clearance_m": min(static) if static else None,
        "runs": [{k: v for k, v in r.items() if k != "replans"} |
                 {"replans": [{k: p[k] for k in ("t", "planner_time_s", "items", "action")}
                              for p in r["replans"]]} for r in rs],
    }


def _f(v: float | None, fmt: str) -> str:
    return "-" if v is None else format(v, fmt)


def render(res: dict[str, Any]) -> str:
    head = ["scenario", "re-planner", "n", "success", "collisions", "min moving clearance m",
            "(mean ± sd of runs)", "min static clearance m", "flown m", "replans",
            "replan median s", "replan max s"]
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join(["---"] * len(head)) + "|"]
    last = None
    for r in res["rows"]:
        v = {k: c["mean"] for k, c in r["values"].items()}
        mc = r["values"]["min_moving_clearance_m"]
        spread = "-" if mc["mean"] is None else f"{mc['mean']:.2f} ± {mc['sd']:.2f}"
        lines.append("| " + " | ".join([
            r["group"] if r["group"] != last else "", r["label"], str(r["n"]),
            _f(v["success"], ".2f"), str(r["collided_runs"]),
            _f(r["smallest_moving_clearance_m"], ".2f"), spread,
            _f(r["smallest_clearance_m"], ".3f"), _f(v["length_m"], ".1f"),
            _f(v["replans"], ".1f"), _f(v["replan_median_s"], ".3f"),
            _f(v["replan_max_s"], ".3f")]) + " |")
        last = r["group"]
    lines += ["", "success: the share of runs that reached the goal with no violation (d_min "
              "kept from the moving obstacles and the static world, no collision); collisions: "
              "runs that hit a moving obstacle; clearances in metres, the smallest of all runs "
              "(d_min: crossing_3d 10 m, ros_5m_moving 0.15 m; the robot's static clearance is "
              f"kept to within {STATIC_TOL_M * 1000:g} mm, its route starting off the lattice "
              "after a re-plan); replans: per run; replan times: the planner's wall time on "
              "this machine, over every re-plan of the row."]
    return "\n".join(lines)


def plot(res: dict[str, Any], path: Path) -> None:
    """Success rate and smallest moving clearance per re-planner, one panel per scenario."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = res["scenarios"]
    fig, axes = plt.subplots(1, len(names), figsize=(5 * len(names), 3.6), squeeze=False)
    for ax, name in zip(axes[0], names, strict=True):
        rows = [r for r in res["rows"] if r["group"] == name]
        x = np.arange(len(rows))
        ax.bar(x, [r["values"]["success"]["mean"] for r in rows], color="tab:green",
               label="success rate")
        ax.set_xticks(x, [r["label"] for r in rows])
        ax.set_ylim(0, 1.05)
        ax.set_title(name)
        ax2 = ax.twinx()
        ax2.plot(x, [r["smallest_moving_clearance_m"] or 0.0 for r in rows], "o-",
                 color="tab:red", label="min moving clearance m")
        ax2.set_ylabel("min moving clearance, m")
        ax.set_ylabel("success rate")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
