"""The companion computer's re-planner: it watches the moving obstacles the vehicle's sensor
reports, predicts their tracks, and replaces the remaining mission when the route would come
too close to one (docs/formats.md §3 "Re-planning in flight").

Every ``1 / RATE_HZ`` seconds of simulated time (:meth:`Companion.due`) it looks:

* **Seen**: the obstacles within ``sensor_range`` (their ADSB_VEHICLE reports through the
  endpoint, :mod:`sim.px4.onboard`; the same numbers straight from :mod:`sim.traffic` with
  ``--link none``), each with its position and velocity. Its shape is known by its ICAO address
  (a traffic database: the scenario's shape, placed where the report says).
* **Prediction**: each seen obstacle goes on straight at its reported velocity for
  ``HORIZON_S`` seconds.
* **Trigger**: the remaining route (from the present position through the position items
  still to fly), timed at the larger of the present ground speed and the cruise speed, comes
  within d_min + margin of a predicted position at the same time within the horizon.
* **Plan**: from the present position to the scenario's goal, with the scenario's algorithm
  (and its ``[planner]`` options) or ``--replan`` (:func:`planner.api.plan`, the scenario's
  flight constraints), on the world
  with the predicted swept volume over the horizon occupied
  (:func:`planner.moving.swept_occupancy`, grown by the margin;
  :func:`planner.moving.with_occupied`).
  The waypoints become items as ``uavtp plan`` makes them (:func:`flight.mission.from_plan`),
  the first waypoint being the present position; the upload marks the item after it current,
  so PX4 goes on there from where the vehicle is: no second takeoff (the takeoff item at the
  present position is never flown).
* **Brake first**: when holding where the vehicle is stays clear of every predicted track over
  the horizon (:meth:`Companion.safe_to_hold`), the companion commands the hold at once and
  plans while the vehicle stops, so a slow planner costs time, not clearance; the new route
  starts at the hold point and is sent once the vehicle has stopped there. Where holding is
  not safe it plans while the vehicle flies on. The record of such a replan has ``braked``
  true.
* **No route** (the start is inside the swept volume, or the goal is cut off): hold where the
  vehicle is (DO_REPOSITION to the present position) and try again every ``RETRY_S``.

Latency: the planner's wall time is charged as simulated time. A decision taken at ``t`` after
``w`` wall seconds of planning takes effect at ``t + w``; meanwhile the vehicle flies on what
it has (with ``--link none`` the plan is computed at ``t`` and applied when the simulated clock
reaches ``t + w``; through the endpoint the planner runs in a worker thread and the simulation
may not run ahead of it by more than the wall time it has spent). Flights that re-plan are
therefore not bit-for-bit repeatable: the latency is the machine's.

Each decision is recorded in :attr:`Companion.replans`: ``t`` (s since arming), ``reason``,
``planner_time_s``, ``items`` (the new mission's item count, 0 for a hold) and ``action``
(``"mission"`` or ``"hold"``).
"""

from __future__ import annotations

import math
import re
import time
from dataclasses import dataclass, replace

import numpy as np

from flight import mission as fm
from planner.errors import PlanningError, UserError
from planner.lattice import Lattice
from planner.scenario import Scenario
from sim.vehicle import GeoFrame, State

RATE_HZ = 2.0  # looks per second of simulated time
HORIZON_S = 30.0  # how far ahead tracks are predicted and the route is timed
RETRY_S = 2.0  # seconds between two tries while holding
MIN_GAP_S = 2.0  # seconds between two replans (a new route is not re-planned at once)
ROUTE_STEP_M = 1.0  # spacing of the timed route's points
BRAKED = "braked to plan"  # in a replan's reason (so the tlog's text keeps it)
SETTLED_MPS = 0.5  # a braked vehicle slower than this ...
SETTLED_M = 1.0  # ... and this close to the hold point has stopped there


