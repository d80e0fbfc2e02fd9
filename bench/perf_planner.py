"""Speed and quality of the ACO-APF planner on the paper's maps (issue 3's Performance).

    python -m bench.perf_planner [--seeds N] [--maps maze_30,...] [--variants ...] [--json FILE]

For maze_30, maze_100, maze_500 and paper_3d with the paper's 80 ants x 400 iterations:
wall time of ``plan()``, peak RSS, ant steps per second (moves and backtracks over the walk
time) and length / Dijkstra optimum, each the mean over the seeds. Dijkstra (scipy's
csgraph) is the baseline measured in the same run: its time on each map is printed beside
ours, and its length is the optimum.

Every (map, variant) runs in a fresh interpreter; the peak RSS is the interpreter's after
its first seed (one planning run, including the interpreter, numpy, scipy and numba's
compiler, about 170 MB before any world is loaded), and ``RSS all`` after every seed (the
allocator does not give all memory back between runs). numba's compile time is measured
separately: once with an empty cache directory (a cold compile of every kernel) and once
with the warm cache every later run uses; the runs themselves always start warm.

Variants: ``aco-apf`` (the defaults: detour heuristic, detour erasure and shortcut pass of
each iteration's best path, one thread), ``no-shortcut`` (erasure only), ``raw`` (neither:
the colony alone), ``paper-eta`` (Eq. 6 literally), ``2-threads``. Targets on a 2-core machine:
maze_500 <= 2 s and <= 200 MB, maze_100 <= 0.3 s, mean length / optimum <= 1.03.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MAPS = ("maze_30", "maze_100", "maze_500", "paper_3d")
VARIANTS = {
    "aco-apf": {},
    "no-shortcut": {"shortcut": False},
    "raw": {"shortcut": False, "erase": False},
    "paper-eta": {"heuristic": "paper"},
    "2-threads": {"threads": 2},
}
TARGETS = {"maze_500": (2.0, 200.0), "maze_100": (0.3, None)}
RATIO_TARGET = 1.03
PAPER_TIME_S = {"maze_30": 4.85, "maze_100": 9.40, "maze_500": 20.38}


def _child(name: str, options: dict, seeds: list[int], optimum: float) -> dict:
    """One (map, variant) in this process: every seed, then this process's peak RSS."""
    from planner import load_scenario, plan_scenario
    from planner.metrics import peak_rss_mb

    scn = load_scenario(ROOT / "missions" / f"{name}.toml")
    # load the compiled kernels (numba's cache) before the clock starts
    plan_scenario(scn, "aco-apf", seed=0, **{**options, "ants": 2, "iterations": 1}, margin=False)
    runs, first_rss = [], None
    for seed in seeds:
        t0 = time.perf_counter()
        r = plan_scenario(scn, "aco-apf", seed=seed, **options, margin=False)
        wall = time.perf_counter() - t0
        st = r.stats
        runs.append({"seed": seed, "wall_s": wall, "found": r.found,
                     "ratio": r.length_m / optimum if r.found else None,
                     "colony_ratio": (st["colony_length_m"] / optimum if r.found else None),
                     "ant_steps": st.get("ant_steps", 0), "walk_s": st.get("walk_s", 0.0),
                     "converged_iteration": r.converged_iteration,
                     "unsafe_points": r.unsafe_points})
        if first_rss is None:
            first_rss = peak_rss_mb()
    rss = peak_rss_mb()
    return {"runs": runs, "peak_rss_mb": first_rss, "peak_rss_all_mb": rss}


def _baseline(name: str) -> tuple[float, float]:
    """Dijkstra's optimum length (m) and its wall time (s, best of 3) on a map."""
    from planner import load_scenario, plan_scenario

    scn = load_scenario(ROOT / "missions" / f"{name}.toml")
    times, length = [], 0.0
    for _ in range(3):
        t0 = time.perf_counter()
        r = plan_scenario(scn, "dijkstra", margin=False)
        times.append(time.perf_counter() - t0)
        length = r.length_m
    return length, min(times)


def _python(code: str, env: dict | None = None) -> tuple[float, str]:
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, env={**os.environ, **(env or {})}, check=True)
    return time.perf_counter() - t0, out.stdout


_WARMUP = ("import time; t = time.perf_counter();"
           "from planner import load_scenario, plan_scenario;"
           "s = load_scenario('missions/maze_30.toml');"
           "s3 = load_scenario('missions/paper_3d.toml');"
           "[plan_scenario(x, 'aco-apf', ants=4, iterations=2, threads=n, margin=False) "
           "for x in (s, s3) for n in (1, 2)];"
           "plan_scenario(s, 'apf', margin=False); print(time.perf_counter() - t)")


def compile_times() -> dict[str, float]:
    """Seconds for a tiny plan with an empty numba cache (cold) and with the warm cache."""
    with tempfile.TemporaryDirectory() as cache:
        _, cold = _python(_WARMUP, {"NUMBA_CACHE_DIR": cache})
    _python(_WARMUP)  # make sure the project's own cache is warm
    _, warm = _python(_WARMUP)
    return {"cold_s": float(cold), "warm_s": float(warm)}


