"""The fixed-wing airframe a planned path is shaped for before it becomes a mission: turns of
the radius at cruise speed and the feasibility check's bank, climbs within what the check
allows."""

from __future__ import annotations

import math

from flight.climb import climb_limit
from flight.feasibility import FW_BANK_DEG
from flight.px4_params import climb_rates
from planner.lattice import Lattice
from planner.result import PlanResult
from planner.scenario import Scenario, VehicleKind
from planner.shaping import Airframe, Shaped, shape_fixed_wing


def airframe(cruise_speed: float) -> Airframe:
    """The limits :func:`planner.shaping.shape_fixed_wing` shapes for at ``cruise_speed``:
    the climb and descent the feasibility check allows in calm air (FW_T_CLMB_MAX, or less
    where the aircraft climbs less at that airspeed: :mod:`flight.climb`; FW_T_SINK_MAX)."""
    v = cruise_speed
    sink = climb_rates(VehicleKind.FIXED_WING)[1]
    rate = climb_limit(v)
    return Airframe(v, FW_BANK_DEG, math.degrees(math.asin(min(1.0, rate / v))),
                    max_descent_deg=math.degrees(math.asin(min(1.0, sink / v))))


def shape(result: PlanResult, scenario: Scenario) -> Shaped | None:
    """A fixed-wing scenario's found path shaped to what the aircraft can fly: fillets of the
    turn radius, Dubins legs where a fillet does not fit, the climb limit. ``None`` for other
    vehicles or when nothing was found."""
    if scenario.mission.vehicle != VehicleKind.FIXED_WING or not result.found:
        return None
    return shape_fixed_wing(result.waypoints, airframe(scenario.mission.cruise_speed),
                            Lattice.of(scenario.world, scenario.mission.flight_constraints))
