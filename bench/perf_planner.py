"""Speed and quality of the ACO-APF planner on the paper's maps (issues 3 and 17).

    python -m bench.perf_planner [--seeds N] [--maps maze_30,...] [--variants ...] [--json FILE]
                                 [--no-compile] [--base DIR]

For maze_30, maze_100, maze_500, paper_3d and city_3d with the paper's 80 ants x 400
iterations: wall time of ``plan()``, peak RSS, ant steps per second per core (moves and
backtracks over the walk time and the threads), length / Dijkstra optimum, the iteration of
the final best and the convergence curve, each over the seeds. Dijkstra (numba, the
lattice optimum) is the baseline measured in the same run: its time on each map is printed
beside ours, and its length is the optimum. ``1-thread`` is the default on one core, so the
speed-up from the second core is a ratio of two rows of the same run.

Every (map, variant) runs in a fresh interpreter; the peak RSS is the interpreter's after
its first seed (one planning run, including the interpreter, numpy, scipy and numba's
compiler, about 170 MB before any world is loaded), and ``RSS all`` after every seed (the
allocator does not give all memory back between runs). numba's compile time is measured
separately: once with an empty cache directory (a cold compile of every kernel) and once
with the warm cache every later run uses; the runs themselves always start warm.
The seeds of a (map, variant) plan on one loaded world, after a warm-up plan: what a world
keeps between queries (its lattice, the obstacles' feature transform, the clearance) is made
once, as for a user who plans again on the same world. The line "load + plan ... on a
freshly loaded world" is what a first plan costs.

Variants: ``aco-apf`` (the defaults, the colony alone), ``1-thread`` (the same on one core),
``merge`` (``merge="exact"``: construct-merge-solve), ``blind`` (alpha = beta = 0),
``blind-merge`` and ``stop-2`` (the defaults ending after two restarts in a row without a
better path: the iterations it stopped at are printed; not part of the fixed budget).
``--base DIR`` runs each (map, variant) again on another checkout (``variant@base``) right
after ours and prints the ratios: new against old under the same load.

Targets (issue 17, 2 cores): maze_500 <= 2 s, maze_100 <= 0.3 s, paper_3d <= 0.2 s,
city_3d <= 5 s and <= 600 MB; mean length / optimum <= 1.01 on maze_500 and <= 1.02
elsewhere; the best found after iteration 1 on the mazes.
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

from planner.files import write_text

ROOT = Path(__file__).resolve().parents[1]
MAPS = ("maze_30", "maze_100", "maze_500", "paper_3d", "city_3d")
VARIANTS = {
    "aco-apf": {},
    "1-thread": {"threads": 1},
    "merge": {"merge": "exact"},
    "blind": {"alpha": 0.0, "beta": 0.0},
    "blind-merge": {"alpha": 0.0, "beta": 0.0, "merge": "exact"},
    "stop-2": {"stop": 2},  # the defaults with a stagnation stop: not the 80 x 400 budget
}
# (seconds, MB, length / optimum) of the defaults per map
TARGETS = {"maze_500": (2.0, None, 1.01), "maze_100": (0.3, None, 1.02),
           "paper_3d": (0.2, None, 1.02), "city_3d": (5.0, 600.0, 1.02),
           "maze_30": (None, None, 1.02)}
PAPER_TIME_S = {"maze_30": 4.85, "maze_100": 9.40, "maze_500": 20.38}


def _child(name: str, options: dict, seeds: list[int], optimum: float) -> dict:
    """One (map, variant) in this process: every seed, then this process's peak RSS."""
    from planner import load_scenario, plan_scenario
    from planner.metrics import peak_rss_mb

    scn = load_scenario(ROOT / "missions" / f"{name}.toml")
    # load the compiled kernels (numba's cache) before the clock starts: two iterations, so
    # that the core chooser also walks (and loads or compiles) the parallel kernel once
    plan_scenario(scn, "aco-apf", seed=0, **{**options, "ants": 2, "iterations": 2}, margin=False)
    runs, first_rss = [], None
    for seed in seeds:
        t0, c0 = time.perf_counter(), time.process_time()
        r = plan_scenario(scn, "aco-apf", seed=seed, **options, margin=False)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        st = r.stats
        runs.append({"seed": seed, "wall_s": wall, "cpu_s": cpu, "found": r.found,
                     "ratio": r.length_m / optimum if r.found else None,
                     "colony_ratio": (st["colony_length_m"] / optimum
                                      if st.get("colony_length_m") is not None else None),
                     "ant_steps": st.get("ant_steps", 0), "walk_s": st.get("walk_s", 0.0),
                     "threads": st.get("threads", 1), "restarts": st.get("restarts", 0),
                     "walk_parallel_s": st.get("walk_parallel_s", 0.0),
                     "parallel_iterations": st.get("parallel_iterations", 0),
                     "converged_iteration": r.converged_iteration,
                     "iterations_run": len(r.history), "stopped_at": st.get("stopped_at"),
                     "curve": [h / optimum if h is not None and h < 1e300 else None
                               for h in r.history],
                     "unsafe_points": r.unsafe_points})
        if first_rss is None:
            first_rss = peak_rss_mb()
    rss = peak_rss_mb()
    # the runs above share what the world keeps between queries (its lattice, feature
    # transform and clearance, made by the warm-up): a user's first plan pays for them
    t0 = time.perf_counter()
    fresh = load_scenario(ROOT / "missions" / f"{name}.toml")
    plan_scenario(fresh, "aco-apf", seed=seeds[0], **options, margin=False)
    return {"runs": runs, "peak_rss_mb": first_rss, "peak_rss_all_mb": rss,
            "fresh_s": time.perf_counter() - t0}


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


