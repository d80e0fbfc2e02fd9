"""Home is where the vehicle arms, not the world's origin (issue 16): MAVSDK's telemetry.home
after arming 300 m from the origin on a hillside (5.8 m up), a frame-3 mission flown at its
heights above that home, the return landing at home, DO_SET_HOME (pymavlink) moving home and
the relative altitudes with it."""

from __future__ import annotations

import asyncio
import math
import time

import numpy as np
import pytest
from pymavlink import mavutil

from flight import link as fl
from flight import mission as fm
from sim.monitor import X, Y, Z
from sim.px4.endpoint import Endpoint
from sim.vehicle import GeoFrame
from tests.sim.helpers import item, scenario

mavlink = mavutil.mavlink
WAIT_S = 20.0
START = (300.0, 0.0)  # the scenario's start: 300 m east of the origin, on the hill's flank
HILL = {"kind": "hill", "name": "ridge", "center": [300, 60], "height": 12.0, "sigma": 50.0}


def ground(x: float, y: float) -> float:
    c, h, s = HILL["center"], HILL["height"], HILL["sigma"]
    return h * math.exp(-((x - c[0]) ** 2 + (y - c[1]) ** 2) / (2 * s * s))


@pytest.fixture(scope="module", autouse=True)
def quiet():
    fl.quiet_mavsdk_logs()


@pytest.fixture(scope="module")
def scn():
    return scenario(world={"size": [41, 41, 10], "resolution": 10.0}, obstacles=[HILL],
                    start=[*START, 20.0], goal=[300, 200, 20], h_max=80.0, d_min=0.0)


async def first(gen, ok=lambda v: True, timeout: float = WAIT_S):
    async def go():
        async for v in gen:
            if ok(v):
                return v
    return await asyncio.wait_for(go(), timeout)


def test_mavsdk_home_is_where_the_vehicle_arms_on_raised_ground(scn):
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

    geo = GeoFrame(scn.world.origin)
    lat, lon, _ = geo.geodetic(*START, 0.0)
    z0 = ground(*START)
    assert 5.5 < z0 < 6.5  # 5.8 m up the ridge's flank
    with Endpoint(scn) as ep:
        link = fl.open_link(ep.url, "mavsdk", timeout_s=10)
        try:
            tel = TelemetryAsync(link.system)

            async def go():
                await first(tel.subscribe_health(), lambda h: h.is_armable)
                await ActionAsync(link.system).arm()
                await first(tel.subscribe_armed(), lambda a: a)
                home = await first(tel.subscribe_home())
                pos = await first(tel.subscribe_position())
                ned = await first(tel.subscribe_position_velocity_ned())
                return home, pos, ned
            home, pos, ned = link._run(go())
        finally:
            link.close()
    assert home.latitude_deg == pytest.approx(lat, abs=1e-7)
    assert home.longitude_deg == pytest.approx(lon, abs=1e-7)  # 300 m east: 0.004 deg
    assert abs(home.longitude_deg - scn.world.origin.lon) > 0.003
    assert home.absolute_altitude_m == pytest.approx(488.0 + z0, abs=0.01)
    # standing, the vehicle is at home: 0 m above it
    assert pos.relative_altitude_m == pytest.approx(0.0, abs=0.05)
    # and at the local NED frame's origin, where it started (PX4's estimator origin), not
    # 300 m east and 5.8 m up of the world's origin (PX4's tests take home as that origin)
    p = ned.position
    assert (p.north_m, p.east_m, p.down_m) == pytest.approx((0.0, 0.0, 0.0), abs=0.05)


def _frame3_mission(scn) -> tuple[fm.MissionItem, ...]:
    """Takeoff where the vehicle stands, two waypoints up the slope 15 m above home (frame
    3), then RTL."""
    geo = GeoFrame(scn.world.origin)
    rel = fm.FRAME_GLOBAL_RELATIVE_ALT
    items = [item(geo, 0, fm.NAV_TAKEOFF, (*START, 15.0), frame=rel, current=1),
             item(geo, 1, fm.NAV_WAYPOINT, (300.0, 60.0, 15.0), frame=rel, param2=2.0),
             item(geo, 2, fm.NAV_WAYPOINT, (240.0, 60.0, 15.0), frame=rel, param2=2.0),
             fm.MissionItem(3, fm.FRAME_MISSION, fm.NAV_RETURN_TO_LAUNCH)]
    return tuple(items)


