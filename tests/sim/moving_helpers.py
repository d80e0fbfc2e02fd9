"""A scenario where a moving obstacle crosses the straight route just as the vehicle passes
(shared by the tests of moving obstacles)."""

from __future__ import annotations

from planner.scenario import Scenario, parse_scenario
from tests.sim.helpers import mission

START, GOAL = (20.0, 150.0, 20.0), (280.0, 150.0, 20.0)
# the crosser reaches the route (y = 150) 25 s after arming, when the vehicle (7 s of climb,
# then 8 m/s... ~10 m/s along the leg) is at x = 150
CROSSER = {"kind": "cylinder", "name": "crosser", "center": [150.0, 60.0], "radius": 6.0,
           "z": [0.0, 70.0], "path": [[150.0, 60.0], [150.0, 240.0]], "speed": 3.6,
           "repeat": "stop"}


def crossing(replan: str = "astar", *, speed: float = 3.6, moving: dict | None = None,
             **mission_fields) -> Scenario:
    m = {"start": list(START), "goal": list(GOAL), "h_min": 5.0, "h_max": 60.0,
         "v_max": 12.0, "d_min": 5.0, "cruise_speed": 8.0, "sensor_range": 60.0,
         "replan": replan, **mission_fields}
    return parse_scenario({"world": {"size": [31, 31, 8], "resolution": 10.0},
                           "mission": m,
                           "moving": [moving or {**CROSSER, "speed": speed}],
                           "planner": {"algorithm": "astar"}}, "<crossing>")


def straight(scn: Scenario):
    """The mission a static planner makes of this world: straight from start to goal."""
    return mission(scn, [START, GOAL])
