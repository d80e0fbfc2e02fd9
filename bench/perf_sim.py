"""Speed of ``uavtp fly --link none``: a 10-minute F450 mission and a 10-minute c172x mission,
each next to raw JSBSim stepping of the same model for the same simulated time, measured in
the same run (targets: F450 >= 300x real time, c172x >= 200x).

    python -m bench.perf_sim [--runs N] [--json FILE]

The raw baseline is ``FGFDMExec.run()`` in a bare loop with constant inputs (output off), so
the ratio fly / raw is what our controller, guidance and monitor cost on top of JSBSim.
"""

from __future__ import annotations

import argparse
import sys
import time

from flight import mission as fm
from planner.files import write_json
from planner.scenario import Scenario, VehicleKind, parse_scenario
from sim import fdm
from sim.flight import FlightReport, fly
from sim.vehicle import GeoFrame

TARGETS = {VehicleKind.MULTIROTOR: 300.0, VehicleKind.FIXED_WING: 200.0}


def _items(geo: GeoFrame, pts: list[tuple[float, float, float]], speed: float,
           accept: float) -> list[fm.MissionItem]:
    def at(seq: int, cmd: int, p: tuple[float, float, float], **kw) -> fm.MissionItem:
        lat, lon, _ = geo.geodetic(p[0], p[1], 0.0)
        return fm.MissionItem(seq, fm.FRAME_GLOBAL_RELATIVE_ALT_INT, cmd, x=round(lat * 1e7),
                              y=round(lon * 1e7), z=p[2], **kw)

    items = [at(0, fm.NAV_TAKEOFF, pts[0]),
             fm.MissionItem(1, fm.FRAME_MISSION, fm.DO_CHANGE_SPEED, param1=1.0,
                            param2=speed, param3=-1.0)]
    for p in pts[1:]:
        items.append(at(len(items), fm.NAV_WAYPOINT, p, param2=accept))
    items.append(at(len(items), fm.NAV_LAND, (pts[-1][0], pts[-1][1], 0.0)))
    return items


def multirotor_case() -> tuple[fm.Mission, Scenario]:
    """A survey of a 1 km square at 12 m/s: seven 900 m lines, ~10 minutes in all."""
    scn = parse_scenario({
        "world": {"size": [101, 101, 8], "resolution": 10.0},
        "mission": {"start": [50, 50, 30], "goal": [950, 950, 30], "h_min": 10.0,
                    "h_max": 60.0, "v_max": 12.0, "d_min": 5.0, "cruise_speed": 12.0}},
        "<bench multirotor>")
    pts = [(50.0, 50.0, 30.0)]
    for k, y in enumerate(range(50, 651, 100)):
        xs = (50.0, 950.0) if k % 2 == 0 else (950.0, 50.0)
        pts += [(xs[0], float(y), 30.0), (xs[1], float(y), 30.0)]
    geo = GeoFrame(scn.world.origin)
    o = scn.world.origin
    return fm.Mission((o.lat, o.lon, o.alt), tuple(_items(geo, pts, 12.0, 2.0))), scn


def fixed_wing_case() -> tuple[fm.Mission, Scenario]:
    """A 6 km square circuit and a straight-in landing at 40 m/s, ~10 minutes."""
    scn = parse_scenario({
        "world": {"size": [81, 81, 8], "resolution": 100.0},
        "mission": {"start": [1000, 1000, 300], "goal": [1000, 3000, 300], "h_min": 100.0,
                    "h_max": 700.0, "v_max": 55.0, "d_min": 100.0, "cruise_speed": 40.0,
                    "vehicle": "fixed-wing"}}, "<bench fixed-wing>")
    pts = [(1000.0, 1000.0, 300.0), (7000.0, 1000.0, 300.0), (7000.0, 7000.0, 400.0),
           (1000.0, 7000.0, 300.0), (1000.0, 3500.0, 200.0)]
    geo = GeoFrame(scn.world.origin)
    o = scn.world.origin
    items = _items(geo, pts, 40.0, 10.0)
    lat, lon, _ = geo.geodetic(1000.0, 200.0, 0.0)
    items[-1] = fm.MissionItem(items[-1].seq, fm.FRAME_GLOBAL_RELATIVE_ALT_INT, fm.NAV_LAND,
                               x=round(lat * 1e7), y=round(lon * 1e7), z=0.0)
    return fm.Mission((o.lat, o.lon, o.alt), tuple(items), vehicle=VehicleKind.FIXED_WING), scn


