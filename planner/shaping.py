"""Vehicle-aware shaping of a waypoint polyline: what a fixed-wing aircraft can fly.

A fixed-wing aircraft turns on circles of at least R = v^2 / (g tan(bank_max)) and climbs at
no more than its climb angle. The turns are shaped in the horizontal plane (bank turns are
level turns); the altitude is spread linearly along each piece:

- every corner gets a fillet arc of radius R when the legs leave room: the tangent lengths
  t = R tan(turn / 2) of the two corners of a leg must fit into its horizontal length;
- a leg too short for its corners is flown as a Dubins path (shortest curve with turns of
  radius R between two positions and headings) through both its waypoints instead, with the
  heading of the straight leg next to it;
- a fillet that would cut closer than d_min to an obstacle is replaced the same way (the
  Dubins curve passes through the waypoint instead of inside the corner).

What remains impossible (a climb steeper than the aircraft's, a vertical leg, a detour that
hits an obstacle) is reported with the leg and the reason, and the path is not feasible.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from planner.errors import PlanningError
from planner.lattice import Lattice

G0 = 9.80665


def turn_radius(speed_mps: float, bank_deg: float, g: float = G0) -> float:
    """Minimum level-turn radius R = v^2 / (g tan(bank)) in metres (coordinated turn)."""
    if not 0.0 < bank_deg < 90.0:
        raise PlanningError(f"bank angle must be in (0, 90) degrees, got {bank_deg}")
    return speed_mps * speed_mps / (g * math.tan(math.radians(bank_deg)))


@dataclass(frozen=True)
class Airframe:
    """The limits that shape a path: airspeed, bank limit, climb- and descent-angle limits
    (``max_descent_deg`` None: the climb's)."""

    speed_mps: float
    bank_deg: float = 30.0
    max_climb_deg: float = 10.0
    g: float = G0
    max_descent_deg: float | None = None

    def slope_limit(self, dz: float) -> float:
        """The steepest leg (deg) climbing (``dz`` > 0) or descending."""
        if dz < 0 and self.max_descent_deg is not None:
            return self.max_descent_deg
        return self.max_climb_deg

    @property
    def radius(self) -> float:
        return turn_radius(self.speed_mps, self.bank_deg, self.g)


@dataclass(frozen=True)
class ShapingProblem:
    """One problem or change: ``leg`` j joins waypoints j and j+1 (``corner`` i is waypoint i)."""

    severity: str  # "error" (not flyable) or "warning" (reshaped)
    code: str  # climb-angle, vertical-leg, short-leg, dubins, clearance
    message: str
    leg: int | None = None
    corner: int | None = None


@dataclass(frozen=True)
class Turn:
    """A shaped turn: a fillet at ``corner``, or an arc of a Dubins leg ``leg``."""

    kind: str  # "fillet" or "dubins"
    radius: float
    center: np.ndarray  # horizontal (x, y)
    angle_rad: float
    corner: int | None = None
    leg: int | None = None


@dataclass
class Shaped:
    """The flyable path (dense ENU points), or why there is none."""

    points: np.ndarray
    radius: float
    turns: list[Turn] = field(default_factory=list)
    findings: list[ShapingProblem] = field(default_factory=list)

    @property
    def feasible(self) -> bool:
        return not any(f.severity == "error" for f in self.findings)

    @property
    def reason(self) -> str:
        """The first error, '' when feasible."""
        return next((f.message for f in self.findings if f.severity == "error"), "")


# -- Dubins paths (horizontal plane) ----------------------------------------------------------
def _mod2pi(a: float) -> float:
    return a % (2 * math.pi)


def dubins_words(alpha: float, beta: float, d: float) -> dict[str, tuple[float, float, float]]:
    """Segment lengths (in units of R; turns as angles) of the six Dubins words that exist
    from heading alpha to heading beta over distance d (all normalised: start at the origin,
    goal on the +x axis at d). Standard closed forms (Shkel and Lumelsky 2001)."""
    sa, ca, sb, cb = math.sin(alpha), math.cos(alpha), math.sin(beta), math.cos(beta)
    cab = math.cos(alpha - beta)
    out = {}
    p2 = 2 + d * d - 2 * cab + 2 * d * (sa - sb)
    if p2 >= 0:
        tmp = math.atan2(cb - ca, d + sa - sb)
        out["LSL"] = (_mod2pi(-alpha + tmp), math.sqrt(p2), _mod2pi(beta - tmp))
    p2 = 2 + d * d - 2 * cab + 2 * d * (sb - sa)
    if p2 >= 0:
        tmp = math.atan2(ca - cb, d - sa + sb)
        out["RSR"] = (_mod2pi(alpha - tmp), math.sqrt(p2), _mod2pi(-beta + tmp))
    p2 = -2 + d * d + 2 * cab + 2 * d * (sa + sb)
    if p2 >= 0:
        p = math.sqrt(p2)
        tmp = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
        out["LSR"] = (_mod2pi(-alpha + tmp), p, _mod2pi(-_mod2pi(beta) + tmp))
    p2 = -2 + d * d + 2 * cab - 2 * d * (sa + sb)
    if p2 >= 0:
        p = math.sqrt(p2)
        tmp = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
        out["RSL"] = (_mod2pi(alpha - tmp), p, _mod2pi(beta - tmp))
    tmp = (6 - d * d + 2 * cab + 2 * d * (sa - sb)) / 8
    if abs(tmp) <= 1:
        p = _mod2pi(2 * math.pi - math.acos(tmp))
        t = _mod2pi(alpha - math.atan2(ca - cb, d - sa + sb) + p / 2)
        out["RLR"] = (t, p, _mod2pi(alpha - beta - t + p))
    tmp = (6 - d * d + 2 * cab + 2 * d * (sb - sa)) / 8
    if abs(tmp) <= 1:
        p = _mod2pi(2 * math.pi - math.acos(tmp))
        t = _mod2pi(-alpha + math.atan2(-ca + cb, d + sa - sb) + p / 2)
        out["LRL"] = (t, p, _mod2pi(beta - alpha - t + p))
    return out


def dubins(q0: tuple[float, float, float], q1: tuple[float, float, float], radius: float,
           max_step_rad: float = math.radians(5.0)) -> tuple[np.ndarray, list[Turn], float]:
    """Shortest Dubins path from (x, y, heading) q0 to q1 (heading: radians from +x, counter-
    clockwise): dense (N, 2) points, its arcs, and its length."""
    dx, dy = q1[0] - q0[0], q1[1] - q0[1]
    d = math.hypot(dx, dy) / radius
    th = math.atan2(dy, dx) if d > 0 else 0.0
    alpha, beta = _mod2pi(q0[2] - th), _mod2pi(q1[2] - th)
    words = dubins_words(alpha, beta, d)
    word, segs = min(words.items(), key=lambda kv: sum(kv[1]))
    x, y, h = q0
    pts = [(x, y)]
    turns: list[Turn] = []
    for kind, s in zip(word, segs, strict=True):
        if kind == "S":
            x, y = x + s * radius * math.cos(h), y + s * radius * math.sin(h)
            pts.append((x, y))
            continue
        side = 1.0 if kind == "L" else -1.0
        cx, cy = x - side * radius * math.sin(h), y + side * radius * math.cos(h)
        n = max(1, int(math.ceil(s / max_step_rad)))
        for k in range(1, n + 1):
            hk = h + side * s * k / n
            pts.append((cx + side * radius * math.sin(hk), cy - side * radius * math.cos(hk)))
        if s > 1e-12:
            turns.append(Turn("dubins", radius, np.array([cx, cy]), s))
        h += side * s
        x, y = pts[-1]
    return np.array(pts), turns, sum(segs) * radius


# -- checks and shaping -----------------------------------------------------------------------
def _heading(v: np.ndarray) -> float:
    return math.atan2(float(v[1]), float(v[0]))


def _turn(u: np.ndarray, w: np.ndarray) -> float:
    """Unsigned heading change between horizontal directions u and w."""
    c = float(np.clip(u @ w / (np.linalg.norm(u) * np.linalg.norm(w)), -1.0, 1.0))
    return math.acos(c)


def check_climbs(waypoints: np.ndarray, aircraft: Airframe) -> list[ShapingProblem]:
    """Legs steeper than the climb limit, or vertical."""
    p = np.asarray(waypoints, dtype=float)
    out = []
    for j in range(len(p) - 1):
        h = float(np.hypot(*(p[j + 1, :2] - p[j, :2])))
        dz = float(p[j + 1, 2] - p[j, 2])
        if h <= 1e-9:
            if abs(dz) > 1e-9:
                out.append(ShapingProblem("error", "vertical-leg",
                                   f"leg {j}: climbs {dz:+.1f} m straight up or down, which a "
                                   f"fixed-wing aircraft cannot fly", leg=j))
            continue
        ang = math.degrees(math.atan2(abs(dz), h))
        lim = aircraft.slope_limit(dz)
        if ang > lim + 1e-9:
            out.append(ShapingProblem("error", "climb-angle",
                               f"leg {j}: climb angle {ang:.1f} deg exceeds "
                               f"{lim:g} deg ({dz:+.1f} m over {h:.1f} m)", leg=j))
    return out


def shape_fixed_wing(waypoints: np.ndarray, aircraft: Airframe, lattice: Lattice | None = None,
                     max_step_deg: float = 5.0) -> Shaped:
    """Reshape ENU waypoints (N, 3) into a path a fixed-wing aircraft can fly (module doc).

    With ``lattice``, every chord of the result is checked with ``Lattice.segment_ok`` (a 2-D
    lattice checks the horizontal track) and fillets that fail become Dubins legs.
    """
    p = np.asarray(waypoints, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3 or len(p) < 2:
        raise PlanningError("shaping: waypoints must be an (N >= 2, 3) array of ENU metres")
    if not aircraft.speed_mps > 0:
        raise PlanningError(f"shaping: speed must be > 0 m/s, got {aircraft.speed_mps}")
    R = aircraft.radius
    step = math.radians(max_step_deg)
    findings = check_climbs(p, aircraft)
    n = len(p)
    hv = np.diff(p[:, :2], axis=0)
    hlen = np.linalg.norm(hv, axis=1)
    if (hlen <= 1e-9).any():
        if not any(f.code == "vertical-leg" for f in findings):
            findings.append(ShapingProblem("error", "vertical-leg", "two waypoints at one spot"))
        return Shaped(p.copy(), R, [], findings)
    theta = np.zeros(n)
    for i in range(1, n - 1):
        theta[i] = _turn(hv[i - 1], hv[i])
    # legs flown as Dubins paths: those too short for their fillets, those next to a
    # straight-back turn, and (below) those next to a fillet that clips an obstacle
    dub = np.zeros(n - 1, dtype=bool)
    reverse = np.flatnonzero(theta > math.pi - 1e-6)
    dub[reverse] = True
    while True:
        shaped, clash = _build(p, R, theta, _settle(dub, theta, hlen, R), hv, hlen, step,
                               lattice)
        if clash is None or clash[0] != "fillet":
            break
        i = clash[1]
        dub[i - 1] = dub[i] = True  # fly through that waypoint instead of cutting its corner
    dub = _settle(dub, theta, hlen, R)
    pts, turns, lengths = shaped
    for j in sorted(lengths):
        need = R * (math.tan(min(theta[j], 3.0) / 2) + math.tan(min(theta[j + 1], 3.0) / 2))
        why = (f"its turns need {need:.1f} m" if need > hlen[j] else "a fillet there clips an "
               "obstacle or turns back")
        findings.append(ShapingProblem("warning", "short-leg" if need > hlen[j] else "dubins",
                                f"leg {j}: {hlen[j]:.1f} m long, {why} at R = {R:.1f} m; flown "
                                f"as a Dubins path of {lengths[j]:.1f} m through both waypoints",
                                leg=j))
    if clash is not None:
        findings.append(ShapingProblem("error", "clearance", clash[2], leg=clash[1]))
    findings += _climbs_along(pts, aircraft)
    return Shaped(pts, R, turns, findings)


def _tangents(dub: np.ndarray, theta: np.ndarray, R: float) -> np.ndarray:
    """Fillet tangent length per waypoint: R tan(turn / 2), 0 where the aircraft flies
    through the waypoint (the ends, and both ends of every Dubins leg)."""
    pinned = np.zeros(len(theta), dtype=bool)
    pinned[[0, -1]] = True
    pinned[:-1] |= dub
    pinned[1:] |= dub
    return np.where(pinned | (theta < 1e-9), 0.0, R * np.tan(np.minimum(theta, 3.0) / 2))


def _settle(dub: np.ndarray, theta: np.ndarray, hlen: np.ndarray, R: float) -> np.ndarray:
    # add legs too short for their fillets until none is left; pinning only shortens the
    # tangents, so this ends
    dub = dub.copy()
    while True:
        tan = _tangents(dub, theta, R)
        short = ~dub & (tan[:-1] + tan[1:] > hlen + 1e-9)
        if not short.any():
            return dub
        dub |= short


def _build(p, R, theta, dub, hv, hlen, step, lattice):
    """Assemble fillets, straight pieces and Dubins legs; check them against the lattice.

    Returns ((points, turns, {leg: Dubins length}), clash) where clash is None or
    ("fillet", corner, message) / ("dubins", leg, message).
    """
    n = len(p)
    u = hv / hlen[:, None]
    tan = _tangents(dub, theta, R)
    heading = np.zeros(n)
    for i in range(n):
        # through a waypoint the aircraft keeps the heading of a straight leg next to it
        if i > 0 and not dub[i - 1]:
            heading[i] = _heading(u[i - 1])
        elif i < n - 1 and not dub[i]:
            heading[i] = _heading(u[i])
        elif 0 < i < n - 1 and np.linalg.norm(u[i - 1] + u[i]) > 1e-9:
            heading[i] = _heading(u[i - 1] + u[i])
        else:
            heading[i] = _heading(u[min(i, n - 2)] if i == 0 else u[i - 1])
    pieces: list[np.ndarray] = [p[:1]]
    turns: list[Turn] = []
    lengths: dict[int, float] = {}
    ok = _checker(lattice)
    for j in range(n - 1):
        if dub[j]:
            xy, arcs, length = dubins((p[j, 0], p[j, 1], heading[j]),
                                      (p[j + 1, 0], p[j + 1, 1], heading[j + 1]), R, step)
            s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))])
            z = p[j, 2] + (p[j + 1, 2] - p[j, 2]) * s / max(s[-1], 1e-12)
            seg = np.column_stack([xy, z])
            bad = ok(seg)
            if bad is not None:
                return ((np.concatenate(pieces), turns, lengths),
                        ("dubins", j, f"leg {j}: the turn-limited path (R = {R:.1f} m) from "
                         f"waypoint {j} to {j + 1} {bad}"))
            turns += [Turn("dubins", t.radius, t.center, t.angle_rad, leg=j) for t in arcs]
            lengths[j] = length
            pieces.append(seg[1:])
            continue
        # straight leg j, shortened by the fillets at its ends, then the fillet at j + 1
        a = p[j] + (p[j + 1] - p[j]) * (tan[j] / hlen[j])
        b = p[j + 1] - (p[j + 1] - p[j]) * (tan[j + 1] / hlen[j])
        straight = np.vstack([a, b])
        bad = ok(straight)
        if bad is not None:
            return ((np.concatenate(pieces), turns, lengths),
                    ("dubins", j, f"leg {j}: the straight leg {bad}"))
        pieces.append(straight if tan[j] > 0 else b[None])
        if j + 1 < n - 1 and tan[j + 1] > 0:
            arc, turn = _fillet(p, j + 1, R, u, hlen, tan, step)
            bad = ok(arc)
            if bad is not None:
                return ((np.concatenate(pieces), turns, lengths),
                        ("fillet", j + 1, f"waypoint {j + 1}: the R = {R:.1f} m turn {bad}"))
            turns.append(turn)
            pieces.append(arc[1:])
    pts = np.concatenate(pieces)
    keep = np.ones(len(pts), dtype=bool)
    keep[1:] = np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-9
    return (pts[keep], turns, lengths), None


