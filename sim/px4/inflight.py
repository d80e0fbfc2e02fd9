"""What the simulated PX4 checks before it changes what it flies in the air: the flight that
would follow, predicted from where the vehicle is (:func:`flight.feasibility.check` with a
:class:`flight.feasibility.StartState`), and where a mission uploaded in flight goes on.

A mission uploaded while flying one goes on at the item marked current in the upload (an item
with ``current`` = 1), else at the present index clamped to the new count, from where the
vehicle is (PX4 does not restart it). A commanded return to launch or reposition is checked
as the mission that describes it: a takeoff item where the vehicle is (never flown: the
check's PX4 rules want a mission to start with one) and the return or the waypoint, flown
from item 1.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping

from flight import mission as fm
from flight.feasibility import StartState, check
from planner.errors import UserError
from planner.scenario import Scenario
from sim.vehicle import GeoFrame, Vec3

_ITEM = re.compile(r"^item \d+: ")


def continue_at(items: tuple[fm.MissionItem, ...], present: int) -> int:
    """The item a mission uploaded in flight goes on at (see the module docstring)."""
    marked = [it.seq for it in items if it.current == 1]
    if marked:
        return marked[0]
    return min(max(present, 0), len(items) - 1)


def problem(mission: fm.Mission, scenario: Scenario, kind: str, wind: float,
            start: StartState, params: Mapping[str, float] | None = None) -> str:
    """Why flying ``mission`` from ``start`` would break a constraint: the check's first error
    (its message names the item and the reason), or "" when the flight would be clean.
    ``params``: the vehicle's PX4 parameters (default: PX4's defaults)."""
    try:
        report = check(mission, scenario, kind, wind=wind, start=start, params=params)
    except (UserError, ValueError) as e:
        return str(e)
    errors = report.errors
    return errors[0].message if errors else ""


def item(geo: GeoFrame, command: int, x: float, y: float, z: float) -> fm.MissionItem:
    """A mission item at ENU (x, y) and z metres above home (relative altitude)."""
    lat, lon, _ = geo.geodetic(x, y, 0.0)
    return fm.MissionItem(0, fm.FRAME_GLOBAL_RELATIVE_ALT_INT, command, param4=math.nan,
                          x=round(lat * 1e7), y=round(lon * 1e7), z=float(z))


def described(home: tuple[float, float, float], geo: GeoFrame, kind: str, here: Vec3,
              then: fm.MissionItem, fence: tuple[fm.MissionItem, ...]) -> fm.Mission:
    """The mission a command in flight describes: a takeoff where the vehicle is, then
    ``then`` (flown from item 1)."""
    items = [item(geo, fm.NAV_TAKEOFF, *here), then]
    return fm.Mission(home, fm.resequence(items, fm.MISSION), fence, vehicle=kind)


def reason(why: str) -> str:
    """A check's message without the item of a described mission (the command's own)."""
    return _ITEM.sub("", why)