_TEXT = re.compile(r"^replan at (?P<t>[-\d.]+) s: (?P<action>mission|hold), (?P<items>\d+) items, "
                   r"planner (?P<wall>[\d.]+) s: (?P<reason>.*)$", re.S)


def replan_text(r: dict) -> str:
    """The STATUSTEXT the companion sends for a replan record (the tlog keeps it)."""
    return (f"replan at {r['t']:.3f} s: {r['action']}, {r['items']} items, planner "
            f"{r['planner_time_s']:.6f} s: {r['reason']}")


def parse_replan_text(text: str) -> dict | None:
    """A replan record from :func:`replan_text`'s text (None for any other text)."""
    m = _TEXT.match(text)
    if m is None:
        return None
    return {"t": float(m["t"]), "reason": m["reason"], "planner_time_s": float(m["wall"]),
            "items": int(m["items"]), "action": m["action"],
            "braked": BRAKED in m["reason"]}


@dataclass(frozen=True)
class Seen:
    """One obstacle as the sensor reports it at ``t`` (s since arming)."""

    index: int  # in scenario.moving
    t: float
    position: np.ndarray  # ENU reference point (3,)
    velocity: np.ndarray  # ENU m/s (3,)


@dataclass
class Decision:
    """What the companion does at ``t_apply``: a new mission (``items``, going on at
    ``current``) or a hold at ``here``."""

    t_apply: float
    action: str  # "mission" | "hold"
    here: tuple[float, float, float]
    items: tuple[fm.MissionItem, ...] = ()
    current: int = 0
    braked: bool = False  # taken while the vehicle stops: it acts once the vehicle has stopped


def timed_route(here: np.ndarray, route: list, speed: float, horizon: float
                ) -> tuple[np.ndarray, np.ndarray]:
    """Points (n, 3) along the polyline from ``here`` through ``route`` every ROUTE_STEP_M
    metres up to ``speed * horizon``, with the time (n,) the vehicle reaches each."""
    poly = np.vstack([np.asarray(here, dtype=float).reshape(1, 3),
                      np.asarray(route, dtype=float).reshape(-1, 3)])
    seg = np.diff(poly, axis=0)
    length = np.linalg.norm(seg, axis=1)
    cum = np.concatenate([[0.0], np.cumsum(length)])
    reach = min(float(cum[-1]), speed * horizon)
    s = np.arange(0.0, reach + 1e-9, ROUTE_STEP_M)
    if not len(s):
        s = np.zeros(1)
    k = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, max(len(seg) - 1, 0))
    if not len(seg):
        return poly[:1].repeat(len(s), axis=0), s / speed
    frac = np.where(length[k] > 0, (s - cum[k]) / np.where(length[k] > 0, length[k], 1.0), 0.0)
    return poly[k] + seg[k] * frac[:, None], s / speed


