"""Does the feasibility check tell the truth? Random missions on worlds nobody tuned for,
checked by ``flight.feasibility.check`` and then flown in JSBSim whatever the verdict.

    python -m bench.flight_truth [--worlds N] [--seed S] [--jobs J] [--json FILE]

For each random scenario (:mod:`bench.random_missions`: both vehicles, 2-D and 3-D, calm and
windy) it flies several missions: the one ``uavtp plan`` writes (A* with the margin), the same
path planned at d_min alone, and doctored copies of the first (a large acceptance radius, a
DO_JUMP back to an earlier waypoint, a hold, a return to launch at the end). Each flight is
clean when it completes without a crash and without a violation. The table counts, per kind
of mission, what the check said against how the flight went: *passed but violated* must be 0
(a check that lets a bad flight through is broken); *refused but clean* shows how
conservative the check is (a check that refuses everything is not the goal).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace

from flight import mission as fm
from flight.feasibility import check
from flight.sequence import DO_JUMP
from planner import plan_scenario
from planner.files import write_json
from planner.scenario import Scenario, VehicleKind

KINDS = ("planned", "at d_min", "acceptance 60 m", "do-jump back", "hold 20 s", "rtl end")
WORLDS = [(VehicleKind.MULTIROTOR, 3), (VehicleKind.MULTIROTOR, 2), (VehicleKind.FIXED_WING, 3)]


@dataclass(frozen=True)
class Trial:
    seed: int
    vehicle: str
    ndim: int
    wind: bool
    kind: str
    feasible: bool
    clean: bool
    detail: str


def variants(scn: Scenario) -> dict[str, fm.Mission]:
    """The missions flown in one scenario, by kind (a kind is left out where it cannot be
    made, e.g. no path at d_min alone)."""
    out: dict[str, fm.Mission] = {}
    planned = plan_scenario(scn, "astar")
    if not planned.found:
        return out
    base = fm.from_plan(planned, scn)
    out["planned"] = base
    bare = plan_scenario(scn, "astar", margin=False)
    if bare.found:
        out["at d_min"] = fm.from_plan(bare, scn)
    wps = [it for it in base.items if it.command == fm.NAV_WAYPOINT]
    if len(wps) >= 3:
        mid = wps[len(wps) // 2]
        items = [replace(it, param2=60.0) if it.seq == mid.seq else it for it in base.items]
        out["acceptance 60 m"] = replace(base, items=fm.resequence(items, fm.MISSION))
        jump = fm.MissionItem(0, fm.FRAME_MISSION, DO_JUMP, param1=float(wps[1].seq),
                              param2=1.0)
        items = list(base.items)
        items.insert(items.index(wps[-1]) + 1, jump)
        out["do-jump back"] = replace(base, items=fm.resequence(items, fm.MISSION))
        items = [replace(it, param1=20.0) if it.seq == mid.seq else it for it in base.items]
        out["hold 20 s"] = replace(base, items=fm.resequence(items, fm.MISSION))
    if scn.mission.vehicle == VehicleKind.MULTIROTOR:
        out["rtl end"] = fm.from_plan(planned, scn, end="rtl")
    return out


def run_world(args: tuple[int, str, int, bool]) -> list[Trial]:
    """Every mission of one random scenario: checked, then flown."""
    from bench.random_missions import random_scenario
    from sim.flight import fly

    seed, vehicle, ndim, wind = args
    scn = random_scenario(seed, vehicle, ndim, wind)
    out = []
    for kind, m in variants(scn).items():
        rep = check(m, scn)
        flight = fly(m, scn, wind=scn.mission.wind)
        why = "; ".join(f"{v['kind']}: {v['detail']}" for v in flight.violations[:2])
        out.append(Trial(seed, str(vehicle), ndim, wind, kind, rep.feasible, flight.ok,
                         why if not flight.ok else
                         "; ".join(f.message for f in rep.errors[:2])))
    return out


def table(trials: list[Trial]) -> list[str]:
    lines = ["| missions | flown | passed, clean | passed but violated | refused but clean "
             "| refused, violated |", "|---|---|---|---|---|---|"]
    for kind in KINDS:
        ts = [t for t in trials if t.kind == kind]
        if not ts:
            continue
        c = Counter((t.feasible, t.clean) for t in ts)
        lines.append(f"| {kind} | {len(ts)} | {c[True, True]} | **{c[True, False]}** | "
                     f"{c[False, True]} | {c[False, False]} |")
    c = Counter((t.feasible, t.clean) for t in trials)
    lines.append(f"| **all** | {len(trials)} | {c[True, True]} | **{c[True, False]}** | "
                 f"{c[False, True]} | {c[False, False]} |")
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.flight_truth", description=__doc__)
    ap.add_argument("--worlds", type=int, default=40, help="random scenarios per kind of world")
    ap.add_argument("--seed", type=int, default=1, help="first seed")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", metavar="FILE")
    a = ap.parse_args(argv)
    cells = [(a.seed + k, v, nd, k % 2 == 1) for v, nd in WORLDS for k in range(a.worlds)]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=max(1, a.jobs)) as pool:
        trials = [t for ts in pool.map(run_world, cells) for t in ts]
    wall = time.perf_counter() - t0
    print(f"`python -m bench.flight_truth --worlds {a.worlds} --seed {a.seed}`: "
          f"{len(cells)} scenarios, {len(trials)} flights, {wall:.0f} s\n")
    print("\n".join(table(trials)))
    bad = [t for t in trials if t.feasible and not t.clean]
    for t in bad:
        print(f"passed but violated: seed {t.seed} {t.vehicle} {t.ndim}-D {t.kind}: "
              f"{t.detail}", file=sys.stderr)
    if a.json:
        write_json({"worlds": len(cells), "flights": len(trials), "wall_s": round(wall, 1),
                    "trials": [t.__dict__ for t in trials]}, a.json)
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
