"""The companion re-planner (:mod:`sim.companion`) flying with a :class:`sim.flight.Flight`
straight (``uavtp fly --link none``): it looks at the flight's own state and its sensor
(:meth:`sim.traffic.Traffic.sensed`, the numbers the endpoint's ADSB_VEHICLE reports carry)
and replaces the mission in the flight as PX4 does with one uploaded in flight: checked
flight-true from where the vehicle is first (:func:`sim.px4.inflight.problem`; a mission the
check refuses is not flown, the vehicle holds instead), then flown on from its current item.
"""

from __future__ import annotations

from dataclasses import replace

from flight import mission as fm
from planner.errors import UserError
from planner.scenario import Scenario
from sim.companion import Companion, Decision, Seen
from sim.px4 import inflight


def remaining_route(flight) -> list:
    """The ENU positions the flight's guidance still flies to, in order (none when it is
    finished or holding)."""
    g = flight.guidance
    if getattr(flight, "holding", False) or g.finished or not hasattr(g, "plan"):
        return []
    plan = g.plan
    return [plan[k].target for k in sorted(plan) if k >= g.cur and plan[k].positional
            and plan[k].target is not None]


def seen_by(flight, t: float) -> list[Seen]:
    """The obstacles the flight's sensor sees at ``t`` (s since arming)."""
    tr = flight.moving.traffic
    s = flight.state
    ks = tr.sensed((s.x, s.y, s.z), t)
    if not ks:
        return []
    pos, vel = tr.positions(t), tr.velocities(t)
    return [Seen(k, t, pos[k], vel[k]) for k in ks]


class FlightCompanion:
    """:class:`sim.companion.Companion` stepped by a flight's control cycle."""

    def __init__(self, companion: Companion) -> None:
        self.companion = companion

    @property
    def replans(self) -> list[dict]:
        return self.companion.replans

    def step(self, flight) -> None:
        c, watch = self.companion, flight.moving
        if watch is None:
            return
        t = flight.state.t + watch.t_offset
        d = c.ready(t, flight.state)
        if d is not None:
            self._apply(flight, d)
        if not c.due(t):
            return
        s = flight.state
        if s.on_ground:  # nothing to re-plan before the takeoff or after the landing
            c.look(t, s, [], [])
            return
        seen = seen_by(flight, t)
        why = c.look(t, s, remaining_route(flight), seen)
        if why is not None:
            if c.braking(t, s, seen) and not flight.holding:
                self._hold(flight)
            c.decide(t, s, seen, why, flight.mission.home[2])
            d = c.ready(t, s)  # at once when no latency is charged
            if d is not None:
                self._apply(flight, d)

    def _apply(self, flight, d: Decision) -> None:
        m = flight.mission
        if d.action == "mission":
            new = fm.Mission(m.home, d.items, m.fence, m.rally, vehicle=flight.kind)
            why = inflight.problem(new, flight.scenario, flight.kind, flight.wind.speed,
                                   replace(flight.start_state(d.current), sequencer=None),
                                   flight.params)
            if not why:
                flight.replace_mission(new, d.current)
                return
            self.companion.refused(f"in flight, from here: {why}")
        elif not flight.holding:  # already holding here: nothing to change
            self._hold(flight)

    @staticmethod
    def _hold(flight) -> None:
        m = flight.mission
        here = flight.state
        there = inflight.item(flight.geo, fm.NAV_WAYPOINT, here.x, here.y,
                              here.z - (m.home[2] - flight.geo.origin.alt))
        flight.hold_here(inflight.described(m.home, flight.geo, flight.kind,
                                            (here.x, here.y, here.z), there, m.fence, m.rally))


def replanner_name(scenario: Scenario, replan: str | None) -> str:
    """The re-planner a flight uses: ``replan``, else the scenario's; a one-line UserError
    naming ``--replan`` for an unknown planner."""
    from planner.api import algorithms

    name = replan if replan is not None else getattr(scenario.mission, "replan", "none")
    if name != "none" and name not in algorithms():
        raise UserError(f"--replan {name!r}: expected none or one of "
                        f"{', '.join(algorithms())}")
    return name


def companion_for(scenario: Scenario, replan: str | None, latency: float | None = None):
    """The companion stepped by a flight straight (:mod:`sim.companion_flight`), or None
    without moving obstacles or with ``replan`` "none"."""
    name = replanner_name(scenario, replan)
    if name == "none" or not getattr(scenario, "moving", ()):
        return None
    return FlightCompanion(Companion(scenario, name, latency=latency))
