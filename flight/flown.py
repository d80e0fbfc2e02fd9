"""What a PX4 vehicle flies for a mission: each item's manoeuvre, and the path and time it
takes, predicted for the feasibility check.

:func:`manoeuvre` turns one mission item into what the navigator asks of the vehicle (the
simulator's guidance flies exactly these); :func:`predict` chains the manoeuvres of the items
in flight order (:func:`flight.sequence.flight_order`) into the nominal flown path, which the
check tests against the world, the altitude band and the geofence, and the monitor measures
the track error against. The tracking envelope (how far the simulated vehicle strays from
this nominal path, measured by ``bench/envelope.py``) is added by the check, not here.

Manoeuvres, as PX4's navigator flies them (multicopter / fixed-wing):

* ``takeoff`` (NAV_TAKEOFF): climb where the vehicle stands to the item's altitude; reached
  within the altitude acceptance. A fixed-wing starts in the air at that altitude.
* ``goto`` (NAV_WAYPOINT): fly the line from the last position reached to the item; reached
  within the acceptance radius (param2, or NAV_ACC_RAD) and the altitude acceptance; param1
  holds there that many seconds. A multicopter cuts the corner inside the acceptance radius;
  a fixed-wing turns on its turn radius onto the next leg (a fillet).
* ``loiter`` (NAV_LOITER_UNLIM / _TIME / _TO_ALT): fly to the item, then hold there for good,
  for param1 seconds, or until the item's altitude is reached (_TO_ALT first flies there at
  the present altitude). A multicopter holds position; a fixed-wing circles at the loiter
  radius (param3, param2 for _TO_ALT; NAV_LOITER_RAD when 0), which must be at least its turn
  radius. Nothing after an unlimited loiter is flown.
* ``delay`` (NAV_DELAY): hold where the vehicle is for param1 seconds.
* ``land`` (NAV_LAND): a multicopter flies to above the point at its altitude and descends
  vertically; a fixed-wing glides down at FW_LND_ANG.
* ``rtl`` (NAV_RETURN_TO_LAUNCH): climb to RTL_RETURN_ALT above home (or the rally point
  RTL_TYPE chooses, :mod:`flight.rtl_destination`) when lower, fly straight there, then a
  multicopter descends and lands; a fixed-wing circles there at NAV_LOITER_RAD, descending
  to RTL_DESCEND_ALT.
* ``speed`` (DO_CHANGE_SPEED): the speed of the following legs (param2, m/s).
* ``marker``: items that change nothing the vehicle flies (DO_LAND_START, camera, gimbal and
  payload commands, DO_SET_ACTUATOR, COMPONENT_ARM_DISARM but a forced disarm): passed at
  once.

Commands the simulator cannot fly (VTOL commands, NAV_LOITER_TURNS, which PX4's own checker
refuses, CONDITION_GATE, DO_SET_HOME in a mission, a time-of-day NAV_DELAY) raise
:class:`Unflyable`: they are refused, never skipped.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from flight import mission as fm
from flight import rtl_destination
from planner.scenario import VehicleKind

Vec3 = tuple[float, float, float]
FOREVER = math.inf
ARC_STEP_DEG = 10.0  # sampling of turns and circles
XY = tuple[float, float]
AIRBORNE_M = 0.5  # above the ground by more: a multicopter is flying, not standing
IN_FLIGHT_TURN = math.nan  # the turn onto a first leg flown from a state in flight: not known

# items that change nothing the vehicle flies
MARKERS = frozenset(getattr(mavlink, f"MAV_CMD_{n}") for n in (
    "DO_LAND_START", "DO_SET_SERVO", "DO_SET_ROI_LOCATION", "DO_SET_ROI_WPNEXT_OFFSET",
    "DO_SET_ROI_NONE", "DO_CONTROL_VIDEO", "DO_SET_ROI", "DO_DIGICAM_CONTROL",
    "DO_MOUNT_CONFIGURE", "DO_MOUNT_CONTROL", "DO_SET_CAM_TRIGG_DIST", "DO_GRIPPER",
    "DO_WINCH", "DO_SET_CAM_TRIGG_INTERVAL", "OBLIQUE_SURVEY", "SET_CAMERA_MODE",
    "SET_CAMERA_ZOOM", "SET_CAMERA_FOCUS", "DO_GIMBAL_MANAGER_PITCHYAW",
    "DO_GIMBAL_MANAGER_CONFIGURE", "IMAGE_START_CAPTURE", "IMAGE_STOP_CAPTURE",
    "DO_TRIGGER_CONTROL", "VIDEO_START_CAPTURE", "VIDEO_STOP_CAPTURE",
    # outputs, not flight: the vehicle applies it as it passes (sim.px4.actuators)
    "DO_SET_ACTUATOR"))
ARM_DISARM = mavlink.MAV_CMD_COMPONENT_ARM_DISARM
FORCE = 21196  # COMPONENT_ARM_DISARM param2: force (common.xml's magic number)
NAV_DELAY = mavlink.MAV_CMD_NAV_DELAY
NOT_SIMULATED = {
    mavlink.MAV_CMD_NAV_LOITER_TURNS: "PX4 does not fly NAV_LOITER_TURNS in a mission (its "
                                      "feasibility checker refuses it)",
    mavlink.MAV_CMD_NAV_VTOL_TAKEOFF: "the simulated vehicles are not VTOL aircraft",
    mavlink.MAV_CMD_NAV_VTOL_LAND: "the simulated vehicles are not VTOL aircraft",
    mavlink.MAV_CMD_DO_VTOL_TRANSITION: "the simulated vehicles are not VTOL aircraft",
    mavlink.MAV_CMD_CONDITION_GATE: "gates are not simulated",
    mavlink.MAV_CMD_DO_SET_HOME: "moving home during a mission is not simulated",
    mavlink.MAV_CMD_CONDITION_DELAY: "PX4's checker refuses CONDITION_DELAY in a mission",
}


class Unflyable(ValueError):
    """An item the vehicle cannot fly as given; ``item`` is its seq."""

    def __init__(self, item: int, code: str, message: str) -> None:
        self.item, self.code = item, code
        super().__init__(message)


@dataclass(frozen=True)
class Manoeuvre:
    """What the navigator asks of the vehicle for one item (positions ENU, z above the
    world's origin)."""

    seq: int
    kind: str  # takeoff goto loiter delay land rtl speed marker
    target: Vec3 | None = None
    accept: float = 0.0  # goto: horizontal acceptance radius, m
    hold_s: float = 0.0  # goto / loiter / delay: seconds (FOREVER: an unlimited loiter)
    radius: float = 0.0  # loiter: the circle a fixed-wing flies (a multicopter holds)
    to_alt: bool = False  # loiter: until the item's altitude is reached
    speed: float = 0.0  # speed: m/s
    implied: bool = False  # takeoff: PX4's climb before a mission without one

    @property
    def positional(self) -> bool:
        return self.kind in ("takeoff", "goto", "loiter", "land")


def _number(v: float, default: float = 0.0) -> float:
    v = float(v)
    return v if math.isfinite(v) else default


def manoeuvre(item: fm.MissionItem, position: Callable[[fm.MissionItem], Vec3], vehicle: str,
              params: Mapping[str, float]) -> Manoeuvre:
    """The manoeuvre of ``item``; ``position`` gives an item's ENU position (z above the
    world's origin). Raises :class:`Unflyable` for what the simulator cannot fly."""
    cmd, n = item.command, item.seq
    if cmd in NOT_SIMULATED:
        raise Unflyable(n, "unsupported-command", f"item {n}: command {cmd}: "
                        f"{NOT_SIMULATED[cmd]}")
    if cmd == fm.DO_CHANGE_SPEED:
        return Manoeuvre(n, "speed", speed=_number(item.param2, -1.0))
    if cmd in MARKERS:
        return Manoeuvre(n, "marker")
    if cmd == ARM_DISARM:  # PX4's navigator sends it on: arming armed is nothing, a
        if item.param1 == 0.0 and item.param2 == FORCE:  # disarm in the air PX4 refuses
            raise Unflyable(n, "unsupported-command", f"item {n}: a forced disarm in a "
                            "mission stops the motors in flight")
        return Manoeuvre(n, "marker")
    if cmd == NAV_DELAY:
        d = _number(item.param1, -1.0)
        if d < 0:
            raise Unflyable(n, "unsupported-command", f"item {n}: NAV_DELAY until a time of "
                            "day (param1 -1) is not simulated")
        return Manoeuvre(n, "delay", hold_s=d)
    if cmd == fm.NAV_RETURN_TO_LAUNCH:
        return Manoeuvre(n, "rtl")
    if cmd == fm.NAV_TAKEOFF:
        return Manoeuvre(n, "takeoff", position(item))
    if cmd == fm.NAV_WAYPOINT:
        acc = _number(item.param2)
        acc = acc if acc > 0 else params["NAV_ACC_RAD"]
        return Manoeuvre(n, "goto", position(item), accept=acc,
                         hold_s=max(_number(item.param1), 0.0))
    if cmd == fm.NAV_LAND:
        return Manoeuvre(n, "land", position(item))
    loiters = {fm.NAV_LOITER_UNLIM: (FOREVER, item.param3, False),
               fm.NAV_LOITER_TIME: (max(_number(item.param1), 0.0), item.param3, False),
               fm.NAV_LOITER_TO_ALT: (0.0, item.param2, True)}
    if cmd in loiters:
        hold, r, to_alt = loiters[cmd]
        r = abs(_number(r))
        r = r if r > 0 else params["NAV_LOITER_RAD"]
        return Manoeuvre(n, "loiter", position(item), hold_s=hold,
                         radius=r if vehicle == VehicleKind.FIXED_WING else 0.0, to_alt=to_alt)
    raise Unflyable(n, "unsupported-command", f"item {n}: command {cmd} is not supported in a "
                    "PX4 mission")


# -- the predicted flight ------------------------------------------------------------------------
@dataclass
class Piece:
    """One stretch of the predicted flight: a polyline flown for item ``seq``."""

    seq: int
    kind: str  # climb leg hold orbit descent return
    points: np.ndarray  # (N, 3) ENU, N >= 1
    speed: float  # m/s along it
    turn_deg: float = 0.0  # the sharpest heading change at its ends
    band: bool = True  # the altitude band and d_min apply (not the takeoff climb or touchdown)
    duration_s: float = 0.0
    radius: float = 0.0  # orbit: the circle's radius
    # m beyond the tracking envelope, sideways in the horizontal plane: the swing of a course
    # set in flight, a fixed-wing's turn started anywhere inside its acceptance radius
    slack: float = 0.0
    # m the flown track may leave the leg where it cuts a corner inside a large acceptance
    # radius (that corner's Region is what is checked for clearance)
    cut: float = 0.0


@dataclass
class Region:
    """A patch of the plane the vehicle may sweep (a corner it cuts), to be kept clear."""

    seq: int
    kind: str  # corner
    points: np.ndarray  # (3, 3) triangle, ENU


@dataclass
class Prediction:
    pieces: list[Piece] = field(default_factory=list)
    regions: list[Region] = field(default_factory=list)
    never_flown: list[int] = field(default_factory=list)  # seqs after an unlimited loiter
    ends: str = "air"  # "landed" or "air"

    @property
    def duration_s(self) -> float:
        return float(sum(p.duration_s for p in self.pieces))

    def polyline(self) -> np.ndarray:
        """The nominal flown path: every piece's points in order, (N, 3)."""
        pts = [p.points for p in self.pieces if len(p.points)]
        if not pts:
            return np.zeros((0, 3))
        out = np.concatenate(pts)
        keep = np.ones(len(out), dtype=bool)
        keep[1:] = np.any(np.abs(np.diff(out, axis=0)) > 1e-9, axis=1)
        return out[keep]


@dataclass(frozen=True)
class Airframe:
    """What the prediction needs of the vehicle."""

    kind: str  # multirotor / fixed-wing
    cruise: float  # m/s before any speed item
    v_max: float
    climb: float  # m/s
    sink: float
    turn_radius: Callable[[float], float] = lambda v: 0.0  # fixed-wing: at airspeed v
    alt_accept: float = 0.8


def _dist(a: Vec3, b: Vec3) -> float:
    return math.dist(a, b)


def _leg_time(a: Vec3, b: Vec3, v: float, af: Airframe) -> float:
    h = math.hypot(b[0] - a[0], b[1] - a[1])
    dz = b[2] - a[2]
    vert = abs(dz) / (af.climb if dz > 0 else af.sink) if abs(dz) > 1e-9 else 0.0
    return max(h / max(v, 0.1), vert)


def _heading_change(a: Vec3, b: Vec3, c: Vec3) -> float:
    u = np.subtract(b[:2], a[:2])
    w = np.subtract(c[:2], b[:2])
    lu, lw = float(np.linalg.norm(u)), float(np.linalg.norm(w))
    if lu < 1e-6 or lw < 1e-6:
        return 0.0
    return math.degrees(math.acos(float(np.clip(u @ w / (lu * lw), -1.0, 1.0))))


def circle(center: Vec3, radius: float, z0: float, z1: float, start_deg: float = 0.0,
           turns: float = 1.0) -> np.ndarray:
    """Points of ``turns`` clockwise circles (as seen from above) of ``radius`` around
    ``center``, from bearing ``start_deg``, the altitude going linearly from z0 to z1."""
    n = max(2, int(math.ceil(360.0 * turns / ARC_STEP_DEG)) + 1)
    b = math.radians(start_deg) + np.linspace(0.0, 2 * math.pi * turns, n)
    return np.column_stack([center[0] + radius * np.sin(b), center[1] + radius * np.cos(b),
                            np.linspace(z0, z1, n)])


def circle_entry(p: XY, centre: XY, r: float) -> XY | None:
    """The point where a line from ``p`` joins the clockwise circle of radius ``r`` around
    ``centre`` on its tangent (None when p is on or inside the circle)."""
    dx, dy = p[0] - centre[0], p[1] - centre[1]
    d = math.hypot(dx, dy)
    if d <= r + 1e-6:
        return None
    # clockwise: the radius to the tangent point is the radius toward p turned clockwise
    a = math.atan2(dy, dx) - math.acos(r / d)
    return (centre[0] + r * math.cos(a), centre[1] + r * math.sin(a))


def circle_exit(centre: XY, r: float, q: XY) -> XY | None:
    """The point where a clockwise circle is left on its tangent toward ``q`` (None when q is
    on or inside the circle)."""
    dx, dy = q[0] - centre[0], q[1] - centre[1]
    d = math.hypot(dx, dy)
    if d <= r + 1e-6:
        return None
    a = math.atan2(dy, dx) + math.acos(r / d)
    return (centre[0] + r * math.cos(a), centre[1] + r * math.sin(a))


def fillet(p: np.ndarray, v: np.ndarray, q: np.ndarray, r: float) -> np.ndarray | None:
    """The arc of radius ``r`` tangent to legs p-v and v-q (horizontal plane; the altitude
    of v), from where it leaves p-v to where it joins v-q; None when the turn is under one
    degree or the legs are too short for it."""
    u, w = (v - p)[:2], (q - v)[:2]
    lu, lw = float(np.linalg.norm(u)), float(np.linalg.norm(w))
    if lu < 1e-6 or lw < 1e-6 or r <= 0:
        return None
    u, w = u / lu, w / lw
    theta = math.acos(float(np.clip(u @ w, -1.0, 1.0)))
    if theta < math.radians(1.0) or theta > math.radians(179.0):
        return None
    t = r * math.tan(theta / 2)
    if t > lu or t > lw:
        return None
    side = 1.0 if u[0] * w[1] - u[1] * w[0] > 0 else -1.0  # left turn: centre on the left
    p0 = v[:2] - u * t
    centre = p0 + side * r * np.array([-u[1], u[0]])
    a0 = math.atan2(p0[1] - centre[1], p0[0] - centre[0])
    n = max(2, int(math.ceil(math.degrees(theta) / ARC_STEP_DEG)) + 1)
    ang = a0 + side * np.linspace(0.0, theta, n)
    return np.column_stack([centre[0] + r * np.cos(ang), centre[1] + r * np.sin(ang),
                            np.full(n, float(v[2]))])


class _Predictor:
    def __init__(self, manoeuvres: list[Manoeuvre], af: Airframe, params: Mapping[str, float],
                 start: Vec3, home: Vec3, ground: Callable[[float, float], float],
                 first_turn: float = 0.0, first_swing: float = 0.0,
                 rally: tuple[Vec3, ...] = ()) -> None:
        self.m, self.af, self.p = manoeuvres, af, params
        self.rally = rally
        self.first_turn, self.first_swing = first_turn, first_swing
        self._pending_cut = 0.0  # for the next leg: the depth of the corner cut before it
        self._pending_swing = 0.0  # for the next leg: how far from its start it may begin
        self.pos: Vec3 = start
        self.last: Vec3 = start  # where the current line starts (the last item reached)
        self.home, self.ground = home, ground
        self.speed = min(af.cruise, af.v_max)
        self.out = Prediction()

    def add(self, seq: int, kind: str, pts: list[Vec3] | np.ndarray, band: bool = True,
            turn: float = 0.0, duration: float | None = None, speed: float | None = None,
            radius: float = 0.0) -> None:
        arr = np.asarray(pts, dtype=float).reshape(-1, 3)
        slack = self.first_swing if not self.out.pieces and kind == "leg" else 0.0
        cut = 0.0
        if kind == "leg":
            cut, self._pending_cut = self._pending_cut, 0.0
            slack, self._pending_swing = max(slack, self._pending_swing), 0.0
        v = self.speed if speed is None else speed
        if duration is None:
            duration = sum(_leg_time(tuple(a), tuple(b), v, self.af)
                           for a, b in zip(arr[:-1], arr[1:], strict=True))
        self.out.pieces.append(Piece(seq, kind, arr, v, turn, band, float(duration), radius,
                                     slack, cut))
        self.pos = tuple(float(c) for c in arr[-1])

    def next_goto(self, i: int) -> Manoeuvre | None:
        """The next waypoint after manoeuvre i, if the vehicle flies on to it without
        stopping (only speed and marker items between)."""
        for m in self.m[i + 1:]:
            if m.kind in ("speed", "marker"):
                continue
            return m if m.kind == "goto" else None
        return None

    def run(self) -> Prediction:
        for i, m in enumerate(self.m):
            getattr(self, f"_{m.kind}")(i, m)
            if self.out.ends == "landed" or (m.kind == "loiter" and m.hold_s == FOREVER):
                self.out.never_flown = [x.seq for x in self.m[i + 1:]
                                        if x.kind not in ("speed", "marker")]
                break
        if self.af.kind == VehicleKind.FIXED_WING:
            self._fillets()
        return self.out

    def _fillets(self) -> None:
        """A fixed-wing turns from leg to leg on its turn radius at the leg's speed: each
        vertex between two legs that leave room becomes the arc tangent to both."""
        ps = self.out.pieces
        for a, b in zip(ps[:-1], ps[1:], strict=True):
            if a.kind != "leg" or b.kind != "leg" or len(a.points) < 2 or len(b.points) < 2:
                continue
            p, v, q = a.points[-2], a.points[-1], b.points[1]
            if np.linalg.norm(b.points[0] - v) > 1e-6:
                continue
            arc = fillet(p, v, q, self.af.turn_radius(b.speed))
            if arc is not None:
                a.points = np.vstack([a.points[:-1], arc])
                b.points = np.vstack([arc[-1:], b.points[1:]])

    # -- manoeuvres ---------------------------------------------------------------------
    def _speed(self, i: int, m: Manoeuvre) -> None:
        if m.speed > 0:
            self.speed = min(m.speed, self.af.v_max)

    def _marker(self, i: int, m: Manoeuvre) -> None:
        pass

    def _takeoff(self, i: int, m: Manoeuvre) -> None:
        x, y, z = self.pos
        tz = m.target[2]
        if self.af.kind == VehicleKind.MULTIROTOR and z > self.ground(x, y) + AIRBORNE_M:
            # PX4 flies a takeoff item reached in the air (a jump back, an upload in flight
            # from item 0) as a waypoint to its position
            self._goto(i, replace(m, kind="goto", accept=self.p["NAV_ACC_RAD"]))
            return
        if self.af.kind == VehicleKind.MULTIROTOR and z < tz - self.af.alt_accept:
            self.add(m.seq, "climb", [self.pos, (x, y, tz)], band=False, speed=0.0)
        fixed_wing = self.af.kind == VehicleKind.FIXED_WING
        self.last = self.pos = (x, y, max(z, tz)) if fixed_wing else (x, y, tz)

    def _goto(self, i: int, m: Manoeuvre) -> None:
        w = m.target
        nxt = None if m.hold_s > 0 else self.next_goto(i)
        self._goal = w
        turn_in = self._turn_in()
        # into a stop (a hold, a landing, a loiter): the table's corners do not say (the worst)
        turn_out = _heading_change(self.last, w, nxt.target) if nxt is not None else math.nan
        self.add(m.seq, "leg", [self.last, w], turn=_sharper(turn_in, turn_out))
        if m.hold_s > 0 and self.af.kind == VehicleKind.FIXED_WING:
            # PX4 circles the waypoint for its hold time, at NAV_LOITER_RAD (at least the
            # turn radius), and leaves the circle wherever the time runs out
            r = max(self.p["NAV_LOITER_RAD"], self.af.turn_radius(self.speed))
            self.last = w
            self._fw_loiter(i, Manoeuvre(m.seq, "loiter", w, hold_s=m.hold_s, radius=r),
                            exit_on_tangent=False)
            self._pending_swing = 2.0 * r
            return
        if m.hold_s > 0:
            self.add(m.seq, "hold", [w], duration=m.hold_s, speed=0.0)
        elif nxt is not None and self.af.kind == VehicleKind.MULTIROTOR and \
                m.accept > self.p["NAV_ACC_RAD"] + 1e-9:
            self._corner(m, nxt)  # the default radius's cut is in the tracking envelope
        elif nxt is not None and m.accept > self.p["NAV_ACC_RAD"] + 1e-9:
            # a fixed-wing may start its turn as soon as it is within the radius: the flown
            # track may leave the fillet by up to the radius beyond the default
            self.out.pieces[-1].slack += m.accept - self.p["NAV_ACC_RAD"]
            self._pending_swing = max(self._pending_swing, m.accept - self.p["NAV_ACC_RAD"])
        self.last = w

    def _turn_in(self) -> float:
        """The heading change where the previous leg ends and the next one starts."""
        prev = self.out.pieces[-1] if self.out.pieces else None
        if prev is None:
            return self.first_turn
        if prev.kind != "leg" or len(prev.points) < 2:
            # from a hold, a climb or a circle: the table's corners do not say (the worst)
            return math.nan
        return _heading_change(tuple(prev.points[-2]), self.last, self._goal)

    def _corner(self, m: Manoeuvre, nxt: Manoeuvre) -> None:
        """The triangle a multicopter may cut: from where it switches (inside the acceptance
        radius, at the altitude acceptance) to as far along the next leg."""
        w, p, q = np.asarray(m.target), np.asarray(self.last), np.asarray(nxt.target)
        d_in = w - p
        lh = float(np.hypot(d_in[0], d_in[1]))
        if lh < 1e-6:
            return
        dz = abs(float(d_in[2]))
        u = min(1.0, m.accept / lh, self.af.alt_accept / dz if dz > 1e-9 else math.inf)
        e = w - u * d_in
        d_out = q - w
        lo = float(np.linalg.norm(d_out))
        if lo < 1e-6:
            return
        x = w + d_out * min(1.0, float(np.linalg.norm(w - e)) / lo)
        self.out.regions.append(Region(m.seq, "corner", np.stack([e, w, x])))
        # the flown track leaves the legs by up to the cut's depth near this corner
        depth = _point_line_distance(w, e, x)
        leg = self.out.pieces[-1]
        leg.cut = max(leg.cut, depth)
        self._pending_cut = depth

    def _loiter(self, i: int, m: Manoeuvre) -> None:
        if self.af.kind == VehicleKind.FIXED_WING:
            self._fw_loiter(i, m)
            return
        c = m.target
        x, y, z = self.pos
        if m.to_alt:  # there at the present altitude first
            self.add(m.seq, "leg", [self.last, (c[0], c[1], z)])
        else:
            self.add(m.seq, "leg", [self.last, c])
        z0 = self.pos[2]
        t = m.hold_s if m.hold_s != FOREVER else 0.0
        if m.to_alt and abs(c[2] - z0) > 1e-6:
            self.add(m.seq, "climb" if c[2] > z0 else "descent", [self.pos, c])
        self.add(m.seq, "hold", [c], duration=t, speed=0.0)
        self.last = c

    def _fw_loiter(self, i: int, m: Manoeuvre, exit_on_tangent: bool = True) -> None:
        """Onto the circle on its tangent (from on or inside it: straight on along the
        course, then round; turning onto a circle of the turn radius from a course across it
        swings out by up to sqrt(2) radii, 2 with wind), round it, and off it on the tangent
        toward what follows."""
        c, r, p = m.target, m.radius, self.last
        z0 = self.pos[2]
        zl = z0 if m.to_alt else c[2]
        entry = circle_entry(p[:2], c[:2], r)
        swing = 0.0
        if entry is None:
            u = self._course()
            f = np.subtract(p[:2], c[:2])
            b = float(f @ u)
            t = -b + math.sqrt(max(b * b - float(f @ f) + r * r, 0.0))
            entry = (p[0] + t * u[0], p[1] + t * u[1])
            swing = 2.0 * r
        self.add(m.seq, "leg", [p, (entry[0], entry[1], zl)])
        self.out.pieces[-1].slack = swing  # checked for clearance too
        start = math.degrees(math.atan2(entry[0] - c[0], entry[1] - c[1]))
        end = self._orbit(m, z0, start)
        self.last = self.pos
        q = self._next_target(i)
        if q is None or m.hold_s == FOREVER or not exit_on_tangent:
            return
        e = circle_exit(c[:2], r, q[:2])
        if e is None:
            return
        to = math.degrees(math.atan2(e[0] - c[0], e[1] - c[1]))
        sweep = (to - end) % 360.0
        if sweep > 1e-6:
            self.add(m.seq, "orbit", circle(c, r, c[2], c[2], start_deg=end, turns=sweep / 360),
                     radius=r)
        self.last = self.pos

    def _course(self) -> np.ndarray:
        """The horizontal unit direction of the last leg flown (north when there is none)."""
        for pc in reversed(self.out.pieces):
            if len(pc.points) >= 2:
                d = np.subtract(pc.points[-1][:2], pc.points[-2][:2])
                n = float(np.hypot(*d))
                if n > 1e-6:
                    return d / n
        return np.array([0.0, 1.0])

    def _next_target(self, i: int) -> Vec3 | None:
        for m in self.m[i + 1:]:
            if m.kind in ("speed", "marker", "delay"):
                continue
            if m.kind == "rtl":
                return self._rtl_goal()
            return m.target if m.positional else None
        return None

    def _orbit(self, m: Manoeuvre, z0: float, start_deg: float = 0.0) -> float:
        """The circles flown round a loiter from bearing ``start_deg``; the bearing it ends
        at."""
        c, r, v = m.target, m.radius, self.speed
        lap = 2 * math.pi * r / max(v, 0.1)
        if m.to_alt:
            rate = self.af.climb if m.target[2] > z0 else self.af.sink
            t = abs(m.target[2] - z0) / rate
            turns = max(1.0, t / lap)
            pts = circle(c, r, z0, c[2], start_deg=start_deg, turns=turns)
        else:
            t = m.hold_s if m.hold_s != FOREVER else lap
            turns = max(1.0, t / lap)
            pts = circle(c, r, c[2], c[2], start_deg=start_deg, turns=turns)
        self.add(m.seq, "orbit", pts, duration=t, radius=r)
        return (start_deg + 360.0 * turns) % 360.0

    def _delay(self, i: int, m: Manoeuvre) -> None:
        self.add(m.seq, "hold", [self.pos], duration=m.hold_s, speed=0.0)

    def _land(self, i: int, m: Manoeuvre) -> None:
        x, y, _ = m.target
        z = self.pos[2]
        self.add(m.seq, "leg", [self.last, (x, y, z)])
        g = self.ground(x, y)
        self.add(m.seq, "descent", [(x, y, z), (x, y, g)], band=False, speed=0.0)
        self.out.ends = "landed"
        self.last = self.pos

    def _rtl_goal(self) -> Vec3:
        """Home or a rally point: where a return from here goes (RTL_TYPE)."""
        return rtl_destination.destination(self.pos, self.home, self.rally,
                                           int(self.p.get("RTL_TYPE", 0)))

    def _rtl(self, i: int, m: Manoeuvre) -> None:
        hx, hy, hz = self._rtl_goal()
        x, y, z = self.pos
        zr = max(z, hz + self.p["RTL_RETURN_ALT"])
        if self.af.kind == VehicleKind.MULTIROTOR:
            if zr > z + 1e-6:
                self.add(m.seq, "climb", [self.pos, (x, y, zr)], speed=0.0)
            self.add(m.seq, "return", [(x, y, zr), (hx, hy, zr)], turn=math.nan)  # from a stop
            self.add(m.seq, "descent", [(hx, hy, zr), (hx, hy, self.ground(hx, hy))],
                     band=False, speed=0.0)
            self.out.ends = "landed"
        else:
            self.add(m.seq, "return", [self.pos, (hx, hy, zr)], turn=math.nan)
            r = max(self.p["NAV_LOITER_RAD"], self.af.turn_radius(self.speed))
            zd = min(zr, hz + self.p["RTL_DESCEND_ALT"])
            self.add(m.seq, "orbit", circle((hx, hy, zr), r, zr, zd, turns=1.0), radius=r)
        self.last = self.pos


def _sharper(a: float, b: float) -> float:
    """The sharper of two heading changes; NaN (not known) wins."""
    return math.nan if math.isnan(a) or math.isnan(b) else max(a, b)


def _point_line_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    ab = b - a
    n = float(ab @ ab)
    t = 0.0 if n <= 0 else min(1.0, max(0.0, float((p - a) @ ab) / n))
    return float(np.linalg.norm(a + t * ab - p))


def predict(manoeuvres: list[Manoeuvre], airframe: Airframe, params: Mapping[str, float],
            start: Vec3, home: Vec3, ground: Callable[[float, float], float] | None = None,
            first_turn: float = 0.0, first_swing: float = 0.0,
            rally: tuple[Vec3, ...] = ()) -> Prediction:
    """The nominal flight of ``manoeuvres`` (in flight order) from ``start`` (ENU; standing
    on the ground, or in the air for a fixed-wing); RTL returns to ``home``; ``ground(x, y)``
    is the height a vehicle stands at (0 by default). ``first_turn`` (deg): the heading
    change onto the first leg (NaN, IN_FLIGHT_TURN: from a state in flight whose course is
    not known; the tracking envelope then takes the worst turn); ``first_swing`` (m): what
    a first leg flown from there may swing out beyond the envelope (its ``slack``);
    ``rally``: the rally points (ENU) a return may go to instead of home
    (:mod:`flight.rtl_destination`)."""
    return _Predictor(manoeuvres, airframe, params, start, home,
                      ground or (lambda x, y: 0.0), first_turn, first_swing, rally).run()
