"""Repeated plans of several planners on one scenario, in this interpreter: the runs behind the
path tables (Table 5, Fig. 10, Fig. 11), their best paths and mean convergence curves."""

from __future__ import annotations

import math
from typing import Any

from bench import measure as bm
from bench.report import Counter
from bench.seeds import map_runs


def collect(scenario: str, keys: tuple[str, ...], runs: dict[str, int], budget: dict | None,
            counter: Counter) -> dict[str, list[dict[str, Any]]]:
    """Per variant key: ``runs[key]`` runs (seeds 1..n) with history and path points, every
    key's seeds one batch of jobs (:func:`bench.seeds.map_runs`)."""
    jobs = [(bm.warm_run, (scenario, key, seed, budget, True, True))
            for key in keys for seed in range(1, runs[key] + 1)]
    done = iter(map_runs(jobs, counter.step))
    return {key: [next(done) for _ in range(runs[key])] for key in keys}


def best_run(runs: list[dict]) -> dict | None:
    """The shortest path of the runs (the lowest seed among equals), or None."""
    found = [r for r in runs if r["found"]]
    return min(found, key=lambda r: (r["length_m"], r["seed"])) if found else None


def mean_history(runs: list[dict]) -> list[float | None]:
    """Per iteration, the mean best-so-far length over the runs (None until all have a path,
    so the curve never rises)."""
    hist = [r.get("history") or [] for r in runs]
    n = max((len(h) for h in hist), default=0)
    out: list[float | None] = []
    for i in range(n):
        xs = [h[i] if i < len(h) else None for h in hist]
        ok = all(x is not None and math.isfinite(x) for x in xs)
        out.append(sum(xs) / len(xs) if ok else None)
    return out


def strip(runs: list[dict]) -> list[dict]:
    """Runs without the bulky history and points (kept once, for the best run, elsewhere)."""
    return [{k: v for k, v in r.items() if k not in ("history", "points")} for r in runs]
