"""Validate and summarise a scenario: nodes, occupied and traversable share, start/goal clearance.

--npy saves the traversable mask (bool, shape = world.size, indexed [i, j(, k)]) in the .npy
format, under exactly the name given.
"""

from __future__ import annotations

import argparse


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", metavar="SCENARIO", help="scenario file (TOML)")
    p.add_argument("--json", metavar="FILE", help="write the summary as JSON ('-' for stdout)")
    p.add_argument("--npy", metavar="FILE", help="save the traversable mask as a .npy file")
    p.add_argument("--plot", metavar="FILE.png", help="draw the world")


def summary(scn) -> dict:
    import numpy as np

    from planner.api import reachable
    from planner.lattice import Lattice

    w = scn.world
    lat = Lattice(w, scn.constraints)
    n = int(w.occupied.size)
    occ = int(w.occupied.sum())
    trav = int(lat.traversable.sum())

    def end(p, node):
        c = float(w.clearance[node])
        return {"position_m": list(map(float, p)), "node": list(node),
                "clearance_m": c if np.isfinite(c) else None}

    return {
        "scenario": scn.source,
        "ndim": w.ndim,
        "size": list(w.shape),
        "resolution_m": w.resolution,
        "extent_m": [float(v) for v in w.extent],
        "origin": {"lat": w.origin.lat, "lon": w.origin.lon, "alt": w.origin.alt},
        "altitude_m": w.altitude,
        "obstacles": len(w.obstacles),
        "map": w.map_name,
        "nodes": n,
        "occupied": occ,
        "occupied_pct": round(100.0 * occ / n, 4),
        "traversable": trav,
        "traversable_pct": round(100.0 * trav / n, 4),
        "constraints": {"h_min": scn.mission.h_min, "h_max": scn.mission.h_max,
                        "d_min": scn.mission.d_min, "v_max": scn.mission.v_max},
        "start": end(scn.mission.start, scn.start_node),
        "goal": end(scn.mission.goal, scn.goal_node),
        "reachable": bool(reachable(lat, scn.start_node, scn.goal_node)),
    }


def run(args: argparse.Namespace) -> int:
    from planner.scenario import load_scenario
    from uavtp.output import output_path, write_json

    for target in (args.json, args.npy, args.plot):
        if target and target != "-":
            output_path(target)
    scn = load_scenario(args.scenario)
    s = summary(scn)
    if args.npy:
        from planner.files import write_npy
        from planner.lattice import traversable_mask

        write_npy(args.npy, traversable_mask(scn.world, scn.constraints))
    if args.plot:
        from planner.lattice import traversable_mask
        from planner.plot import world_figure

        world_figure(scn.world, args.plot, start=scn.mission.start, goal=scn.mission.goal,
                     traversable=traversable_mask(scn.world, scn.constraints),
                     title=scn.source)
    if args.json:
        write_json(s, args.json)
    if args.json != "-":
        size = " x ".join(map(str, s["size"]))
        print(f"{s['scenario']}: {s['ndim']}-D world, {size} nodes at {s['resolution_m']:g} m "
              f"({' x '.join(f'{v:g}' for v in s['extent_m'])} m), {s['obstacles']} "
              f"obstacle{'' if s['obstacles'] == 1 else 's'}"
              + (f", map {s['map']}" if s["map"] else ""))
        print(f"  occupied {s['occupied']} ({s['occupied_pct']:.2f} %), traversable "
              f"{s['traversable']} ({s['traversable_pct']:.2f} %)")
        for k in ("start", "goal"):
            e = s[k]
            c = "inf" if e["clearance_m"] is None else f"{e['clearance_m']:.2f} m"
            print(f"  {k} {tuple(e['position_m'])} node {tuple(e['node'])}, clearance {c}")
        print(f"  goal {'reachable' if s['reachable'] else 'NOT reachable'} from the start")
    return 0
