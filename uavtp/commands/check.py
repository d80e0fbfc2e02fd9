"""Pre-upload feasibility report of a mission, item by item.

Checks what PX4's feasibility checker refuses (commands, frames, a takeoff or landing as
MIS_TKO_LAND_REQ requires, landing last, geofence, waypoint distances, fixed-wing landing
slope; with the PX4 parameters of --params FILE, else PX4's defaults) and, with --scenario,
what the scenario forbids (d_min along every leg, the altitude band, v_max, fixed-wing turns
and climbs). Exit status 1 when the mission is not feasible. Reads .plan and QGC WPL 110 files.
"""

from __future__ import annotations

import argparse

from planner.scenario import VehicleKind


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("mission", metavar="MISSION.plan", help="QGroundControl .plan (or WPL) file")
    p.add_argument("--scenario", metavar="SCENARIO",
                   help="scenario file (TOML) to check obstacles, band and speed against")
    p.add_argument("--vehicle", choices=tuple(VehicleKind),
                   help="vehicle type (default: the scenario's, else the file's)")
    p.add_argument("--bank", type=float, default=30.0, metavar="DEG",
                   help="bank angle of fixed-wing turns, degrees (default 30)")
    p.add_argument("--params", metavar="FILE",
                   help="QGroundControl .params file: the vehicle's PX4 parameters (default: "
                        "PX4's defaults)")
    p.add_argument("--json", metavar="FILE", help="write the report as JSON ('-' for stdout)")


def run(args: argparse.Namespace) -> int:
    from flight.feasibility import check
    from flight.params_file import read_params
    from flight.plan_file import read_mission
    from planner.errors import UserError
    from uavtp.output import output_path, write_json

    if args.json and args.json != "-":
        output_path(args.json)
    if not 0.0 < args.bank < 90.0:
        raise UserError(f"--bank must be between 0 and 90 degrees, got {args.bank:g}")
    params = read_params(args.params) if args.params else None
    mission = read_mission(args.mission)
    scenario = None
    if args.scenario:
        from planner.scenario import load_scenario

        scenario = load_scenario(args.scenario)
    report = check(mission, scenario, args.vehicle, bank_deg=args.bank,
                   params=params.values if params is not None else None)
    if args.json:
        write_json(report.to_json(), args.json)
    if args.json != "-":
        against = f" against {args.scenario}" if args.scenario else ""
        print(f"{args.mission}: {len(mission.items)} mission items, {len(mission.fence)} fence "
              f"items, {len(mission.rally)} rally points ({report.vehicle}){against}")
        for note in mission.meta.get("notes", []):
            print(f"  note    {note}")
        if params is not None:
            print(f"  note    {args.params}: {len(params.values)} parameters set, "
                  f"{len(params.ignored)} the simulated vehicle does not have ignored")
        for f in report.findings:
            print(f"  {f.severity:<7} {f.code:<24} {f.message}")
        ne, nw = len(report.errors), len(report.warnings)
        tally = f"{ne} error{'s' * (ne != 1)}, {nw} warning{'s' * (nw != 1)}"
        print(f"feasible ({tally})" if report.feasible else f"NOT feasible: {tally}")
    return 0 if report.feasible else 1
