"""The feasibility report checks the flight the vehicle will fly, not the waypoint polyline:
each defect flagged at the right item with the right code, constraint and amount."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from flight import climb as fw_climb
from flight import mission as fm
from flight.feasibility import StartState, check, validator
from flight.flown import Unflyable
from flight.geofence import Zone, swept_breach
from flight.mission import FRAME_MISSION, MissionItem, from_plan, resequence
from flight.plan_file import read_plan
from flight.sequence import DO_JUMP
from planner import plan_scenario, tracking
from planner.scenario import parse_scenario
from planner.wind import Wind
from tests.flight.helpers import QGC, box_scenario, known_result, paper_3d

ROOT = Path(__file__).resolve().parents[2]

CLEAN = [[0, 0, 20], [0, 80, 20], [100, 100, 20]]


def errors(report):
    return [(f.item, f.code) for f in report.errors]


def with_items(m, items):
    return replace(m, items=resequence(items, fm.MISSION))


def fw_scenario(d_min: float = 100.0, h_max: float = 600.0):
    """A 6 km x 6 km valley at 100 m for the c172x (cruise 40 m/s): one box in the middle."""
    return parse_scenario({
        "world": {"origin": {"lat": 47.0, "lon": 8.0, "alt": 400.0}, "size": [61, 61, 7],
                  "resolution": 100.0},
        "obstacle": [{"kind": "box", "min": [2800, 2800, 0], "max": [3200, 3200, 600]}],
        "mission": {"start": [500.0, 500.0, 300.0], "goal": [5500.0, 5500.0, 300.0],
                    "h_min": 100.0, "h_max": h_max, "v_max": 55.0, "d_min": d_min,
                    "vehicle": "fixed-wing", "cruise_speed": 40.0},
    }, "valley.toml")


def test_clean_missions_have_no_errors():
    scn = box_scenario()
    r = check(from_plan(known_result(CLEAN), scn), scn)
    assert r.feasible and r.findings == []
    # the report carries the predicted flight time: climb 20 m at 3 m/s, 80 m + 102 m at
    # 10 m/s, descend 20 m at 1.5 m/s
    assert r.to_json()["flight_time_s"] == pytest.approx(20 / 3 + 80 / 10 + 101.98 / 10
                                                         + 20 / 1.5, abs=0.2)
    p3 = paper_3d()
    r = check(from_plan(plan_scenario(p3, "dijkstra"), p3), p3)
    assert r.feasible and r.errors == []


def test_our_own_planner_keeps_the_margin_a_flight_needs():
    """Planned at d_min a leg fails the flight-true check (the vehicle strays by its
    envelope); planned with the scenario's margin it passes."""
    p3 = paper_3d()
    assert p3.mission.margin_m == tracking.default_margin("multirotor", 10.0) > 1.0
    bare = check(from_plan(plan_scenario(p3, "astar", margin=False), p3), p3)
    assert not bare.feasible and {f.code for f in bare.errors} == {"segment-clearance"}
    assert all(0 < f.by < p3.mission.margin_m for f in bare.errors)
    assert check(from_plan(plan_scenario(p3, "astar"), p3), p3).feasible


def test_a_leg_needs_d_min_plus_the_tracking_envelope():
    scn = box_scenario()  # box nodes span x, y in [40, 60]; d_min 5 m
    # the one leg starts after the takeoff climb and ends in the landing: stops, whose
    # corners the measured table does not cover, so the worst turn's envelope
    env = tracking.envelope("multirotor", 10.0, math.nan)
    assert env == max(tracking.envelope("multirotor", 10.0, th) for th in range(0, 181, 30))
    assert 0.5 < env < 3.0
    near = check(from_plan(known_result([[0, 65.1, 20], [100, 65.1, 20]]), scn), scn)
    assert errors(near) == [(3, "segment-clearance")]
    f = near.errors[0]
    # the exact clearance of the leg is 5.0992 m: degE7 positions round by millimetres
    assert f.constraint == "clearance" and f.by == pytest.approx(5.0 + env - 5.1, abs=0.01)
    assert f.message == (f"item 3: the leg to item 3 passes 5.1 m from obstacle #1 (box); it "
                         f"needs d_min 5 m + {env:.1f} m tracking envelope at 10 m/s")
    y = 65.0 + env + 0.05
    assert check(from_plan(known_result([[0, y, 20], [100, y, 20]]), scn), scn).feasible
    through = check(from_plan(known_result([[0, 50, 20], [100, 50, 20]]), scn), scn)
    assert errors(through) == [(3, "segment-clearance")]
    assert "passes through obstacle #1 (box)" in through.errors[0].message
    # the ends alone are far from the box: only the check along the leg finds it
    assert scn.world.clearance_at([[0, 50, 20], [100, 50, 20]]).min() == 40.0