def measure(maps: list[str], variants: list[str], seeds: list[int]) -> dict:
    out = {"compile": compile_times(), "maps": {}}
    for name in maps:
        optimum, t_dijkstra = _baseline(name)
        entry = {"optimum_m": optimum, "dijkstra_s": t_dijkstra, "variants": {}}
        for v in variants:
            code = (f"import json; from bench.perf_planner import _child; "
                    f"print(json.dumps(_child({name!r}, {VARIANTS[v]!r}, {seeds!r}, "
                    f"{optimum!r})))")
            _, text = _python(code)
            entry["variants"][v] = json.loads(text.strip().splitlines()[-1])
        out["maps"][name] = entry
    return out


def _mean(xs: list[float]) -> float:
    return statistics.fmean(xs) if xs else float("nan")


def table(res: dict) -> str:
    c = res["compile"]
    lines = [f"numba: cold compile {c['cold_s']:.1f} s, warm cache load {c['warm_s']:.2f} s "
             "(tiny plans, fresh interpreters; the runs below start warm)", "",
             f"{'map':<9} {'variant':<12} {'wall s':>7} {'(sd)':>6} {'RSS MB':>7} {'(all)':>5} "
             f"{'Msteps/s':>8} {'len/opt':>8} {'(max)':>6} {'colony':>7} {'conv':>5} "
             f"{'found':>5} {'vs dijkstra':>11}"]
    for name, e in res["maps"].items():
        for v, d in e["variants"].items():
            runs = d["runs"]
            wall = [r["wall_s"] for r in runs]
            ratios = [r["ratio"] for r in runs if r["ratio"] is not None]
            colony = [r["colony_ratio"] for r in runs if r["colony_ratio"] is not None]
            rate = sum(r["ant_steps"] for r in runs) / max(1e-9, sum(r["walk_s"] for r in runs))
            sd = statistics.stdev(wall) if len(wall) > 1 else 0.0
            found = sum(r["found"] for r in runs)
            conv = _mean([r["converged_iteration"] for r in runs])
            lines.append(
                f"{name:<9} {v:<12} {_mean(wall):7.2f} {sd:6.2f} {d['peak_rss_mb']:7.0f} "
                f"{d['peak_rss_all_mb']:5.0f} "
                f"{rate / 1e6:8.1f} {_mean(ratios):8.4f} {max(ratios, default=float('nan')):6.3f} "
                f"{_mean(colony):7.3f} {conv:5.0f} {found:>2}/{len(runs):<2} "
                f"{_mean(wall) / e['dijkstra_s']:10.0f}x")
        lines.append(f"{'':<9} {'dijkstra':<12} {e['dijkstra_s']:7.3f} {'':>6} {'':>7} {'':>5} "
                     f"{'':>8} {1.0:8.4f}   (optimum {e['optimum_m']:.1f} m"
                     + (f"; the paper's ACO-APF took {PAPER_TIME_S[name]:.2f} s"
                        if name in PAPER_TIME_S else "") + ")")
    lines.append("")
    lines.append("colony = the colony's best before the shortcut pass; conv = mean iteration "
                 "of the final best; Msteps/s = ant moves + backtracks per second of walking.")
    lines.append(verdict(res))
    return "\n".join(lines)


def verdict(res: dict) -> str:
    notes = []
    for name, e in res["maps"].items():
        d = e["variants"].get("aco-apf")
        if not d:
            continue
        wall = _mean([r["wall_s"] for r in d["runs"]])
        ratio = _mean([r["ratio"] for r in d["runs"] if r["ratio"] is not None])
        t_max, rss_max = TARGETS.get(name, (None, None))
        if t_max is not None:
            notes.append(f"{name} {wall:.2f} s (target {t_max:g}: "
                         f"{'met' if wall <= t_max else 'MISSED'})")
        if rss_max is not None:
            notes.append(f"{name} {d['peak_rss_mb']:.0f} MB (target {rss_max:g}: "
                         f"{'met' if d['peak_rss_mb'] <= rss_max else 'MISSED'})")
        notes.append(f"{name} len/opt {ratio:.4f} (target {RATIO_TARGET}: "
                     f"{'met' if ratio <= RATIO_TARGET else 'MISSED'})")
    return "targets (aco-apf defaults): " + "; ".join(notes)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="bench.perf_planner", description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=5, help="seeds 1..N per map (default 5)")
    ap.add_argument("--maps", default=",".join(MAPS), help="comma-separated mission names")
    ap.add_argument("--variants", default=",".join(VARIANTS),
                    help=f"comma-separated, of: {', '.join(VARIANTS)}")
    ap.add_argument("--json", metavar="FILE", help="also write the measurements as JSON")
    args = ap.parse_args(argv)
    variants = [v for v in args.variants.split(",") if v]
    unknown = [v for v in variants if v not in VARIANTS]
    if unknown:
        ap.error(f"unknown variant {unknown[0]!r}")
    res = measure([m for m in args.maps.split(",") if m], variants,
                  list(range(1, args.seeds + 1)))
    print(table(res))
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