def _fillet(p, i, R, u, hlen, tan, step):
    """The horizontal arc of radius R at corner i, altitude linear along it."""
    u1, u2 = u[i - 1], u[i]
    t = tan[i]
    c2 = p[i, :2]
    t1, t2 = c2 - t * u1, c2 + t * u2
    side = 1.0 if (u1[0] * u2[1] - u1[1] * u2[0]) > 0 else -1.0  # left turn: centre on the left
    normal = np.array([-u1[1], u1[0]]) * side
    centre = t1 + R * normal
    th = _turn(u1, u2)
    n = max(2, int(math.ceil(th / step)))
    h0 = math.atan2(t1[1] - centre[1], t1[0] - centre[0])
    ang = h0 + side * th * np.linspace(0.0, 1.0, n + 1)
    xy = centre + R * np.column_stack([np.cos(ang), np.sin(ang)])
    xy[0], xy[-1] = t1, t2
    z1 = p[i, 2] - (p[i, 2] - p[i - 1, 2]) * t / hlen[i - 1]
    z2 = p[i, 2] + (p[i + 1, 2] - p[i, 2]) * t / hlen[i]
    z = z1 + (z2 - z1) * np.linspace(0.0, 1.0, n + 1)
    return np.column_stack([xy, z]), Turn("fillet", R, centre, th, corner=i)


