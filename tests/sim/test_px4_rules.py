"""PX4's mission rules with PX4's parameters deciding: MAVSDK's ``mission`` plugin (plain
waypoints, no takeoff item) uploads and flies, PX4 climbing first where the vehicle stands;
MIS_TKO_LAND_REQ set over the parameter protocol makes the same upload a refusal."""

from __future__ import annotations

import asyncio
import math
import time

import numpy as np
import pytest

from flight import mission as fm
from flight import px4_params
from flight.feasibility import check
from flight.link import mavsdk_connect, quiet_mavsdk_logs
from sim.flight import Flight, fly
from sim.monitor import T, X, Y, Z
from sim.px4.endpoint import Endpoint
from sim.vehicle import GeoFrame
from tests.sim.helpers import item, scenario

LEGS = [(60.0, 0.0, 20.0), (60.0, 60.0, 25.0), (0.0, 60.0, 20.0)]


@pytest.fixture(scope="module")
def scn():
    return scenario()


def _plan(scn):
    from mavsdk.plugins.mission.mission import MissionItem, MissionPlan

    geo = GeoFrame(scn.world.origin)
    items = []
    for x, y, z in LEGS:
        lat, lon, _ = geo.geodetic(x, y, 0.0)
        items.append(MissionItem(latitude_deg=lat, longitude_deg=lon, relative_altitude_m=z,
                                 speed_m_s=8.0, is_fly_through=True, acceptance_radius_m=2.0,
                                 camera_action=MissionItem.CameraAction.NONE,
                                 vehicle_action=MissionItem.VehicleAction.NONE))
    return MissionPlan(items)


async def _fly_with_mission_plugin(ep, scn, tko_land_req: int | None = None):
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.mission import MissionAsync, MissionError
    from mavsdk.asyncio.plugins.param import ParamAsync
    from mavsdk.plugins.mission.mission import MissionResult

    quiet_mavsdk_logs()
    sdk, system, bridge = await mavsdk_connect(ep.url)
    try:
        if tko_land_req is not None:
            await ParamAsync(system).set_param_int("MIS_TKO_LAND_REQ", tko_land_req)
        m = MissionAsync(system)
        await m.set_return_to_launch_after_mission(True)
        try:
            await m.upload_mission(_plan(scn))
        except MissionError as e:
            return MissionResult(e.result).name
        await ActionAsync(system).arm()
        await m.start_mission()
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not (await m.is_mission_finished()
                                                   and not ep.autopilot.armed):
            await asyncio.sleep(0.05)
        return await m.is_mission_finished()
    finally:
        if bridge is not None:
            bridge.close()
        sdk.destroy()


def test_mavsdk_mission_plugin_without_a_takeoff_item_flies(scn):
    with Endpoint(scn) as ep:
        assert asyncio.run(_fly_with_mission_plugin(ep, scn)) is True
        ap = ep.autopilot
        cmds = [it.command for it in ap.items]
        report = ap.report()
    assert fm.NAV_TAKEOFF not in cmds and cmds[0] == fm.NAV_WAYPOINT
    assert report.completed and not report.violations
    assert report.items_reached == report.items_total == len(cmds)
    s = report.samples
    # PX4 climbs where it stands first (to the first item's 20 m; MIS_TAKEOFF_ALT is 2.5 m)
    low = s[s[:, Z] < 19.0]
    low = low[low[:, T] < s[np.argmax(s[:, Z] >= 19.0), T]]
    assert len(low) > 20 and np.hypot(low[:, X], low[:, Y]).max() < 1.0
    # then flies the waypoints at their altitudes, and returns (RTL after the mission)
    assert s[:, Z].max() == pytest.approx(60.0, abs=1.0)  # RTL_RETURN_ALT
    assert math.hypot(*report.final[:2]) < 2.0 and report.final[2] < 0.5


def test_mis_tko_land_req_set_by_a_ground_station_refuses_the_same_upload(scn):
    with Endpoint(scn) as ep:
        # refused at upload (MAV_MISSION_INVALID, which MAVSDK reads as INVALID_ARGUMENT)
        assert asyncio.run(_fly_with_mission_plugin(ep, scn, tko_land_req=1)) == \
            "INVALID_ARGUMENT"
        assert not ep.autopilot.items and ep.autopilot.params["MIS_TKO_LAND_REQ"] == 1


def test_the_climb_goes_to_mis_takeoff_alt_when_the_first_item_is_lower(scn):
    """A first waypoint 6 m up with MIS_TAKEOFF_ALT 12: the vehicle climbs to 12 m where it
    stands, then descends onto the waypoint (PX4's calculate_takeoff_altitude)."""
    geo = GeoFrame(scn.world.origin)
    o = scn.world.origin
    items = (item(geo, 0, fm.NAV_WAYPOINT, (60.0, 0.0, 6.0)),
             item(geo, 1, fm.NAV_LAND, (60.0, 0.0, 0.0)))
    m = fm.Mission((o.lat, o.lon, o.alt), items, vehicle="multirotor")
    params = {"MIS_TAKEOFF_ALT": 12.0}
    assert check(m, scn, params=params).feasible
    f = Flight(m, scn, params=px4_params.with_values("multirotor", params))
    t_max = f.estimate_duration()
    while not f.done and f.state.t < t_max:
        f.tick()
    r = f.report()
    s = r.samples
    top = s[np.argmax(s[:, Z])]
    assert top[Z] == pytest.approx(12.0, abs=0.9) and math.hypot(top[X], top[Y]) < 1.0
    assert r.completed and fly(m, scn).max_altitude_m < 7.0  # PX4's default 2.5 m: no climb
