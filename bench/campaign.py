"""What the campaign engine costs and gives: cells per minute with 1 and 2 Dask workers, and
the engine's overhead per cell, measured through the command itself.

    python -m bench.campaign [--seeds N] [--out bench/results/campaign.md]

Writes a campaign (paper_grid_30 and maze_30, A* and Theta*, N seeds, calm and a 4 m/s
light-turbulence wind; plan, check, fly and replay, link none) into a temporary folder and
runs it three times with ``uavtp campaign`` (a child process: bench stands below the command
line): serially, with ``--workers 1`` and with ``--workers 2``. From each run's rows:

- the cells phase: from the first cell's start to the last cell's end (each row's
  ``finished_at`` less its ``cell_time_s``), so the cluster's start-up and warm-up (once a
  run, reported apart as the run's wall time) are not a cell's cost;
- cells per minute over that phase;
- with one worker, the engine's overhead per cell: (phase - the cells' own times) / cells,
  beside the median cell;
- where the second worker's gain went: the cores the cells got (their CPU, ``cell_cpu_s``,
  per second of the phase) and the CPU a cell took, 1 worker against 2 (the gain is their
  product), and the workers' idle time at the head and the tail of the phase;
- a CPU-bound control beside the runs (a pure-Python loop in one process, then in two, no
  engine): what a second process gains on this machine under its load at that moment. The
  second worker's gain over the control's is the engine's own scaling; the machine is
  shared, so a gain below 1.8 with a control below 1.8 is the load, not the engine;
- the numba kernels the cells compiled and loaded (``cell_numba_*``: 0 once a worker has
  warmed).

It also checks that the three runs give the same rows (what they found, not how fast).

"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench.report import machine, machine_text
from planner.files import write_json, write_text

MISSIONS = Path(__file__).resolve().parents[1] / "missions"
SCENARIOS = ("paper_grid_30.toml", "maze_30.toml")
ALGORITHMS = ("astar", "theta")
WINDS = ("0", "4@270:light")
# what a row found (the rows of every engine must agree on these)
FOUND = ("status", "failed_stage", "plan_length_m", "length_ratio", "check_feasible",
         "fly_completed", "fly_min_clearance_m", "fly_track_rms_m", "replay_min_clearance_m",
         "replay_track_max_m")
CONTROL_LOOP = 3_000_000  # the control's unit: ~1 s of a pure-Python loop on an idle core


def campaign_file(folder: Path, seeds: int) -> Path:
    path = folder / "bench.toml"
    scen = ", ".join(f'"{MISSIONS / s}"' for s in SCENARIOS)
    write_text(path, "[campaign]\nname = \"bench\"\n"
               f"scenarios = [{scen}]\n"
               f"algorithms = {json.dumps(list(ALGORITHMS))}\n"
               f"seeds = {seeds}\nwinds = {json.dumps(list(WINDS))}\n"
               'link = "none"\nstages = ["plan", "check", "fly", "replay"]\n')
    return path


def run(path: Path, out: Path, engine: list[str]) -> dict:
    """One ``uavtp campaign`` run: its --json object and its wall time."""
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "uavtp", "campaign", str(path), "--out",
                        str(out), "--json", str(out.with_suffix(".json")), "-q", *engine],
                       capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if p.returncode not in (0, 1):
        raise SystemExit(f"uavtp campaign {' '.join(engine)}: exit {p.returncode}: "
                         f"{p.stderr[-2000:]}")
    return {**json.loads(out.with_suffix(".json").read_text()), "wall_s": wall}


def phase(rows: list[dict]) -> dict:
    """The cells phase of a run (see the module) and where its time went."""
    starts = [r["finished_at"] - r["cell_time_s"] for r in rows]
    t0, t1 = min(starts), max(r["finished_at"] for r in rows)
    span = t1 - t0
    busy = sum(r["cell_time_s"] for r in rows)
    cpu = sum(r.get("cell_cpu_s") or 0.0 for r in rows)
    by_worker: dict = {}
    for r, s in zip(rows, starts, strict=True):
        w = by_worker.setdefault(r.get("worker") or "here", [math.inf, 0.0])
        w[0], w[1] = min(w[0], s), max(w[1], r["finished_at"])
    return {"cells": len(rows), "phase_s": round(span, 3), "cells_s": round(busy, 3),
            "cpu_s": round(cpu, 3),
            # the share of the workers' time in cells (the engine's: 1 - idle between cells)
            "busy": round(busy / (len(by_worker) * span), 4),
            # the CPU a running cell got per second (the machine's load, and our processes)
            "cpu_share": round(cpu / busy, 4),
            "median_cell_s": round(statistics.median(r["cell_time_s"] for r in rows), 3),
            "median_cell_cpu_s": round(statistics.median(r.get("cell_cpu_s") or 0.0
                                                         for r in rows), 3),
            # the CPU the cells got per second of the phase: how many cores they had
            "cores_used": round(cpu / span, 3),
            # workers idle at the head (one started late) and the tail (one ran out of cells)
            "head_idle_s": round(max(w[0] for w in by_worker.values()) - t0, 3),
            "tail_idle_s": round(t1 - min(w[1] for w in by_worker.values()), 3),
            "numba_compiles_in_cells": sum(r.get("cell_numba_compiles") or 0 for r in rows),
            "numba_loads_in_cells": sum(r.get("cell_numba_loads") or 0 for r in rows),
            "cells_per_minute": round(60 * len(rows) / span, 2)}


def _spin(n: int) -> tuple[float, float, float]:
    """The control's unit of work: a pure-Python loop (no numpy, numba or I/O)."""
    t0, c0 = time.perf_counter(), time.process_time()
    x = 0
    for i in range(n):
        x ^= i * 2654435761 & 0xFFFF
    return t0, time.perf_counter(), time.process_time() - c0


