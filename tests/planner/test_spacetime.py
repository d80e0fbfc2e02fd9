"""Planning around known moving obstacles (issue 18): the vehicle's time along the path, the
conflicts it meets, and the plan -> time -> block -> plan rounds of planner.spacetime."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from planner import load_scenario, plan, plan_scenario
from planner.lattice import Constraints
from planner.moving import MovingObstacle
from planner.obstacles import Cylinder
from planner.spacetime import (
    Timing,
    conflicts,
    path_clearance,
    plan_in_time,
    scenario_timing,
    timed_samples,
)
from planner.world import World

ROOT = Path(__file__).resolve().parents[2]


def test_timed_samples_follow_the_speed_profile():
    pts, ts = timed_samples(np.array([[0.0, 0.0, 5.0], [10.0, 0.0, 5.0], [10.0, 4.0, 5.0]]),
                            Timing(2.0, depart_s=3.0), step=2.0)
    assert len(pts) == 1 + 5 + 2
    np.testing.assert_allclose(pts[5], [10, 0, 5])
    np.testing.assert_allclose(ts[[0, 5, 7]], [3.0, 8.0, 10.0])  # 10 m then 4 m at 2 m/s
    assert Timing(1.0, slack_s=2.0, slack_frac=0.1).slack(30.0) == pytest.approx(5.0)


def crossing(t_cross: float) -> MovingObstacle:
    """A 2 m cylinder running north at 1 m/s along x = 20, at y = 10 at ``t_cross``."""
    y0 = 10.0 - t_cross
    return MovingObstacle(Cylinder((20.0, y0), 2.0), np.array([[20.0, y0], [20.0, 60.0]]), 1.0,
                          "stop", known=True)


def test_conflicts_find_where_and_when_the_path_meets_the_obstacle():
    path = np.array([[0.0, 10.0, 0.0], [40.0, 10.0, 0.0]])
    # at 2 m/s the vehicle is at x = 20 at t = 10 s; the cart is at y = 10 at t = 10 s
    exact = Timing(2.0, slack_s=0.0, slack_frac=0.0)
    cf = conflicts(path, exact, [crossing(10.0)], need=1.0, step=0.5)
    assert len(cf) == 1
    c = cf[0]
    # samples every 0.25 s: at 8.75 s the vehicle is at x = 17.5, the cart at y = 8.75,
    # hypot(2.5, 1.25) - 2 = 0.80 m apart (at 8.5 s: hypot(3, 1.5) - 2 = 1.35 m); symmetric after
    assert (c.t0, c.t1, c.clearance) == (8.75, 11.25, 0.0)
    # the cart 6 s late misses the vehicle by 3.4 m as predicted, but comes within 0.9 m when
    # 3.1 s off (the default slack at 11 s: 2 s + 10 %)
    assert conflicts(path, exact, [crossing(16.0)], need=1.0, step=0.5) == []
    assert conflicts(path, Timing(2.0), [crossing(16.0)], need=1.0, step=0.5)
    # the same cart 30 s later: the vehicle is long past
    assert conflicts(path, Timing(2.0), [crossing(40.0)], need=1.0, step=0.5) == []
    assert path_clearance(path, Timing(2.0), [crossing(40.0)], 0.5) > 10.0


def open_world() -> World:
    return World(np.zeros((41, 21), dtype=bool), 1.0, altitude=0.0)


def test_plan_in_time_detours_only_around_an_obstacle_there_at_that_time():
    w, start, goal, c = open_world(), (0, 10), (40, 10), Constraints(d_min=1.0)
    static = plan(w, start, goal, "astar", constraints=c)
    assert static.length_m == pytest.approx(40.0)
    r = plan_in_time(w, start, goal, "astar", [crossing(10.0)], Timing(2.0), constraints=c)
    assert r.found and r.length_m > 40.0
    st = r.stats["moving"]
    assert st["rounds"] >= 2 and len(st["avoided"]) >= 1
    assert st["avoided"][0]["obstacle"] == "moving #1 (cylinder)"
    assert st["min_clearance_m"] >= 1.0
    assert path_clearance(r.waypoints, Timing(2.0), [crossing(10.0)], 0.25) >= 1.0
    # the cart passing 30 s later does not move the route
    late = plan_in_time(w, start, goal, "astar", [crossing(40.0)], Timing(2.0), constraints=c)
    assert late.length_m == pytest.approx(40.0) and late.stats["moving"]["rounds"] == 1
    assert late.stats["moving"]["avoided"] == []


def test_scenario_timing_climbs_then_cruises():
    s = load_scenario(ROOT / "missions/crossing_3d.toml")
    t = scenario_timing(s)
    assert (t.speed, t.depart_s) == (10.0, 10.0)  # 30 m at 3 m/s


def known(s):
    return dataclasses.replace(s, moving=tuple(dataclasses.replace(m, known=True)
                                               for m in s.moving))


@pytest.mark.parametrize("name, algorithm", [("crossing_3d", "astar"),
                                             ("ros_5m_moving", "astar")])
def test_bundled_scenarios_need_the_motion(name, algorithm):
    s = load_scenario(ROOT / f"missions/{name}.toml")
    assert s.moving and not any(m.known for m in s.moving)
    static = plan_scenario(s, algorithm)  # known = false: the motion is not the planner's
    assert "moving" not in static.stats
    timing = scenario_timing(s)
    step = s.world.resolution / 2
    # the static route meets a moving obstacle inside d_min at the time the vehicle passes
    assert path_clearance(static.waypoints, timing, s.moving, step) < s.mission.d_min
    # told the motion, the planner keeps d_min + margin from it at every time
    r = plan_scenario(known(s), algorithm)
    st = r.stats["moving"]
    assert r.found and st["avoided"] and not st["unresolved"], r.message
    need = s.mission.flight_constraints.d_min
    assert st["min_clearance_m"] >= need
    assert path_clearance(r.waypoints, timing, s.moving, step / 4) >= need - 1e-9


def test_uavtp_plan_reports_the_conflicts_avoided(tmp_path):
    import json

    from uavtp.cli import main

    text = (ROOT / "missions/crossing_3d.toml").read_text().replace("known = false",
                                                                    "known = true")
    scn = tmp_path / "known.toml"
    scn.write_text(text)
    out = tmp_path / "plan.json"
    assert main(["plan", str(scn), "--json", str(out), "--plan", str(tmp_path / "p.plan"),
                 "--quiet"]) == 0
    st = json.loads(out.read_text())["stats"]["moving"]
    assert [c["obstacle"] for c in st["avoided"]] == ["moving #1 (sphere, inspection drone)",
                                                      "moving #2 (cylinder, helicopter)"]
    assert st["unresolved"] == [] and st["min_clearance_m"] >= 11.8