def test_a_corner_within_a_large_acceptance_radius_is_checked_as_flown():
    scn = box_scenario()
    m = from_plan(known_result([[0, 0, 20], [0, 100, 20], [100, 100, 20]]), scn)
    assert check(m, scn).feasible  # the default 2 m radius: the envelope covers the cut
    items = list(m.items)
    items[3] = replace(items[3], param2=80.0)  # the corner at (0, 100) is cut 80 m short
    r = check(with_items(m, items), scn)
    assert errors(r) == [(3, "corner-clearance")]
    assert r.errors[0].constraint == "clearance"
    assert "with its 80 m acceptance radius the vehicle may cut the corner" in \
        r.errors[0].message


def test_relative_altitudes_are_taken_against_the_vehicle_s_home_not_the_plan_s():
    """PX4's own test missions (test/mavsdk_tests/fw_mission.plan) put plannedHomePosition at
    altitude 0; against a scenario whose home is 488 m up, their 20 m items were read as
    -468 m. The vehicle's home decides, as in PX4; the plan's home is a warning."""
    scn = paper_3d()
    m = from_plan(plan_scenario(scn, "astar"), scn)
    assert all(f.code != "home" for f in check(m, scn).findings)  # our plan: the same home
    lat, lon, _ = m.home
    for home in ((lat, lon, 0.0), (lat + 0.001, lon, 600.0)):
        r = check(replace(m, home=home), scn)
        assert r.feasible, [f.message for f in r.errors]
        first = r.findings[0]
        assert (first.item, first.severity, first.code) == (-1, "warning", "home")
        assert "as PX4 does" in first.message
    # the vehicle's home: the takeoff point on a hill 8.4 m above the 488 m origin
    assert "496 m below" in check(replace(m, home=(lat, lon, 0.0)), scn).findings[0].message
    assert "111 m from" in check(replace(m, home=(lat + 0.001, lon, 600.0)), scn
                                 ).findings[0].message
    # without a scenario the plan's home is the only one there is
    assert all(f.code != "home" for f in check(replace(m, home=(lat, lon, 0.0))).findings)


def test_altitude_band():
    scn = box_scenario()
    m = from_plan(known_result([[0, 0, 20], [0, 80, 40], [100, 100, 20]]), scn)
    items = list(m.items)
    items[3] = replace(items[3], z=60.0)
    r = check(with_items(m, items), scn)
    assert (3, "altitude-high") in errors(r)
    f = next(f for f in r.errors if f.code == "altitude-high")
    assert f.message == "item 3: the leg to item 3 reaches 60 m, above h_max 50 m"
    assert f.constraint == "altitude" and f.by == pytest.approx(10.0)
    items[3] = replace(items[3], z=3.0)
    assert (3, "altitude-low") in errors(check(with_items(m, items), scn))


def test_return_to_launch_at_the_return_altitude():
    """RTL climbs to RTL_RETURN_ALT (60 m) before going home: in a 50 m band that is a
    breach at the RTL item, and a lower return altitude (a PX4 parameter) makes it fine."""
    from flight import px4_params

    scn = box_scenario()
    m = from_plan(known_result([[0, 0, 20], [0, 80, 20], [30, 100, 20]]), scn, end="rtl")
    rtl = m.items[-1].seq
    r = check(m, scn)
    assert errors(r) == [(rtl, "altitude-high")]
    assert r.errors[0].message == f"item {rtl}: the climb of item {rtl} reaches 60 m, above " \
        "h_max 50 m"
    low = {**px4_params.defaults("multirotor"), "RTL_RETURN_ALT": 30.0}
    assert check(m, scn, params=low).feasible
    # the return leg itself is flown and checked: straight home from (100, 100) over the box
    m2 = from_plan(known_result(CLEAN), scn, end="rtl")
    r2 = check(m2, scn, params=low)
    assert (m2.items[-1].seq, "rtl-clearance") in errors(r2)


