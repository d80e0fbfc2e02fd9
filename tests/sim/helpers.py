"""Scenarios and missions built in code for the simulator tests (no planner, no files)."""

from __future__ import annotations

from flight import mission as fm
from flight.link import mavsdk_connect, quiet_mavsdk_logs
from planner.scenario import Scenario, parse_scenario
from sim.vehicle import GeoFrame

REL = fm.FRAME_GLOBAL_RELATIVE_ALT_INT


def scenario(world: dict | None = None, obstacles: list | None = None, **mission) -> Scenario:
    m = {"start": [20, 20, 20], "goal": [40, 40, 20], "h_min": 5.0, "h_max": 60.0,
         "v_max": 12.0, "d_min": 5.0, "cruise_speed": 8.0, **mission}
    data = {"world": world or {"size": [31, 31, 8], "resolution": 10.0}, "mission": m}
    if obstacles:
        data["obstacle"] = obstacles
    return parse_scenario(data, "<test>")


def item(geo: GeoFrame, seq: int, command: int, p: tuple[float, float, float] = (0, 0, 0),
         frame: int = REL, **params) -> fm.MissionItem:
    lat, lon, _ = geo.geodetic(p[0], p[1], 0.0)
    return fm.MissionItem(seq, frame, command, x=round(lat * 1e7), y=round(lon * 1e7),
                          z=float(p[2]), **params)


def mission(scn: Scenario, waypoints: list[tuple[float, float, float]], *, speed: float = 8.0,
            accept: float = 2.0, end: str | None = "land", vehicle: str = "multirotor",
            land_at: tuple[float, float] | None = None) -> fm.Mission:
    """TAKEOFF at waypoint 0, DO_CHANGE_SPEED, the other waypoints, then LAND at the last (or
    at ``land_at``) or RTL, in the scenario's frame."""
    geo = GeoFrame(scn.world.origin)
    items = [item(geo, 0, fm.NAV_TAKEOFF, waypoints[0]),
             fm.MissionItem(1, fm.FRAME_MISSION, fm.DO_CHANGE_SPEED, param1=1.0,
                            param2=float(speed), param3=-1.0)]
    for p in waypoints[1:]:
        items.append(item(geo, len(items), fm.NAV_WAYPOINT, p, param2=float(accept)))
    if end == "land":
        x, y = land_at if land_at is not None else waypoints[-1][:2]
        items.append(item(geo, len(items), fm.NAV_LAND, (x, y, 0.0)))
    elif end == "rtl":
        items.append(fm.MissionItem(len(items), fm.FRAME_MISSION, fm.NAV_RETURN_TO_LAUNCH))
    o = scn.world.origin
    return fm.Mission(home=(o.lat, o.lon, o.alt), items=tuple(items), vehicle=vehicle)


async def with_mavsdk(url: str, body):
    """``await body(system)`` with a MAVSDK 4 System connected to ``url``, torn down after."""
    quiet_mavsdk_logs()
    sdk, system, bridge = await mavsdk_connect(url)
    try:
        return await body(system)
    finally:
        if bridge is not None:
            bridge.close()
        sdk.destroy()
