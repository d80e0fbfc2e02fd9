"""What ``uavtp world`` and ``uavtp plan`` do with a scenario file, through the library they
are built on (the campaign imports nothing of the command line): the same calls, the same
files written, and the exit status the command line would give. A user error the command
line would print as more than one line, or any other exception, propagates: the campaign
files the input as a crash. ``tests/reliability/test_fuzz.py`` runs ``python -m uavtp plan``
on files of the campaign to hold the two together (docs/formats.md §2, §3)."""

from __future__ import annotations

import math
from pathlib import Path

from flight.aircraft import shape
from flight.mission import from_plan
from flight.plan_file import write_plan
from planner import plan_scenario
from planner.api import reachable
from planner.errors import UserError
from planner.files import write_json
from planner.lattice import Lattice
from planner.scenario import load_scenario
from reliability.outcomes import one_line


class Refused(UserError):
    """The planner ran and found no path, or none the aircraft can fly: ``uavtp plan``
    prints one line and exits 1."""

    exit_status = 1


def exit_status(error: UserError) -> int:
    """The command line's exit status for ``error``; re-raised if its message is not the one
    line the command line promises."""
    if not one_line(str(error)):
        raise error
    return error.exit_status


def world_status(scenario: str | Path, json_path: Path) -> int:
    """``uavtp world SCENARIO --json FILE``: the lattice, the traversable count, the
    clearance at the start and goal and whether the goal is reachable, with every number the
    summary gives written as JSON; the exit status."""
    try:
        scn = load_scenario(str(scenario))
        w, m = scn.world, scn.mission
        lat = Lattice(w, scn.constraints)
        clearance = [float(w.clearance[node]) for node in (scn.start_node, scn.goal_node)]
        write_json({"nodes": int(w.occupied.size), "occupied": int(w.occupied.sum()),
                    "traversable": int(lat.traversable.sum()),
                    "extent_m": [float(v) for v in w.extent], "resolution_m": w.resolution,
                    "origin": [w.origin.lat, w.origin.lon, w.origin.alt],
                    "altitude_m": w.altitude, "constraints": [m.h_min, m.h_max, m.d_min,
                                                              m.v_max],
                    "start_m": [float(v) for v in m.start],
                    "goal_m": [float(v) for v in m.goal],
                    "clearance_m": [c if math.isfinite(c) else None for c in clearance],
                    "reachable": bool(reachable(lat, scn.start_node, scn.goal_node))},
                   str(json_path))
    except UserError as e:
        return exit_status(e)
    return 0


def plan_status(scenario: str | Path, algorithm: str | None = None,
                options: dict[str, object] | None = None, json_path: Path | None = None,
                plan_path: Path | None = None) -> int:
    """``uavtp plan SCENARIO [-a ALGORITHM] [-o KEY=VALUE ...] -q [--json FILE] [--plan
    FILE]``: plan, shape a fixed-wing path, write the JSON and (a path found and flyable) the
    mission; the exit status."""
    try:
        scn = load_scenario(str(scenario))
        result = plan_scenario(scn, algorithm, None, **(options or {}))
        shaped = shape(result, scn)
        if json_path is not None:
            out = result.to_json()
            if shaped is not None:
                out["shaping"] = {"radius_m": round(shaped.radius, 3),
                                  "feasible": shaped.feasible,
                                  "findings": [f.message for f in shaped.findings]}
            write_json(out, str(json_path))
        if not result.found:
            raise Refused(result.message or "no path found")
        if shaped is not None and not shaped.feasible:
            raise Refused(f"{scenario}: fixed-wing: {shaped.reason}; no mission written")
        if plan_path is not None:
            write_plan(from_plan(result, scn), plan_path)
    except UserError as e:
        return exit_status(e)
    return 0


