"""How steep the simulated fixed-wing (JSBSim's c172x) climbs to a waypoint, by airspeed: the
data the feasibility check limits climbs by (``flight/fw_climb.json``, read by
:func:`flight.climb.climb_rate`).

    python -m bench.climb [--out flight/fw_climb.json] [--jobs N]

FW_T_CLMB_MAX (4 m/s) is the c172x's climb at its trim airspeed; slower it climbs less (near
its 28 m/s minimum airspeed about 2.5 m/s): a leg climbing at 4 m/s there is flown below its
slope, the waypoint is reached too low and the aircraft circles it (PX4 keeps a waypoint
until the altitude acceptance is met too). For each airspeed of the grid the mission is the
one ``uavtp plan`` writes (``flight.mission.from_plan``) for three waypoints in an empty
world: a 3 km leg climbing at the angle tried, then a level leg on; flown calm, at two
heights (the c172x climbs less in thinner air). The angle kept is the steepest on a 0.1 deg
grid (by bisection) flown with no violation at both heights (the track monitor flags the
circling). ``climb_mps`` is v sin(angle), less the safety margin ``MARGIN``.
"""

from __future__ import annotations

import argparse
import datetime
import math
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from flight.px4_params import airspeeds, climb_rates
from planner.files import write_json
from planner.result import PlanResult
from planner.scenario import VehicleKind, parse_scenario

SPEEDS = (28.0, 31.0, 34.0, 37.0, 40.0, 44.0, 48.0, 52.0, 55.0)  # FW_AIRSPD_MIN to _MAX
HEIGHTS = (200.0, 700.0)  # m above the 488 m origin of the bundled worlds
LEG_M = 3000.0
LOW_DEG = 2.0  # flown at every speed (checked, not assumed)
STEP_DEG = 0.1
MARGIN = 0.1  # m/s taken off the steepest climb flown


def _flies(args: tuple[float, float, float]) -> bool:
    """Whether the climb at ``deg`` and airspeed ``v`` from ``h`` m is flown clean."""
    from flight.mission import from_plan
    from sim.flight import fly

    v, deg, h = args
    dz = LEG_M * math.tan(math.radians(deg))
    scn = parse_scenario({
        "world": {"origin": {"lat": 47.397742, "lon": 8.545594, "alt": 488.0},
                  "size": [81, 41, 14], "resolution": 100.0},
        "mission": {"start": [500.0, 2000.0, h], "goal": [7500.0, 2000.0, h],
                    "h_min": 50.0, "h_max": 1300.0, "v_max": 60.0, "d_min": 0.0,
                    "vehicle": "fixed-wing", "cruise_speed": v},
    }, "climb.toml")
    wps = np.array([[500.0, 2000.0, h], [500.0 + LEG_M, 2000.0, h + dz],
                    [7500.0, 2000.0, h + dz]])
    plan = PlanResult(algorithm="climb", seed=0, found=True,
                      grid_path=np.zeros((0, 3), dtype=np.int64), waypoints=wps)
    r = fly(from_plan(plan, scn), scn, VehicleKind.FIXED_WING)
    return r.completed and not r.violations


def steepest(v: float, jobs: int) -> float:
    """The steepest climb angle (deg, on the grid) flown clean at airspeed ``v`` at every
    height, by bisection between LOW_DEG and the angle of FW_T_CLMB_MAX."""
    top = math.degrees(math.asin(min(1.0, climb_rates(VehicleKind.FIXED_WING)[0] / v)))
    lo, hi = round(LOW_DEG / STEP_DEG), math.floor(top / STEP_DEG + 1e-9)
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        def clean(k: int) -> bool:
            return all(pool.map(_flies, [(v, k * STEP_DEG, h) for h in HEIGHTS]))

        if not clean(lo):
            raise RuntimeError(f"the c172x does not climb {LOW_DEG} deg at {v:g} m/s")
        if clean(hi):
            return hi * STEP_DEG
        while hi - lo > 1:  # clean at lo, not at hi
            mid = (lo + hi) // 2
            lo, hi = (mid, hi) if clean(mid) else (lo, mid)
    return lo * STEP_DEG


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.climb", description=__doc__)
    ap.add_argument("--out", default="flight/fw_climb.json")
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args(argv)
    lo, hi = airspeeds(VehicleKind.FIXED_WING)[0], airspeeds(VehicleKind.FIXED_WING)[-1]
    t0 = time.perf_counter()
    rows = []
    for v in SPEEDS:
        deg = steepest(v, a.jobs)
        rate = v * math.sin(math.radians(deg)) - MARGIN
        rows.append((v, deg, rate))
        print(f"{v:5.1f} m/s: {deg:4.1f} deg flown clean, {rate:.2f} m/s kept", flush=True)
    wall = time.perf_counter() - t0
    write_json({"what": "steepest climb the simulated c172x flies clean, by airspeed "
                        "(python -m bench.climb)",
                "measured": datetime.date.today().isoformat(), "wall_s": round(wall, 1),
                "airspeed_range": [lo, hi], "heights_m": list(HEIGHTS), "margin_mps": MARGIN,
                "airspeeds": [r[0] for r in rows], "angle_deg": [round(r[1], 1) for r in rows],
                "climb_mps": [round(r[2], 3) for r in rows]}, a.out)
    print(f"{len(rows)} airspeeds in {wall:.0f} s -> {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
