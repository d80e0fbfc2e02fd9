"""The world a plan is checked and flown in when no scenario is given (``uavtp check / fly /
serve`` of a ``.plan`` or WPL file alone, docs/formats.md §2).

An open field around the plan's home that covers every mission, fence and rally position
with a margin (a fixed-wing's turns need room: twice its turn radius at FW_AIRSPD_MAX),
flat ground at home's altitude, no obstacles (the plan's geofence still binds), from the
ground up to above the highest item. The vehicle starts at home, on the ground; its speeds
are PX4's limits (MPC_XY_VEL_MAX, FW_AIRSPD_MAX) and cruise its defaults.
"""

from __future__ import annotations

import math

import numpy as np

from flight import px4_params
from flight.mission import (
    NAV_FENCE_CIRCLE_EXCLUSION,
    NAV_FENCE_CIRCLE_INCLUSION,
    Mission,
    height_above_origin,
)
from planner.scenario import Scenario, VehicleKind, parse_scenario
from planner.shaping import turn_radius
from planner.world import Origin, World

MARGIN_M = 100.0  # beyond the outermost position (a multicopter's)
HEADROOM_M = 30.0  # above the highest item
MIN_TOP_M = 120.0  # the world's top at least (PX4's usual ceiling for small drones)
AXIS_NODES = 300  # horizontal nodes per axis at most: coarser lattices for larger plans
_CIRCLES = (NAV_FENCE_CIRCLE_INCLUSION, NAV_FENCE_CIRCLE_EXCLUSION)


def open_scenario(mission: Mission, vehicle: str | None = None,
                  source: str = "<plan>") -> Scenario:
    """The open world around ``mission``'s home (see the module docstring)."""
    kind = vehicle or mission.vehicle
    if kind not in tuple(VehicleKind):
        kind = VehicleKind.MULTIROTOR
    lat0, lon0, alt0 = mission.home
    at_home = World(np.zeros((1, 1), dtype=bool), 1.0, Origin(lat0, lon0, alt0))
    items = [it for it in (*mission.items, *mission.fence, *mission.rally)
             if it.is_position and (it.x or it.y)]
    with np.errstate(all="ignore"):
        xy = at_home.from_geodetic(np.array([[it.lat, it.lon, alt0] for it in items]
                                            ).reshape(-1, 3))[:, :2]
    xy = xy[np.all(np.isfinite(xy), axis=1)]
    # fence circles reach out by their radius
    reach = max([float(it.param1) for it in mission.fence
                 if it.command in _CIRCLES and math.isfinite(it.param1)], default=0.0)
    v_max, cruise = _speeds(kind)
    margin = MARGIN_M + reach
    if kind == VehicleKind.FIXED_WING:
        margin += 2.0 * turn_radius(v_max, 30.0)
    lo = np.minimum(xy.min(axis=0), 0.0) - margin if len(xy) else np.full(2, -margin)
    hi = np.maximum(xy.max(axis=0), 0.0) + margin if len(xy) else np.full(2, margin)
    heights = [height_above_origin(it, alt0, alt0) for it in mission.items if it.is_position]
    top = max([MIN_TOP_M] + [z + HEADROOM_M for z in heights if math.isfinite(z)])
    res = max(10.0, math.ceil(float(np.max(hi - lo)) / AXIS_NODES / 10.0) * 10.0)
    lo = np.floor(lo / res) * res  # home on a lattice node
    n = np.ceil((hi - lo) / res).astype(int) + 1
    nz = int(math.ceil(top / res)) + 1
    corner = _corner(at_home, lo)
    start = [float(-lo[0]), float(-lo[1]), res]
    data = {
        "world": {"origin": {"lat": float(corner[0]), "lon": float(corner[1]),
                             "alt": float(alt0)},
                  "size": [int(n[0]), int(n[1]), nz], "resolution": res},
        "mission": {"start": start, "goal": start, "h_min": 0.0, "h_max": (nz - 1) * res,
                    "v_max": v_max, "d_min": 0.0, "vehicle": str(kind),
                    "cruise_speed": min(cruise, v_max), "margin": 0.0},
    }
    return parse_scenario(data, f"{source} (open world around its home)")


def _corner(at_home: World, lo: np.ndarray) -> np.ndarray:
    """The geodetic corner of a world whose frame puts home at ``-lo`` (the tangent planes at
    home and at the corner differ by centimetres a kilometre out: corrected until home is on
    its node within a millimetre)."""
    home = at_home.origin
    aim = np.array([lo[0], lo[1], 0.0])
    for _ in range(4):
        corner = at_home.to_geodetic(aim[None])[0]
        there = World(np.zeros((1, 1), dtype=bool), 1.0, Origin(*corner))
        got = there.from_geodetic(np.array([[home.lat, home.lon, home.alt]]))[0]
        err = got[:2] + lo
        if np.all(np.abs(err) < 1e-4):
            break
        aim[:2] += err
    return corner


def _speeds(kind: str) -> tuple[float, float]:
    """(v_max, cruise) of PX4's defaults for the vehicle."""
    p = px4_params.defaults(kind)
    cruise, _ = px4_params.default_speed(kind, p)
    if kind == VehicleKind.FIXED_WING:
        return p["FW_AIRSPD_MAX"], cruise
    return p["MPC_XY_VEL_MAX"], cruise
