"""The open world of a plan without a scenario (flight/open_world.py): around the plan's home,
covering its items with the margin, flat at home's altitude, the vehicle starting at home."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flight import mission as fm
from flight.feasibility import check
from flight.home import home_at, scenario_start
from flight.open_world import MARGIN_M, open_scenario
from planner.world import Origin, World

HOME = (47.397742, 8.545594, 488.0)  # PX4 SITL's home
AT_HOME = World(np.zeros((1, 1), dtype=bool), 1.0, Origin(*HOME))


def _item(seq: int, command: int, e: float, n: float, z: float, **kw) -> fm.MissionItem:
    lat, lon, _ = AT_HOME.to_geodetic(np.array([[e, n, 0.0]]))[0]
    return fm.MissionItem(seq, fm.FRAME_GLOBAL_RELATIVE_ALT, command, x=round(lat * 1e7),
                          y=round(lon * 1e7), z=z, **kw)


def south_west() -> fm.Mission:
    """PX4's geofence-avoid shape: takeoff at home, waypoints west and south of it, RTL; an
    exclusion circle 300 m east."""
    items = (_item(0, fm.NAV_TAKEOFF, 0, 0, 20, current=1),
             _item(1, fm.NAV_WAYPOINT, -80, -130, 20),
             _item(2, fm.NAV_WAYPOINT, -490, -150, 25),
             fm.MissionItem(3, fm.FRAME_MISSION, fm.NAV_RETURN_TO_LAUNCH))
    lat, lon, _ = AT_HOME.to_geodetic(np.array([[300.0, 0.0, 0.0]]))[0]
    fence = (fm.MissionItem(0, fm.FRAME_GLOBAL, fm.NAV_FENCE_CIRCLE_EXCLUSION, param1=50.0,
                            x=round(lat * 1e7), y=round(lon * 1e7), mission_type=fm.FENCE),)
    return fm.Mission(HOME, items, fence)


def test_the_open_world_covers_the_items_around_home():
    m = south_west()
    scn = open_scenario(m)
    w = scn.world
    # every position, in the world's frame, inside it with the margin to spare
    pts = [it for it in (*m.items, *m.fence) if it.is_position]
    xy = w.from_geodetic(np.array([[it.lat, it.lon, HOME[2]] for it in pts]))[:, :2]
    assert np.all(xy >= MARGIN_M - 1e-6)
    assert np.all(xy[:, 0] <= w.extent[0] - MARGIN_M) and np.all(xy[:, 1] <= w.extent[1])
    # the circle 300 m east reaches 350 m east of home: covered with its radius
    hx, hy = scenario_start(scn)
    assert w.extent[0] - hx >= 350.0 + MARGIN_M - 1e-6
    # home is the start, on the ground at home's altitude: where the vehicle arms
    home = home_at(w, hx, hy)
    assert home == pytest.approx(HOME, abs=1e-6)
    assert w.origin.alt == HOME[2] and not w.obstacles
    assert (hx, hy) == (w.resolution * round(hx / w.resolution),
                        w.resolution * round(hy / w.resolution))  # on a lattice node
    assert scn.mission.h_max >= 120.0 and scn.mission.d_min == 0.0
    assert scn.mission.v_max == 12.0  # MPC_XY_VEL_MAX


def test_a_plan_west_and_south_of_home_checks_clean_and_its_fence_still_binds():
    m = south_west()
    r = check(m, open_scenario(m))
    assert r.feasible, [f.message for f in r.errors]
    assert r.findings == []
    # the fence is the plan's: a waypoint moved into the exclusion circle is refused
    bad = fm.Mission(HOME, (*m.items[:2], _item(2, fm.NAV_WAYPOINT, 300, 10, 25),
                            m.items[3]), m.fence)
    r = check(bad, open_scenario(bad))
    assert not r.feasible and {f.code for f in r.errors} == {"geofence"}


def test_a_fixed_wing_world_leaves_room_for_its_turns():
    m = south_west()
    mc, fw = open_scenario(m), open_scenario(m, "fixed-wing")
    assert fw.mission.vehicle == "fixed-wing"
    # twice the turn radius at FW_AIRSPD_MAX (55 m/s, 30 deg bank: 534 m) more on each side
    assert fw.world.extent[0] - mc.world.extent[0] >= 2 * 2 * 534.0 - 2 * fw.world.resolution
    assert math.prod(fw.world.shape) < 20_000_000