def raw_jsbsim(model: str, sim_time: float, dt: float = 1.0 / 120.0) -> float:
    """Wall seconds for JSBSim alone to step ``model`` through ``sim_time`` seconds."""
    f = fdm.load_aircraft(model, dt)
    f["ic/h-agl-ft"] = 1000.0
    if model == "c172x":
        f["ic/vt-kts"] = 78.0
    f.run_ic()
    if model == "F450":
        f["fcs/ScasEngage"] = 1.0
        f["fcs/throttle-cmd-norm"] = 0.417
    else:
        f["propulsion/set-running"] = -1
        f["fcs/mixture-cmd-norm"] = 1.0
        f["fcs/throttle-cmd-norm"] = 0.65
    run = f.run
    n = int(round(sim_time / dt))
    t0 = time.perf_counter()
    for _ in range(n):
        run()
    return time.perf_counter() - t0


def measure(kind: str, runs: int = 1) -> dict:
    m, scn = multirotor_case() if kind == VehicleKind.MULTIROTOR else fixed_wing_case()
    model = "F450" if kind == VehicleKind.MULTIROTOR else "c172x"
    best_fly: FlightReport | None = None
    best_raw = float("inf")
    for _ in range(runs):
        r = fly(m, scn, kind)
        if best_fly is None or r.wall_time_s < best_fly.wall_time_s:
            best_fly = r
        best_raw = min(best_raw, raw_jsbsim(model, r.sim_time_s))
    r = best_fly
    raw_x = r.sim_time_s / best_raw
    return {"vehicle": kind, "model": model, "completed": r.completed,
            "items": f"{r.items_reached}/{r.items_total}", "sim_time_s": r.sim_time_s,
            "fly_wall_s": round(r.wall_time_s, 3), "fly_speedup": round(r.speedup, 1),
            "raw_wall_s": round(best_raw, 3), "raw_speedup": round(raw_x, 1),
            "fly_over_raw": round(r.speedup / raw_x, 3),
            "overhead_us_per_step": round((r.wall_time_s - best_raw) / (r.sim_time_s * 120)
                                          * 1e6, 2),
            "target": TARGETS[kind], "meets_target": r.speedup >= TARGETS[kind],
            "track_rms_m": r.track_rms_m, "violations": len(r.violations)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.perf_sim", description=__doc__)
    ap.add_argument("--runs", type=int, default=3, help="best of N (default 3)")
    ap.add_argument("--json", metavar="FILE", help="write the rows as JSON ('-': stdout)")
    args = ap.parse_args(argv)
    rows = [measure(k, max(1, args.runs)) for k in tuple(VehicleKind)]
    if args.json:
        write_json(rows, args.json)
    if args.json != "-":
        print(f"{'vehicle':<11} {'sim s':>7} {'fly x':>8} {'raw x':>8} {'fly/raw':>8} "
              f"{'+us/step':>9} {'target':>7}  ok  track rms")
        for r in rows:
            print(f"{r['vehicle']:<11} {r['sim_time_s']:7.1f} {r['fly_speedup']:8.1f} "
                  f"{r['raw_speedup']:8.1f} {r['fly_over_raw']:8.3f} "
                  f"{r['overhead_us_per_step']:9.2f} {r['target']:7.0f}  "
                  f"{'yes' if r['meets_target'] else 'NO ':<3} {r['track_rms_m']:.2f} m")
    return 0 if all(r["completed"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
