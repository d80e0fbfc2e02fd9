"""Plane geometry of what a fixed-wing flies: straight legs, the fillet arcs that join them,
and loiter circles entered and left on a tangent.

A :class:`Path` is a chain of :class:`Line` and :class:`Arc` elements in the horizontal
plane; the last element goes on for ever (a line beyond its end, a circle round and round).
:mod:`sim.fixed_wing` follows one (:meth:`Path.locate` says where the aircraft is on it and
what the path does a little further on); :mod:`sim.guidance` builds the same geometry to
know when an item is reached. The fillet is :func:`flight.flown.fillet`'s (the arc of the
turn radius tangent to both legs, from where it leaves the first to where it joins the
second), so that the aircraft flies the nominal path the feasibility check predicts.

Conventions: x east, y north; a course is atan2(east, north) (0 north, clockwise); a signed
curvature is positive for a right turn (clockwise seen from above); a cross-track error is
positive to the right of the direction of travel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from flight.flown import circle_entry, circle_exit  # noqa: F401  (the check's geometry)

TWO_PI = 2.0 * math.pi
XY = tuple[float, float]


def wrap(a: float) -> float:
    """Angle wrapped to [-pi, pi)."""
    return (a + math.pi) % TWO_PI - math.pi


@dataclass(frozen=True)
class Line:
    """From ``start`` along the unit direction ``u`` for ``length`` metres."""

    start: XY
    u: XY
    length: float

    def locate(self, x: float, y: float) -> tuple[float, float, float]:
        """(distance along, cross-track error, course of the line) of the point (x, y)."""
        dx, dy = x - self.start[0], y - self.start[1]
        ux, uy = self.u
        return dx * ux + dy * uy, dx * uy - dy * ux, math.atan2(ux, uy)

    @property
    def end(self) -> XY:
        return (self.start[0] + self.length * self.u[0], self.start[1] + self.length * self.u[1])

    curvature = 0.0


@dataclass(frozen=True)
class Arc:
    """A turn of ``radius`` around ``centre``, from the point at angle ``a0`` (atan2 of its
    offset from the centre, counter-clockwise from east) through ``sweep`` radians (positive
    counter-clockwise: a left turn; math.inf magnitude: round and round)."""

    centre: XY
    radius: float
    a0: float
    sweep: float

    @property
    def length(self) -> float:
        return abs(self.sweep) * self.radius

    @property
    def left(self) -> bool:
        return self.sweep > 0

    @property
    def curvature(self) -> float:
        return (-1.0 if self.left else 1.0) / self.radius

    def point(self, angle: float) -> XY:
        return (self.centre[0] + self.radius * math.cos(angle),
                self.centre[1] + self.radius * math.sin(angle))

    @property
    def start(self) -> XY:
        return self.point(self.a0)

    @property
    def end(self) -> XY:
        return self.point(self.a0 + self.sweep)

    def locate(self, x: float, y: float) -> tuple[float, float, float]:
        """(distance along from the start, cross-track error, course of the arc there)."""
        dx, dy = x - self.centre[0], y - self.centre[1]
        d = math.hypot(dx, dy)
        a = math.atan2(dy, dx)
        turned = wrap(a - self.a0) if self.left else wrap(self.a0 - a)
        # the direction of travel: counter-clockwise (left) is the radius turned +90 deg
        tx, ty = (-dy, dx) if self.left else (dy, -dx)
        course = math.atan2(tx, ty)
        # right of the direction of travel is outside a left turn, inside a right one
        err = (d - self.radius) if self.left else (self.radius - d)
        return turned * self.radius, err, course


Element = Line | Arc


@dataclass(frozen=True)
class Place:
    """Where a point is on a path: the element, the distance along it, the cross-track error,
    the path's course there, and the curvature a little further on (``ahead`` metres)."""

    index: int
    along: float
    error: float
    course: float
    curvature_ahead: float


class Path:
    """A chain of elements flown in order; :meth:`locate` keeps track of the element the
    aircraft is on (it moves to the next once past the end of the present one)."""

    def __init__(self, elements: list[Element]) -> None:
        self.elements = elements
        self.index = 0

    def locate(self, x: float, y: float, ahead: float) -> Place:
        els = self.elements
        while self.index < len(els) - 1:
            along, _, _ = els[self.index].locate(x, y)
            if along < els[self.index].length:
                break
            self.index += 1
        el = els[self.index]
        along, err, course = el.locate(x, y)
        k, rest = self.index, el.length - along
        while ahead > rest and k < len(els) - 1:
            ahead -= max(rest, 0.0)
            k += 1
            rest = els[k].length
        return Place(self.index, along, err, course, els[k].curvature)

    @property
    def last(self) -> bool:
        """On the last element (the one that goes on for ever)."""
        return self.index == len(self.elements) - 1


# -- building paths -------------------------------------------------------------------------
def line(a: XY, b: XY, beyond: bool = False) -> Line | None:
    """The line from a to b (None when they coincide); ``beyond``: on for ever past b."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    n = math.hypot(dx, dy)
    if n < 1e-6:
        return None
    return Line(a, (dx / n, dy / n), math.inf if beyond else n)


def fillet(p: XY, v: XY, q: XY, r: float) -> Arc | None:
    """The turn of radius ``r`` from leg p-v onto leg v-q, as :func:`flight.flown.fillet`
    draws it; None when the turn is under 1 or over 179 degrees or the legs are too short."""
    ux, uy = v[0] - p[0], v[1] - p[1]
    wx, wy = q[0] - v[0], q[1] - v[1]
    lu, lw = math.hypot(ux, uy), math.hypot(wx, wy)
    if lu < 1e-6 or lw < 1e-6 or r <= 0:
        return None
    ux, uy, wx, wy = ux / lu, uy / lu, wx / lw, wy / lw
    theta = math.acos(max(-1.0, min(1.0, ux * wx + uy * wy)))
    if theta < math.radians(1.0) or theta > math.radians(179.0):
        return None
    t = r * math.tan(theta / 2)
    if t > lu or t > lw:
        return None
    side = 1.0 if ux * wy - uy * wx > 0 else -1.0  # left turn: centre on the left
    p0 = (v[0] - ux * t, v[1] - uy * t)
    centre = (p0[0] - side * r * uy, p0[1] + side * r * ux)
    a0 = math.atan2(p0[1] - centre[1], p0[0] - centre[0])
    return Arc(centre, r, a0, side * theta)


def orbit(centre: XY, r: float, at: XY | None = None) -> Arc:
    """The clockwise circle of radius ``r`` around ``centre``, round and round, from the
    point nearest ``at`` (default: its east point)."""
    a0 = 0.0 if at is None else math.atan2(at[1] - centre[1], at[0] - centre[0])
    return Arc(centre, r, a0, -math.inf)


def clockwise_angle(centre: XY, a: XY, b: XY) -> float:
    """How far (radians, 0..2 pi) a clockwise turn around ``centre`` goes from a to b."""
    aa = math.atan2(a[1] - centre[1], a[0] - centre[0])
    ab = math.atan2(b[1] - centre[1], b[0] - centre[0])
    return (aa - ab) % TWO_PI