def jump(target: float, repeats: float) -> MissionItem:
    return MissionItem(0, FRAME_MISSION, DO_JUMP, param1=target, param2=repeats)


def test_do_jump_is_followed_as_px4_follows_it():
    scn = box_scenario()
    m = from_plan(known_result([[0, 0, 20], [0, 100, 20], [100, 100, 20]]), scn)
    items = list(m.items[:-1])  # without the landing
    land = m.items[-1]
    # back to item 3 (0, 100) once: the flight goes (100,100) -> (0,100) again: clean
    ok = check(with_items(m, items + [jump(3, 1), land]), scn)
    assert ok.feasible
    # back to item 2 (0, 0): the jump's leg (100,100) -> (0,0) crosses the box (and its
    # fence polygon)
    r = check(with_items(m, items + [jump(2, 1), land]), scn)
    assert errors(r) == [(2, "geofence"), (2, "segment-clearance")]
    # the flight time counts the loop: one more pass of two legs
    once = check(with_items(m, items + [jump(3, 0), land]), scn).prediction.duration_s
    twice = ok.prediction.duration_s
    assert twice - once == pytest.approx(2 * 100 / 10, abs=0.5)
    for target, reps, why in [(999, 1, "not an item of the mission"),
                              (5, 20, "DO_JUMPs in a row"), (3, -1, "for ever")]:
        bad = check(with_items(m, items + [jump(target, reps), land]), scn)
        assert errors(bad) == [(5, "do-jump")], (target, reps)
        assert why in bad.errors[0].message
    # to itself with a few repeats: passed over, flown as if absent
    assert check(with_items(m, items + [jump(5, 3), land]), scn).feasible


def test_holds_and_loiters_count_toward_the_mission_duration():
    scn = box_scenario()
    m = from_plan(known_result(CLEAN), scn)
    items = list(m.items)
    base = check(m, scn).prediction.duration_s
    items[3] = replace(items[3], param1=60.0)  # hold 60 s at the waypoint
    r = check(with_items(m, items), scn)
    assert r.feasible and r.prediction.duration_s == pytest.approx(base + 60.0, abs=1.0)
    items[3] = replace(items[3], param1=3e38)
    r = check(with_items(m, items), scn)
    assert errors(r) == [(3, "duration")] and r.errors[0].constraint == "duration"
    assert r.errors[0].message.startswith("item 3: its 3e+38 s hold makes the flight take ")
    loiter = MissionItem(0, fm.FRAME_GLOBAL_RELATIVE_ALT_INT, fm.NAV_LOITER_TIME,
                         param1=3600.0, x=items[3].x, y=items[3].y, z=items[3].z)
    r = check(with_items(m, list(m.items[:4]) + [loiter] + list(m.items[4:])), scn)
    assert errors(r) == [(4, "duration")]
    unlim = replace(loiter, command=fm.NAV_LOITER_UNLIM, param1=0.0)
    r = check(with_items(m, list(m.items[:4]) + [unlim] + list(m.items[4:])), scn)
    assert r.feasible
    assert [(f.item, f.code) for f in r.warnings] == [(5, "never-flown"), (6, "never-flown")]


def test_commands_the_simulator_cannot_fly_are_refused_not_skipped():
    scn = box_scenario()
    m = from_plan(known_result(CLEAN), scn)
    items = list(m.items)
    turns = MissionItem(0, fm.FRAME_GLOBAL_RELATIVE_ALT_INT, fm.NAV_LOITER_TURNS, param1=2,
                        x=items[3].x, y=items[3].y, z=20.0)
    r = check(with_items(m, items[:4] + [turns] + items[4:]), scn)
    assert errors(r) == [(4, "unsupported-command")]
    assert "PX4 does not fly NAV_LOITER_TURNS" in r.errors[0].message
    vtol = MissionItem(0, FRAME_MISSION, 3000, param1=4)
    assert errors(check(with_items(m, items[:2] + [vtol] + items[2:]), scn)) == \
        [(2, "unsupported-command")]
    camera = MissionItem(0, FRAME_MISSION, 2000)  # IMAGE_START_CAPTURE: changes no flight
    assert check(with_items(m, items[:2] + [camera] + items[2:]), scn).feasible
    with pytest.raises(Unflyable):
        from flight.flown import manoeuvre
        manoeuvre(turns, lambda it: (0.0, 0.0, 0.0), "multirotor", {"NAV_ACC_RAD": 2.0})


