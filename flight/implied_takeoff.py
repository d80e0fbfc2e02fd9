"""The takeoff PX4 flies before a mission that has none.

PX4's navigator (``mission.cpp``: ``do_need_vertical_takeoff``, ``calculate_takeoff_altitude``)
accepts a mission whose first position item is not a NAV_TAKEOFF when MIS_TKO_LAND_REQ does
not ask for one, and a multicopter that starts it on the ground first climbs where it stands,
to the first item's altitude or MIS_TAKEOFF_ALT above the ground, whichever is higher, then
flies the item. A fixed-wing starts in the air in the simulator, so it needs none.

:func:`with_implied_takeoff` puts that climb into a plan (flight order) as a takeoff
manoeuvre marked ``implied``, carrying the first item's seq: the check predicts it, the
simulator's guidance flies it, and nothing is reported reached for it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace

from flight.flown import Manoeuvre
from planner.scenario import VehicleKind


def with_implied_takeoff(plan: list[Manoeuvre], vehicle: str, params: Mapping[str, float],
                         at: tuple[float, float, float]) -> list[Manoeuvre]:
    """``plan`` with PX4's climb before its first position item when that is not a takeoff
    (a multicopter standing at ``at``, ENU with z the ground's); ``plan`` itself otherwise."""
    if vehicle != VehicleKind.MULTIROTOR:
        return plan
    k = next((i for i, m in enumerate(plan) if m.positional), None)
    if k is None or plan[k].kind == "takeoff":
        return plan
    first = plan[k]
    z = max(first.target[2], at[2] + params["MIS_TAKEOFF_ALT"])
    climb = replace(Manoeuvre(first.seq, "takeoff", (at[0], at[1], z)), implied=True)
    return plan[:k] + [climb] + plan[k:]


def implied_climb(plan: list[Manoeuvre]) -> float | None:
    """The altitude (ENU z) of the implied takeoff of ``plan``, or None when it has none."""
    return next((m.target[2] for m in plan if m.implied), None)
