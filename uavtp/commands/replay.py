"""Check a recorded flight (.tlog) again, offline, against a scenario.

Reads the log with pymavlink (ours from `uavtp fly --tlog`, or any PX4 / ArduPilot tlog with
GLOBAL_POSITION_INT), rebuilds the path flown from arming to disarm in the scenario's frame
and runs every in-flight check again: clearance to the obstacles along the whole path
(between position fixes too), the altitude band, ground speed against v_max, the geofence,
the items reached in order, and the track error per leg against the mission (--mission, or
the mission transferred in the log). --json writes the `uavtp fly --json` report plus a row
per leg; --plot draws the flown and planned paths over the obstacles in 3-D beside the
altitude and speed profiles. Exit status 1 when a check fails, 2 for bad input.
"""

from __future__ import annotations

import argparse


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("tlog", metavar="FLIGHT.tlog", help="MAVLink telemetry log of the flight")
    p.add_argument("--scenario", metavar="SCENARIO", required=True,
                   help="scenario file (TOML): the world and constraints to check against")
    p.add_argument("--mission", metavar="MISSION.plan",
                   help="the mission flown (.plan or WPL; default: the one in the log)")
    p.add_argument("--json", metavar="FILE", help="write the report as JSON ('-' for stdout)")
    p.add_argument("--plot", metavar="FILE.png",
                   help="draw flown vs planned path in 3-D, altitude and speed profiles")
    p.add_argument("--quiet", action="store_true", help="no summary")


def run(args: argparse.Namespace) -> int:
    from planner.scenario import load_scenario
    from sim.replay import replay
    from uavtp.output import output_path, write_json

    for target in (args.json, args.plot):
        if target and target != "-":
            output_path(target)
    scenario = load_scenario(args.scenario)
    mission = None
    if args.mission:
        from flight.plan_file import read_mission

        mission = read_mission(args.mission)
    result = replay(args.tlog, scenario, mission)
    if args.plot:
        plot(args.plot, result, scenario, title=f"{args.tlog}: replay")
    if args.json:
        write_json(result.to_json(), args.json)
    if not args.quiet and args.json != "-":
        print("\n".join(summary(result, scenario, args.tlog)))
    return 0 if result.ok else 1


def plot(target: str, result, scenario, title: str = "") -> None:
    from planner.files import write_to_path
    from sim.plot import flight_figure

    r, m = result.report, scenario.mission
    write_to_path(target, lambda p: flight_figure(
        scenario.world, r.samples, r.planned, p, h_min=m.h_min, h_max=m.h_max, v_max=m.v_max,
        violations=r.violations, title=title, view="3d", moving=scenario.moving))


def summary(result, scenario, name: str) -> list[str]:
    """The human summary of a replay: verdict, numbers against the limits, legs, violations."""
    r, m = result.report, scenario.mission
    state = ("crashed: " + (r.crash_reason or "") if r.crashed
             else "completed" if r.completed else "NOT completed")
    lines = [f"{name}: {r.vehicle} over {scenario.source}, mission from "
             f"{'the log' if result.mission_source == 'log' else 'the file given'}: {state}",
             f"  items {r.items_reached}/{r.items_total}, {r.sim_time_s:.1f} s flown, "
             f"replayed in {r.wall_time_s:.2f} s"]
    clear = "-" if r.min_clearance_m is None else f"{r.min_clearance_m:.2f} m"
    lines.append(f"  min clearance {clear} (d_min {m.d_min:g} m), altitude "
                 f"{r.min_altitude_m:.1f}..{r.max_altitude_m:.1f} m (band {m.h_min:g}.."
                 f"{m.h_max:g} m), max ground speed {r.max_ground_speed_mps:.2f} m/s "
                 f"(v_max {m.v_max:g} m/s)")
    lines.append(f"  track error rms {r.track_rms_m:.2f} m, max {r.track_max_m:.2f} m")
    if r.min_moving_clearance_m is not None:
        lines.append(f"  min clearance to moving obstacles {r.min_moving_clearance_m:.2f} m "
                     f"(d_min {m.d_min:g} m), {len(r.replans)} replan"
                     f"{'s' * (len(r.replans) != 1)} in the log")
    for p in r.replans:
        lines.append(f"  t={p['t']:8.2f} s  replan     {p['action']}: {p['reason']} "
                     f"({p['planner_time_s']:.2f} s, {p['items']} items)")
    if result.legs:
        lines.append("  item  command    planned    flown  track rms   max  clearance  "
                     "reached")
    for leg in result.legs:
        def f(v, unit=""):
            return "-" if v is None else f"{v:.2f}{unit}"
        at = f"{leg['t_reached']:.1f} s" if leg["reached"] else "no"
        lines.append(f"  {leg['item']:>4}  {leg['command']:<9} {leg['planned_m']:>7.1f} m "
                     f"{leg['flown_m']:>6.1f} m {f(leg['track_rms_m']):>8} "
                     f"{f(leg['track_max_m']):>6} {f(leg['min_clearance_m']):>9}  {at}")
    for note in result.notes:
        lines.append(f"  note: {note}")
    for v in r.violations:
        lines.append(f"  t={v['t']:8.2f} s  {v['kind']:<10} {v['detail']}")
    n = len(r.violations)
    if result.ok:
        lines.append("PASS: every check holds")
    else:
        why = [f"{n} violation{'s' * (n != 1)}"] if n else []
        if not r.completed and not r.crashed:
            why.append(f"{r.items_total - r.items_reached} item"
                       f"{'s' * (r.items_total - r.items_reached != 1)} not reached")
        lines.append("FAIL: " + ", ".join(why or ["not completed"]))
    return lines
