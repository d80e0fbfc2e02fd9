"""Mission sequencing on scripted states (no dynamics): acceptance, speed, holds, landing, RTL."""

from __future__ import annotations

import numpy as np
import pytest

from flight import mission as fm
from planner.world import Origin, World
from sim.guidance import ACCEPT, MissionGuidance, item_position, planned_track
from sim.vehicle import GOTO, IDLE, LAND, LOITER, TAKEOFF, GeoFrame, Limits, State
from tests.sim.helpers import item

GEO = GeoFrame(Origin())


def _state(x, y, z, t=0.0, on_ground=False, armed=True) -> State:
    return State(t=t, x=x, y=y, z=z, on_ground=on_ground, armed=armed)


def _items(*rows):
    return [item(GEO, n, cmd, p, **kw) for n, (cmd, p, kw) in enumerate(rows)]


def test_item_position_frames():
    w = World(np.zeros((2, 2, 2), bool), 1.0, Origin())
    rel = item(GEO, 0, fm.NAV_WAYPOINT, (120.0, -40.0, 25.0))
    x, y, z = item_position(rel, GEO)
    assert (x, y, z) == pytest.approx((120.0, -40.0, 25.0), abs=0.02)  # degE7 rounding
    amsl = item(GEO, 0, fm.NAV_WAYPOINT, (0.0, 0.0, 500.0), frame=fm.FRAME_GLOBAL_INT)
    assert item_position(amsl, GEO)[2] == pytest.approx(500.0 - w.origin.alt)
    # relative to a home 10 m above the world's origin
    assert item_position(rel, GEO, home_alt=w.origin.alt + 10.0)[2] == pytest.approx(35.0)


def test_waypoint_acceptance_radius_and_altitude():
    items = _items((fm.NAV_WAYPOINT, (100.0, 0.0, 20.0), {"param2": 5.0}),
                   (fm.NAV_WAYPOINT, (100.0, 100.0, 20.0), {}))
    g = MissionGuidance(items, GEO, "multirotor", Limits(cruise=8.0))
    sp = g.update(_state(0.0, 0.0, 20.0))
    assert sp.mode == GOTO and sp.target == pytest.approx((100.0, 0.0, 20.0), abs=0.02)
    assert sp.next == pytest.approx((100.0, 100.0, 20.0), abs=0.02)
    assert sp.accept == 5.0 and sp.speed == 8.0
    assert g.update(_state(94.9, 0.0, 20.0)).target[0] == pytest.approx(100.0, abs=0.02)
    # inside 5 m but 1 m too low (NAV_MC_ALT_RAD is 0.8 m): not yet
    assert g.update(_state(95.1, 0.0, 19.0)).target[1] == pytest.approx(0.0, abs=0.02)
    sp = g.update(_state(95.1, 0.0, 19.5, t=3.0))
    assert g.reached == [(0, 3.0)] and g.current == 1
    assert sp.previous == pytest.approx((100.0, 0.0, 20.0), abs=0.02)
    # the second waypoint has no param2: the multirotor default
    assert sp.accept == ACCEPT["multirotor"] == 2.0
    assert g.update(_state(100.0, 97.9, 20.0)).mode == GOTO
    sp = g.update(_state(100.0, 98.1, 20.0, t=9.0))
    assert g.finished and g.reached[-1] == (1, 9.0)
    assert sp.mode == LOITER and sp.target == pytest.approx((100.0, 100.0, 20.0), abs=0.02)


def test_change_speed_is_capped_at_v_max_and_applies_to_later_legs():
    items = _items((fm.DO_CHANGE_SPEED, (0, 0, 0), {"param1": 1.0, "param2": 30.0}),
                   (fm.NAV_WAYPOINT, (100.0, 0.0, 20.0), {}),
                   (fm.DO_CHANGE_SPEED, (0, 0, 0), {"param1": 1.0, "param2": -1.0}),
                   (fm.NAV_WAYPOINT, (200.0, 0.0, 20.0), {}),
                   (fm.DO_CHANGE_SPEED, (0, 0, 0), {"param1": 1.0, "param2": 4.0}),
                   (fm.NAV_WAYPOINT, (300.0, 0.0, 20.0), {}))
    g = MissionGuidance(items, GEO, "multirotor", Limits(v_max=12.0, cruise=8.0))
    assert g.update(_state(0.0, 0.0, 20.0)).speed == 12.0  # 30 m/s asked, v_max 12
    assert g.update(_state(100.0, 0.0, 20.0)).speed == 12.0  # -1: unchanged
    assert g.update(_state(200.0, 0.0, 20.0)).speed == 4.0
    assert [s for s, _ in g.reached] == [0, 1, 2, 3, 4]


def test_hold_time_then_continue():
    items = _items((fm.NAV_WAYPOINT, (10.0, 0.0, 20.0), {"param1": 5.0}),
                   (fm.NAV_WAYPOINT, (50.0, 0.0, 20.0), {}))
    g = MissionGuidance(items, GEO, "multirotor", Limits())
    assert g.update(_state(10.0, 0.0, 20.0, t=1.0)).mode == LOITER
    assert g.update(_state(10.0, 0.0, 20.0, t=5.9)).mode == LOITER and g.current == 0
    sp = g.update(_state(10.0, 0.0, 20.0, t=6.0))
    assert sp.mode == GOTO and g.reached == [(0, 6.0)]


