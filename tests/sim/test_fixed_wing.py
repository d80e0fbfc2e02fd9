"""The c172x: a km-scale 4-leg mission with a straight-in landing; turn radius; loiter."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flight.feasibility import check
from planner.shaping import turn_radius
from sim.fixed_wing import BANK_DEG, FixedWing
from sim.flight import Flight, Wind, fly
from sim.landing import FLARE_FLOAT, GLIDE_DEG, landing_plan
from sim.monitor import BAND, ROLL, VE, VN, VU, T, X, Z, track_errors
from sim.path import Arc
from sim.vehicle import GOTO, LOITER, Setpoint
from tests.sim.helpers import mission, scenario

WORLD = {"size": [61, 61, 8], "resolution": 100.0}
LIMITS = dict(h_min=100.0, h_max=600.0, v_max=55.0, d_min=100.0, cruise_speed=40.0,
              vehicle="fixed-wing", start=[500, 500, 200], goal=[1000, 500, 200])
WAYPOINTS = [(500.0, 500.0, 200.0), (4500.0, 500.0, 250.0), (4500.0, 4500.0, 300.0),
             (1000.0, 4500.0, 250.0), (1000.0, 3000.0, 150.0)]


@pytest.fixture(scope="module")
def four_legs():
    scn = scenario(WORLD, **LIMITS)
    m = mission(scn, WAYPOINTS, speed=40.0, accept=10.0, vehicle="fixed-wing",
                land_at=(1000.0, 500.0))
    return scn, fly(m, scn, "fixed-wing")


def test_four_legs_reach_every_item_and_land(four_legs):
    _, r = four_legs
    assert r.completed and not r.crashed, (r.crash_reason, r.violations)
    assert r.items_reached == r.items_total == 7
    assert r.violations == []
    # touched down near the landing point, on the runway line, and stopped within the roll-out
    s = r.samples
    touch = s[np.flatnonzero(s[:, Z] < 1.5)[0]]
    assert abs(touch[X + 1] - 500.0) < 100.0 and abs(touch[X] - 1000.0) < 15.0
    assert -5.0 < touch[VU] < 0.0  # a gentle sink rate
    assert abs(r.final[0] - 1000.0) < 15.0
    assert 0.0 < 500.0 - r.final[1] < 400.0
    assert r.max_ground_speed_mps < 45.0


def test_mid_leg_track_and_altitude(four_legs):
    _, r = four_legs
    s = r.samples
    p = r.planned  # the nominal path: legs joined by the fillet arcs of the turn radius
    d, seg, frac = track_errors(s[:, X:Z + 1], p)
    length = np.linalg.norm(np.diff(p[:, :2], axis=0), axis=1)[seg]
    # mid-leg: more than two turn radii from either end of a straight leg (arcs are short)
    r_turn = turn_radius(40.0, BANK_DEG)
    mid = (frac * length > 2 * r_turn) & ((1 - frac) * length > 2 * r_turn) & \
        (s[:, BAND] > 0.5)
    assert len(np.unique(seg[mid])) == 4  # the four cruise legs
    assert float(np.sqrt(np.mean(d[mid] ** 2))) <= 3.0
    z_planned = p[seg, 2] + frac * (p[seg + 1, 2] - p[seg, 2])
    assert np.max(np.abs(s[mid, Z] - z_planned[mid])) <= 10.0
    # the altitude band holds while cruising; the flight ends on the ground
    band = s[:, BAND] > 0.5
    assert s[band, Z].min() >= LIMITS["h_min"] - 10.0
    assert s[-1, Z] < 2.0
    # the turns too: the whole mission proper keeps to the nominal path within metres
    assert r.track_max_m < 10.0


def test_turns_respect_the_turn_radius(four_legs):
    _, r = four_legs
    s = r.samples
    roll = np.abs(s[:, ROLL])
    # in calm air the turns drawn at BANK_DEG need no more than it, a little overshoot (the
    # controller's limit, FW_R_LIM, is for turns downwind)
    assert np.degrees(roll.max()) <= BANK_DEG + 4.0
    course = np.unwrap(np.arctan2(s[:, VE], s[:, VN]))
    turning = np.diff(np.concatenate([[0], (roll > math.radians(20)).astype(int), [0]]))
    turns = 0
    for a, b in zip(np.flatnonzero(turning == 1), np.flatnonzero(turning == -1), strict=True):
        if s[b - 1, T] - s[a, T] < 3.0:
            continue
        arc = np.sum(np.hypot(np.diff(s[a:b, X]), np.diff(s[a:b, X + 1])))
        v = np.mean(np.hypot(s[a:b, VE], s[a:b, VN]))
        r_min = v * v / (9.80665 * math.tan(math.radians(BANK_DEG)))
        assert arc / abs(course[b - 1] - course[a]) >= 0.95 * r_min
        turns += 1
    assert turns == 3  # the three 90-degree corners


def test_the_turn_is_the_checks_fillet_at_the_speed_flown():
    """DO_CHANGE_SPEED 48 m/s: the aircraft starts trimmed at 48 m/s and turns on the arc of
    the radius at 48 m/s that the feasibility check predicts, not at the scenario's cruise."""
    scn = scenario(WORLD, **LIMITS)
    m = mission(scn, WAYPOINTS, speed=48.0, accept=10.0, vehicle="fixed-wing",
                land_at=(1000.0, 500.0))
    pred = check(m, scn).prediction
    f = Flight(m, scn, "fixed-wing")
    assert f.state.airspeed == pytest.approx(48.0, abs=0.3)
    while f.guidance.current != 2:
        f.tick()
    f.tick()
    v = f.vehicle
    arc = next(e for e in v._path.elements if isinstance(e, Arc))
    r48 = turn_radius(48.0, BANK_DEG)
    assert arc.radius == pytest.approx(r48, rel=1e-9) and r48 > 1.4 * turn_radius(40.0, 30)
    leg = next(p for p in pred.pieces if p.seq == 2 and p.kind == "leg")
    # the predicted piece: the straight leg, then the arc into the corner at (4500, 500)
    assert arc.start == pytest.approx(tuple(leg.points[1, :2]), abs=1e-6)
    assert arc.end == pytest.approx(tuple(leg.points[-1, :2]), abs=1e-6)