def _python(code: str, env: dict | None = None, tree: Path = ROOT) -> tuple[float, str]:
    """Run ``code`` in a fresh interpreter on the project tree ``tree`` (its own planner)."""
    t0 = time.perf_counter()
    env = {**os.environ, **(env or {})}
    if tree != ROOT:
        env["PYTHONPATH"] = str(tree)  # before the editable install of this tree
    out = subprocess.run([sys.executable, "-c", code], cwd=tree, capture_output=True,
                         text=True, env=env, check=True)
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


def measure(maps: list[str], variants: list[str], seeds: list[int], compile_s: bool = True,
            base: Path | None = None) -> dict:
    """Every (map, variant); with ``base`` (another checkout of the project, e.g. a
    ``git worktree`` of an older commit) each one also runs there right after ours, as
    ``variant@base``, so that both see the same machine load."""
    out = {"compile": compile_times() if compile_s else None, "maps": {},
           "base": str(base) if base else None}
    for name in maps:
        optimum, t_dijkstra = _baseline(name)
        entry = {"optimum_m": optimum, "dijkstra_s": t_dijkstra, "variants": {}}
        for v in variants:
            # this file's _child on the tree's planner (runpy: the same measurement code)
            code = (f"import json, runpy; "
                    f"c = runpy.run_path({str(Path(__file__).resolve())!r})['_child']; "
                    f"print(json.dumps(c({name!r}, {VARIANTS[v]!r}, {seeds!r}, "
                    f"{optimum!r})))")
            for tree, label in ((ROOT, v), (base, f"{v}@base")):
                if tree is not None:
                    _, text = _python(code, tree=tree)
                    entry["variants"][label] = json.loads(text.strip().splitlines()[-1])
        out["maps"][name] = entry
    return out


def _mean(xs: list[float]) -> float:
    return statistics.fmean(xs) if xs else float("nan")


