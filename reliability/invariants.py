"""What an accepted input must satisfy, checked here independently of the code that accepted
it: a scenario's numbers and its start and goal, a mission's items (each one MAVLink can
carry), a mission file that reads back the same after writing, and a list the vehicle
stored (inside the world, the altitude band and d_min)."""

from __future__ import annotations

import json
import math

import numpy as np

from flight import mission as fm
from flight.feasibility import check
from flight.mission_protocol import item_msg, mav
from flight.plan_file import parse_plan, plan_dict
from flight.wpl import parse_wpl, wpl_text
from planner.errors import UserError
from planner.lattice import Lattice
from planner.scenario import MAX_NODES

F32_MAX = 3.4028234663852886e38


def scenario_violations(scn) -> list[str]:
    """What an accepted scenario must satisfy, checked without the loader's code."""
    w, m, out = scn.world, scn.mission, []
    if w.occupied.size > MAX_NODES:
        out.append(f"{w.occupied.size} nodes accepted (limit {MAX_NODES})")
    if not (math.isfinite(w.resolution) and w.resolution > 0):
        out.append(f"resolution {w.resolution}")
    o = w.origin
    if not (-90 <= o.lat <= 90 and -180 <= o.lon <= 180 and math.isfinite(o.alt)):
        out.append(f"origin {o}")
    nums = (m.h_min, m.h_max, m.v_max, m.d_min, m.cruise_speed)
    if not all(math.isfinite(v) for v in nums):
        out.append(f"non-finite mission numbers {nums}")
    if not (m.h_min < m.h_max and 0 < m.cruise_speed <= m.v_max and m.d_min >= 0):
        out.append(f"inconsistent mission numbers {nums}")
    lat = Lattice(w, scn.constraints)
    for name in ("start", "goal"):
        node = getattr(scn, f"{name}_node")
        if not lat.is_traversable(node):
            out.append(f"{name} node {node} is not traversable")
    return out


def mission_violations(m: fm.Mission) -> list[str]:
    """What an accepted mission must satisfy: every item fits MISSION_ITEM_INT, latitudes and
    longitudes are in range, lists are numbered, flags are 0 or 1, nothing is infinite."""
    out = []
    lat, lon, alt = m.home
    if not (-90 <= lat <= 90 and -180 <= lon <= 180 and math.isfinite(alt)):
        out.append(f"home {m.home}")
    packer = mav.MAVLink(None, 255, 190)
    for mt in (fm.MISSION, fm.FENCE, fm.RALLY):
        for n, it in enumerate(m.of_type(mt)):
            where = f"{fm.MISSION_TYPE_NAMES[mt]} item {n}"
            if it.seq != n or it.mission_type != mt:
                out.append(f"{where}: seq {it.seq}, mission_type {it.mission_type}")
            if it.current not in (0, 1) or it.autocontinue not in (0, 1):
                out.append(f"{where}: current {it.current}, autocontinue {it.autocontinue}")
            if it.frame in fm.GLOBAL_FRAMES and not (abs(it.x) <= 900_000_000 and
                                                     abs(it.y) <= 1_800_000_000):
                out.append(f"{where}: latitude/longitude {it.x}, {it.y} out of range")
            for name in ("param1", "param2", "param3", "param4", "z"):
                v = float(getattr(it, name))
                if math.isinf(v) or (math.isfinite(v) and abs(v) > F32_MAX):
                    out.append(f"{where}: {name} {v:g} has no float32")
            try:
                item_msg(it, (1, 1)).pack(packer)
            except Exception as e:  # noqa: BLE001 (struct.error, OverflowError, TypeError)
                out.append(f"{where}: cannot be sent as MISSION_ITEM_INT: {e}")
    return out


def round_trip_plan(m: fm.Mission) -> list[str]:
    """An accepted .plan written again and read back: the same mission."""
    try:
        again = parse_plan(json.dumps(plan_dict(m), allow_nan=False))
    except (UserError, ValueError) as e:
        return [f"accepted .plan does not write back: {e}"]
    diffs = fm.mission_differences(m, again)  # (a missing speed hint is written as QGC's)
    if again.vehicle != m.vehicle:
        diffs.append(f"vehicle {m.vehicle} -> {again.vehicle}")
    return [f"accepted .plan reads back different: {diffs[0]}"] if diffs else []


def round_trip_wpl(m: fm.Mission) -> list[str]:
    """An accepted WPL file written again and read back: the same mission."""
    try:
        again = parse_wpl(wpl_text(m))
    except UserError as e:
        return [f"accepted WPL does not write back: {e}"]
    diffs = fm.mission_differences(m, again)
    return [f"accepted WPL reads back different: {diffs[0]}"] if diffs else []


def stored_violations(scn, home, mt: int, items: tuple[fm.MissionItem, ...]) -> list[str]:
    """A list the vehicle stored: numbered, sendable, and (mission items) every waypoint and
    takeoff inside the world, inside [h_min, h_max] and at least d_min from obstacles,
    measured here from the world itself; the feasibility check must agree."""
    w, m = scn.world, scn.mission
    out = mission_violations(fm.Mission(home, **{
        {fm.MISSION: "items", fm.FENCE: "fence", fm.RALLY: "rally"}[mt]: items}))
    if out or mt != fm.MISSION:
        return out
    for it in items:
        if it.command not in (fm.NAV_WAYPOINT, fm.NAV_TAKEOFF):
            continue
        if it.frame not in fm.RELATIVE_FRAMES:
            out.append(f"item {it.seq}: position in frame {it.frame}")
            continue
        p = w.from_geodetic(np.array([[it.lat, it.lon, w.origin.alt]]))[0]
        z = float(it.z) + home[2] - w.origin.alt
        q = np.array([p[0], p[1], z]) if w.ndim == 3 else p[:2]
        if not (m.h_min - 0.01 <= z <= m.h_max + 0.01):
            out.append(f"item {it.seq}: altitude {z:g} outside the band")
        ext = np.array(w.extent)
        if np.any(q < -0.05) or np.any(q > ext + 0.05):
            out.append(f"item {it.seq}: outside the world")
        elif it.command == fm.NAV_WAYPOINT and \
                float(w.clearance_at(q[None])[0]) < m.d_min - 0.05:
            out.append(f"item {it.seq}: closer than d_min to an obstacle")
    errors = check(fm.Mission(home, items), scn).errors
    if errors:
        out.append(f"stored despite: {errors[0].message}")
    return out
