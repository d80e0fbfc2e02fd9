"""Upload a mission (mission items, geofence, rally points) to a vehicle and verify it.

After the upload every list is downloaded again and compared item by item at MAVLink
precision; any difference exits with status 1, as does a vehicle that rejects the mission
(its MISSION_ACK error and STATUSTEXT reason are printed) or does not answer.
"""

from __future__ import annotations

import argparse


def add_arguments(p: argparse.ArgumentParser) -> None:
    from flight.link import CLIENTS, DEFAULT_URL

    p.add_argument("mission", metavar="MISSION.plan", help="QGroundControl .plan (or WPL) file")
    p.add_argument("--url", default=DEFAULT_URL,
                   help=f"vehicle connection, pymavlink style (default {DEFAULT_URL})")
    p.add_argument("--client", choices=CLIENTS, default="mavsdk",
                   help="ground-station client (default mavsdk)")
    p.add_argument("--timeout", type=float, default=10.0, metavar="S",
                   help="seconds to wait for the vehicle's heartbeat (default 10)")
    p.add_argument("--json", metavar="FILE", help="write timings and the verification as JSON "
                   "('-' for stdout)")


def run(args: argparse.Namespace) -> int:
    import math

    from flight.link import quiet_mavsdk_logs, require_verified, upload_and_verify
    from flight.link_url import check_url
    from flight.plan_file import read_mission
    from planner.errors import UserError
    from uavtp.output import output_path, write_json

    if args.json and args.json != "-":
        output_path(args.json)
    if not (args.timeout > 0 and math.isfinite(args.timeout)):
        raise UserError(f"--timeout must be > 0 seconds, got {args.timeout:g}")
    check_url(args.url)
    mission = read_mission(args.mission)
    if args.client == "mavsdk":
        quiet_mavsdk_logs()
    t = upload_and_verify(mission, args.url, args.client, timeout_s=args.timeout)
    if args.json:
        write_json({"mission": args.mission, "items": len(mission.items),
                    "fence_items": len(mission.fence), "rally_points": len(mission.rally),
                    **t.to_json()}, args.json)
    if args.json != "-":
        up = sum(t.upload_s.values()) * 1e3
        down = sum(t.download_s.values()) * 1e3
        print(f"{args.mission}: uploaded {len(mission.items)} mission items, "
              f"{len(mission.fence)} fence items, {len(mission.rally)} rally points to "
              f"{args.url} with {args.client} in {up:.1f} ms; downloaded in {down:.1f} ms, "
              + ("identical" if t.ok else f"{len(t.differences)} differences"))
    require_verified(t)
    return 0