def test_speeds():
    scn = box_scenario()
    m = from_plan(known_result(CLEAN), scn)
    items = list(m.items)
    items[1] = replace(items[1], param2=15.0)
    r = check(with_items(m, items), scn)
    assert errors(r) == [(1, "speed")]
    assert r.errors[0].message == "item 1: speed 15 m/s exceeds v_max 12 m/s"
    fw = fw_scenario()
    # the final loiter is entered from its centre: its swing (2 turn radii) stays 1 km from
    # the fence
    mf = from_plan(known_result([[500, 500, 300], [2250, 1000, 300], [4000, 1500, 300]]), fw)
    assert check(mf, fw).feasible
    items = list(mf.items)
    items[1] = replace(items[1], param2=20.0)  # below the c172x's 28 m/s
    r = check(with_items(mf, items), fw)
    assert errors(r) == [(1, "speed-stall")] and r.errors[0].by == pytest.approx(8.0)


def test_fixed_wing_turns_climbs_loiters_and_landing():
    fw = fw_scenario()
    r = turn_radius_40 = 40.0 ** 2 / (9.80665 * math.tan(math.radians(30)))
    assert r == pytest.approx(282.6, abs=0.1)
    # two 90 deg turns 300 m apart: each needs R tan 45 = 282.6 m of leg on both sides, so
    # the second one has no room left
    path = [[500, 500, 300], [1500, 500, 300], [1500, 800, 300], [2500, 800, 300]]
    t = check(from_plan(known_result(path), fw), fw)
    assert errors(t) == [(4, "turn-radius")] and t.errors[0].constraint == "turn"
    assert "a 90 deg turn at 40 m/s needs 282.6 m of straight leg" in t.errors[0].message
    # a climb of 500 m over 1000 m: 26.6 deg against asin(4 / 40) = 5.7 deg
    c = check(from_plan(known_result([[500, 500, 150], [1500, 500, 550],
                                      [5500, 500, 550]]), fw), fw)
    assert (3, "climb-angle") in errors(c)
    # our own loiter at the goal gets the turn radius, a 10 m one is refused
    m = from_plan(known_result([[500, 500, 300], [4000, 1500, 300]]), fw)
    assert m.items[-1].command == fm.NAV_LOITER_UNLIM
    assert m.items[-1].param3 == math.ceil(turn_radius_40)
    assert check(m, fw).feasible
    items = list(m.items)
    items[-1] = replace(items[-1], param3=10.0)
    assert errors(check(with_items(m, items), fw)) == [(len(items) - 1, "loiter-radius")]
    # a landing straight below the last waypoint is far steeper than FW_LND_ANG
    land = from_plan(known_result([[500, 500, 300], [5500, 500, 300]]), fw, end="land")
    assert (land.items[-1].seq, "landing-slope") in errors(check(land, fw))
    # a loiter to altitude of radius 1 m (param2, as in PX4's fw_mission.plan) between two
    # waypoints is flown as an orbit and an exit orbit: one error, not one per orbit
    corner = from_plan(known_result([[500, 500, 300], [2500, 500, 300], [2500, 2500, 300]]), fw)
    items = list(corner.items)
    items[-3] = replace(items[-3], command=fm.NAV_LOITER_TO_ALT, param1=75.0, param2=1.0)
    loiter = [e for e in errors(check(with_items(corner, items), fw)) if e[1] == "loiter-radius"]
    assert loiter == [(items[-3].seq, "loiter-radius")]


