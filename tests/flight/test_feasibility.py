"""The feasibility report: each defect flagged at the right item with the right code."""

from __future__ import annotations

from dataclasses import replace

import pytest

from flight import mission as fm
from flight.feasibility import check, validator
from flight.geofence import Zone
from flight.mission import MissionItem, from_plan, resequence
from flight.plan_file import read_plan
from planner import plan_scenario
from tests.flight.helpers import QGC, box_scenario, known_result, paper_3d

CLEAN = [[0, 0, 20], [0, 80, 20], [100, 100, 20]]


def errors(report):
    return [(f.item, f.code) for f in report.errors]


def test_clean_missions_have_no_errors():
    scn = box_scenario()
    r = check(from_plan(known_result(CLEAN), scn), scn)
    assert r.feasible and r.findings == []
    # a real planner's answer on the paper's 3-D scenario
    p3 = paper_3d()
    r = check(from_plan(plan_scenario(p3, "dijkstra"), p3), p3)
    assert r.feasible and r.errors == []
    assert r.to_json() == {"feasible": True, "findings": []}


def test_segment_near_an_obstacle():
    scn = box_scenario()  # box nodes span x, y in [40, 60]; d_min 5 m
    m = from_plan(known_result([[0, 62.1, 20], [100, 62.1, 20]]), scn)
    r = check(m, scn)
    assert errors(r) == [(3, "segment-clearance")]
    assert r.errors[0].message == \
        "item 3: segment 2->3 passes 2.1 m from obstacle #1 (box), d_min is 5 m"
    through = check(from_plan(known_result([[0, 50, 20], [100, 50, 20]]), scn), scn)
    assert errors(through) == [(3, "segment-clearance")]
    assert "item 3: segment 2->3 passes through obstacle #1 (box)" in \
        through.errors[0].message
    # the ends alone are far from the box: only the check along the segment finds it
    assert scn.world.clearance_at([[0, 50, 20], [100, 50, 20]]).min() == 40.0


def test_waypoint_too_close():
    scn = box_scenario()
    m = from_plan(known_result([[0, 0, 20], [30, 30, 20], [0, 100, 20]]), scn)
    far = check(m, scn)
    assert far.feasible
    m = from_plan(known_result([[0, 0, 20], [37, 37, 20], [0, 100, 20]]), scn)
    r = check(m, scn)
    assert (3, "clearance") in errors(r)
    msg = next(f.message for f in r.errors if f.code == "clearance")
    assert msg == "item 3: waypoint is 4.2 m from obstacle #1 (box), d_min is 5 m"


def test_above_h_max():
    scn = box_scenario()
    m = from_plan(known_result([[0, 0, 20], [0, 80, 40], [100, 100, 20]]), scn)
    items = list(m.items)
    items[3] = replace(items[3], z=60.0)
    r = check(replace(m, items=tuple(items)), scn)
    assert (3, "altitude-high") in errors(r)
    assert "item 3: altitude 60 m is above h_max 50 m" in [f.message for f in r.errors]
    items[3] = replace(items[3], z=3.0)
    assert (3, "altitude-low") in errors(check(replace(m, items=tuple(items)), scn))


def test_faster_than_v_max():
    scn = box_scenario()
    m = from_plan(known_result(CLEAN), scn)
    items = list(m.items)
    items[1] = replace(items[1], param2=15.0)
    r = check(replace(m, items=tuple(items)), scn)
    assert errors(r) == [(1, "speed")]
    assert r.errors[0].message == "item 1: speed 15 m/s exceeds v_max 12 m/s"
    # no speed item: a fixed-wing flies at its default 15 m/s (FW_AIRSPD_TRIM)
    fw = box_scenario(vehicle="fixed-wing")
    m = from_plan(known_result(CLEAN), fw, end="rtl")
    r = check(replace(m, items=resequence([it for it in m.items if it.command != 178])), fw)
    assert (1, "speed") in errors(r)


def test_fixed_wing_turn_too_tight():
    path = [[0, 0, 20], [50, 0, 20], [50, 20, 20], [100, 20, 20]]
    fw = box_scenario(vehicle="fixed-wing")
    r = check(from_plan(known_result(path), fw, end="rtl"), fw)
    assert errors(r) == [(3, "turn-radius"), (4, "turn-radius")]
    # R = v^2 / (g tan 30 deg) = 100 / (9.80665 * 0.57735) = 17.66 m; a 90 deg turn needs
    # R tan 45 deg = 17.66 m of leg on each side, and the 20 m leg 3->4 holds two such turns
    assert r.errors[0].message == (
        "item 3: a 90 deg turn at 10 m/s needs 17.7 m of straight leg before and after it "
        "(turn radius 17.7 m at 30 deg bank), but segment 3->4 is only 20.0 m long")
    mc = box_scenario()
    assert check(from_plan(known_result(path), mc, end="rtl"), mc).feasible
    # a steep bank (60 deg: R = 5.9 m) makes it flyable
    assert check(from_plan(known_result(path), fw, end="rtl"), fw, bank_deg=60).feasible


