"""One planning run of a benchmark, in this interpreter or in a fresh one.

    python -m bench.measure '{"scenario": "maze_30", "variant": "mmas", "seed": 1}'

prints the run's JSON on one line. A fresh interpreter is how ``bench.scales`` gives each run
a peak RSS of its own: the child loads the scenario and runs a tiny plan of the same planner
first (numba's compiled kernels loaded from the cache, the world's lattice built), so the
measured run starts warm; ``rss_before_mb`` is the peak RSS at that point and ``peak_rss_mb``
the peak after the run (interpreter, numpy, scipy and numba included: ~170 MB before any world).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time
from functools import cache
from pathlib import Path
from typing import Any

import missions
from bench.variants import get
from planner.metrics import peak_rss_mb

MISSIONS = Path(missions.__file__).resolve().parent
ROOT = Path(__file__).resolve().parents[1]


def scenario_path(name: str) -> Path:
    """A bundled world's scenario by name, or any scenario file given by its path."""
    return Path(name) if name.endswith(".toml") else MISSIONS / f"{name}.toml"


@cache
def load(name: str):
    from planner import load_scenario

    return load_scenario(scenario_path(name))


@cache
def optimum(name: str) -> float:
    """The lattice optimum (Dijkstra) in metres."""
    from planner import plan_scenario

    return float(plan_scenario(load(name), "dijkstra", margin=False).length_m)


def _options(algorithm: str, variant_options: dict, budget: dict | None) -> dict:
    from planner import option_names

    names = option_names(algorithm)
    return {**{k: v for k, v in (budget or {}).items() if k in names}, **variant_options}


@cache
def warm(name: str, key: str) -> None:
    """A tiny plan of the variant on the scenario: kernels loaded, lattice built (once a
    process: a seed job calls it on whichever worker it lands)."""
    from planner import plan_scenario

    v = get(key)
    opts = {**_options(v.algorithm, v.options, None),
            **_options(v.algorithm, {}, {"ants": 2, "iterations": 1, "samples": 200})}
    plan_scenario(load(name), v.algorithm, seed=0, **opts, margin=False)


def warm_algorithm(name: str, algorithm: str, options: dict) -> None:
    """A tiny plan of ``algorithm`` with ``options`` on the scenario (kernels loaded), once
    a process."""
    _warm_algorithm(name, algorithm, json.dumps(options, sort_keys=True))


@cache
def _warm_algorithm(name: str, algorithm: str, options: str) -> None:
    from planner import plan_scenario

    opts = {**json.loads(options), **_options(algorithm, {}, {"ants": 2, "iterations": 1})}
    plan_scenario(load(name), algorithm, seed=0, **opts)


def warm_run(name: str, key: str, seed: int, budget: dict | None = None,
             history: bool = False, paths: bool = False) -> dict[str, Any]:
    """:func:`run_once` after :func:`warm`: a seed job for :func:`bench.seeds.map_runs`."""
    warm(name, key)
    return run_once(name, key, seed, budget, history=history, paths=paths)


def run_once(name: str, key: str, seed: int, budget: dict | None = None,
             history: bool = False, paths: bool = False) -> dict[str, Any]:
    """One plan of variant ``key`` on scenario ``name``: the metrics every table draws on."""
    from planner import plan_scenario
    from planner.metrics import turns

    v = get(key)
    scn = load(name)
    opts = _options(v.algorithm, v.options, budget)
    t0 = time.perf_counter()
    r = plan_scenario(scn, v.algorithm, seed=seed, **opts, margin=False)
    wall = time.perf_counter() - t0
    hist = [h for h in r.history if h is not None and math.isfinite(h)]
    out: dict[str, Any] = {
        "seed": seed, "found": bool(r.found),
        "length_m": r.length_m if r.found else None,
        "fitness": optimum(name) / r.length_m if r.found and r.length_m > 0 else None,
        "cells": r.cells if r.found else None,
        "turns": r.turns if r.found else None,
        "waypoint_turns": turns(r.waypoints) if r.found else None,
        "unsafe_points": r.unsafe_points if r.found else None,
        "converged_iteration": r.converged_iteration if r.found and r.history else None,
        "history_mean_m": sum(hist) / len(hist) if hist else None,
        "time_s": wall,
        "ant_steps": r.stats.get("ant_steps"),
        "walk_s": r.stats.get("walk_s"),
        "colony_length_m": r.stats.get("colony_length_m") if r.found else None,
        "message": r.message,
    }
    if history:
        out["history"] = [h if h is not None and math.isfinite(h) else None for h in r.history]
    if paths and r.found:
        out["points"] = scn.world.coords(r.grid_path).tolist()
    return out


def child(job: dict) -> dict[str, Any]:
    """The job in this (fresh) interpreter, with its peak RSS."""
    warm(job["scenario"], job["variant"])
    optimum(job["scenario"])
    before = peak_rss_mb()
    out = run_once(job["scenario"], job["variant"], int(job["seed"]), job.get("budget"))
    out["rss_before_mb"] = before
    out["peak_rss_mb"] = peak_rss_mb()
    return out


def in_child(name: str, key: str, seed: int, budget: dict | None = None) -> dict[str, Any]:
    """:func:`run_once` in a fresh interpreter (see the module)."""
    job = json.dumps({"scenario": name, "variant": key, "seed": seed, "budget": budget})
    p = subprocess.run([sys.executable, "-m", "bench.measure", job], cwd=ROOT,
                       capture_output=True, text=True)
    if p.returncode != 0:
        tail = (p.stderr.strip().splitlines() or ["no output"])[-1]
        raise RuntimeError(f"bench.measure {name} {key} seed {seed} failed: {tail}")
    return json.loads(p.stdout.strip().splitlines()[-1])


if __name__ == "__main__":
    print(json.dumps(child(json.loads(sys.argv[1]))))
