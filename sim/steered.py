"""A guidance for flights steered from outside (a pilot's sticks, an offboard computer, a
followed target): :class:`sim.flight.Flight` flies it in place of the mission's
:class:`sim.guidance.MissionGuidance`, through the same interface.

The setpoint comes from a ``law`` (the vehicle's state -> :class:`sim.vehicle.Setpoint`),
e.g. :mod:`sim.px4.pilot`. There are no mission items: nothing is reached, nothing is left to
fly (``finished``: the endpoint runs the clock at real time, in step with whoever steers),
and the track against a nominal path is not measured. The altitude band applies from its
floor up (a pilot takes off and lands through the floor, as a mission's takeoff and landing
do); its ceiling, d_min, the geofence and the world's box always apply.
"""

from __future__ import annotations

from collections.abc import Callable

from sim.vehicle import Setpoint, State


class SteeredGuidance:
    """The mission-guidance interface around a setpoint ``law`` (see the module docstring);
    ``h_min`` is the altitude band's floor (metres above home)."""

    finished = True
    tracked = False
    rtl_phase = 0
    current = None
    items_total = 0
    items_reached = 0

    def __init__(self, law: Callable[[State], Setpoint], h_min: float,
                 speed: float = 0.0) -> None:
        self.law = law
        self.h_min = h_min
        self.speed = speed  # DO_CHANGE_SPEED writes it; the law's own limits apply
        self.reached: list[tuple[int, float]] = []
        self._z = 0.0
        self._air = False

    @property
    def band(self) -> bool:
        return self._air and self._z >= self.h_min

    def update(self, s: State) -> Setpoint:
        self._z, self._air = s.z, not s.on_ground
        return self.law(s)
