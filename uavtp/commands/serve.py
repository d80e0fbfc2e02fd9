"""Run the mock PX4 endpoint: a simulated vehicle (sysid 1, compid 1) that QGroundControl,
MAVSDK, MAVProxy or pymavlink talk to over MAVLink 2 on UDP, and that flies in JSBSim.

Uploads of missions, geofences and rally points are checked against the scenario before
they replace the stored ones (a rejected upload keeps the old mission; its MISSION_ACK says
why, and so does a STATUSTEXT naming the item). Arm, set AUTO.MISSION (or MISSION_START) and
the vehicle flies; arm and take off without a mission, land, RTL, reposition and speed
commands work too. Ground stations read and set its PX4 parameters over the parameter
protocol (--params FILE starts it with a QGroundControl .params file's values). Telemetry is
in simulated time, at --speedup times real time ('max': as fast as the machine allows while
the vehicle is under way). It listens on loopback unless --listen says otherwise; with
--signing-key only MAVLink 2-signed messages are obeyed. Ctrl-C stops it and prints what it
did.
"""

from __future__ import annotations

import argparse
import signal
import sys

from planner.scenario import VehicleKind


def add_arguments(p: argparse.ArgumentParser) -> None:
    from sim.px4.endpoint import DEFAULT_LISTEN

    p.add_argument("scenario", metavar="SCENARIO", help="scenario file (TOML)")
    p.add_argument("--listen", default=DEFAULT_LISTEN, metavar="udpin:HOST:PORT",
                   help=f"udpin:HOST:PORT waits for ground stations (default {DEFAULT_LISTEN}, "
                        "loopback only); udpout:HOST:PORT sends to one (QGroundControl: "
                        "udpout:127.0.0.1:14550)")
    p.add_argument("--vehicle", choices=tuple(VehicleKind),
                   help="vehicle (default: the scenario's)")
    p.add_argument("--speedup", default="1", metavar="X|max",
                   help="simulated seconds per wall second, or max (default 1)")
    p.add_argument("--tlog", metavar="FILE", help="record every message in and out (.tlog)")
    p.add_argument("--start-time", metavar="ISO8601",
                   help="UTC date and time the vehicle's clock starts at (SYSTEM_TIME, the "
                        "tlog's stamps; default: now), e.g. 2026-12-17T10:00:00Z")
    p.add_argument("--signing-key", metavar="HEX",
                   help="64 hex digits: require MAVLink 2 signing with this key")
    p.add_argument("--wind", metavar="SPEED[@FROM][:TURB]",
                   help="steady wind and Dryden turbulence, e.g. 6@270:moderate")
    p.add_argument("--seed", type=int, default=1, help="turbulence seed (default 1)")
    p.add_argument("--params", metavar="FILE",
                   help="QGroundControl .params file: the vehicle's PX4 parameters at start "
                        "(default: PX4's defaults; ground stations may change them)")


def run(args: argparse.Namespace) -> int:
    from flight.link import mavsdk_url
    from flight.params_file import read_params
    from planner.scenario import load_scenario
    from sim.flight import Wind
    from sim.px4.clock import parse_start_time
    from sim.px4.endpoint import Endpoint, parse_key, parse_listen, parse_speedup
    from uavtp.output import output_path

    parse_listen(args.listen)
    speedup = parse_speedup(args.speedup)
    key = parse_key(args.signing_key) if args.signing_key is not None else None
    wind = Wind.parse(args.wind, args.seed) if args.wind else None
    start = parse_start_time(args.start_time)
    if args.tlog:
        output_path(args.tlog)
    params = read_params(args.params) if args.params else None
    scenario = load_scenario(args.scenario)
    ep = Endpoint(scenario, listen=args.listen, vehicle=args.vehicle, speedup=speedup,
                  tlog=args.tlog, signing_key=key, wind=wind, start_time=start,
                  params=params.values if params is not None else None)
    ap = ep.autopilot
    pace = "as fast as possible" if speedup == float("inf") else f"{speedup:g}x real time"
    print(f"uavtp serve: {args.scenario}: PX4 {ap.kind} (sysid 1) on {ep.listen}, {pace}"
          + (", signing required" if key else "") + f"; ground stations connect with "
          f"{ep.url} (MAVSDK: {mavsdk_url(ep.url)}); Ctrl-C stops", file=sys.stderr,
          flush=True)
    if params is not None:
        print(f"uavtp serve: {args.params}: {len(params.values)} parameters set, "
              f"{len(params.ignored)} the simulated vehicle does not have ignored",
              file=sys.stderr, flush=True)

    def stop(signum, frame) -> None:
        ep.stop()

    old = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        ep.serve_forever()
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        ep.close()
    st = ep.stats
    refused = sum(ep.refused.values())
    print(f"uavtp serve: stopped after {ap.t:.1f} s simulated: {st['received']} messages in, "
          f"{st['sent']} out, {st['bad_data']} garbage, {st['wrong_target']} for other "
          f"vehicles, {refused} refused unsigned; {ap.flights} mission"
          f"{'s' * (ap.flights != 1)} flown", file=sys.stderr)
    return 0
