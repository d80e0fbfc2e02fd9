"""Mission sequencing as PX4's navigator does it, over :class:`flight.mission.Mission` items.

:class:`MissionGuidance` turns the current item into a :class:`sim.vehicle.Setpoint` and moves
on when the vehicle has reached it:

* NAV_TAKEOFF: climb where the vehicle stands; reached within the altitude acceptance.
* NAV_WAYPOINT: fly the line from the previous position item; reached within the acceptance
  radius (param2, or the vehicle's default, as PX4's NAV_ACC_RAD) and the altitude acceptance
  (NAV_MC_ALT_RAD / NAV_FW_ALT_RAD); param1 is a hold time in seconds. A fixed-wing switches
  early enough to turn onto the next leg on its turn radius (R tan(turn / 2)), and a waypoint
  it overflies counts when it passes it at the right altitude.
* NAV_LOITER_UNLIM: go there and hold for good.
* DO_CHANGE_SPEED: the new speed (param2, m/s; capped at v_max) for the following legs (a
  fixed-wing takes it as its airspeed, within what the airframe flies).
* NAV_LAND: multirotor: go above the point, descend, touch down; fixed-wing: glide slope from
  the previous waypoint to the touchdown point (after a loiter-down when that leg is too short
  to glide). Reached when landed.
* NAV_RETURN_TO_LAUNCH: back to home at the present altitude, then land (multirotor) or
  loiter over home (fixed-wing).
* After the last item: hold (multirotor) or loiter (fixed-wing) at the last position.

Altitudes: relative-altitude frames are metres above home, global frames AMSL; terrain frames
are taken as relative (the simulated ground is home's altitude plus the scenario's hills).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from flight import mission as fm
from flight import px4_params
from planner.scenario import VehicleKind
from sim.landing import landing_track
from sim.vehicle import (
    GOTO,
    IDLE,
    LAND,
    LOITER,
    TAKEOFF,
    GeoFrame,
    Limits,
    Setpoint,
    State,
    Vec3,
)

# NAV_ACC_RAD and NAV_MC_ALT_RAD / NAV_FW_ALT_RAD: the ones the mission writer and the
# feasibility check use (flight.px4_params)
ACCEPT = {v: px4_params.acceptance_radius(v) for v in VehicleKind}
ALT_ACCEPT = {v: px4_params.altitude_acceptance(v) for v in VehicleKind}


@dataclass(frozen=True)
class Step:
    """One mission item, resolved: its command and (for position items) ENU position."""

    seq: int
    command: int
    position: Vec3 | None
    accept: float  # metres, horizontal
    hold: float  # seconds
    speed: float  # DO_CHANGE_SPEED: m/s (<= 0: unchanged)


def item_position(item: fm.MissionItem, geo: GeoFrame, home_alt: float | None = None) -> Vec3:
    """The ENU position of a position item. Relative frames count from home (``home_alt``
    AMSL, default the world origin's), AMSL frames from sea level; terrain frames count from
    home too (the simulated ground is home's, apart from hills)."""
    o = geo.origin.alt
    h = o if home_alt is None else home_alt
    x, y, _ = geo.enu(item.lat, item.lon, o)
    if item.frame in fm.AMSL_FRAMES:
        z = float(item.z) - o
    else:
        z = float(item.z) + h - o
    return (x, y, z)


def resolve(items: tuple[fm.MissionItem, ...] | list[fm.MissionItem], geo: GeoFrame,
            kind: str, home_alt: float | None = None) -> list[Step]:
    """Mission items -> :class:`Step` rows in sequence order."""
    out = []
    for it in sorted(items, key=lambda i: i.seq):
        pos = item_position(it, geo, home_alt) if it.is_position and it.command != \
            fm.NAV_RETURN_TO_LAUNCH else None
        acc = it.param2 if it.command == fm.NAV_WAYPOINT and _pos(it.param2) else ACCEPT[kind]
        hold = it.param1 if it.command == fm.NAV_WAYPOINT and _pos(it.param1) else 0.0
        speed = it.param2 if it.command == fm.DO_CHANGE_SPEED and _pos(it.param2) else 0.0
        out.append(Step(it.seq, it.command, pos, float(acc), float(hold), float(speed)))
    return out


def _pos(v: float) -> bool:
    return isinstance(v, int | float) and math.isfinite(v) and v > 0


def planned_track(steps: list[Step], home: Vec3, start: Vec3, kind: str,
                  ground: Callable[[float, float], float] | None = None) -> list[Vec3]:
    """The polyline the mission asks for: from the start through every position item, with
    the vertical climb of a takeoff and the final descent of a landing to ``ground(x, y)``
    (the height of the vehicle standing there; 0 by default)."""
    gz = ground or (lambda x, y: 0.0)
    pts: list[Vec3] = [start]
    for st in steps:
        last = pts[-1]
        if st.command == fm.NAV_TAKEOFF and st.position is not None:
            if kind == VehicleKind.MULTIROTOR:
                pts.append((last[0], last[1], st.position[2]))
            else:
                pts.append((last[0], last[1], max(last[2], st.position[2])))
        elif st.command in (fm.NAV_WAYPOINT, fm.NAV_LOITER_UNLIM) and st.position is not None:
            pts.append(st.position)
        elif st.command == fm.NAV_LAND and st.position is not None:
            x, y = st.position[0], st.position[1]
            if kind == VehicleKind.MULTIROTOR:
                pts.append((x, y, last[2]))
                pts.append((x, y, gz(x, y)))
            else:
                prev = pts[-2] if len(pts) > 1 else last
                course = math.atan2(last[0] - prev[0], last[1] - prev[1])
                pts.extend(landing_track(last, (x, y, gz(x, y)), course))
        elif st.command == fm.NAV_RETURN_TO_LAUNCH:
            pts.append((home[0], home[1], last[2]))
            if kind == VehicleKind.MULTIROTOR:
                pts.append((home[0], home[1], gz(home[0], home[1])))
    return pts


def mission_proper(steps: list[Step], kind: str) -> list[bool]:
    """Whether the vehicle flies the mission proper (where the clearance and altitude limits
    apply) while it heads for each step, and, one more entry, after the last: not in the
    takeoff climb nor the landing descent, nor after a mission that ends on the ground. A
    multirotor's return to launch also leaves it once it descends above home, which only the
    flight (``rtl_phase`` 2) or the positions flown (in a replay) show."""
    last = steps[-1].command if steps else None
    lands = last == fm.NAV_LAND or (last == fm.NAV_RETURN_TO_LAUNCH
                                    and kind == VehicleKind.MULTIROTOR)
    return [st.command not in (fm.NAV_TAKEOFF, fm.NAV_LAND) for st in steps] + [not lands]


class MissionGuidance:
    """Sequences a mission for one vehicle; call :meth:`update` with the vehicle's state.

    ``reached`` lists (seq, t) in the order items were reached; ``current`` is the seq of the
    item being flown (``None`` when finished); ``finished`` is True after the last item.
    """

    def __init__(self, items: tuple[fm.MissionItem, ...] | list[fm.MissionItem],
                 geo: GeoFrame, kind: str, limits: Limits, *, home: Vec3 = (0.0, 0.0, 0.0),
                 home_alt: float | None = None, turn_radius: float = 0.0,
                 start_index: int = 0) -> None:
        self.kind = kind
        self.limits = limits
        self.home = home
        self.steps = resolve(items, geo, kind, home_alt)
        self.turn_radius = turn_radius
        self.alt_accept = ALT_ACCEPT[kind]
        self.speed = min(limits.cruise, limits.v_max)
        self.index = start_index
        self.reached: list[tuple[int, float]] = []
        self.finished = not self.steps
        self._sp: Setpoint | None = None
        self._last: Vec3 | None = None  # position of the last position item reached
        self._hold_until: float | None = None
        self._rtl_phase = 0
        self._latch: Vec3 | None = None
        self._leg: tuple[Vec3 | None, float] | None = None
        self._rtl_from: Vec3 = home
        self._final: Setpoint | None = None

    @property
    def current(self) -> int | None:
        return None if self.finished else self.steps[self.index].seq

    @property
    def rtl_phase(self) -> int:
        """Return to launch: 0 not started, 1 flying home, 2 descending (multirotor)."""
        return self._rtl_phase

    @property
    def items_total(self) -> int:
        return len(self.steps)

    def update(self, s: State) -> Setpoint:
        """The setpoint for the vehicle now; advances past every item reached."""
        if self._last is None:
            self._last = s.enu
        for _ in range(len(self.steps) + 1):
            if self.finished:
                return self._end(s)
            st = self.steps[self.index]
            sp = self._setpoint(st, s)
            if sp is None:  # reached: next item
                continue
            if sp != self._sp:
                self._sp = sp
            return self._sp
        return self._end(s)

    def set_current(self, seq: int, s: State) -> None:
        """Fly item ``seq`` next (MISSION_SET_CURRENT), from where the vehicle is now."""
        idx = next((i for i, st in enumerate(self.steps) if st.seq == seq), None)
        if idx is None:
            raise ValueError(f"no mission item {seq}")
        self.index = idx
        self.finished = False
        self._last = s.enu
        self._hold_until = self._latch = self._leg = self._final = None
        self._rtl_phase = 0

    # -- items --------------------------------------------------------------------------
    def _advance(self, st: Step, s: State, last: Vec3 | None = None) -> None:
        self.reached.append((st.seq, s.t))
        if last is not None or st.position is not None:
            self._last = last if last is not None else st.position
        self.index += 1
        self._hold_until = None
        self._latch = None
        self._leg = None
        self._rtl_phase = 0
        if self.index >= len(self.steps):
            self.finished = True

    def _setpoint(self, st: Step, s: State) -> Setpoint | None:
        cmd = st.command
        if cmd == fm.DO_CHANGE_SPEED:
            if st.speed > 0:
                self.speed = min(st.speed, self.limits.v_max)
            self._advance(st, s)
            return None
        if cmd == fm.NAV_TAKEOFF:
            # climb where the vehicle stands (PX4); the next leg starts above that spot
            z = st.position[2] if st.position is not None else 10.0
            if self._latch is None:
                self._latch = (s.x, s.y, z)
            if s.z >= z - self.alt_accept:
                self._advance(st, s, self._latch)
                return None
            return Setpoint(TAKEOFF, self._latch)
        if cmd in (fm.NAV_WAYPOINT, fm.NAV_LOITER_UNLIM):
            return self._waypoint(st, s)
        if cmd == fm.NAV_LAND:
            if self._landed(s):
                self._advance(st, s)
                return None
            tgt = st.position if st.position is not None else (s.x, s.y, 0.0)
            return Setpoint(LAND, (tgt[0], tgt[1], 0.0), self._last, speed=self.speed)
        if cmd == fm.NAV_RETURN_TO_LAUNCH:
            return self._rtl(st, s)
        self._advance(st, s)  # unsupported commands are skipped, as PX4 skips unknown DO items
        return None

    def _waypoint(self, st: Step, s: State) -> Setpoint | None:
        tgt = st.position
        prev = self._last
        if self._leg is None:  # what stays fixed while flying to this waypoint
            nxt = self._next_position()
            accept = st.accept
            if self.kind == VehicleKind.FIXED_WING and nxt is not None and \
                    st.command == fm.NAV_WAYPOINT:
                accept = max(accept, self._switch_distance(prev, tgt, nxt))
            self._leg = (nxt, accept)
        nxt, accept = self._leg
        if self._hold_until is not None:  # holding at the waypoint (param1 seconds)
            if s.t >= self._hold_until:
                self._advance(st, s)
                return None
            return Setpoint(LOITER, tgt, speed=self.speed)
        dh = math.hypot(tgt[0] - s.x, tgt[1] - s.y)
        alt_ok = abs(tgt[2] - s.z) <= self.alt_accept
        passed = False
        if self.kind == VehicleKind.FIXED_WING:  # PX4 FW: a waypoint overflown counts as reached
            dx, dy = tgt[0] - prev[0], tgt[1] - prev[1]
            L = math.hypot(dx, dy)
            if L > 1e-6:
                passed = ((s.x - prev[0]) * dx + (s.y - prev[1]) * dy) / L >= L and \
                    dh < 3.0 * max(accept, self.turn_radius)
        if (dh <= accept or passed) and alt_ok:
            if st.command == fm.NAV_LOITER_UNLIM:
                self._advance(st, s)
                return None
            if st.hold > 0:
                self._hold_until = s.t + st.hold
                return Setpoint(LOITER, tgt, speed=self.speed)
            self._advance(st, s)
            return None
        if passed or (self.kind == VehicleKind.FIXED_WING and dh <= accept):
            # there but not at its altitude: circle it until the altitude is reached
            return Setpoint(LOITER, tgt, speed=self.speed)
        if st.command == fm.NAV_LOITER_UNLIM:
            nxt = None
        return Setpoint(GOTO, tgt, prev, nxt, speed=self.speed, accept=accept)

    def _switch_distance(self, prev: Vec3, tgt: Vec3, nxt: Vec3) -> float:
        a = math.atan2(tgt[0] - prev[0], tgt[1] - prev[1])
        b = math.atan2(nxt[0] - tgt[0], nxt[1] - tgt[1])
        turn = abs((b - a + math.pi) % (2 * math.pi) - math.pi)
        return self.turn_radius * math.tan(min(turn, math.radians(150)) / 2.0)

    def _next_position(self) -> Vec3 | None:
        """The position of the following waypoint (to fly the corner), if the next position
        item is one."""
        for st in self.steps[self.index + 1:]:
            if st.command == fm.DO_CHANGE_SPEED:
                continue
            return st.position if st.command in (fm.NAV_WAYPOINT, fm.NAV_LOITER_UNLIM) else None
        return None

    def _rtl(self, st: Step, s: State) -> Setpoint | None:
        hx, hy, _ = self.home
        z = max(s.z, self._last[2] if self._last is not None else s.z)
        if self.kind == VehicleKind.FIXED_WING:
            if math.hypot(hx - s.x, hy - s.y) <= max(st.accept, self.turn_radius):
                self._advance(st, s)
                return None
            if self._rtl_phase == 0:
                self._rtl_from = (s.x, s.y, z)
                self._rtl_phase = 1
            return Setpoint(GOTO, (hx, hy, self._rtl_from[2]), self._rtl_from, speed=self.speed)
        if self._landed(s) and self._rtl_phase == 2:
            self._advance(st, s)
            return None
        if self._rtl_phase == 0:
            self._rtl_from = (s.x, s.y, z)
            self._rtl_phase = 1
        if self._rtl_phase == 1:
            if math.hypot(hx - s.x, hy - s.y) <= ACCEPT[VehicleKind.MULTIROTOR]:
                self._rtl_phase = 2
            else:
                return Setpoint(GOTO, (hx, hy, self._rtl_from[2]), self._rtl_from,
                                speed=self.speed)
        return Setpoint(LAND, (hx, hy, 0.0), (hx, hy, self._rtl_from[2]), speed=self.speed)

    @staticmethod
    def _landed(s: State) -> bool:
        return s.on_ground and not s.armed

    def _end(self, s: State) -> Setpoint:
        """After the last item: stay landed, or hold / loiter where the mission ended."""
        if self._final is None:
            if self._landed(s):
                self._final = Setpoint(IDLE, s.enu)
            else:
                at = self._last if self._last is not None else s.enu
                self._final = Setpoint(LOITER, at, speed=self.speed)
        self._sp = self._final
        return self._final
