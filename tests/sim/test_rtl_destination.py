"""Where a return to launch goes (RTL_TYPE with rally points, as PX4's navigator chooses): the
choice by hand-computed distances, the feasibility check's predicted return, and the flown
return through MAVSDK 4 (param, mission_raw, action plugins)."""

from __future__ import annotations

import asyncio
import math
import time

import pytest

from flight import mission as fm
from flight import px4_params
from flight.feasibility import check
from flight.rtl_destination import destination
from sim.px4.endpoint import Endpoint
from sim.vehicle import GeoFrame
from tests.sim.helpers import item, mission, scenario
from tests.sim.helpers import with_mavsdk as _session

HOME = (0.0, 0.0, 0.0)


def test_the_closest_of_home_and_the_rally_points():
    # 400 m north of home, a rally point 300 m north: 100 m away against 400 m
    assert destination((0.0, 400.0, 20.0), HOME, [(0.0, 300.0, 0.0)], 6) == (0.0, 300.0, 0.0)
    # above home, a rally point 141 m away: home
    assert destination((0.0, 0.0, 20.0), HOME, [(-100.0, 100.0, 0.0)], 6) == HOME
    # two rally points: the nearer (hypot(50, 50) = 70.7 m against hypot(30, 200) = 202 m)
    at, near, far = (100.0, 100.0, 20.0), (150.0, 150.0, 0.0), (130.0, -100.0, 0.0)
    assert destination(at, HOME, [far, near], 0) == near
    # a rally point must be 2 m closer than home to win: 398.5 m against 400 m does not
    assert destination((0.0, 400.0, 20.0), HOME, [(0.0, 801.5, 0.0)], 6) == HOME
    assert destination((0.0, 400.0, 20.0), HOME, [(0.0, 797.9, 0.0)], 6) == (0.0, 797.9, 0.0)
    # within 10 m of home a rally point is home itself
    assert destination((0.0, 9.0, 20.0), HOME, [(0.0, 9.5, 0.0)], 6) == HOME
    # RTL_TYPE 5: the closest rally point even when home is closer; home without one
    assert destination((0.0, 0.0, 20.0), HOME, [(0.0, 300.0, 0.0)], 5) == (0.0, 300.0, 0.0)
    assert destination((0.0, 50.0, 20.0), HOME, [], 5) == HOME


def test_rtl_types_that_return_along_the_mission_are_refused():
    for t in (1, 2, 3, 4):
        assert "not simulated" in px4_params.value_problem("RTL_TYPE", t)
    for t in (0, 5, 6):
        assert px4_params.value_problem("RTL_TYPE", t) == ""


def _world():
    return scenario(world={"size": [61, 61, 8], "resolution": 10.0}, start=[20, 20, 20],
                    goal=[40, 400, 20])


def test_the_check_predicts_the_return_to_the_rally_point():
    scn = _world()
    geo = GeoFrame(scn.world.origin)
    m = mission(scn, [(0, 0, 20), (0, 400, 20)], end="rtl")
    rally = (item(geo, 0, fm.NAV_RALLY_POINT, (0, 300, 0), mission_type=fm.RALLY),)
    m = fm.Mission(m.home, m.items, rally=rally, vehicle=m.vehicle)
    params = dict(px4_params.defaults("multirotor"), RTL_TYPE=6)
    ret = [p for p in check(m, scn, params=params).prediction.pieces if p.kind == "return"]
    end = ret[-1].points[-1]
    assert math.hypot(end[0] - 0.0, end[1] - 300.0) < 0.5
    home = check(m, scn).prediction  # RTL_TYPE 0 considers rally points too: PX4's type 0
    assert math.hypot(*[p for p in home.pieces if p.kind == "return"][-1].points[-1][:2]
                      - [0.0, 300.0]) < 0.5



def _rally_item(geo: GeoFrame, seq: int, x: float, y: float):
    from mavsdk.asyncio.plugins.mission_raw import MissionItem

    lat, lon, _ = geo.geodetic(x, y, 0.0)
    return MissionItem(seq, fm.FRAME_GLOBAL_RELATIVE_ALT, fm.NAV_RALLY_POINT, int(seq == 0), 0,
                       0.0, 0.0, 0.0, 0.0, round(lat * 1e7), round(lon * 1e7), 0.0, fm.RALLY)


@pytest.mark.parametrize("rally_y, fly_to_y, lands_at", [(300.0, 400.0, (0.0, 300.0)),
                                                         (100.0, 0.0, None)])
def test_a_commanded_return_lands_at_the_closest(rally_y, fly_to_y, lands_at):
    """400 m north of the launch point (20, 20) with a rally point 300 m north: the rally
    point (100 m against 380 m); above the launch point with one at (100, 100): home
    (113 m against 0 m)."""
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync
    from mavsdk.asyncio.plugins.param import ParamAsync

    scn = _world()
    geo = GeoFrame(scn.world.origin)
    rally_x = 0.0 if rally_y == 300.0 else 100.0

    with Endpoint(scn) as ep:
        ap = ep.autopilot
        launch = (ap.state.x, ap.state.y)  # where it stands: home once it takes off
        lands_at = lands_at or launch

        async def body(system):
            a, raw, p = ActionAsync(system), MissionRawAsync(system), ParamAsync(system)
            await p.set_param_int("RTL_TYPE", 6)
            await raw.upload_rally_points([_rally_item(geo, 0, rally_x, rally_y)])
            await a.set_takeoff_altitude(15.0)
            await a.arm()
            await a.takeoff()
            await _wait(lambda: ap.activity == "hold", 60)
            if fly_to_y:
                lat, lon, _ = geo.geodetic(0.0, fly_to_y, 0.0)
                await a.goto_location(lat, lon, scn.world.origin.alt + 15.0, 0.0)
                await _wait(lambda: ap.activity == "hold"
                            and abs(ap.state.y - fly_to_y) < 2.0, 120)
            await a.return_to_launch()
            await _wait(lambda: not ap.armed, 150)

        asyncio.run(_session(ep.url, body))
        assert ap.params["RTL_TYPE"] == 6 and ap.state.on_ground
        assert math.hypot(ap.state.x - lands_at[0], ap.state.y - lands_at[1]) < 2.0


async def _wait(cond, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < deadline, "condition not met in time"
        await asyncio.sleep(0.02)


def test_a_return_from_a_low_hover_is_not_held_to_mission_rules():
    """Hovering at MIS_TAKEOFF_ALT 2.5 m (below NAV_ACC_RAD + 1 m, PX4's minimum for a
    mission's takeoff item): a return is a command, not a mission, and is flown."""
    from mavsdk.asyncio.plugins.action import ActionAsync

    low = scenario(world={"size": [61, 61, 8], "resolution": 10.0}, h_min=1.0, d_min=1.0)
    with Endpoint(low) as ep:
        ap = ep.autopilot

        async def body(system):
            a = ActionAsync(system)
            await a.arm()
            await a.takeoff()
            await _wait(lambda: ap.activity == "hold", 60)
            held = ap.state.h_agl
            await a.return_to_launch()
            await _wait(lambda: not ap.armed, 120)
            return held

        held = asyncio.run(_session(ep.url, body))
        assert held == pytest.approx(2.5, abs=0.8) and ap.state.on_ground