def test_a_fixed_wing_swing_is_sideways_not_down():
    # the loiter at the goal is entered from its centre: turning onto the circle swings the
    # entry leg up to 2 radii (566 m) sideways. A plain below (its nodes 300 m down) is no
    # reason to refuse it (was: the swing was taken in every direction, 100 + 11 + 566 m
    # needed from the ground); a mast 600 m to the side of the goal still is.
    def valley(*extra):
        return parse_scenario({
            "world": {"origin": {"lat": 47.0, "lon": 8.0, "alt": 400.0}, "size": [61, 61, 7],
                      "resolution": 100.0},
            "obstacle": [{"kind": "box", "name": "plain", "min": [0, 0, 0],
                          "max": [6000, 6000, 10]}, *extra],
            "mission": {"start": [500.0, 3000.0, 300.0], "goal": [4500.0, 3000.0, 300.0],
                        "h_min": 100.0, "h_max": 600.0, "v_max": 55.0, "d_min": 100.0,
                        "vehicle": "fixed-wing", "cruise_speed": 40.0},
        }, "valley.toml")

    path = [[500, 3000, 300], [4500, 3000, 300]]
    plain = valley()
    m = from_plan(known_result(path), plain)
    assert m.items[-1].command == fm.NAV_LOITER_UNLIM
    assert check(m, plain).feasible
    mast = valley({"kind": "box", "name": "mast", "min": [4400, 3600, 0],
                   "max": [4600, 3800, 600]})
    r = check(from_plan(known_result(path), mast), mast)
    last = m.items[-1].seq
    assert errors(r) == [(last, "segment-clearance")]
    # the swept disc's edge reaches 566 m of the 600 m to the mast: 34 m are left of 111
    env = tracking.envelope("fixed-wing", 40.0, 0.0)
    assert r.errors[0].by == pytest.approx(100.0 + env - 34.0, abs=0.5)
    assert "swinging up to 566 m sideways, may pass 34.0 m from obstacle #2 (box, mast)" in \
        r.errors[0].message


def test_turbulence_the_envelope_does_not_hold_in_is_refused():
    # the fixed-wing's envelope is measured in steady wind and holds in no turbulence (in
    # moderate turbulence fixed_wing_valley's flights left it and stalled into obstacles);
    # the multirotor's holds up to moderate
    fw = fw_scenario()
    m = from_plan(known_result([[500, 500, 300], [2250, 1000, 300], [4000, 1500, 300]]), fw)
    for wind, ok in (("8@270", True), ("8@270:light", False), ("8@270:moderate", False)):
        s = replace(fw, mission=replace(fw.mission, wind=Wind.parse(wind)))
        r = check(m, s)
        assert r.feasible is ok, (wind, errors(r))
        if not ok:
            assert errors(r) == [(-1, "untracked")]
            assert r.errors[0].message.startswith(
                f"no tracking envelope of the fixed-wing holds in {wind.split(':')[1]} "
                "turbulence (it holds in: none)")
    scn = box_scenario()
    mc = from_plan(known_result(CLEAN), scn)
    for wind, ok in (("3@90:light", True), ("3@90:moderate", True), ("3@90:severe", False)):
        s = replace(scn, mission=replace(scn.mission, wind=Wind.parse(wind)))
        assert check(mc, s).feasible is ok, wind


def test_a_swing_keeps_its_reach_from_the_fence():
    square = Zone(True, vertices=((0, 0), (1000, 0), (1000, 1000), (0, 1000)))
    a, b = np.array([100.0, 500.0]), np.array([900.0, 500.0])  # 100 m from the square's sides
    assert swept_breach([square], a, b, 99.0) is None
    assert swept_breach([square], a, b, 101.0) is square
    post = Zone(False, vertices=((400, 650), (600, 650), (600, 750), (400, 750)))  # 150 m off
    assert swept_breach([square, post], a, b, 99.0) is None
    assert swept_breach([square, post], a, b, 120.0) is square  # the sides are 100 m away
    assert swept_breach([post], a, b, 149.0) is None
    assert swept_breach([post], a, b, 151.0) is post
    disc = Zone(False, center=(500.0, 700.0), radius=100.0)  # 100 m from the segment's middle
    assert swept_breach([disc], a, b, 99.0) is None and swept_breach([disc], a, b, 101.0) is disc
    ring = Zone(True, center=(500.0, 500.0), radius=500.0)  # the ends 400 m from its centre
    assert swept_breach([ring], a, b, 99.0) is None and swept_breach([ring], a, b, 101.0) is ring
    # the segment itself outside: the breach fence_breach finds
    assert swept_breach([square], a, np.array([1100.0, 500.0]), 0.0) is square