def test_takeoff_climbs_where_it_stands_and_land_waits_for_touchdown():
    items = _items((fm.NAV_TAKEOFF, (0.0, 0.0, 15.0), {}),
                   (fm.NAV_WAYPOINT, (60.0, 0.0, 15.0), {}),
                   (fm.NAV_LAND, (60.0, 0.0, 0.0), {}))
    g = MissionGuidance(items, GEO, "multirotor", Limits())
    sp = g.update(_state(3.0, 4.0, 0.15, on_ground=True, armed=False))
    assert sp.mode == TAKEOFF and sp.target == (3.0, 4.0, 15.0)
    assert g.update(_state(3.1, 4.0, 9.0)).target == (3.0, 4.0, 15.0)  # latched
    sp = g.update(_state(3.0, 4.0, 14.3))
    assert sp.mode == GOTO and sp.previous == (3.0, 4.0, 15.0)
    sp = g.update(_state(59.0, 0.0, 15.0))
    assert sp.mode == LAND and sp.target[:2] == pytest.approx((60.0, 0.0), abs=0.02)
    assert g.update(_state(60.0, 0.0, 0.15, on_ground=True, armed=True)).mode == LAND
    sp = g.update(_state(60.0, 0.0, 0.15, t=40.0, on_ground=True, armed=False))
    assert g.finished and g.reached[-1] == (2, 40.0) and sp.mode == IDLE


def test_fixed_wing_counts_an_overflown_waypoint():
    items = _items((fm.NAV_WAYPOINT, (2000.0, 0.0, 200.0), {"param2": 10.0}),
                   (fm.NAV_WAYPOINT, (2000.0, 3000.0, 200.0), {}))
    g = MissionGuidance(items, GEO, "fixed-wing", Limits(cruise=40.0), turn_radius=280.0)
    g.update(_state(0.0, 0.0, 200.0))
    # a 90 deg corner: switch R tan 45 = 280 m before it
    assert g.update(_state(1715.0, 0.0, 200.0)).target[0] == pytest.approx(2000.0, abs=0.1)
    g.update(_state(1725.0, 0.0, 200.0, t=5.0))
    assert g.reached == [(0, 5.0)]
    # passing abeam the second waypoint 60 m to the side counts as reached
    g.update(_state(1940.0, 3001.0, 200.0, t=80.0))
    assert g.reached[-1] == (1, 80.0)


def test_fixed_wing_loiters_until_the_altitude_is_reached():
    items = _items((fm.NAV_WAYPOINT, (2000.0, 0.0, 300.0), {}),
                   (fm.NAV_WAYPOINT, (4000.0, 0.0, 300.0), {}))
    g = MissionGuidance(items, GEO, "fixed-wing", Limits(cruise=40.0), turn_radius=280.0)
    g.update(_state(0.0, 0.0, 200.0))
    sp = g.update(_state(2001.0, 0.0, 250.0))  # over it, 50 m low
    assert sp.mode == LOITER and g.current == 0
    g.update(_state(2001.0, 0.0, 295.0, t=60.0))  # within NAV_FW_ALT_RAD (10 m)
    assert g.reached == [(0, 60.0)]


def test_rtl_returns_at_altitude_then_lands():
    items = _items((fm.NAV_WAYPOINT, (100.0, 0.0, 20.0), {}),
                   (fm.NAV_RETURN_TO_LAUNCH, (0, 0, 0), {}))
    g = MissionGuidance(items, GEO, "multirotor", Limits(), home=(5.0, 5.0, 0.15))
    g.update(_state(100.0, 0.0, 20.0))
    sp = g.update(_state(100.0, 0.0, 20.0))
    assert sp.mode == GOTO and sp.target == (5.0, 5.0, 20.0)
    assert g.rtl_phase == 1
    sp = g.update(_state(5.5, 5.0, 20.0))
    assert sp.mode == LAND and sp.target[:2] == (5.0, 5.0) and g.rtl_phase == 2
    g.update(_state(5.0, 5.0, 0.15, t=30.0, on_ground=True, armed=False))
    assert g.finished and g.reached[-1] == (1, 30.0)


def test_planned_track_adds_the_climb_and_the_descent():
    items = _items((fm.NAV_TAKEOFF, (0.0, 0.0, 15.0), {}),
                   (fm.DO_CHANGE_SPEED, (0, 0, 0), {"param2": 5.0}),
                   (fm.NAV_WAYPOINT, (60.0, 0.0, 20.0), {}),
                   (fm.NAV_LAND, (60.0, 40.0, 0.0), {}))
    g = MissionGuidance(items, GEO, "multirotor", Limits())
    pts = np.array(planned_track(g.steps, (2.0, 0.0, 0.0), (2.0, 0.0, 0.0), "multirotor"))
    want = [(2, 0, 0), (2, 0, 15), (60, 0, 20), (60, 40, 20), (60, 40, 0)]
    assert pts == pytest.approx(np.array(want, dtype=float), abs=0.02)


def test_set_current_restarts_from_where_the_vehicle_is():
    items = _items((fm.NAV_WAYPOINT, (100.0, 0.0, 20.0), {}),
                   (fm.NAV_WAYPOINT, (100.0, 100.0, 20.0), {}),
                   (fm.NAV_WAYPOINT, (0.0, 100.0, 20.0), {}))
    g = MissionGuidance(items, GEO, "multirotor", Limits())
    g.update(_state(0.0, 0.0, 20.0))
    g.set_current(2, _state(40.0, 10.0, 20.0))
    sp = g.update(_state(40.0, 10.0, 20.0))
    assert g.current == 2 and sp.previous == (40.0, 10.0, 20.0)
    assert sp.target == pytest.approx((0.0, 100.0, 20.0), abs=0.02)
    with pytest.raises(ValueError):
        g.set_current(7, _state(0.0, 0.0, 20.0))