def control(n: int = CONTROL_LOOP, rounds: int = 3) -> dict:
    """What a second CPU-bound process gains on this machine now, with no engine: per round,
    two units of work one after the other in one process, then one in each of two at once
    (processes started before the clock); the gain is the ratio of the two times, the median
    of ``rounds`` alternations (the load of others moves within seconds)."""
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    gains = []
    with ctx.Pool(2) as pool:
        pool.map(_spin, [1000] * 2, chunksize=1)
        for _ in range(rounds):
            a = pool.apply(_spin, (2 * n,))
            one = a[1] - a[0]
            got = pool.map(_spin, [n] * 2, chunksize=1)
            two = max(g[1] for g in got) - min(g[0] for g in got)
            gains.append(one / two)
    return {"gains": [round(g, 3) for g in gains], "ratio": round(statistics.median(gains), 3),
            "load": round(os.getloadavg()[0], 2)}


def measure(seeds: int) -> dict:
    with tempfile.TemporaryDirectory(prefix="bench-campaign-") as tmp:
        folder = Path(tmp)
        path = campaign_file(folder, seeds)
        runs, controls = {}, []
        for label, engine in (("serial", []), ("1 worker", ["--workers", "1"]),
                              ("2 workers", ["--workers", "2"])):
            if engine:  # the machine's share measured beside each engine run
                controls.append(control())
            load = round(os.getloadavg()[0], 2)
            res = run(path, folder / label.replace(" ", "_"), engine)
            runs[label] = {**phase(res["rows"]), "wall_s": round(res["wall_s"], 2),
                           "load_at_start": load, "passed": res["summary"]["passed"],
                           "found": {r["cell"]: [r.get(k) for k in FOUND] for r in res["rows"]}}
        controls.append(control())
    same = len({json.dumps(r["found"], sort_keys=True) for r in runs.values()}) == 1
    one, two = runs["1 worker"], runs["2 workers"]
    overhead = (one["phase_s"] - one["cells_s"]) / one["cells"]
    speedup = two["cells_per_minute"] / one["cells_per_minute"]
    machine_ratio = statistics.mean(c["ratio"] for c in controls)
    return {"command": f"python -m bench.campaign --seeds {seeds}", "machine": machine(),
            "grid": {"scenarios": list(SCENARIOS), "algorithms": list(ALGORITHMS),
                     "seeds": seeds, "winds": list(WINDS)},
            "runs": {k: {x: y for x, y in v.items() if x != "found"} for k, v in runs.items()},
            "speedup_2_workers": round(speedup, 3),
            # speedup = 2 x busy ratio (the engine) x CPU-share ratio (the load) x CPU-per-cell
            # ratio (the cells' own work), exactly: each factor 1 on an ideal idle machine
            "busy_ratio": round(two["busy"] / one["busy"], 3),
            "cpu_share_ratio": round(two["cpu_share"] / one["cpu_share"], 3),
            "cores_ratio": round(two["cores_used"] / one["cores_used"], 3),
            "cell_cpu_ratio": round(one["cpu_s"] / two["cpu_s"], 3),
            "controls": controls, "control_ratio": round(machine_ratio, 3),
            # the engine's own share of the shortfall: the speedup against what the machine
            # gave a second CPU-bound process at the same time
            "speedup_vs_control": round(speedup / machine_ratio, 3),
            "overhead_per_cell_s": round(overhead, 4),
            "overhead_pct_of_median": round(100 * overhead / one["median_cell_s"], 2),
            "same_rows": same}