def summary(d: dict) -> dict:
    """The means of one (map, variant): wall s, length / optimum, steps/s per core, ..."""
    runs = d["runs"]
    ratios = [r["ratio"] for r in runs if r["ratio"] is not None]
    # core-seconds of walking: the serial iterations on one core, the parallel ones on all
    walk = sum(r["walk_s"] + r.get("walk_parallel_s", 0.0) * (r.get("threads", 1) - 1)
               for r in runs)
    return {"wall_s": _mean([r["wall_s"] for r in runs]), "ratio": _mean(ratios),
            "cpu_s": _mean([r.get("cpu_s", float("nan")) for r in runs]),
            "ratio_max": max(ratios, default=float("nan")),
            "steps_per_core_s": sum(r["ant_steps"] for r in runs) / max(1e-9, walk),
            "conv": _mean([r["converged_iteration"] for r in runs]),
            "found": sum(r["found"] for r in runs), "n": len(runs),
            "threads": runs[0].get("threads", 1) if runs else 1}


def table(res: dict) -> str:
    c = res["compile"]
    lines = [(f"numba: cold compile {c['cold_s']:.1f} s, warm cache load {c['warm_s']:.2f} s "
              "(tiny plans, fresh interpreters; the runs below start warm)") if c else
             "numba: compile not timed (--no-compile); the runs below start warm", "",
             f"{'map':<9} {'variant':<12} {'wall s':>7} {'(sd)':>6} {'RSS MB':>7} {'(all)':>5} "
             f"{'Msteps/s/core':>13} {'len/opt':>8} {'(max)':>6} {'conv':>5} "
             f"{'found':>5} {'vs dijkstra':>11}"]
    for name, e in res["maps"].items():
        for v, d in e["variants"].items():
            m = summary(d)
            wall = [r["wall_s"] for r in d["runs"]]
            sd = statistics.stdev(wall) if len(wall) > 1 else 0.0
            lines.append(
                f"{name:<9} {v:<12} {m['wall_s']:7.2f} {sd:6.2f} {d['peak_rss_mb']:7.0f} "
                f"{d['peak_rss_all_mb']:5.0f} {m['steps_per_core_s'] / 1e6:13.2f} "
                f"{m['ratio']:8.4f} {m['ratio_max']:6.3f} {m['conv']:5.0f} "
                f"{m['found']:>2}/{m['n']:<2} {m['wall_s'] / e['dijkstra_s']:10.0f}x")
        lines.append(f"{'':<9} {'dijkstra':<12} {e['dijkstra_s']:7.3f} {'':>6} {'':>7} {'':>5} "
                     f"{'':>13} {1.0:8.4f}   (optimum {e['optimum_m']:.1f} m"
                     + (f"; the paper's ACO-APF took {PAPER_TIME_S[name]:.2f} s"
                        if name in PAPER_TIME_S else "") + ")")
        fresh = [f"{v} {d['fresh_s']:.2f}" for v, d in e["variants"].items() if "fresh_s" in d]
        if fresh:
            lines.append(f"{'':<9} load + plan of the first seed on a freshly loaded world "
                         f"(s): {', '.join(fresh)}")
        for v, d in e["variants"].items():
            stops = [r["stopped_at"] for r in d["runs"] if r.get("stopped_at")]
            if stops:
                lines.append(f"{'':<9} {v}: stagnation stop in {len(stops)} of "
                             f"{len(d['runs'])} seeds, at iterations "
                             f"{', '.join(map(str, stops))} (not the full budget)")
        for v in list(e["variants"]):
            if v.endswith("@base"):
                lines.append(_against_base(e, v[:-5]))
        su = speedup(e)
        if su:
            runs = e["variants"]["aco-apf"]["runs"]
            share = sum(r.get("parallel_iterations", 0) for r in runs) / max(
                1, sum(len(r["curve"]) for r in runs))
            lines.append(f"{'':<9} second core: {su:.2f}x faster walking (1-thread walk time "
                         f"/ default walk time, same seeds); {100 * share:.0f} % of the "
                         "default's iterations walked on both cores (planner.cores)")
    lines += ["", "conv = mean iteration of the final best; Msteps/s/core = ant moves + "
              "backtracks per second of walking per thread.", verdict(res)]
    return "\n".join(lines)


