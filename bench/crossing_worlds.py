"""Worlds the re-planner has never seen: seeded crossing traffic, flown through MAVSDK (issue 18).

    python -m bench.crossing_worlds [--worlds N] [--first SEED] [--replan NAME] [--out DIR]

World k (seed ``first + k - 1``) is a block of 500-700 m x 400-500 m at 10 m nodes with two to
four static towers beside the straight route and one or two obstacles (a drone or a mast
truck, 10-15 m radius, 2-4.5 m/s, crossing at 60-120 degrees) timed to be on the straight route
when a 10 m/s multirotor passes there; none is known to the planner. Each world is planned
with the colony (``aco-apf``), then flown twice: straight in JSBSim with no re-planning (the
traffic must break d_min, or the world proves nothing) and through the mock PX4 endpoint with
MAVSDK as the ground station and the companion re-planning in flight (``--replan``); the
tlog of that flight is replayed and its moving clearance compared with the flight's.
"""

from __future__ import annotations

import argparse
import math
import random
import sys
import tempfile
import time
from pathlib import Path

from planner.files import write_text

D_MIN = 10.0
CRUISE = 10.0


def world_text(seed: int) -> str:
    """The scenario file (TOML) of world ``seed``."""
    rnd = random.Random(seed)
    w, h = rnd.choice([(600, 400), (700, 500), (500, 400)])
    y0 = round(rnd.uniform(0.35, 0.65) * h / 10) * 10
    y1 = round(rnd.uniform(0.35, 0.65) * h / 10) * 10
    alt = rnd.choice([30.0, 40.0])
    out = ["[world]", "origin = { lat = 47.397742, lon = 8.545594, alt = 488.0 }",
           f"size = [{w // 10 + 1}, {h // 10 + 1}, 13]", "resolution = 10.0", ""]
    for i in range(rnd.randint(2, 4)):  # towers 60-120 m beside the straight route
        cx = rnd.uniform(0.15, 0.85) * w
        cy = y0 + (y1 - y0) * cx / w + rnd.choice([-1, 1]) * rnd.uniform(60, 120)
        if 30 < cy < h - 30:
            out += ["[[obstacle]]", 'kind = "box"', f'name = "tower {i + 1}"',
                    f"min = [{cx - 20:.0f}, {cy - 20:.0f}, 0]",
                    f"max = [{cx + 20:.0f}, {cy + 20:.0f}, {rnd.choice([50, 70, 90])}]", ""]
    n = rnd.randint(1, 2)
    for j in range(n):
        fx = (rnd.uniform(0.3, 0.75) * w if n == 1
              else (0.35 + 0.35 * j) * w + rnd.uniform(-30, 30))
        fy = y0 + (y1 - y0) * fx / w
        t_pass = 10.0 + math.hypot(fx, fy - y0) / CRUISE  # the climb, then the cruise
        speed = rnd.uniform(2.0, 4.5)
        a = math.radians(rnd.uniform(60, 120) * rnd.choice([1, -1]))
        sx, sy = fx - math.cos(a) * speed * t_pass, fy - math.sin(a) * speed * t_pass
        ex, ey = fx + math.cos(a) * speed * 40, fy + math.sin(a) * speed * 40
        r = rnd.choice([10, 12, 15])
        if rnd.random() < 0.5:
            out += ["[[moving]]", 'kind = "sphere"', f'name = "drone {j + 1}"',
                    f"center = [{sx:.1f}, {sy:.1f}, {alt}]", f"radius = {r}",
                    f"path = [[{sx:.1f}, {sy:.1f}, {alt}], [{ex:.1f}, {ey:.1f}, {alt}]]"]
        else:
            out += ["[[moving]]", 'kind = "cylinder"', f'name = "mast truck {j + 1}"',
                    f"center = [{sx:.1f}, {sy:.1f}]", f"radius = {r}", "z = [0, 60]",
                    f"path = [[{sx:.1f}, {sy:.1f}], [{ex:.1f}, {ey:.1f}]]"]
        out += [f"speed = {speed:.2f}", 'repeat = "stop"', "known = false", ""]
    out += ["[mission]", f"start = [0.0, {y0:.1f}, {alt}]", f"goal = [{float(w)}, {y1:.1f}, {alt}]",
            "h_min = 10.0", "h_max = 110.0", "v_max = 12.0", f"d_min = {D_MIN}",
            'vehicle = "multirotor"', f"cruise_speed = {CRUISE}", "sensor_range = 80.0",
            'replan = "aco-apf"', "", "[planner]", 'algorithm = "aco-apf"', ""]
    return "\n".join(out)