def render(res: dict) -> str:
    g = res["grid"]
    lines = ["## Campaign engine: cells per minute and overhead", "",
             f"`{res['command']}`: {len(g['scenarios'])} scenarios x {len(g['algorithms'])} "
             f"planners x {g['seeds']} seeds x {len(g['winds'])} winds = "
             f"{res['runs']['serial']['cells']} cells (plan, check, fly, replay; link none)",
             f"machine: {machine_text(res['machine'])}", "",
             "| engine | load at start | cells | passed | cells phase (s) | median cell (s) | "
             "median cell CPU (s) | busy | CPU share | cores used | head / tail idle (s) | "
             "cells / min | run wall (s) |", "|" + "---|" * 13]
    for k, r in res["runs"].items():
        lines.append(f"| {k} | {r['load_at_start']:.2f} | {r['cells']} | {r['passed']} | "
                     f"{r['phase_s']:.1f} | {r['median_cell_s']:.2f} | "
                     f"{r['median_cell_cpu_s']:.2f} | {r['busy']:.3f} | "
                     f"{r['cpu_share']:.3f} | {r['cores_used']:.2f} | "
                     f"{r['head_idle_s']:.1f} / {r['tail_idle_s']:.1f} | "
                     f"{r['cells_per_minute']:.1f} | {r['wall_s']:.1f} |")
    ctl = ", ".join(f"{c['ratio']:.2f} (load {c['load']:.2f})" for c in res["controls"])
    lines += ["", f"second worker: {res['speedup_2_workers']:.2f} x the cells per minute of one"
              f" = 2 x {res['busy_ratio']:.3f} (the workers' busy share, 2 / 1 worker: the "
              f"engine) x {res['cpu_share_ratio']:.3f} (the CPU a running cell got per "
              f"second, 2 / 1: the load) x {res['cell_cpu_ratio']:.3f} (CPU per cell, 1 / 2)",
              f"CPU-bound control (a pure-Python loop, two units in one process against one "
              f"in each of two, no engine), second process's gain before, between and after "
              f"the runs: {ctl}; mean {res['control_ratio']:.2f}",
              f"second worker against the control: {res['speedup_vs_control']:.2f} "
              "(1.00: the engine scales as far as the machine let a second process)",
              f"engine overhead per cell (1 worker): {res['overhead_per_cell_s']:.3f} s = "
              f"{res['overhead_pct_of_median']:.1f} % of the median cell",
              "our numba kernels compiled / loaded from the cache inside the cells, per run: "
              + ", ".join(f"{k} {r['numba_compiles_in_cells']} / {r['numba_loads_in_cells']}"
                          for k, r in res["runs"].items()),
              "the three runs give the same rows: " + ("yes" if res["same_rows"] else "NO")]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.campaign", description=__doc__)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--out", default="bench/results/campaign.md")
    args = ap.parse_args(argv)
    res = measure(args.seeds)
    text = render(res)
    write_text(args.out, text + "\n")
    write_json(res, str(Path(args.out).with_suffix(".json")))
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