def test_a_frame_3_mission_flies_above_home_and_returns_to_it(scn):
    """Heights above home (5.8 m up a slope), not above the origin; RTL at RTL_RETURN_ALT
    above home and the landing within a metre of it."""
    ep = Endpoint(scn)
    ap = ep.autopilot
    zs: list[tuple[float, float, float]] = []
    homes: list[tuple[float, float, float]] = []
    with ep:
        link = fl.open_link(ep.url, "mavsdk", timeout_s=10)
        try:
            from mavsdk.asyncio.plugins.action import ActionAsync

            link.upload(fm.MISSION, _frame3_mission(scn))  # MAVSDK's mission_raw

            async def go():
                await ActionAsync(link.system).arm()
                await link.raw.start_mission()
            link._run(go())
            deadline = time.monotonic() + 120
            flown = False
            while time.monotonic() < deadline:
                s = ap.state
                if ap.activity == "mission":
                    zs.append((s.x, s.y, s.z))
                    if ap.armed:  # disarmed after the landing, home follows the vehicle again
                        homes.append(ap.home)
                    flown = True
                if flown and not ap.armed:
                    break
                time.sleep(0.01)
            final = ap.state
            report = ap.report()
        finally:
            link.close()
    z0 = ground(*START)
    assert report is not None and report.completed
    # the flight's own samples (20 Hz simulated time): polling from here at --speedup max
    # sees too few of them on a loaded machine to find the vehicle within 1 m of a point
    p = report.samples[:, [X, Y, Z]]
    assert len(zs) and len(p) > 100
    assert len(set(homes)) == 1  # set where it armed, kept in flight
    home = homes[0]
    assert home[2] == pytest.approx(488.0 + z0, abs=0.01)
    # at waypoint 1 (on the ridge's top, 12 m up) the vehicle is 15 m above home, not above
    # the ground under it (27 m) nor the origin (15 m)
    near = p[np.hypot(p[:, 0] - 300.0, p[:, 1] - 60.0) < 1.0]
    assert len(near)
    assert np.median(near[:, 2]) == pytest.approx(z0 + 15.0, abs=0.5)
    # the return climbs to RTL_RETURN_ALT (60 m) above home, then lands there
    assert p[:, 2].max() == pytest.approx(z0 + 60.0, abs=1.0)
    assert math.hypot(final.x - START[0], final.y - START[1]) < 1.0
    assert final.z == pytest.approx(z0, abs=0.1)


def test_do_set_home_moves_home_and_the_heights_with_it(scn):
    """MAV_CMD_DO_SET_HOME at a position (pymavlink): HOME_POSITION reports it, arming keeps
    it, a takeoff to 10 m climbs to 10 m above it; param1 = 1 puts it back where the vehicle
    is."""
    geo = GeoFrame(scn.world.origin)
    lat, lon, _ = geo.geodetic(100.0, 100.0, 0.0)
    with Endpoint(scn) as ep:
        ap = ep.autopilot
        m = mavutil.mavlink_connection(ep.url, source_system=255, source_component=190)
        try:
            m.wait_heartbeat(timeout=WAIT_S)

            def command(cmd, *p):
                m.mav.command_long_send(1, 1, cmd, 0, *p)
                ack = m.recv_match(type="COMMAND_ACK", blocking=True, timeout=WAIT_S,
                                   condition=f"COMMAND_ACK.command=={cmd}")
                return ack.result

            def set_home(lat_deg, lon_deg, alt):  # COMMAND_INT: positions to 1e-7 degree
                cmd = mavlink.MAV_CMD_DO_SET_HOME
                m.mav.command_int_send(1, 1, mavlink.MAV_FRAME_GLOBAL, cmd, 0, 0, 0, 0, 0, 0,
                                       round(lat_deg * 1e7), round(lon_deg * 1e7), alt)
                ack = m.recv_match(type="COMMAND_ACK", blocking=True, timeout=WAIT_S,
                                   condition=f"COMMAND_ACK.command=={cmd}")
                return ack.result

            assert set_home(lat, lon, 500.0) == mavlink.MAV_RESULT_ACCEPTED
            m.mav.command_long_send(1, 1, mavlink.MAV_CMD_REQUEST_MESSAGE, 0,
                                    mavlink.MAVLINK_MSG_ID_HOME_POSITION, 0, 0, 0, 0, 0, 0)
            hp = m.recv_match(type="HOME_POSITION", blocking=True, timeout=WAIT_S)
            assert (hp.latitude, hp.longitude, hp.altitude) == \
                (round(lat * 1e7), round(lon * 1e7), 500_000)
            # outside the world: refused, home unchanged
            assert set_home(lat - 0.01, lon, 500.0) == mavlink.MAV_RESULT_DENIED
            assert command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1, 0, 0, 0, 0, 0, 0) == \
                mavlink.MAV_RESULT_ACCEPTED
            assert ap.home == pytest.approx((lat, lon, 500.0), abs=1e-7)  # kept at arming
            assert command(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan,
                           math.nan, 510.0) == mavlink.MAV_RESULT_ACCEPTED
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline and not (
                    ap.activity == "hold" and abs(ap.state.z - 22.0) < 0.05):
                time.sleep(0.02)
            assert ap.activity == "hold"
            # 10 m above the 500 m home: 22 m above the origin, 16 m above the ground here
            assert ap.state.z == pytest.approx(510.0 - 488.0, abs=0.05)
            assert command(mavlink.MAV_CMD_DO_SET_HOME, 1, 0, 0, 0, 0, 0, 0) == \
                mavlink.MAV_RESULT_ACCEPTED
            s = ap.state
            assert ap.home == pytest.approx((s.lat, s.lon, s.alt), abs=1e-6)
        finally:
            m.close()
