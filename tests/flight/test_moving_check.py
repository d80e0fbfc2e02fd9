"""The feasibility check against known moving obstacles (issue 18): the predicted flight at
its predicted times, against where each obstacle will be."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from flight.feasibility import RESULT_OF_CODE, StartState, check
from flight.mission import from_plan
from planner import load_scenario, plan_scenario
from planner.spacetime import scenario_timing, timed_samples

ROOT = Path(__file__).resolve().parents[2]


def known(s, which=None):
    return dataclasses.replace(s, moving=tuple(
        dataclasses.replace(m, known=which is None or m.name == which) for m in s.moving))


@pytest.fixture(scope="module")
def crossing():
    s = load_scenario(ROOT / "missions/crossing_3d.toml")
    return s, from_plan(plan_scenario(s), s)  # the straight line at 30 m


def moving_errors(report):
    return [f for f in report.errors if f.code == "moving-clearance"]


def test_known_traffic_on_the_route_is_an_error_naming_item_obstacle_and_time(crossing):
    s, m = crossing
    r = check(m, known(s))
    errs = moving_errors(r)
    assert [f.item for f in errs] == [3, 3]  # the leg to waypoint 1 (item 3), the only leg
    drone, heli = errs
    assert "moving #1 (sphere, inspection drone)" in drone.message
    assert "moving #2 (cylinder, helicopter)" in heli.message
    assert drone.constraint == "moving_clearance" and drone.by == pytest.approx(
        10.0 + 1.8, abs=0.1)  # it flies through it: by d_min + envelope
    # the vehicle climbs 30 m at 3 m/s, then at 10 m/s reaches the drone's track (x = 300,
    # less its 15 m radius and the 11.8 m it must keep) about 27 s later: ~37-40 s
    t = float(drone.message.split(" at t = ")[1].split(" s")[0])
    assert 36.0 < t < 42.0
    assert not r.feasible and RESULT_OF_CODE["moving-clearance"] == mavlink.MAV_MISSION_DENIED


def test_unknown_traffic_is_not_checkable(crossing):
    s, m = crossing
    assert not any(ob.known for ob in s.moving)
    assert check(m, s).feasible  # the static world is clear; the traffic is the sensor's


def test_only_the_known_obstacle_is_checked(crossing):
    s, m = crossing
    errs = moving_errors(check(m, known(s, "helicopter")))
    assert len(errs) == 1 and "helicopter" in errs[0].message


def test_the_space_time_plan_passes_the_check():
    s = known(load_scenario(ROOT / "missions/crossing_3d.toml"))
    r = plan_scenario(s)
    assert r.stats["moving"]["avoided"]
    assert check(from_plan(r, s), s).feasible


def test_the_planner_times_the_path_as_the_check_predicts_it(crossing):
    s, m = crossing
    pred = check(m, s).prediction
    t, times = 0.0, []
    for pc in pred.pieces:  # when the prediction is at x = 300 (on the leg)
        if pc.kind == "leg" and len(pc.points) >= 2 and pc.points[0][0] < 300 < pc.points[-1][0]:
            a, b = pc.points[0], pc.points[-1]
            times.append(t + pc.duration_s * (300 - a[0]) / (b[0] - a[0]))
        t += pc.duration_s
    pts, ts = timed_samples(np.array([s.mission.start, s.mission.goal]), scenario_timing(s), 5.0)
    xs = np.interp(300.0, pts[:, 0], ts)
    timing = scenario_timing(s)
    assert len(times) == 1 and abs(times[0] - xs) < timing.slack(xs)


def test_in_flight_the_check_starts_at_the_given_time(crossing):
    s, m = crossing
    sk = known(s, "inspection drone")
    here = StartState(position=(200.0, 200.0, 30.0), home=(0.0, 0.0, 0.0), current=3)
    assert not moving_errors(check(m, sk, start=here))  # no time given: not checked
    # at x = 200 at 30 s: at x = 300 10 s later, as the drone crosses
    at = dataclasses.replace(here, time_s=30.0)
    assert moving_errors(check(m, sk, start=at))
    # from x = 200 at 60 s: at x = 300 at 70 s, when the drone is at y = 80 + 2.9 * 70 = 283 m,
    # 83 m north of the route
    late = dataclasses.replace(here, time_s=60.0)
    assert not moving_errors(check(m, sk, start=late))
