"""Where the vehicle's home is for a mission, the same for the check and for the vehicle.

PX4 sets home where the vehicle is when it arms (or where DO_SET_HOME puts it); relative
altitudes, the takeoff altitude and the return to launch count from it. In a scenario the
vehicle stands at the mission's takeoff point when the mission has one (the simulator starts
it there), else where it stands already: the scenario's start (docs/formats.md §1: the start
is home until the vehicle moves). Standing, its position is the ground under it (a vehicle's
reference point is the foot of its gear), so home is that point's latitude and longitude and
the ground's altitude there. A scenario's world origin is only the frame's reference.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from typing import TYPE_CHECKING

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from planner.world import World

if TYPE_CHECKING:  # flight.mission builds its missions' homes with this module
    from flight.mission import MissionItem

Home = tuple[float, float, float]  # lat deg, lon deg, alt AMSL m


def ground_of(world: World) -> Callable[[float, float], float]:
    """The height (ENU z) of the ground, the world's hills, at (x, y)."""
    hills = [ob for ob in world.obstacles if ob.kind == "hill"]

    def ground(x: float, y: float) -> float:
        if not hills:
            return 0.0
        return max(float(h.surface(np.array(x), np.array(y))) for h in hills)

    return ground


def home_at(world: World, x: float, y: float) -> Home:
    """Home of a vehicle standing at ENU (x, y): there, at the ground's altitude."""
    lat, lon, _ = world.to_geodetic(np.array([[x, y, 0.0]]))[0]
    return (float(lat), float(lon), world.origin.alt + ground_of(world)(x, y))


def launch_xy(items: Iterable[MissionItem], world: World,
              standing: tuple[float, float]) -> tuple[float, float]:
    """Where a mission flown from the ground starts: its first takeoff item with a position
    inside the world, else ``standing`` (ENU x, y), where the vehicle is (it cannot stand
    outside the world: the check then finds the takeoff out of reach, MIS_DIST_1WP)."""
    take = next((it for it in sorted(items, key=lambda i: i.seq)
                 if it.command == mavlink.MAV_CMD_NAV_TAKEOFF and (it.x or it.y)), None)
    if take is None:
        return standing
    with np.errstate(all="ignore"):
        x, y, _ = world.from_geodetic(np.array([[take.lat, take.lon, world.origin.alt]]))[0]
    if not (math.isfinite(x) and math.isfinite(y)) or \
            not world.in_bounds(np.array([x, y, 0.0][:world.ndim]))[0]:
        return standing
    return float(x), float(y)


def scenario_start(scenario) -> tuple[float, float]:
    """Where the vehicle stands before any mission moves it: the scenario's start (x, y)."""
    s = scenario.mission.start
    return float(s[0]), float(s[1])


def vehicle_home(items: Iterable[MissionItem], scenario,
                 standing: tuple[float, float] | None = None) -> Home:
    """The home a vehicle standing at ``standing`` (default: the scenario's start) sets when
    it arms to fly ``items``: at the takeoff point, or where it stands."""
    w = scenario.world
    x, y = launch_xy(items, w, standing if standing is not None else scenario_start(scenario))
    return home_at(w, x, y)
