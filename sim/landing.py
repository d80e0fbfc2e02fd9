"""Where a fixed-wing lands: the geometry of its landing pattern, shared by the fixed-wing's
controller (:mod:`sim.fixed_wing`, which flies it) and the planned track the guidance draws
(:func:`sim.guidance.planned_track`, which the flight is measured against).

The final approach is a glide slope of ``GLIDE_DEG`` that meets the ground ``FLARE_FLOAT``
short of the touchdown point (the flare floats the rest), straight in from the last waypoint
when that leg is long enough to glide down, else after a clockwise loiter-down of
``PATTERN_RADIUS`` to ``FINAL_HEIGHT``; the roll-out follows the same line.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sim.vehicle import Vec3

GLIDE_DEG = 5.0  # final approach path angle (PX4 FW_LND_ANG)
# metres the flare floats beyond where the glide slope meets the ground (measured on the c172x
# at sim.fixed_wing.LAND_AIRSPEED): the glide slope aims this far short of the touchdown point
FLARE_FLOAT = 292.0
FINAL_HEIGHT = 60.0  # metres above ground where a loiter-down hands over to the final glide
PATTERN_RADIUS = 220.0  # metres: loiter-down radius (turn radius ~160 m at 30 m/s, 30 deg)
ROLLOUT = 400.0  # metres of runway after the touchdown point the roll-out may use


@dataclass(frozen=True)
class LandingPlan:
    """How a landing is flown: the final glide along ``u`` from ``start`` to ``touchdown``,
    preceded, when the leg in is too short to glide down, by a clockwise loiter around
    ``loiter`` that descends to the final approach height and is left at ``start``."""

    u: tuple[float, float]
    start: Vec3
    touchdown: Vec3
    loiter: Vec3 | None = None
    radius: float = 0.0


def landing_plan(last: Vec3, land: Vec3, course: float) -> LandingPlan:
    """The landing from ``last`` onto ``land`` (its z: the ground there); ``course`` (rad)
    gives the direction when the two points coincide."""
    dx, dy = land[0] - last[0], land[1] - last[1]
    d = math.hypot(dx, dy)
    u = (dx / d, dy / d) if d >= 1.0 else (math.sin(course), math.cos(course))
    tan_g = math.tan(math.radians(GLIDE_DEG))
    h = max(last[2] - land[2], 0.0)
    if d >= h / tan_g + FLARE_FLOAT:  # straight in
        return LandingPlan(u, last, land)
    hf = min(h, FINAL_HEIGHT)
    f = hf / tan_g + FLARE_FLOAT
    tx, ty = land[0] - f * u[0], land[1] - f * u[1]
    r = PATTERN_RADIUS
    centre = (tx + r * u[1], ty - r * u[0], land[2] + hf)  # right of the final approach
    return LandingPlan(u, (tx, ty, land[2] + hf), land, centre, r)


def landing_track(last: Vec3, land: Vec3, course: float = 0.0) -> list[Vec3]:
    """The polyline of a landing from ``last`` onto ``land`` (its z: the ground there): to the
    final approach (through one descending turn of the loiter-down, if there is one), down the
    glide slope to the touchdown point, then the roll-out along the same line."""
    plan = landing_plan(last, land, course)
    ux, uy = plan.u
    tan_g = math.tan(math.radians(GLIDE_DEG))
    st = plan.start
    pts: list[Vec3] = []
    if plan.loiter is not None:  # one clockwise turn of the loiter-down, from and back to start
        cx, cy, _ = plan.loiter
        b0 = math.atan2(st[0] - cx, st[1] - cy)
        n = 24
        for k in range(n + 1):
            b = b0 + 2.0 * math.pi * k / n
            z = last[2] + (st[2] - last[2]) * k / n
            pts.append((cx + plan.radius * math.sin(b), cy + plan.radius * math.cos(b), z))
    else:
        glide = (st[2] - land[2]) / tan_g + FLARE_FLOAT
        if math.hypot(land[0] - st[0], land[1] - st[1]) > glide:
            pts.append((land[0] - glide * ux, land[1] - glide * uy, st[2]))
    pts.append(land)
    pts.append((land[0] + ROLLOUT * ux, land[1] + ROLLOUT * uy, land[2]))
    return pts
