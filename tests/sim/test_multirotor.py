"""The F450 with its cascaded controller: hover, a 4-waypoint mission, landing accuracy."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.flight import fly
from sim.monitor import BAND, VE, VN, X, Y, Z, track_errors
from sim.multirotor import CG_ON_GROUND, Multirotor
from sim.vehicle import LOITER, TAKEOFF, Limits, Setpoint
from tests.sim.helpers import mission, scenario

WAYPOINTS = [(20.0, 20.0, 20.0), (170.0, 20.0, 20.0), (170.0, 140.0, 30.0), (40.0, 180.0, 25.0),
             (40.0, 40.0, 20.0)]


@pytest.fixture(scope="module")
def four_waypoints():
    scn = scenario(obstacles=[{"kind": "box", "min": [90, 80, 0], "max": [130, 110, 40]}])
    return scn, fly(mission(scn, WAYPOINTS, speed=8.0, accept=2.0), scn)


def test_hover_holds_altitude_for_60_s():
    v = Multirotor()
    v.reset((0.0, 0.0, 0.0))
    v.command(Setpoint(TAKEOFF, (0.0, 0.0, 20.0)))
    v.step(120 * 20)  # 1.5 m/s climb: there after ~14 s
    s = v.read()
    assert s.z == pytest.approx(20.0, abs=0.1)
    v.command(Setpoint(LOITER, (0.0, 0.0, 20.0)))
    z, xy = [], []
    for _ in range(60 * 20):  # 60 s at 20 Hz
        v.step(6)
        s = v.read()
        z.append(s.z)
        xy.append(math.hypot(s.x, s.y))
        assert v.health() is None
    assert s.t == pytest.approx(80.0, abs=1e-6)
    assert max(abs(np.array(z) - 20.0)) <= 0.5
    assert max(xy) <= 0.5


def test_takeoff_climbs_at_the_takeoff_speed():
    v = Multirotor(limits=Limits(takeoff_speed=1.5))
    v.reset((0.0, 0.0, 0.0))
    v.command(Setpoint(TAKEOFF, (0.0, 0.0, 30.0)))
    v.step(120 * 10)
    s = v.read()
    assert s.vu == pytest.approx(1.5, abs=0.05)
    assert 12.0 < s.z < 15.5  # ~1.5 m/s for ~9 s after spooling up


def test_four_waypoints_at_8_mps(four_waypoints):
    scn, r = four_waypoints
    assert r.completed and not r.crashed, r.violations
    assert r.items_reached == r.items_total == 7  # takeoff, speed, 4 waypoints, land
    assert [seq for seq, _ in r.reached] == list(range(7))
    assert r.track_rms_m <= 1.0
    assert r.violations == []
    # the speed asked for, not more: 8 m/s on the long legs, never above v_max
    assert 7.8 <= r.max_ground_speed_mps <= 8.5
    # lands within 0.5 m of the goal, standing on its gear
    gx, gy, _ = WAYPOINTS[-1]
    assert math.hypot(r.final[0] - gx, r.final[1] - gy) <= 0.5
    assert r.final[2] == pytest.approx(CG_ON_GROUND, abs=0.05)
    # a 150 m leg at 8 m/s takes ~19 s plus braking, not much more
    t = dict(r.reached)
    assert 18.75 < t[2] - t[1] < 22.0


def test_mid_leg_tracking_is_tight(four_waypoints):
    _, r = four_waypoints
    s = r.samples
    d, seg, frac = track_errors(s[:, X:Z + 1], r.planned)
    length = np.linalg.norm(np.diff(r.planned, axis=0), axis=1)[seg]
    mid = (frac * length > 10.0) & ((1 - frac) * length > 10.0) & (s[:, BAND] > 0.5)
    assert mid.sum() > 1000
    assert float(np.sqrt(np.mean(d[mid] ** 2))) <= 0.3
    # altitude band respected throughout the mission part
    assert s[s[:, BAND] > 0.5, Z].min() >= 19.0
    assert np.hypot(s[:, VE], s[:, VN]).max() <= 12.0
    # the report's min clearance is the closest the flown path came to the box: between
    # samples too (the vehicle moves 0.4 m from one to the next), so a little below theirs
    sampled = _box_distance(s[s[:, BAND] > 0.5])
    assert sampled - 0.01 <= r.min_clearance_m <= sampled + 1e-9


def _box_distance(s: np.ndarray) -> float:
    # occupied nodes of the box [90,130] x [80,110] x [0,40] at 10 m: distance to its node set
    nodes = np.array([(x, y, z) for x in range(90, 131, 10) for y in range(80, 111, 10)
                      for z in range(0, 41, 10)], dtype=float)
    p = s[:, [X, Y, Z]]
    return float(np.min(np.linalg.norm(p[:, None, :] - nodes[None], axis=2)))


def test_return_to_launch_lands_at_the_start():
    scn = scenario()
    wps = [(20.0, 20.0, 15.0), (120.0, 20.0, 15.0), (120.0, 90.0, 15.0)]
    r = fly(mission(scn, wps, speed=10.0, end="rtl"), scn)
    assert r.completed and r.items_reached == r.items_total == 5
    assert math.hypot(r.final[0] - 20.0, r.final[1] - 20.0) <= 0.5
    assert r.max_ground_speed_mps == pytest.approx(10.0, abs=0.5)