def _checker(lattice: Lattice | None):
    """A function of a dense piece (N, 3): None when every chord passes segment_ok, else why."""
    def check(seg: np.ndarray) -> str | None:
        if lattice is None:
            return None
        w = lattice.world
        q = seg if w.ndim == 3 else seg[:, :2]
        for a, b in zip(q[:-1], q[1:], strict=True):
            if not lattice.segment_ok(a, b):
                d, node = w.segment_clearance(a, b)
                if not w.in_bounds(np.stack([a, b])).all():
                    return "leaves the world"
                if w.ndim == 3 and not lattice.in_band(np.array([a[2], b[2]])).all():
                    return "leaves the altitude band"
                what = w.obstacle_at(node) if node is not None else "an obstacle"
                return (f"passes {d:.1f} m from {what}, closer than d_min = "
                        f"{lattice.constraints.d_min:g} m")
        return None
    return check


def _climbs_along(pts: np.ndarray, aircraft: Airframe) -> list[ShapingProblem]:
    # the shaped pieces (arcs are shorter than the corners they cut) must respect it too
    d = np.diff(pts, axis=0)
    h = np.hypot(d[:, 0], d[:, 1])
    ang = np.degrees(np.arctan2(np.abs(d[:, 2]), np.maximum(h, 1e-12)))
    lim = np.array([aircraft.slope_limit(dz) for dz in d[:, 2]])
    over = ang - lim
    worst = int(np.argmax(over)) if len(ang) else 0
    if len(ang) and over[worst] > 1e-6:
        x, y, z = pts[worst]
        return [ShapingProblem("error", "climb-angle",
                        f"shaped path near ({x:.0f}, {y:.0f}, {z:.0f}): climb angle "
                        f"{ang[worst]:.1f} deg exceeds {lim[worst]:g} deg in a turn")]
    return []
