"""Mission sequencing on scripted states (no dynamics): acceptance, speed, holds, landing, RTL,
DO_JUMP loops, loiters, delays, and what cannot be flown."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from flight import mission as fm
from planner.errors import UserError
from planner.world import Origin, World
from sim.fixed_wing import turn_radius_at
from sim.guidance import ACCEPT, MissionGuidance, item_position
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
    # no DO_CHANGE_SPEED: PX4's MPC_XY_CRUISE, whatever the scenario's cruise
    assert sp.accept == 5.0 and sp.speed == 5.0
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


def test_fixed_wing_turns_onto_the_next_leg_on_the_fillet():
    items = _items((fm.NAV_WAYPOINT, (2000.0, 0.0, 200.0), {"param2": 10.0}),
                   (fm.NAV_WAYPOINT, (2000.0, 3000.0, 200.0), {}))
    g = MissionGuidance(items, GEO, "fixed-wing", Limits(v_max=55.0))
    sp = g.update(_state(0.0, 0.0, 200.0))
    # PX4's FW_AIRSPD_TRIM (40 m/s): a 90 deg corner on the turn radius at that speed, from
    # R before the corner to R after it (centre R left of the first leg, R before the corner)
    r = turn_radius_at(40.0)
    assert sp.mode == GOTO and sp.speed == 40.0 and sp.radius == pytest.approx(r)
    assert sp.next == pytest.approx((2000.0, 3000.0, 200.0), abs=0.02)
    cx, cy = 2000.0 - r, r
    for deg in (0.0, 30.0, 60.0, 85.0):  # round the arc: not reached before its end
        a = math.radians(-90.0 + deg)
        g.update(_state(cx + r * math.cos(a), cy + r * math.sin(a), 200.0, t=5.0))
    assert g.reached == [] and g.current == 0
    g.update(_state(2000.0, r + 1.0, 200.0, t=9.0))  # past where it joins the next leg
    assert g.reached == [(0, 9.0)]
    sp = g.update(_state(2000.0, r + 1.0, 200.0, t=9.0))
    # the next leg starts where the turn joined it
    assert sp.previous == pytest.approx((2000.0, r, 200.0), abs=0.05)


def test_fixed_wing_counts_an_overflown_waypoint():
    items = _items((fm.NAV_WAYPOINT, (2000.0, 0.0, 200.0), {"param2": 10.0}),
                   (mavlink.MAV_CMD_NAV_DELAY, (0, 0, 0), {"param1": 5.0}))
    g = MissionGuidance(items, GEO, "fixed-wing", Limits(v_max=55.0))
    g.update(_state(0.0, 0.0, 200.0))
    g.update(_state(2001.0, 60.0, 200.0, t=5.0))  # 60 m beside it, past it: overflown
    assert g.reached == [(0, 5.0)]


def test_fixed_wing_loiters_until_the_altitude_is_reached():
    items = _items((fm.NAV_WAYPOINT, (2000.0, 0.0, 300.0), {}),
                   (fm.NAV_WAYPOINT, (4000.0, 0.0, 300.0), {}))
    g = MissionGuidance(items, GEO, "fixed-wing", Limits(v_max=55.0))
    g.update(_state(0.0, 0.0, 200.0))
    sp = g.update(_state(2001.0, 0.0, 250.0))  # over it, 50 m low
    assert sp.mode == LOITER and g.current == 0
    g.update(_state(2001.0, 0.0, 295.0, t=60.0))  # within NAV_FW_ALT_RAD (10 m)
    assert g.reached == [(0, 60.0)]


def test_rtl_climbs_to_the_return_altitude_then_returns_and_lands():
    items = _items((fm.NAV_WAYPOINT, (100.0, 0.0, 20.0), {}),
                   (fm.NAV_RETURN_TO_LAUNCH, (0, 0, 0), {}))
    g = MissionGuidance(items, GEO, "multirotor", Limits(), home=(5.0, 5.0, 0.0))
    g.update(_state(100.0, 0.0, 20.0))
    sp = g.update(_state(100.0, 0.0, 20.0))
    # RTL_RETURN_ALT: 60 m above home, climbed where the last item was reached
    assert sp.mode == GOTO and sp.target == pytest.approx((100.0, 0.0, 60.0), abs=0.02)
    assert g.rtl_phase == 1 and g.band
    sp = g.update(_state(100.0, 0.0, 59.5))
    assert sp.mode == GOTO and sp.target == (5.0, 5.0, 60.0)
    assert sp.previous == pytest.approx((100.0, 0.0, 60.0), abs=0.02)
    sp = g.update(_state(5.5, 5.0, 60.0))
    assert sp.mode == LAND and sp.target[:2] == (5.0, 5.0) and g.rtl_phase == 2
    assert not g.band  # the landing is not the mission proper
    g.update(_state(5.0, 5.0, 0.15, t=30.0, on_ground=True, armed=False))
    assert g.finished and g.reached[-1] == (1, 30.0)


def test_rtl_above_the_return_altitude_goes_straight_home():
    items = _items((fm.NAV_WAYPOINT, (100.0, 0.0, 80.0), {}),
                   (fm.NAV_RETURN_TO_LAUNCH, (0, 0, 0), {}))
    g = MissionGuidance(items, GEO, "multirotor", Limits(), home=(5.0, 5.0, 0.0))
    g.update(_state(100.0, 0.0, 80.0))
    assert g.update(_state(100.0, 0.0, 80.0)).target == pytest.approx((5.0, 5.0, 80.0))


def _loop(repeats: float) -> list:
    """Takeoff, speed, waypoints 2-4, DO_JUMP to 2 (``repeats``), waypoint 6."""
    wps = [(60.0, 0.0, 20.0), (60.0, 60.0, 20.0), (0.0, 60.0, 20.0)]
    return _items((fm.NAV_TAKEOFF, (0.0, 0.0, 20.0), {}),
                  (fm.DO_CHANGE_SPEED, (0, 0, 0), {"param1": 1.0, "param2": 6.0}),
                  *((fm.NAV_WAYPOINT, p, {}) for p in wps),
                  (mavlink.MAV_CMD_DO_JUMP, (0, 0, 0), {"param1": 2.0, "param2": repeats}),
                  (fm.NAV_WAYPOINT, (0.0, 0.0, 20.0), {}))


def _fly_scripted(g: MissionGuidance, limit: int = 200) -> None:
    """Put the vehicle on each setpoint's target in turn, a second apart."""
    sp = g.update(_state(0.0, 0.0, 20.0))
    for k in range(limit):
        if g.finished:
            return
        sp = g.update(_state(*sp.target, t=float(k + 1)))


