"""The fixed-wing's climb by airspeed: what the simulated c172x holds on a leg to a waypoint,
measured in JSBSim (``python -m bench.climb`` writes ``flight/fw_climb.json``).

FW_T_CLMB_MAX is the climb at the trim airspeed; slower, the aircraft climbs less (about
2.2 m/s at its 28 m/s minimum airspeed against 4 m/s), so the feasibility check and the
planner's shaping take the smaller of the two. Between the grid's airspeeds the lookup takes
the smaller of the two around it (never interpolated up); outside the grid, its end.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from functools import cache
from importlib import resources

from flight import px4_params
from planner.scenario import VehicleKind

TABLE = "fw_climb.json"


@cache
def table() -> dict:
    """The measured table, as written by ``python -m bench.climb`` (read once)."""
    return json.loads(resources.files(__package__).joinpath(TABLE).read_text())


def climb_rate(airspeed: float) -> float:
    """The climb (m/s) the simulated fixed-wing holds at ``airspeed`` m/s (module doc)."""
    t = table()
    vs, rates = t["airspeeds"], t["climb_mps"]
    if airspeed <= vs[0]:
        return float(rates[0])
    for i in range(1, len(vs)):
        if airspeed <= vs[i] + 1e-9:
            return float(rates[i]) if airspeed >= vs[i] - 1e-9 else \
                float(min(rates[i - 1], rates[i]))
    return float(rates[-1])


def climb_limit(airspeed: float, params: Mapping[str, float] | None = None) -> float:
    """The climb (m/s) the feasibility check and the planner's shaping allow at
    ``airspeed``: FW_T_CLMB_MAX (of ``params`` over PX4's defaults), or less where the
    aircraft climbs less (:func:`climb_rate`)."""
    fw_max = px4_params.climb_rates(VehicleKind.FIXED_WING, params)[0]
    return min(fw_max, climb_rate(airspeed))