def test_a_tailwind_at_the_start_is_no_stall():
    """The aircraft is trimmed at its airspeed in the wind it starts in."""
    scn = scenario(WORLD, **LIMITS)
    m = mission(scn, WAYPOINTS[:3], speed=28.0, accept=10.0, vehicle="fixed-wing", end=None)
    f = Flight(m, scn, "fixed-wing", Wind(10.0, 270.0))  # from the west: the first leg's tail
    assert f.state.airspeed == pytest.approx(28.0, abs=0.3)
    assert f.state.ground_speed == pytest.approx(38.0, abs=0.5)
    for _ in range(300):
        f.tick()
    assert f.crash_reason is None and f.vehicle.health() is None


def test_landing_plan_straight_in_or_loiter_down():
    tan_g = math.tan(math.radians(GLIDE_DEG))
    need = 150.0 / tan_g + FLARE_FLOAT
    far = landing_plan((0.0, 0.0, 150.0), (0.0, need + 1.0, 0.0), 0.0)
    assert far.loiter is None and far.u == pytest.approx((0.0, 1.0))
    near = landing_plan((0.0, 0.0, 150.0), (0.0, need - 1.0, 0.0), 0.0)
    assert near.loiter is not None
    # the final approach starts on the line, and the loiter circle touches it from the right
    assert near.start[0] == pytest.approx(0.0)
    assert near.loiter[0] == pytest.approx(near.radius)
    assert near.loiter[1] == pytest.approx(near.start[1])


def test_loiter_circles_at_its_radius():
    v = FixedWing()
    v.reset((0.0, 0.0, 300.0), 90.0)
    v.command(Setpoint(LOITER, (1000.0, 0.0, 300.0), radius=500.0))
    v.step(120 * 150)
    d = []
    for _ in range(600):  # 60 s around the circle
        v.step(12)
        s = v.read()
        d.append(math.hypot(s.x - 1000.0, s.y))
    assert abs(np.mean(d) - 500.0) < 15.0
    assert np.ptp(d) < 40.0
    assert abs(s.z - 300.0) < 10.0


def test_goto_holds_airspeed_and_line():
    v = FixedWing()
    v.reset((0.0, 0.0, 300.0), 90.0)
    v.command(Setpoint(GOTO, (20000.0, 100.0, 300.0), (0.0, 100.0, 300.0), speed=45.0))
    v.step(120 * 90)
    s = v.read()
    assert s.airspeed == pytest.approx(45.0, abs=1.0)
    assert abs(s.y - 100.0) < 5.0
    assert v.health() is None