def test_do_jump_flies_the_loop_body_repeats_plus_one_times():
    g = MissionGuidance(_loop(2), GEO, "multirotor", Limits())
    _fly_scripted(g)
    assert g.finished
    # PX4: the body 2-4 flown 1 + 2 times, the jump itself never reached
    assert [s for s, _ in g.reached] == [0, 1, 2, 3, 4, 2, 3, 4, 2, 3, 4, 6]
    assert g.items_total == 6 and g.items_reached == 6  # every item but the DO_JUMP
    assert g.sequencer.counts == {5: 2}


def test_do_jump_corner_is_cut_toward_the_jump_target():
    g = MissionGuidance(_loop(1), GEO, "multirotor", Limits())
    for p in ((0.0, 0.0, 20.0), (60.0, 0.0, 20.0), (60.0, 60.0, 20.0)):
        g.update(_state(*p))
    sp = g.update(_state(60.0, 60.0, 20.0))
    # flying to item 4 (0, 60), the next waypoint is item 2 (60, 0) behind the jump
    assert g.current == 4 and sp.next == pytest.approx((60.0, 0.0, 20.0), abs=0.02)


def test_set_current_keeps_the_jump_counters():
    g = MissionGuidance(_loop(1), GEO, "multirotor", Limits())
    for p in ((0.0, 0.0, 20.0), (60.0, 0.0, 20.0), (60.0, 60.0, 20.0), (0.0, 60.0, 20.0)):
        g.update(_state(*p))
    assert g.current == 2 and g.sequencer.counts == {5: 1}  # the one jump taken
    g.set_current(5, _state(0.0, 60.0, 20.0))  # the DO_JUMP: used up, passed over
    assert g.current == 6 and g.sequencer.counts == {5: 1}


def test_an_unlimited_loiter_is_the_end_of_the_mission():
    items = _items((fm.NAV_WAYPOINT, (100.0, 0.0, 20.0), {}),
                   (fm.NAV_LOITER_UNLIM, (100.0, 100.0, 20.0), {}),
                   (fm.NAV_WAYPOINT, (0.0, 100.0, 20.0), {}))
    g = MissionGuidance(items, GEO, "multirotor", Limits())
    g.update(_state(0.0, 0.0, 20.0))
    g.update(_state(100.0, 0.0, 20.0, t=1.0))
    sp = g.update(_state(100.0, 50.0, 20.0, t=2.0))
    assert sp.mode == GOTO and g.current == 1
    sp = g.update(_state(100.0, 99.0, 20.0, t=3.0))  # arrived: reached, and held for good
    assert g.finished and g.reached == [(0, 1.0), (1, 3.0)] and g.current is None
    assert sp.mode == LOITER and sp.target == pytest.approx((100.0, 100.0, 20.0), abs=0.02)
    assert g.items_total == 2  # item 2 is never flown
    for t in (100.0, 1e6):
        assert g.update(_state(100.0, 100.0, 20.0, t=t)).mode == LOITER