def test_climbs_the_aircraft_cannot_hold_at_its_airspeed_are_refused():
    t = fw_climb.table()
    v, rate = t["airspeeds"], t["climb_mps"]
    assert fw_climb.climb_rate(v[2]) == rate[2]
    mid = (v[0] + v[1]) / 2  # between two airspeeds: the smaller climb
    assert fw_climb.climb_rate(mid) == min(rate[0], rate[1])
    assert fw_climb.climb_rate(10.0) == rate[0] and fw_climb.climb_rate(99.0) == rate[-1]
    # slow, the c172x climbs far less than FW_T_CLMB_MAX (4 m/s)
    assert rate[0] < 3.0 < 3.5 < max(rate) <= 4.0
    fw = fw_scenario(h_max=800.0)
    held = min(4.0, fw_climb.climb_rate(40.0))
    limit = math.degrees(math.asin(held / 40.0))
    # (the slope is taken over the leg and its fillet: the waypoint is passed on the arc)
    for deg, ok in ((limit - 0.2, True), (limit + 0.4, False)):
        dz = 2000 * math.tan(math.radians(deg))
        m = from_plan(known_result([[500, 500, 300], [2500, 500, 300 + dz],
                                    [4000, 1500, 300 + dz]]), fw)
        r = check(m, fw)
        assert r.feasible is ok, (deg, errors(r))
        if not ok:
            assert errors(r) == [(3, "climb-angle")]
            assert f"at most {limit:.1f} deg" in r.errors[0].message
    # a tailwind stretches the climb over more ground: 8 m/s (of any direction, taken as a
    # tailwind) takes the limit to asin(r / 48)
    windy = replace(fw, mission=replace(fw.mission, wind=Wind.parse("8@270")))
    dz = 2000 * math.tan(math.radians(limit - 0.2))
    m = from_plan(known_result([[500, 500, 300], [2500, 500, 300 + dz], [4000, 1500, 300 + dz]]),
                  windy)
    r = check(m, windy)
    assert errors(r) == [(3, "climb-angle")]
    assert "with 8 m/s of wind behind it" in r.errors[0].message
    assert f"at most {math.degrees(math.asin(held / 48.0)):.1f} deg" in r.errors[0].message


def test_px4_structure_checks():
    scn = box_scenario()
    m = from_plan(known_result(CLEAN), scn)
    no_takeoff = with_items(m, m.items[1:])  # PX4 takes off first (MIS_TKO_LAND_REQ 0)
    assert errors(check(no_takeoff, scn)) == []
    assert errors(check(no_takeoff, scn, params={"MIS_TKO_LAND_REQ": 1})) == \
        [(1, "takeoff-landing-required")]
    assert errors(check(with_items(m, list(m.items[:2]) + [m.items[0]]), scn)) == \
        [(2, "takeoff-first")]  # a takeoff after a position item
    after_land = with_items(m, list(m.items) + [m.items[2]])
    assert (5, "land-not-last") in errors(check(after_land, scn))
    odd = list(m.items)
    odd.insert(2, MissionItem(0, 2, 31000))
    odd[6] = replace(odd[6], frame=fm.FRAME_GLOBAL_TERRAIN_ALT)
    assert errors(check(with_items(m, odd), scn)) == \
        [(2, "unsupported-command"), (6, "unsupported-frame")]
    low = list(m.items)
    low[0] = replace(low[0], z=2.5)  # PX4: at least NAV_ACC_RAD (2 m) + 1 m
    r = check(with_items(m, low))
    assert (0, "takeoff-altitude") in errors(r) and r.errors[0].by == pytest.approx(0.5)
    assert errors(check(replace(m, items=()))) == [(-1, "empty")]


