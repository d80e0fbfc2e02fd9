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
  beside the median cell.

It also checks that the three runs give the same rows (what they found, not how fast).
"""

from __future__ import annotations

import argparse
import json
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
    starts = [r["finished_at"] - r["cell_time_s"] for r in rows]
    span = max(r["finished_at"] for r in rows) - min(starts)
    busy = sum(r["cell_time_s"] for r in rows)
    return {"cells": len(rows), "phase_s": round(span, 3), "cells_s": round(busy, 3),
            "median_cell_s": round(statistics.median(r["cell_time_s"] for r in rows), 3),
            "cells_per_minute": round(60 * len(rows) / span, 2)}


def measure(seeds: int) -> dict:
    with tempfile.TemporaryDirectory(prefix="bench-campaign-") as tmp:
        folder = Path(tmp)
        path = campaign_file(folder, seeds)
        runs = {}
        for label, engine in (("serial", []), ("1 worker", ["--workers", "1"]),
                              ("2 workers", ["--workers", "2"])):
            res = run(path, folder / label.replace(" ", "_"), engine)
            runs[label] = {**phase(res["rows"]), "wall_s": round(res["wall_s"], 2),
                           "passed": res["summary"]["passed"],
                           "found": {r["cell"]: [r.get(k) for k in FOUND] for r in res["rows"]}}
    same = len({json.dumps(r["found"], sort_keys=True) for r in runs.values()}) == 1
    one, two = runs["1 worker"], runs["2 workers"]
    overhead = (one["phase_s"] - one["cells_s"]) / one["cells"]
    return {"command": f"python -m bench.campaign --seeds {seeds}", "machine": machine(),
            "grid": {"scenarios": list(SCENARIOS), "algorithms": list(ALGORITHMS),
                     "seeds": seeds, "winds": list(WINDS)},
            "runs": {k: {x: y for x, y in v.items() if x != "found"} for k, v in runs.items()},
            "speedup_2_workers": round(two["cells_per_minute"] / one["cells_per_minute"], 3),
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
             "| engine | cells | passed | cells phase (s) | median cell (s) | cells / min | "
             "run wall (s) |", "|---|---|---|---|---|---|---|"]
    for k, r in res["runs"].items():
        lines.append(f"| {k} | {r['cells']} | {r['passed']} | {r['phase_s']:.1f} | "
                     f"{r['median_cell_s']:.2f} | {r['cells_per_minute']:.1f} | "
                     f"{r['wall_s']:.1f} |")
    lines += ["", f"second worker: {res['speedup_2_workers']:.2f} x the cells per minute of one",
              f"engine overhead per cell (1 worker): {res['overhead_per_cell_s']:.3f} s = "
              f"{res['overhead_pct_of_median']:.1f} % of the median cell",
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