def test_a_timed_loiter_and_a_delay_hold_for_their_seconds():
    items = _items((fm.NAV_LOITER_TIME, (50.0, 0.0, 20.0), {"param1": 30.0}),
                   (mavlink.MAV_CMD_NAV_DELAY, (0, 0, 0), {"param1": 12.0}),
                   (fm.NAV_WAYPOINT, (50.0, 50.0, 20.0), {}))
    g = MissionGuidance(items, GEO, "multirotor", Limits())
    g.update(_state(0.0, 0.0, 20.0))
    assert g.update(_state(49.5, 0.0, 20.0, t=10.0)).mode == LOITER  # arrived at 10 s
    assert g.update(_state(50.0, 0.0, 20.0, t=39.9)).mode == LOITER and g.current == 0
    sp = g.update(_state(50.0, 0.0, 20.0, t=40.0))  # 30 s later: on to the delay
    assert g.reached == [(0, 40.0)] and g.current == 1
    assert sp.mode == LOITER and sp.target == pytest.approx((50.0, 0.0, 20.0), abs=0.02)
    assert g.update(_state(50.0, 0.0, 20.0, t=51.9)).mode == LOITER
    sp = g.update(_state(50.0, 0.0, 20.0, t=52.0))
    assert g.reached[-1] == (1, 52.0) and sp.mode == GOTO


def test_loiter_to_alt_gets_there_at_the_present_altitude_then_climbs():
    items = _items((fm.NAV_LOITER_TO_ALT, (50.0, 0.0, 40.0), {}),
                   (fm.NAV_WAYPOINT, (50.0, 50.0, 40.0), {}))
    g = MissionGuidance(items, GEO, "multirotor", Limits())
    sp = g.update(_state(0.0, 0.0, 20.0))
    assert sp.mode == GOTO and sp.target == pytest.approx((50.0, 0.0, 20.0), abs=0.02)
    sp = g.update(_state(50.0, 0.0, 20.0, t=20.0))
    assert sp.mode == LOITER and sp.target == pytest.approx((50.0, 0.0, 40.0), abs=0.02)
    g.update(_state(50.0, 0.0, 39.5, t=30.0))
    assert g.reached == [(0, 30.0)]


@pytest.mark.parametrize("command, why", [
    (mavlink.MAV_CMD_NAV_LOITER_TURNS, "NAV_LOITER_TURNS"),
    (mavlink.MAV_CMD_NAV_VTOL_TAKEOFF, "VTOL"),
    (mavlink.MAV_CMD_CONDITION_DELAY, "CONDITION_DELAY"),
    (31999, "not supported"),
])
def test_an_item_the_simulator_cannot_fly_is_refused_not_skipped(command, why):
    items = _items((fm.NAV_WAYPOINT, (100.0, 0.0, 20.0), {}), (command, (0, 0, 0), {}))
    with pytest.raises(UserError, match=f"^item 1: .*{why}") as e:
        MissionGuidance(items, GEO, "multirotor", Limits())
    assert "\n" not in str(e.value)


def test_a_do_jump_px4_cannot_follow_is_refused():
    items = _items((fm.NAV_WAYPOINT, (100.0, 0.0, 20.0), {}),
                   (mavlink.MAV_CMD_DO_JUMP, (0, 0, 0), {"param1": 999.0, "param2": 1.0}))
    with pytest.raises(UserError, match="^item 1: DO_JUMP target 999"):
        MissionGuidance(items, GEO, "multirotor", Limits())


@pytest.mark.parametrize("speed", [10.0, 20.0, 60.0])
def test_a_fixed_wing_speed_outside_its_airspeeds_is_refused_not_changed(speed):
    items = _items((fm.DO_CHANGE_SPEED, (0, 0, 0), {"param1": 0.0, "param2": speed}),
                   (fm.NAV_WAYPOINT, (2000.0, 0.0, 200.0), {}))
    with pytest.raises(UserError, match="^item 0: DO_CHANGE_SPEED to .* 28..55 m/s"):
        MissionGuidance(items, GEO, "fixed-wing", Limits(v_max=100.0))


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