def test_geofence_with_px4s_rule():
    scn = box_scenario()
    m = from_plan(known_result(CLEAN), scn)
    geo = scn.world.to_geodetic
    around_wp = fm.zone_items([Zone(False, center=(0.0, 80.0), radius=3.0)], geo)
    r = check(replace(m, fence=resequence(m.fence + around_wp, fm.FENCE)))
    assert (3, "geofence") in errors(r)
    assert "into the exclusion circle (fence item 8)" in r.errors[0].message
    # home under an exclusion circle: the return to launch would break it
    at_home = fm.zone_items([Zone(False, center=(0.0, 0.0), radius=3.0)], geo)
    r = check(replace(m, fence=resequence(m.fence + at_home, fm.FENCE)))
    assert (-1, "geofence-home") in errors(r)
    # two overlapping inclusion polygons: inside either counts (PX4), so the union holds it
    left = Zone(True, ((-10, -10), (60, -10), (60, 110), (-10, 110)))
    right = Zone(True, ((40, -10), (110, -10), (110, 110), (40, 110)))
    r = check(replace(m, fence=fm.zone_items([left, right], geo)))
    assert r.feasible, r.errors
    r = check(replace(m, fence=fm.zone_items([left], geo)))
    assert {c for _, c in errors(r)} == {"geofence"}
    # a self-intersecting inclusion polygon has no inside: malformed
    bow = Zone(True, ((-10, -10), (110, 110), (110, -10), (-10, 110)))
    assert errors(check(replace(m, fence=fm.zone_items([bow], geo)))) == \
        [(-1, "fence-malformed")]


def test_qgc_fixture_without_scenario():
    r = check(read_plan(QGC / "PX4SITL-PX4-MultiRotor.plan"))
    # its waypoints lie 2 km from home, but PX4 measures MIS_DIST_1WP to the first item with
    # a position: its takeoff, at home
    assert errors(r) == [(5, "altitude-unknown"), (7, "altitude-unknown")]
    assert "first-waypoint-distance" not in [f.code for f in r.findings]
    square = check(read_plan(QGC / "simple_square.plan"))
    assert square.feasible and [(f.item, f.code) for f in square.warnings] == \
        [(4, "no-landing")]


def test_validator_checks_mission_and_fence_together():
    scn = box_scenario()
    m = from_plan(known_result([[0, 0, 20], [0, 80, 40], [100, 100, 20]]), scn)
    items = list(m.items)
    items[3] = replace(items[3], z=60.0)
    stored = {"m": fm.Mission(m.home)}
    v = validator(m.home, scn, stored=lambda: stored["m"])
    assert v(fm.MISSION, m.items) == (0, "")
    assert v(fm.MISSION, tuple(items)) == (12, "item 3: the leg to item 3 reaches 60 m, "
                                               "above h_max 50 m")
    assert v(fm.FENCE, m.fence) == (0, "")
    assert v(fm.FENCE, m.fence[:2])[0] == 5
    assert v(fm.MISSION, ()) == (0, "")
    # a fence the stored mission would break is refused; a mission breaking the stored
    # fence is refused
    zone = fm.zone_items([Zone(False, center=(0.0, 80.0), radius=3.0)], scn.world.to_geodetic)
    stored["m"] = replace(stored["m"], items=m.items)
    code, why = v(fm.FENCE, zone)
    assert code == 14 and why.startswith("the stored mission would break this fence")
    stored["m"] = fm.Mission(m.home, fence=zone)
    assert v(fm.MISSION, m.items)[0] == 14


def test_a_check_from_the_air_starts_where_the_vehicle_is():
    scn = box_scenario()
    m = from_plan(known_result(CLEAN), scn)
    # flying at (100, 0, 20) with item 3 (0, 80) next: the leg crosses the box
    start = StartState(position=(100.0, 0.0, 20.0), home=(0.0, 0.0, 0.0), current=3)
    r = check(m, scn, start=start)
    assert (3, "segment-clearance") in errors(r)
    ok = StartState(position=(0.0, 10.0, 20.0), home=(0.0, 0.0, 0.0), current=3)
    assert check(m, scn, start=ok).feasible


def test_unknown_vehicle():
    from planner.errors import UserError

    with pytest.raises(UserError, match="unknown vehicle 'blimp'"):
        check(fm.Mission((0.0, 0.0, 0.0)), vehicle="blimp")
