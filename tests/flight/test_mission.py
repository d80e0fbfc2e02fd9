"""Waypoints -> MAVLink mission items: commands, parameters, coordinates, geofence."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flight import mission as fm
from flight.errors import MissionBuildError
from flight.geofence import Zone, world_zones
from flight.mission import from_plan
from planner.result import PlanResult
from tests.flight.helpers import PAPER_3D_PATH, box_scenario, known_result, paper_2d, paper_3d


@pytest.fixture(scope="module")
def scn3():
    return paper_3d()


def test_items_from_a_known_3d_path(scn3):
    m = from_plan(known_result(PAPER_3D_PATH), scn3)
    # takeoff, speed, one waypoint per waypoint (waypoint i is item i + 2), land
    assert len(m.items) == 9
    assert [it.command for it in m.items] == [22, 178, 16, 16, 16, 16, 16, 16, 21]
    assert [it.seq for it in m.items] == list(range(9))
    assert [it.current for it in m.items] == [1, 0, 0, 0, 0, 0, 0, 0, 0]
    assert [it.frame for it in m.items] == [3, 2, 3, 3, 3, 3, 3, 3, 3]  # QGC's frame
    assert [it.z for it in m.items] == [20.0, 0.0, 20.0, 80.0, 80.0, 120.0, 120.0, 20.0, 0.0]
    assert (m.items[0].x, m.items[0].y) == (m.items[2].x, m.items[2].y)
    speed = m.items[1]
    assert speed.params == (1.0, 10.0, -1.0, 0.0)  # ground speed 10 m/s, throttle unchanged
    assert all(it.param2 == 2.0 for it in m.items if it.command == 16)  # NAV_ACC_RAD, MC
    assert all(math.isnan(it.param4) for it in m.items if it.command in (16, 21, 22))
    assert m.home == (47.397742, 8.545594, 488.0)
    assert m.vehicle == "multirotor" and m.cruise_speed == 10.0


def test_degE7_back_to_enu_within_a_centimetre(scn3):
    m = from_plan(known_result(PAPER_3D_PATH), scn3)
    pos = [it for it in m.items if it.command == 16]
    lla = np.array([[it.lat, it.lon, scn3.world.origin.alt + it.z] for it in pos])
    back = scn3.world.from_geodetic(lla)
    err = np.linalg.norm(back - np.array(PAPER_3D_PATH, dtype=float), axis=1)
    assert err.max() < 0.01
    # the rounding is real: 1e-7 degree of latitude is 1.1 cm, so some error is above zero
    assert err.max() > 0.0
    land = m.items[-1]
    assert (land.x, land.y) == (pos[-1].x, pos[-1].y)


def test_fixed_wing_radius_and_rtl_end(scn3):
    from dataclasses import replace

    fw = replace(scn3, mission=replace(scn3.mission, vehicle="fixed-wing"))
    m = from_plan(known_result(PAPER_3D_PATH), fw, end="rtl")
    assert [it.command for it in m.items][-2:] == [16, 20]
    assert all(it.param2 == 10.0 for it in m.items if it.command == 16)
    assert m.items[0].param1 == 15.0  # takeoff pitch
    assert m.items[-1].frame == 2
    assert len(m.items) == 9


def test_2d_scenario_flies_at_its_altitude():
    scn = paper_2d()
    path = [[0, 0], [10, 60], [60, 90], [290, 290]]
    m = from_plan(known_result(path), scn)
    assert scn.mission.altitude == 30.0
    assert [it.z for it in m.items if it.command in (22, 16)] == [30.0] * 5
    assert len(m.items) == 2 + 4 + 1


def test_altitude_outside_band_is_an_error_not_clamped(scn3):
    path = [list(p) for p in PAPER_3D_PATH]
    path[2][2] = 250.0  # h_max is 200
    with pytest.raises(MissionBuildError, match=r"waypoint 2 at z = 250 m is outside "
                                                r"\[h_min, h_max\] = \[10, 200\] m"):
        from_plan(known_result(path), scn3)
    path[2][2] = 5.0  # h_min is 10
    with pytest.raises(MissionBuildError, match="waypoint 2 at z = 5 m"):
        from_plan(known_result(path), scn3)


def test_no_path_and_bad_end(scn3):
    none = PlanResult("astar", 1, False, np.zeros((0, 3)), np.zeros((0, 3)), message="blocked")
    with pytest.raises(MissionBuildError, match="no path was found"):
        from_plan(none, scn3)
    with pytest.raises(MissionBuildError, match="end must be one of land, rtl, loiter"):
        from_plan(known_result(PAPER_3D_PATH), scn3, end="hover")
    loiter = from_plan(known_result(PAPER_3D_PATH), scn3, end="loiter").items[-1]
    assert loiter.command == fm.NAV_LOITER_UNLIM and loiter.z == PAPER_3D_PATH[-1][2]


def test_geofence_from_the_world(scn3):
    m = from_plan(known_result(PAPER_3D_PATH), scn3)
    cmds = [it.command for it in m.fence]
    # world bounds (4 vertices), two boxes (4 each), two cylinders; hills are terrain
    assert cmds == [5001] * 4 + [5002] * 8 + [5004] * 2
    assert all(it.mission_type == fm.FENCE and it.frame == 0 for it in m.fence)
    assert [it.param1 for it in m.fence] == [4.0] * 12 + [40.0, 50.0]
    assert m.meta["fence_notes"] == []
    zones = fm.fence_zones(m.fence, scn3.world.from_geodetic)
    assert [z.kind for z in zones] == ["polygon"] * 3 + ["circle"] * 2
    inc = np.array(zones[0].vertices)
    assert np.abs(inc - [[-2, -2], [482, -2], [482, 482], [-2, 482]]).max() < 0.01
    slab = np.array(zones[1].vertices)  # "office slab": 220..260 x 160..340
    assert np.abs(slab - [[220, 160], [260, 160], [260, 340], [220, 340]]).max() < 0.01
    assert np.abs(np.array(zones[3].center) - [100, 100]).max() < 0.01
    assert zones[4].radius == 50.0


def test_obstacle_the_path_flies_over_is_not_fenced():
    low = [{"kind": "box", "min": [40, 40, 0], "max": [60, 60, 10], "name": "shed"},
           {"kind": "cylinder", "center": [90, 20], "radius": 5, "z": [0, 50]}]
    scn = box_scenario(obstacles=low)
    m = from_plan(known_result([[0, 0, 20], [100, 100, 20]]), scn)
    assert m.meta["fence_notes"] == [
        "obstacle #1 (box, shed) is not fenced: the planned path flies over it"]
    assert [it.command for it in m.fence] == [5001] * 4 + [5004]


def test_zone_geometry_hand_cases():
    sq = Zone(False, ((0, 0), (10, 0), (10, 10), (0, 10)))
    assert sq.breached_by(np.array([-5, 5]), np.array([15, 5]))  # straight through
    assert not sq.breached_by(np.array([-5, 10]), np.array([15, 10]))  # along an edge
    assert not sq.breached_by(np.array([0, 0]), np.array([0, 10]))  # on the boundary
    assert sq.breached_by(np.array([0, 0]), np.array([10, 10]))  # a diagonal chord
    inc = Zone(True, ((0, 0), (10, 0), (10, 10), (0, 10)))
    assert inc.breached_by(np.array([5, 5]), np.array([11, 5]))
    assert not inc.breached_by(np.array([1, 1]), np.array([9, 9]))
    disc = Zone(False, center=(0.0, 0.0), radius=5.0)
    assert disc.breached_by(np.array([-10, 4.9]), np.array([10, 4.9]))
    assert not disc.breached_by(np.array([-10, 5.1]), np.array([10, 5.1]))


def test_world_zones_skip_obstacles_off_the_2d_plane():
    scn = paper_2d()
    zones, notes = world_zones(scn.world, np.zeros((0, 3)), 2.0)
    assert len(zones) == 1 + 12 and notes == []


def test_same_on_wire_is_float32():
    a = fm.MissionItem(0, 6, 16, z=23.7)
    b = fm.MissionItem(0, 6, 16, z=float(np.float32(23.7)))
    assert a.z != b.z and fm.same_on_wire(a, b)
    c = fm.MissionItem(0, 6, 16, z=23.71)
    assert fm.item_differences(a, c) == ["z 23.7 -> 23.71"]
