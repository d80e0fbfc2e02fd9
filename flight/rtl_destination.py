"""Where a return to launch goes, as PX4's navigator chooses it (``RTL::findRtlDestination``
for RTL_TYPE 0, 5 and 6): home or a rally point, by horizontal distance from where the return
starts. One function for the feasibility check's prediction (:mod:`flight.flown`) and the
simulator's guidance (:mod:`sim.guidance`), so the return that is checked is the one flown.

* RTL_TYPE 0 and 6: the closest of home and the rally points. (PX4's type 6 first plans a
  route along a valid mission to a safe point; without a mission it makes this choice. The
  route along a mission is not simulated: the return flies direct to the closest point.)
* RTL_TYPE 5: the closest rally point; home when there is none.
* A rally point within :data:`NEAR_HOME_M` of home is not a destination of its own (home
  is), and one wins over a closer candidate only when it is :data:`MIN_GAIN_M` closer.
* RTL_TYPE 1 to 4 return by a mission landing or along the mission: not simulated (the
  parameter refuses them, :data:`NOT_FLOWN`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable

Vec3 = tuple[float, float, float]
TYPES = (0, 5, 6)  # the RTL_TYPE values flown
RALLY_ONLY = 5
NOT_FLOWN = ("returns by a mission landing or along the mission path (RTL_TYPE 1-4) are not "
             "simulated; 0, 5 and 6 are")
NEAR_HOME_M = 10.0  # PX4: MAX_DIST_FROM_HOME_FOR_LAND_APPROACHES
MIN_GAIN_M = 2.0  # PX4: MIN_DIST_THRESHOLD


def _dist(a: Vec3, b: Vec3) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1])


def destination(at: Vec3, home: Vec3, rally: Iterable[Vec3], rtl_type: int) -> Vec3:
    """Where a return that starts at ``at`` goes (ENU, like its arguments): ``home`` or one of
    the ``rally`` points, for RTL_TYPE ``rtl_type`` (see the module docstring)."""
    best = tuple(float(c) for c in home)
    d_best = math.inf if rtl_type == RALLY_ONLY else _dist(at, home)
    for p in rally:
        if rtl_type != RALLY_ONLY and _dist(home, p) <= NEAR_HOME_M:
            continue
        d = _dist(at, p)
        if d + MIN_GAIN_M < d_best:
            best, d_best = tuple(float(c) for c in p), d
    return best  # type: ignore[return-value]