def fly_world(seed: int, replan: str, folder: Path) -> dict:
    """Plan world ``seed``, fly it without and with re-planning, replay the second flight."""
    from flight.mission import from_plan
    from planner import plan_scenario
    from planner.scenario import load_scenario
    from sim.flight import fly
    from sim.px4.ground_station import fly_through_endpoint
    from sim.replay import replay

    path = folder / f"world_{seed}.toml"
    write_text(path, world_text(seed))
    scenario = load_scenario(path)
    mission = from_plan(plan_scenario(scenario), scenario)
    bare = fly(mission, scenario, replan="none")
    tlog = folder / f"world_{seed}.tlog"
    flown, _ = fly_through_endpoint(mission, scenario, "mavsdk", tlog=str(tlog), replan=replan)
    again = replay(tlog, scenario).report
    return {"seed": seed, "moving": len(scenario.moving),
            "bare_ok": bare.ok, "bare_min_moving_m": bare.min_moving_clearance_m,
            "bare_kinds": sorted({v["kind"] for v in bare.violations}),
            "ok": flown.ok, "violations": len(flown.violations),
            "replans": len(flown.replans),
            "braked": sum(bool(r.get("braked")) for r in flown.replans),
            "planner_s": max((r["planner_time_s"] for r in flown.replans), default=0.0),
            "min_moving_m": flown.min_moving_clearance_m,
            "replay_ok": again.ok, "replay_min_moving_m": again.min_moving_clearance_m,
            "replay_replans": len(again.replans)}


def table(rows: list[dict]) -> str:
    head = ("| world | moving | no re-planning | its min moving clearance m | with re-planning "
            "(MAVSDK) | replans (braked) | planner s (max) | min moving clearance m | "
            "replay | replay clearance m |")
    lines = [head, "|" + "---|" * 10]
    for r in rows:
        bare = "clean" if r["bare_ok"] else ", ".join(r["bare_kinds"])
        lines.append(
            f"| {r['seed']} | {r['moving']} | {bare} | {r['bare_min_moving_m']:.2f} | "
            f"{'clean' if r['ok'] else str(r['violations']) + ' violations'} | "
            f"{r['replans']} ({r['braked']}) | {r['planner_s']:.2f} | {r['min_moving_m']:.2f} | "
            f"{'clean' if r['replay_ok'] else 'FAILED'}, {r['replay_replans']} replans | "
            f"{r['replay_min_moving_m']:.2f} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.crossing_worlds", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--worlds", type=int, default=5)
    ap.add_argument("--first", type=int, default=1001, help="seed of the first world")
    ap.add_argument("--replan", default="aco-apf")
    ap.add_argument("--out", help="folder for the worlds and tlogs (default: a temporary one)")
    args = ap.parse_args(argv)
    from flight.link import quiet_mavsdk_logs

    quiet_mavsdk_logs()
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(args.out or tmp)
        folder.mkdir(parents=True, exist_ok=True)
        rows = [fly_world(args.first + k, args.replan, folder) for k in range(args.worlds)]
    print(f"`python -m bench.crossing_worlds --worlds {args.worlds} --first {args.first} "
          f"--replan {args.replan}`: {time.perf_counter() - t0:.0f} s\n")
    print(table(rows))
    bad = [r["seed"] for r in rows if r["bare_ok"] or not (r["ok"] and r["replans"])]
    print(f"\n{len(rows) - len(bad)} of {len(rows)} worlds: the traffic breaks d_min without "
          "re-planning, and the re-planned flight is clean with at least one replan"
          + (f"; not: {bad}" if bad else ""))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
