"""Whether a world's local east-north-up frame is sound where the world lies on the Earth.

A scenario's x, y are metres east and north on the plane tangent to the Earth at its origin
(:meth:`planner.world.World.to_geodetic`), z is altitude above the origin. That frame is only
usable while it stays close to the ground's own directions:

* **Near a pole** true north turns across the world (the meridians converge): a vehicle
  steers by the north under it, the world's y axis points along the origin's north. The
  angle between the two is the meridian convergence, about ``dlon * sin(lat)``. At the pole
  it is undefined; 15 degrees doubled the simulated multirotor's track error in a 290 m
  world, 30 degrees crashed it. It may be at most :data:`MAX_CONVERGENCE_DEG` anywhere in the
  world (and :data:`MARGIN_M` around it, where the fence and an overshoot reach).
* **Across longitude +-180 degrees** the world's longitudes wrap: PX4's geofence and the
  .plan's fence polygons, compared in degrees, would enclose the rest of the Earth instead.
* **Far from the origin** the tangent plane leaves the ground: at 1 000 km it is 1 % longer
  than the ground it stands for, and it is no longer one-to-one before a quarter of the way
  round. The world may span at most :data:`MAX_EXTENT_M`.
* **Altitudes** are geodetic heights: no ground is lower than -430 m (the Dead Sea shore) and
  no airframe uavtp simulates flies above 20 km, so the world's altitudes must lie within
  :data:`ALTITUDE_RANGE_M`.
"""

from __future__ import annotations

import math

import numpy as np
import pymap3d

MAX_CONVERGENCE_DEG = 5.0
MARGIN_M = 100.0
MAX_EXTENT_M = 1_000_000.0
ALTITUDE_RANGE_M = (-1_000.0, 20_000.0)
_SAMPLES = 9  # per axis: the convergence peaks at the edges, the grid finds the worst one


def frame_problem(lat: float, lon: float, alt: float, extent: tuple[float, ...],
                  altitudes: tuple[float, float]) -> str | None:
    """Why the frame at (``lat``, ``lon``, ``alt``) does not hold over a world spanning
    ``extent`` metres (x, y[, z]) with flight altitudes ``altitudes`` (metres above the
    origin, lowest and highest), or None when it does."""
    x, y = float(extent[0]), float(extent[1])
    span = math.hypot(x, y)
    if span > MAX_EXTENT_M:
        return (f"the world spans {span / 1000:,.0f} km; the tangent plane at the origin "
                f"holds for at most {MAX_EXTENT_M / 1000:,.0f} km")
    lo, hi = alt + altitudes[0], alt + altitudes[1]
    a0, a1 = ALTITUDE_RANGE_M
    if lo < a0 or hi > a1:
        return (f"the world's altitudes reach {lo if lo < a0 else hi:,.0f} m above sea level; "
                f"they must lie within {a0:,.0f}..{a1:,.0f} m")
    e, n = np.meshgrid(np.linspace(-MARGIN_M, x + MARGIN_M, _SAMPLES),
                       np.linspace(-MARGIN_M, y + MARGIN_M, _SAMPLES))
    la, lo_, _ = pymap3d.enu2geodetic(e.ravel(), n.ravel(), 0.0, lat, lon, alt)
    dlon = (np.asarray(lo_) - lon + 180.0) % 360.0 - 180.0
    convergence = float(np.max(np.abs(dlon * np.sin(np.radians(np.asarray(la))))))
    if convergence > MAX_CONVERGENCE_DEG:
        return (f"latitude {lat:g} is too close to the pole for a world of "
                f"{x:,.0f} x {y:,.0f} m: north turns by {convergence:.1f} degrees across it "
                f"(at most {MAX_CONVERGENCE_DEG:g}); use an origin farther from the pole or "
                "a smaller world")
    unwrapped = lon + dlon
    if unwrapped.max() > 180.0 or unwrapped.min() < -180.0:
        return ("the world crosses longitude +-180 degrees, where the fence's longitudes "
                "wrap round the Earth; move the origin so that the world lies on one side")
    return None