def test_fixed_wing_turn_cuts_a_corner_near_an_obstacle():
    fw = box_scenario(vehicle="fixed-wing", d_min=8.0)
    path = [[0, 70, 20], [70, 70, 20], [70, 0, 20]]
    r = check(from_plan(known_result(path), fw, end="rtl"), fw)
    assert errors(r) == [(3, "turn-clearance")]
    # the corner (70, 70) is 14.14 m from the box's corner node (60, 60); the fillet of
    # radius 17.66 m passes R (sqrt 2 - 1) = 7.32 m inside it: 6.83 m from the node
    assert r.errors[0].message == ("item 3: the fixed-wing turn (radius 17.7 m) cuts the "
                                   "corner by 7.3 m and passes 6.8 m from obstacle #1 (box), "
                                   "d_min is 8 m")


def test_fixed_wing_climb_and_landing():
    fw = box_scenario(vehicle="fixed-wing")
    path = known_result([[0, 0, 20], [0, 40, 45], [0, 90, 45]])
    # by default a fixed-wing mission ends in a loiter at the goal: no landing to check
    assert from_plan(path, fw).items[-1].command == fm.NAV_LOITER_UNLIM
    assert errors(check(from_plan(path, fw), fw)) == [(3, "climb-angle")]
    r = check(from_plan(path, fw, end="land"), fw)
    assert (3, "climb-angle") in errors(r)
    assert ("item 3: segment 2->3 climbs at 32.0 deg; at 10 m/s the aircraft climbs at most "
            "30.0 deg (FW_T_CLMB_MAX 5 m/s)") in [f.message for f in r.errors]
    assert (5, "landing-slope") in errors(r)  # NAV_LAND straight below the last waypoint


def test_px4_structure_checks():
    scn = box_scenario()
    m = from_plan(known_result(CLEAN), scn)
    no_takeoff = replace(m, items=resequence(m.items[1:]))
    assert errors(check(no_takeoff, scn)) == [(1, "takeoff-first")]
    after_land = resequence(list(m.items) + [m.items[2]])
    assert (5, "land-not-last") in errors(check(replace(m, items=after_land), scn))
    odd = list(m.items)
    odd.insert(2, MissionItem(0, 2, 31000))
    odd[6] = replace(odd[6], frame=fm.FRAME_GLOBAL_TERRAIN_ALT)
    assert errors(check(replace(m, items=resequence(odd)), scn)) == \
        [(2, "unsupported-command"), (6, "unsupported-frame")]
    low = list(m.items)
    low[0] = replace(low[0], z=0.5)
    assert (0, "takeoff-altitude") in errors(check(replace(m, items=tuple(low))))
    assert errors(check(replace(m, items=()))) == [(-1, "empty")]


def test_geofence_waypoints_and_segments():
    scn = box_scenario()
    m = from_plan(known_result(CLEAN), scn)
    around_wp = fm.zone_items([Zone(False, center=(0.0, 80.0), radius=3.0)],
                              scn.world.to_geodetic)
    r = check(replace(m, fence=resequence(m.fence + around_wp, fm.FENCE)))
    assert errors(r) == [(3, "geofence")]
    assert r.errors[0].message.startswith("item 3: waypoint is inside the exclusion circle")
    mid_leg = fm.zone_items([Zone(False, center=(0.0, 40.0), radius=3.0)],
                            scn.world.to_geodetic)
    r = check(replace(m, fence=resequence(m.fence + mid_leg, fm.FENCE)))
    assert errors(r) == [(3, "geofence")]
    assert "item 3: segment 2->3 crosses the exclusion circle (fence item 8)" in \
        r.errors[0].message


def test_qgc_fixture_without_scenario():
    r = check(read_plan(QGC / "PX4SITL-PX4-MultiRotor.plan"))
    # its waypoints lie 2 km from home, but PX4 measures MIS_DIST_1WP to the first item with
    # a position: its takeoff, at home
    assert errors(r) == [(5, "altitude-unknown"), (7, "altitude-unknown")]
    assert "first-waypoint-distance" not in [f.code for f in r.findings]
    square = check(read_plan(QGC / "simple_square.plan"))
    assert square.feasible and [(f.item, f.code) for f in square.warnings] == \
        [(4, "no-landing")]


def test_validator_for_the_vehicle():
    scn = box_scenario()
    m = from_plan(known_result([[0, 0, 20], [0, 80, 40], [100, 100, 20]]), scn)
    items = list(m.items)
    items[3] = replace(items[3], z=60.0)
    v = validator(m.home, scn)
    assert v(fm.MISSION, m.items) == (0, "")
    result, reason = v(fm.MISSION, tuple(items))
    assert (result, reason) == (12, "item 3: altitude 60 m is above h_max 50 m")
    assert v(fm.FENCE, m.fence) == (0, "")
    assert v(fm.FENCE, m.fence[:2])[0] == 5
    assert v(fm.MISSION, ()) == (0, "")


def test_unknown_vehicle():
    from planner.errors import UserError

    with pytest.raises(UserError, match="unknown vehicle 'blimp'"):
        check(fm.Mission((0.0, 0.0, 0.0)), vehicle="blimp")