class Companion:
    """The re-planner of one flight (see the module docstring). ``algorithm`` is a planner
    name of :mod:`planner.api`; ``latency``: None charges the planner's measured wall time,
    a number charges that many seconds instead (deterministic runs)."""

    def __init__(self, scenario: Scenario, algorithm: str, *, latency: float | None = None,
                 horizon: float = HORIZON_S, rate_hz: float = RATE_HZ,
                 brake: bool = True) -> None:
        self.scenario = scenario
        self.algorithm = algorithm
        self.latency = latency
        self.brake = brake
        self._braked = False
        self.horizon = horizon
        self.period = 1.0 / rate_hz
        m = scenario.mission
        self.margin = max(float(m.margin_m), scenario.world.resolution)
        self.clearance = float(m.d_min) + self.margin
        self.geo = GeoFrame(scenario.world.origin)
        self.replans: list[dict] = []
        self.pending: Decision | None = None
        self.holding = False
        self._next = 0.0
        self._last_plan = -math.inf

    # -- when ---------------------------------------------------------------------------
    def due(self, t: float) -> bool:
        """Time for a look (and nothing decided is waiting to take effect)."""
        return self.pending is None and t >= self._next - 1e-9

    def ready(self, t: float, state: State | None = None) -> Decision | None:
        """The decision whose latency has run out by ``t`` (taken off the queue); one taken
        while braking waits until the vehicle (``state``) hovers at the hold point (slower
        than ``SETTLED_MPS`` within ``SETTLED_M``; a stop overshoots it and comes back), so
        the new route starts from a hover there, as its check predicts it."""
        d = self.pending
        if d is not None and d.braked and d.action == "mission" and state is not None and (
                state.ground_speed > SETTLED_MPS
                or math.dist((state.x, state.y, state.z), d.here) > SETTLED_M):
            return None
        if d is not None and t >= d.t_apply - 1e-9:
            self.pending = None
            return d
        return None

    # -- what ---------------------------------------------------------------------------
    def look(self, t: float, state: State, route: list, seen: list[Seen]) -> str | None:
        """Why to re-plan now, or None. ``route`` is the ENU positions still to fly, in
        order."""
        self._next = t + self.period
        if self.holding:
            if t >= self._last_plan + RETRY_S:
                return "holding: trying again"
            return None
        if not seen or not route or t < self._last_plan + MIN_GAP_S:
            return None
        m = self.scenario.mission
        here = np.array([state.x, state.y, state.z])
        speed = max(state.ground_speed, m.cruise_speed, 0.5)
        pts, when = timed_route(here, route, speed, self.horizon)
        worst: tuple[float, float, str] | None = None
        for s in seen:
            ob = self.scenario.moving[s.index]
            pred = self.predicted(ob, s, t)
            d = pred.distance(pts, when)
            i = int(np.argmin(d))
            if d[i] < self.clearance and (worst is None or d[i] < worst[0]):
                worst = (float(d[i]), float(when[i]), ob.name or f"moving #{s.index + 1}")
        if worst is None:
            return None
        d, dt, name = worst
        return (f"{name} predicted {d:.1f} m from the route in {dt:.1f} s "
                f"(d_min + margin {self.clearance:g} m)")

    def safe_to_hold(self, t: float, state: State, seen: list[Seen]) -> bool:
        """Whether hovering where the vehicle is keeps d_min + margin from every seen
        obstacle's predicted track over the horizon (and braking is on)."""
        if not self.brake or not seen:
            return False
        here = np.array([[state.x, state.y, state.z]])
        when = np.arange(0.0, self.horizon + 1e-9, 0.25)
        pts = np.repeat(here, len(when), axis=0)
        return all(float(np.min(self.predicted(self.scenario.moving[s.index], s, t)
                                .distance(pts, when))) >= self.clearance for s in seen)

    def braking(self, t: float, state: State, seen: list[Seen]) -> bool:
        """Called as a replan starts: whether to hold at once while planning (see the module
        docstring); the next :meth:`decide` records it."""
        self._braked = self.safe_to_hold(t, state, seen)
        return self._braked

    def predicted(self, ob, s: Seen, t: float):
        """The obstacle ``ob`` seen as ``s``, going on straight at its velocity from ``t``:
        a :class:`planner.moving.MovingObstacle` whose time 0 is ``t``."""
        from planner.moving import MovingObstacle

        v = np.asarray(s.velocity, dtype=float)
        speed = float(np.linalg.norm(v))
        length = self.horizon + 1.0 + max(t - s.t, 0.0)

        def straight(shape, p: np.ndarray) -> MovingObstacle:
            end = p + v * length if speed > 1e-9 else p + np.array([1e-6, 0.0, 0.0])
            return MovingObstacle(shape=shape, path=np.vstack([p, end]), speed=speed,
                                  repeat="stop", known=True, name=ob.name, icao=ob.icao)

        # the shape where the report puts it (the report's time), carried on to now
        reported = straight(ob.shape_at(s.t), np.asarray(s.position, dtype=float))
        age = max(t - s.t, 0.0)
        return straight(reported.shape_at(age), np.asarray(s.position, dtype=float) + v * age)

    def decide(self, t: float, state: State, seen: list[Seen], reason: str,
               home_alt: float) -> Decision:
        """Plan from here (see the module docstring) and queue the decision; the planner's
        wall time is charged as its latency."""
        wall0 = time.perf_counter()
        here = (float(state.x), float(state.y), float(state.z))
        items, why = self._plan(t, here, seen, home_alt)
        wall = time.perf_counter() - wall0
        lag = wall if self.latency is None else float(self.latency)
        self._last_plan = t
        if items:
            current = next(it.seq for it in items if it.current == 1)
            d = Decision(t + lag, "mission", here, items, current, self._braked)
            self.holding = False
        else:
            d = Decision(t + lag, "hold", here)
            self.holding = True
            reason = f"{reason}; no route ({why}): holding"
        if self._braked:
            reason = f"{reason}; {BRAKED}"
        self.replans.append({"t": round(t, 6), "reason": reason,
                             "planner_time_s": round(wall, 6), "items": len(items),
                             "action": d.action, "braked": self._braked})
        self._braked = False
        self.pending = d
        return d

    def refused(self, why: str) -> None:
        """The vehicle refused the last decision's mission: it holds instead, and tries again
        later."""
        self.holding = True
        if self.replans:
            r = self.replans[-1]
            r["action"] = "hold"
            r["reason"] += f"; refused ({why}): holding"

    def _plan(self, t: float, here: tuple[float, float, float], seen: list[Seen],
              home_alt: float) -> tuple[tuple[fm.MissionItem, ...], str]:
        from planner.api import plan
        from planner.moving import swept_occupancy, with_occupied

        sc, m = self.scenario, self.scenario.mission
        w = sc.world
        preds = [self.predicted(sc.moving[s.index], s, t) for s in seen]
        occ = swept_occupancy(w, preds, 0.0, self.horizon, inflate=self.margin)
        world = with_occupied(w, occ)
        q = np.asarray(here[:w.ndim], dtype=float)
        start = tuple(int(v) for v in np.clip(np.rint(q / w.resolution), 0,
                                              np.array(w.shape) - 1))
        lattice = Lattice.of(world, m.flight_constraints)  # plan() below reuses it
        if not lattice.is_traversable(start):
            return (), "the present position is inside the predicted swept volume"
        try:
            # the scenario's [planner] options go with its own algorithm, as `uavtp plan` uses them
            opts = sc.planner.as_options() if self.algorithm == sc.planner.algorithm else {}
            result = plan(world, start, sc.goal_node, self.algorithm,
                          constraints=m.flight_constraints, seed=sc.planner.seed, **opts)
        except (PlanningError, UserError) as e:
            return (), str(e)
        if not result.found:
            return (), result.message or "no path"
        return self._items(result, here, home_alt), ""

    def _items(self, result, here: tuple[float, float, float], home_alt: float
               ) -> tuple[fm.MissionItem, ...]:
        """The plan's mission (as ``uavtp plan`` makes it) starting at the present position,
        its altitudes above the vehicle's home, the item after the present position current."""
        sc, m = self.scenario, self.scenario.mission
        wp = np.array(result.waypoints, dtype=float)
        z = here[2] if sc.world.ndim == 3 else m.altitude
        wp[0] = (here[0], here[1], min(max(z, m.h_min), m.h_max))
        mission = fm.from_plan(replace(result, waypoints=wp), sc)
        shift = mission.home[2] - home_alt  # from_plan's home is under the first waypoint
        items = []
        for it in mission.items:
            if it.frame == fm.FRAME_GLOBAL_RELATIVE_ALT and it.is_position:
                it = replace(it, z=float(np.float32(it.z + shift)))
            items.append(replace(it, current=1 if it.seq == 3 else 0))
        return tuple(items)
