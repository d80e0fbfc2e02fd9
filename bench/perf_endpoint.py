"""Speed of the mock PX4 endpoint: the 10-minute F450 survey of ``bench.perf_sim`` flown
through the endpoint by MAVSDK 4 at ``--speedup max``, next to ``--link none`` in the same
run (targets: >= 300x real time and >= 80 % of --link none), and a 1000-item mission
uploaded by MAVSDK (target: <= 2 s, the endpoint's feasibility check included).

    python -m bench.perf_endpoint [--runs N] [--json FILE]

The flight's wall time is the endpoint's, from the start command to the landing (the
connection, upload and arming come before it and are timed apart).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time

from bench.perf_sim import _items, multirotor_case
from flight import link as fl
from flight import mission as fm
from planner.files import write_json
from sim.flight import fly
from sim.px4.endpoint import Endpoint
from sim.px4.ground_station import fly_through_endpoint
from sim.vehicle import GeoFrame

TARGET_X = 300.0
TARGET_RATIO = 0.8
TARGET_UPLOAD_S = 2.0


def flight_row(runs: int) -> dict:
    m, scn = multirotor_case()
    best_none = best_ep = None
    for _ in range(runs):
        r = fly(m, scn)
        if best_none is None or r.wall_time_s < best_none.wall_time_s:
            best_none = r
        t0 = time.perf_counter()
        e, run = fly_through_endpoint(m, scn, "mavsdk")
        total = time.perf_counter() - t0
        if best_ep is None or e.wall_time_s < best_ep[0].wall_time_s:
            best_ep = (e, run, total)
    e, run, total = best_ep
    ratio = e.speedup / best_none.speedup
    with tempfile.TemporaryDirectory() as d:  # what recording a tlog costs
        logged, _ = fly_through_endpoint(m, scn, "mavsdk", tlog=f"{d}/f.tlog")
    return {"case": "F450 survey, MAVSDK, --speedup max", "sim_time_s": e.sim_time_s,
            "completed": e.completed and run.finished and run.landed,
            "same_flight": e.sim_time_s == best_none.sim_time_s,
            "endpoint_wall_s": e.wall_time_s, "endpoint_speedup": round(e.speedup, 1),
            "none_wall_s": best_none.wall_time_s, "none_speedup": round(best_none.speedup, 1),
            "ratio": round(ratio, 3), "session_wall_s": round(total, 3),
            "with_tlog_speedup": round(logged.speedup, 1),
            "upload_s": round(sum(run.upload_s.values()), 4),
            "meets_target": e.speedup >= TARGET_X and ratio >= TARGET_RATIO}


def upload_case(n: int = 1000):
    """A feasible ``n``-item survey in the 1 km world of the F450 case."""
    _, scn = multirotor_case()
    pts = [(50.0, 50.0, 30.0)]
    k = 0
    while len(pts) < n - 2:  # + DO_CHANGE_SPEED and NAV_LAND
        row, step = divmod(k, 40)
        x = 50.0 + 22.5 * (step if row % 2 == 0 else 39 - step)
        pts.append((x, 50.0 + 20.0 * row, 30.0))
        k += 1
    geo = GeoFrame(scn.world.origin)
    items = fm.resequence(_items(geo, pts, 12.0, 2.0), fm.MISSION)
    o = scn.world.origin
    return fm.Mission((o.lat, o.lon, o.alt), items), scn


def upload_row(runs: int) -> dict:
    m, scn = upload_case()
    times = []
    with Endpoint(scn) as ep:
        link = fl.open_link(ep.url, "mavsdk", timeout_s=10)
        try:
            for _ in range(runs):
                t0 = time.perf_counter()
                link.upload(fm.MISSION, m.items)
                times.append(time.perf_counter() - t0)
        finally:
            link.close()
        ok = fl.verify(m, fm.Mission(m.home, ep.autopilot.items), types=(fm.MISSION,)) == []
    t0 = time.perf_counter()
    from flight.feasibility import validator

    validator(m.home, scn)(fm.MISSION, m.items)
    check_s = time.perf_counter() - t0
    best = min(times)
    return {"case": f"upload {len(m.items)} items, MAVSDK", "stored_identical": ok,
            "upload_s": round(best, 3), "feasibility_check_s": round(check_s, 3),
            "meets_target": ok and best <= TARGET_UPLOAD_S}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.perf_endpoint", description=__doc__)
    ap.add_argument("--runs", type=int, default=5, help="best of N (default 5)")
    ap.add_argument("--json", metavar="FILE", help="write the rows as JSON ('-': stdout)")
    args = ap.parse_args(argv)
    fl.quiet_mavsdk_logs()
    runs = max(1, args.runs)
    flight, upload = flight_row(runs), upload_row(runs)
    if args.json:
        write_json([flight, upload], args.json)
    if args.json != "-":
        f = flight
        print(f"{f['case']}: {f['sim_time_s']:.1f} s simulated in {f['endpoint_wall_s']:.3f} s "
              f"= {f['endpoint_speedup']:.0f}x; --link none {f['none_speedup']:.0f}x; ratio "
              f"{f['ratio']:.2f} (targets {TARGET_X:.0f}x, {TARGET_RATIO:.0%}): "
              f"{'ok' if f['meets_target'] else 'MISSED'}; same flight: {f['same_flight']}; "
              f"with --tlog {f['with_tlog_speedup']:.0f}x")
        u = upload
        print(f"{u['case']}: {u['upload_s']:.3f} s (feasibility check "
              f"{u['feasibility_check_s']:.3f} s; target {TARGET_UPLOAD_S:g} s): "
              f"{'ok' if u['meets_target'] else 'MISSED'}")
    return 0 if flight["completed"] and upload["stored_identical"] else 1


if __name__ == "__main__":
    sys.exit(main())