def _against_base(e: dict, v: str) -> str:
    """Ours over the baseline tree's, same seeds, run back to back."""
    ours, base = summary(e["variants"][v]), summary(e["variants"][f"{v}@base"])
    steps = (sum(r["ant_steps"] for r in e["variants"][v]["runs"])
             / max(1, sum(r["ant_steps"] for r in e["variants"][f"{v}@base"]["runs"])))
    return (f"{'':<9} {v} vs base: {base['wall_s'] / ours['wall_s']:.2f}x faster wall, "
            f"{base['cpu_s'] / ours['cpu_s']:.2f}x less CPU time, "
            f"{ours['steps_per_core_s'] / base['steps_per_core_s']:.2f}x the steps/s/core, "
            f"{steps:.2f}x the ant steps, len/opt {ours['ratio']:.4f} vs {base['ratio']:.4f}")


def speedup(e: dict) -> float | None:
    """Walk time on one thread over the default's (both cores), same seeds and map."""
    one, two = e["variants"].get("1-thread"), e["variants"].get("aco-apf")
    if not one or not two:
        return None
    t1 = sum(r["walk_s"] for r in one["runs"])
    t2 = sum(r["walk_s"] for r in two["runs"])
    return t1 / t2 if t2 > 0 else None


def verdict(res: dict) -> str:
    notes = []
    for name, e in res["maps"].items():
        d = e["variants"].get("aco-apf")
        if not d:
            continue
        m = summary(d)
        t_max, rss_max, r_max = TARGETS.get(name, (None, None, 1.02))
        if t_max is not None:
            notes.append(f"{name} {m['wall_s']:.2f} s (target {t_max:g}: "
                         f"{'met' if m['wall_s'] <= t_max else 'MISSED'})")
        if rss_max is not None:
            notes.append(f"{name} {d['peak_rss_mb']:.0f} MB (target {rss_max:g}: "
                         f"{'met' if d['peak_rss_mb'] <= rss_max else 'MISSED'})")
        notes.append(f"{name} len/opt {m['ratio']:.4f} (target {r_max}: "
                     f"{'met' if m['ratio'] <= r_max else 'MISSED'})")
        if name.startswith("maze"):
            late = sum(r["converged_iteration"] > 1 for r in d["runs"])
            notes.append(f"{name} best after iteration 1 in {late} of {len(d['runs'])} seeds "
                         f"(target: all; {'met' if late == len(d['runs']) else 'MISSED'})")
    return "targets (aco-apf defaults): " + "; ".join(notes)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="bench.perf_planner", description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=5, help="seeds 1..N per map (default 5)")
    ap.add_argument("--maps", default=",".join(MAPS), help="comma-separated mission names")
    ap.add_argument("--variants", default=",".join(VARIANTS),
                    help=f"comma-separated, of: {', '.join(VARIANTS)}")
    ap.add_argument("--json", metavar="FILE", help="also write the measurements as JSON")
    ap.add_argument("--no-compile", action="store_true", help="skip the compile timing")
    ap.add_argument("--base", metavar="DIR", type=Path,
                    help="also run every (map, variant) on this checkout of the project "
                         "(e.g. `git worktree add /tmp/old_main <commit>`), right after ours")
    args = ap.parse_args(argv)
    variants = [v for v in args.variants.split(",") if v]
    unknown = [v for v in variants if v not in VARIANTS]
    if unknown:
        ap.error(f"unknown variant {unknown[0]!r}")
    if args.base is not None and not (args.base / "planner").is_dir():
        ap.error(f"--base {args.base}: not a checkout of the project (no planner/)")
    res = measure([m for m in args.maps.split(",") if m], variants,
                  list(range(1, args.seeds + 1)), not args.no_compile,
                  args.base.resolve() if args.base else None)
    print(table(res))
    if args.json:
        write_text(args.json, json.dumps(res, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
