"""A ground robot driving a plan among moving obstacles, with the companion re-planner.

The paper's ROS test (Fig. 11) is a TurtleBot3 in a 5 m room, not an aircraft: PX4's
multicopter cannot fly ``missions/ros_5m_moving.toml`` (a 0.2 m "takeoff", 2 m acceptance
radii in a room with 0.15 m clearance). So ``bench dynamic`` drives it as the robot the paper
had: a point that follows its route exactly at the cruise speed (a differential drive's
tracking error is not modelled), stepped every ``DT_S`` simulated seconds, seeing the moving
obstacles whose surface is within ``sensor_range`` (position and velocity, as the aircraft's
ADSB_VEHICLE reports give them), and re-planned by the same :class:`sim.companion.Companion`
the simulated aircraft flies with: the same trigger, prediction, swept volume, planner and
latency (the planner's wall time charged as simulated time unless ``latency`` is given),
and the same brake-first rule: where stopping is safe the robot stops as the re-plan starts.
A hold stops the robot where it is until the companion finds a route.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from flight import mission as fm
from flight.home import home_at
from planner.moving import moving_clearance
from planner.scenario import Scenario
from sim.companion import Companion, Decision, Seen
from sim.vehicle import State

DT_S = 0.05


@dataclass
class Drive:
    """How a drive went, the fields of a flight report that ``bench dynamic`` reads."""

    completed: bool = False
    collided: bool = False
    crash_reason: str | None = None
    time_s: float = 0.0
    length_m: float = 0.0
    min_moving_clearance_m: float = math.inf
    min_clearance_m: float = math.inf  # to the static world
    replans: list[dict] = field(default_factory=list)


def _route_of(items: tuple[fm.MissionItem, ...], current: int, scenario: Scenario,
              home_alt: float) -> list[np.ndarray]:
    """The ENU positions of the position items from ``current`` on."""
    w = scenario.world
    out = []
    for it in items:
        if it.seq < current or not it.is_position:
            continue
        z = float(it.z) + home_alt - w.origin.alt
        xy = w.from_geodetic(np.array([[it.lat, it.lon, w.origin.alt]]))[0, :2]
        zz = scenario.mission.altitude if w.ndim == 2 else z
        out.append(np.array([xy[0], xy[1], zz]))
    return out


def drive(scenario: Scenario, waypoints: np.ndarray, replan: str, *,
          latency: float | None = None, speed: float | None = None,
          max_time: float | None = None) -> Drive:
    """Drive ``waypoints`` (n, 3) at ``speed`` (default the cruise speed), re-planning with
    ``replan`` (an algorithm, or "none")."""
    m, w = scenario.mission, scenario.world
    v = float(speed or m.cruise_speed)
    wp = np.asarray(waypoints, dtype=float)
    home_alt = float(home_at(w, float(wp[0, 0]), float(wp[0, 1]))[2])  # as from_plan's
    p = wp[0].copy()
    route = list(wp[1:])
    goal = wp[-1].copy()
    length = float(np.sum(np.linalg.norm(np.diff(wp, axis=0), axis=1)))
    t_max = max_time if max_time is not None else 3.0 * length / v + 60.0
    comp = Companion(scenario, replan, latency=latency) if replan != "none" else None
    out = Drive()
    holding = False
    state = State(x=float(p[0]), y=float(p[1]), z=float(p[2]), on_ground=False, armed=True)
    t = 0.0

    def apply(d: Decision) -> None:
        nonlocal route, holding
        if d.action == "mission":
            route = _route_of(d.items, d.current, scenario, home_alt)
            holding = False
        else:
            route, holding = [], True

    moving = scenario.moving
    while t <= t_max:
        mc = float(moving_clearance(moving, p[None], t)[0])
        sc = float(w.clearance_at(p[None, :w.ndim])[0])
        out.min_moving_clearance_m = min(out.min_moving_clearance_m, mc)
        out.min_clearance_m = min(out.min_clearance_m, sc)
        if mc <= 0.0 or sc <= 0.0:
            out.collided = True
            what = "a moving obstacle" if mc <= 0.0 else "the static world"
            out.crash_reason = f"hit {what} at ({p[0]:.2f}, {p[1]:.2f}) at t = {t:.2f} s"
            break
        if not route and not holding:
            # the end of the route: the goal, to the degE7 rounding of the items' positions
            out.completed = bool(np.linalg.norm(p - goal) < w.resolution / 2)
            if not out.completed:
                out.crash_reason = f"the route ended at ({p[0]:.2f}, {p[1]:.2f}), not the goal"
            break
        if comp is not None:
            d = comp.ready(t, state)
            if d is not None:
                apply(d)
            if comp.due(t):
                seen = [Seen(k, t, ob.position(t), ob.velocity(t)) for k, ob in
                        enumerate(moving) if float(ob.distance(p[None], t)[0]) <=
                        m.sensor_range]
                why = comp.look(t, state, [] if holding else route, seen)
                if why is not None:
                    if comp.braking(t, state, seen) and not holding:
                        route, holding = [], True  # a robot stops at once
                    comp.decide(t, state, seen, why, home_alt)
                    d = comp.ready(t, state)
                    if d is not None:
                        apply(d)
        # drive DT_S along the route
        budget = v * DT_S
        moved = np.zeros(3)
        while budget > 1e-12 and route:
            step = route[0] - p
            dist = float(np.linalg.norm(step))
            if dist <= budget:
                p, budget = route.pop(0).copy(), budget - dist
                moved += step
            else:
                p = p + step * (budget / dist)
                moved += step * (budget / dist)
                budget = 0.0
        out.length_m += float(np.linalg.norm(moved))
        state.x, state.y, state.z = float(p[0]), float(p[1]), float(p[2])
        state.ve, state.vn = float(moved[0] / DT_S), float(moved[1] / DT_S)
        t += DT_S
    out.time_s = round(t, 6)
    out.replans = list(comp.replans) if comp is not None else []
    return out
