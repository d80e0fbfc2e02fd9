"""The unseen crossing worlds of bench.crossing_worlds: seeded, valid scenarios whose traffic
is on the straight route when a 10 m/s multirotor passes there."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bench.crossing_worlds import CRUISE, world_text
from planner.scenario import load_scenario


@pytest.mark.parametrize("seed", range(1001, 1011))
def test_each_world_is_a_valid_scenario_whose_traffic_meets_the_straight_route(seed, tmp_path):
    assert world_text(seed) == world_text(seed)  # seeded
    path = tmp_path / "w.toml"
    path.write_text(world_text(seed))
    s = load_scenario(path)
    assert 1 <= len(s.moving) <= 2 and all(not ob.known for ob in s.moving)
    a, b = np.array(s.mission.start[:2]), np.array(s.mission.goal[:2])
    u = (b - a) / np.linalg.norm(b - a)
    for ob in s.moving:
        # where the vehicle is when the obstacle is nearest the route's line
        t = np.linspace(0.0, 120.0, 2401)
        ref = np.array(ob.shape.center[:2], dtype=float)
        track = ref + ob.offset(t)[:, :2]
        off = np.abs((track - a) @ np.array([-u[1], u[0]]))
        k = int(np.argmin(off))
        along = float((track[k] - a) @ u)
        assert off[k] < 1.0  # it crosses the line
        t_pass = 10.0 + along / CRUISE
        assert t[k] == pytest.approx(t_pass, abs=1.0)  # just as the vehicle gets there
        assert math.isclose(ob.speed, float(np.linalg.norm(ob.velocity(t[k])[:2])), rel_tol=1e-6)
