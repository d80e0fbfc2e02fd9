"""``uavtp bench dynamic`` (issue 18): with no re-planning the bundled scenarios break d_min
against a moving obstacle; the companion re-planner keeps it."""

from __future__ import annotations

import numpy as np
import pytest

from bench import dynamic, runner
from bench.robot_drive import drive
from planner.moving import MovingObstacle
from planner.obstacles import Cylinder
from planner.scenario import parse_scenario


def test_registered():
    assert runner.BENCHES["dynamic"] == "bench.dynamic"
    assert dynamic.speed_factor(1, 5) == 1.0 and dynamic.speed_factor(5, 5) == pytest.approx(0.9)


@pytest.fixture(scope="module")
def quick():
    return dynamic.measure(runs=1, quick=True)


def cell(res, scenario, replanner):
    return next(r for r in res["rows"] if r["group"] == scenario and r["key"] == replanner)


def test_without_replanning_the_traffic_breaks_d_min(quick):
    air = cell(quick, "crossing_3d", "none")
    assert air["collided_runs"] == 1 and air["values"]["success"]["mean"] == 0.0
    assert air["smallest_moving_clearance_m"] < 10.0
    robot = cell(quick, "ros_5m_moving", "none")
    assert robot["smallest_moving_clearance_m"] < 0.15
    assert "moving_clearance" in robot["runs"][0]["violations"]


def test_replanning_keeps_d_min_from_the_traffic(quick):
    air = cell(quick, "crossing_3d", "astar")
    assert air["values"]["success"]["mean"] == 1.0 and air["collided_runs"] == 0
    assert air["smallest_moving_clearance_m"] >= 10.0
    assert air["values"]["replans"]["mean"] >= 1 and air["values"]["replan_max_s"]["mean"] > 0
    robot = cell(quick, "ros_5m_moving", "astar")
    assert robot["smallest_moving_clearance_m"] >= 0.15 and robot["runs"][0]["completed"]
    assert "|" in dynamic.render(quick)


ROAD = {
    "world": {"size": [41, 21], "resolution": 1.0},
    "moving": [{"kind": "cylinder", "name": "cart", "center": [20.0, 0.0], "radius": 2.0,
                "path": [[20.0, 0.0], [20.0, 20.0]], "speed": 1.0, "repeat": "stop"}],
    "mission": {"start": [0, 10], "goal": [40, 10], "altitude": 0.0, "h_max": 5.0,
                "v_max": 2.0, "cruise_speed": 2.0, "d_min": 1.0, "margin": 0.0,
                "sensor_range": 8.0},
}


def test_the_robot_drives_into_a_crossing_cart_unless_it_replans():
    s = parse_scenario(ROAD)
    assert isinstance(s.moving[0], MovingObstacle) and isinstance(s.moving[0].shape, Cylinder)
    line = np.array([[0.0, 10.0, 0.0], [40.0, 10.0, 0.0]])
    # at 2 m/s the robot is at x = 20 at t = 10 s, when the cart's centre reaches y = 10
    blind = drive(s, line, "none")
    assert blind.collided and "moving obstacle" in blind.crash_reason
    assert 8.5 < blind.time_s < 10.0  # 2 m radius: the contact before the centres meet
    seeing = drive(s, line, "astar", latency=0.0)
    assert seeing.completed and not seeing.collided and seeing.replans
    assert seeing.min_moving_clearance_m >= 1.0 and seeing.length_m > 40.0


def test_a_space_time_plan_flies_clean_without_replanning():
    """Told the traffic's motion (known = true), the planner's route keeps d_min + margin from
    it in the simulator's flight too, with no re-planning: the planner's timing holds."""
    import dataclasses

    from flight import mission as fm
    from planner import load_scenario, plan_scenario
    from sim.flight import fly

    s = load_scenario(dynamic.ROOT / "missions/crossing_3d.toml")
    s = dataclasses.replace(s, moving=tuple(dataclasses.replace(m, known=True)
                                            for m in s.moving))
    r = plan_scenario(s, "astar")
    predicted = r.stats["moving"]["min_clearance_m"]
    flown = fly(fm.from_plan(r, s), s, replan="none")
    assert flown.completed and not flown.violations and not flown.replans
    assert flown.min_moving_clearance_m >= s.mission.flight_constraints.d_min
    assert abs(flown.min_moving_clearance_m - predicted) < 0.2 * predicted
