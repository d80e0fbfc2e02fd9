"""Fly a mission in JSBSim and report how it went (docs/formats.md §3).

--link mavsdk (the default) or pymavlink flies it the way a ground station does: the mock
PX4 endpoint starts in this process, the client uploads the mission, fence and rally points
(the endpoint checks them against the scenario and refuses an infeasible mission, exit 1),
downloads them to compare, arms, starts the mission and follows it to landing and disarm;
--tlog then records every MAVLink message in and out. --link none flies the mission
straight in the simulator. Either way it is the F450 quadcopter or the c172x, each with
PX4-like guidance, in lockstep and far faster than real time, and the same flight. The report
gives the items reached, sim and wall time, speed-up, the smallest clearance to the
scenario's obstacles, altitude extremes, top ground speed, the track error against the
planned legs and every violated constraint. Exit status 1 when the flight crashed, did not
finish, or violated a constraint.

With moving obstacles in the scenario (``[[moving]]``), the companion computer re-plans in
flight with ``--replan NAME`` (default: the scenario's ``[mission] replan``; ``none``: never)
when what its sensor sees would cross the remaining route, and uploads the new remaining
mission as PX4 takes one in flight (:mod:`sim.companion`); the report gains every replan and
the smallest clearance to the moving obstacles.
"""

from __future__ import annotations

import argparse

from planner.scenario import VehicleKind

LINKS = ("mavsdk", "pymavlink", "none")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("mission", metavar="MISSION.plan", help="QGroundControl .plan (or WPL) file")
    p.add_argument("--scenario", metavar="SCENARIO",
                   help="scenario file (TOML): the world and constraints to fly against "
                        "(default: an open world around the plan's home)")
    p.add_argument("--vehicle", choices=tuple(VehicleKind),
                   help="vehicle (default: the scenario's)")
    p.add_argument("--link", choices=LINKS, default="mavsdk",
                   help="mavsdk (default) or pymavlink: through the mock PX4 endpoint with "
                        "that client; none: straight in JSBSim")
    p.add_argument("--wind", metavar="SPEED[@FROM][:TURB]",
                   help="steady wind in m/s blowing from FROM degrees true, with Dryden "
                        "turbulence none|light|moderate|severe, e.g. 6@270:moderate")
    p.add_argument("--seed", type=int, default=1, help="turbulence seed (default 1)")
    p.add_argument("--replan", metavar="NAME|none",
                   help="the companion's in-flight re-planner for moving obstacles: a planner "
                        "algorithm or none (default: the scenario's [mission] replan)")
    p.add_argument("--tlog", metavar="FILE", help="record the flight's telemetry as a .tlog")
    p.add_argument("--start-time", metavar="ISO8601",
                   help="UTC date and time the flight starts at, for the vehicle's clock and "
                        "the tlog's stamps (default: now), e.g. 2026-12-17T10:00:00Z")
    p.add_argument("--json", metavar="FILE", help="write the report as JSON ('-' for stdout)")
    p.add_argument("--plot", metavar="FILE.png",
                   help="draw planned vs flown path, altitude and speed profiles")
    p.add_argument("--quiet", action="store_true", help="no progress bar, no summary")


def run(args: argparse.Namespace) -> int:
    from flight.plan_file import read_mission
    from planner.files import write_to_path
    from planner.scenario import load_scenario
    from sim.companion_flight import replanner_name
    from sim.flight import Wind, fly
    from sim.px4.clock import parse_start_time
    from uavtp.output import ProgressBar, output_path, write_json

    for target in (args.json, args.plot, args.tlog):
        if target and target != "-":
            output_path(target)
    wind = Wind.parse(args.wind, args.seed) if args.wind else None
    start = parse_start_time(args.start_time)
    mission = read_mission(args.mission)
    if args.scenario:
        scenario = load_scenario(args.scenario)
    else:
        from flight.open_world import open_scenario

        scenario = open_scenario(mission, args.vehicle, args.mission)
    vehicle = args.vehicle or scenario.mission.vehicle
    replanner_name(scenario, args.replan)  # a bad name: one line before anything flies
    if args.link == "none":
        with ProgressBar("flying", enabled=not args.quiet) as bar:
            report = fly(mission, scenario, vehicle, wind, link=args.link, progress=bar,
                         replan=args.replan)
        if args.tlog:
            from sim.telemetry import write_tlog

            write_to_path(args.tlog, lambda p: write_tlog(p, report, scenario.world, mission,
                                                          start_time=start,
                                                          moving=scenario.moving))
    else:
        from sim.px4.ground_station import fly_through_endpoint

        if args.link == "mavsdk":
            from flight.link import quiet_mavsdk_logs

            quiet_mavsdk_logs()
        with ProgressBar("flying", enabled=not args.quiet) as bar:
            report, _ = fly_through_endpoint(mission, scenario, args.link, vehicle=vehicle,
                                             wind=wind, tlog=args.tlog, progress=bar,
                                             start_time=start, replan=args.replan)
    if args.plot:
        from sim.plot import flight_figure

        m = scenario.mission
        write_to_path(args.plot, lambda p: flight_figure(
            scenario.world, report.samples, report.planned, p, h_min=m.h_min, h_max=m.h_max,
            v_max=m.v_max, violations=report.violations,
            title=f"{args.mission} ({report.vehicle})", moving=scenario.moving))
    if args.json:
        write_json(report.to_json(), args.json)
    if not args.quiet and args.json != "-":
        _summary(args, report)
    return 0 if report.ok else 1


def _summary(args: argparse.Namespace, r) -> None:
    verdict = ("crashed: " + (r.crash_reason or "") if r.crashed
               else "completed" if r.completed else "NOT completed")
    where = args.scenario or "an open world around its home"
    print(f"{args.mission}: {r.vehicle} over {where}, link {r.link}: {verdict}")
    print(f"  items {r.items_reached}/{r.items_total}, {r.sim_time_s:.1f} s simulated in "
          f"{r.wall_time_s:.2f} s ({r.speedup:.0f}x real time)")
    clear = "-" if r.min_clearance_m is None else f"{r.min_clearance_m:.2f} m"
    print(f"  min clearance {clear}, altitude {r.min_altitude_m:.1f}..{r.max_altitude_m:.1f} "
          f"m, max ground speed {r.max_ground_speed_mps:.2f} m/s")
    print(f"  track error rms {r.track_rms_m:.2f} m, max {r.track_max_m:.2f} m")
    if r.min_moving_clearance_m is not None:
        print(f"  min clearance to moving obstacles {r.min_moving_clearance_m:.2f} m, "
              f"{len(r.replans)} replan{'s' * (len(r.replans) != 1)}")
    for p in r.replans:
        print(f"  t={p['t']:8.2f} s  replan     {p['action']}: {p['reason']} "
              f"({p['planner_time_s']:.2f} s, {p['items']} items)")
    for v in r.violations:
        print(f"  t={v['t']:8.2f} s  {v['kind']:<10} {v['detail']}")
    print("no violations" if not r.violations else f"{len(r.violations)} violation"
          f"{'s' * (len(r.violations) != 1)}")
