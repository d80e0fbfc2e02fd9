"""Mission sequencing as PX4's navigator does it: which item is flown (PX4's DO_JUMP
semantics, :class:`flight.sequence.Sequencer`) and the setpoint that flies it (each item's
:class:`flight.flown.Manoeuvre`, whose module docstring is the behaviour this follows).

:class:`MissionGuidance` turns the item being flown into a :class:`sim.vehicle.Setpoint`
and moves on when the vehicle has reached it; ``reached`` gets every visit (an item in a
DO_JUMP loop is reached once per pass), ``current`` is the seq being flown.

* takeoff: climb where the vehicle stands (a fixed-wing starts in the air at the altitude).
* goto: the leg from the last point reached; reached within the acceptance radius and the
  altitude acceptance, then held param1 seconds. A multirotor cuts the corner onto a
  following waypoint; a fixed-wing turns onto the next leg on the fillet arc of its turn
  radius at that leg's speed, and the waypoint counts reached where the arc joins the leg.
* loiter: a multirotor flies there and holds; a fixed-wing joins the clockwise circle on its
  tangent. NAV_LOITER_UNLIM counts reached on arrival and holds for good (the mission is
  over); NAV_LOITER_TIME holds param1 s; NAV_LOITER_TO_ALT gets there at the present altitude,
  then climbs or descends (the fixed-wing on the circle, as the predicted spiral) to the
  item's. A fixed-wing leaves a circle on the tangent toward the next leg.
* delay: hold where the last item was reached for param1 s (a fixed-wing circles it).
* land: a multirotor flies above the point at its altitude and descends; a fixed-wing glides
  (:mod:`sim.landing`). The mission is over when it has landed.
* rtl: climb to RTL_RETURN_ALT above home when lower, straight home; a multirotor lands, a
  fixed-wing joins the circle over home and descends on it to RTL_DESCEND_ALT, and holds.
* speed: the speed of the following legs, capped at v_max; marker: passed at once.

An item the simulator cannot fly, a DO_JUMP PX4 cannot follow or a fixed-wing speed outside
its airspeeds is a one-line UserError when the guidance is made, never skipped. Positions are
the check's (:func:`sim.nominal.item_position`) when a world is given, else ``item_position``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import replace

from flight import flown, px4_params
from flight import mission as fm
from flight.sequence import SequenceError, Sequencer
from planner.errors import UserError
from planner.scenario import VehicleKind
from sim import nominal
from sim import path as geo
from sim.fixed_wing import loiter_radius, turn_radius_at
from sim.vehicle import GOTO, IDLE, LAND, LOITER, TAKEOFF, GeoFrame, Limits, Setpoint, State, Vec3

# NAV_ACC_RAD and NAV_MC_ALT_RAD / NAV_FW_ALT_RAD: the ones the mission writer and the
# feasibility check use (flight.px4_params)
ACCEPT = {v: px4_params.acceptance_radius(v) for v in VehicleKind}
ALT_ACCEPT = {v: px4_params.altitude_acceptance(v) for v in VehicleKind}
PASSES = 64  # items passed in one control cycle at most (markers, speeds): the rest next cycle


def item_position(item: fm.MissionItem, geo_frame: GeoFrame,
                  home_alt: float | None = None) -> Vec3:
    """The ENU position of a position item. Relative frames count from home (``home_alt``
    AMSL, default the world origin's), AMSL frames from sea level; terrain frames count from
    home too (the simulated ground is home's, apart from hills)."""
    o = geo_frame.origin.alt
    h = o if home_alt is None else home_alt
    x, y, _ = geo_frame.enu(item.lat, item.lon, o)
    if item.frame in fm.AMSL_FRAMES:
        z = float(item.z) - o
    else:
        z = float(item.z) + h - o
    return (x, y, z)


class MissionGuidance:
    """Sequences a mission for one vehicle; call :meth:`update` with the vehicle's state.

    ``reached`` lists (seq, t) of every visit in the order reached; ``current`` is the seq of
    the item being flown (None when finished); ``finished`` is True once the mission is over
    (past the last item, landed, or arrived at an unlimited loiter). ``home`` (ENU) is where
    a return to launch goes; ``start`` where the first leg starts (default: where the vehicle
    is at the first update); ``sequencer`` a navigator state to go on from (its jump
    counters); ``position`` the items' ENU positions.
    """

    def __init__(self, items: tuple[fm.MissionItem, ...] | list[fm.MissionItem],
                 geo_frame: GeoFrame, kind: str, limits: Limits, *,
                 home: Vec3 = (0.0, 0.0, 0.0), home_alt: float | None = None,
                 params: Mapping[str, float] | None = None, start_index: int = 0,
                 sequencer: Sequencer | None = None, start: Vec3 | None = None,
                 position: Callable[[fm.MissionItem], Vec3] | None = None,
                 climb_to: float | None = None) -> None:
        self.kind, self.limits, self.home = kind, limits, home
        self.params = params if params is not None else px4_params.defaults(kind)
        self.items = tuple(sorted(items, key=lambda i: i.seq))
        pos = position or (lambda it: item_position(it, geo_frame, home_alt))
        self.plan = nominal.manoeuvres(self.items, pos, kind, self.params, limits.v_max)
        nominal.check_airspeeds(self.plan, kind, limits.v_max)
        try:
            self.sequencer = sequencer if sequencer is not None else Sequencer(self.items)
        except SequenceError as e:
            raise UserError(str(e)) from None
        order = nominal.order(self.items, start_index, self.sequencer)  # validates the loops
        self.seqs_flown = {m.seq for m in nominal.flown_part([self.plan[it.seq]
                                                              for it in order])}
        self.alt_accept = px4_params.altitude_acceptance(kind, self.params)
        self.accept = self.params["NAV_ACC_RAD"]
        self.speed = min(nominal.airframe(kind, limits.v_max, self.params).cruise, limits.v_max)
        self.reached: list[tuple[int, float]] = []
        self._last: Vec3 | None = start  # where the present leg starts
        self._sp: Setpoint | None = None
        self._final: Setpoint | None = None
        self._ph: dict = {}  # the present item's state
        self._climb_to = climb_to  # PX4's takeoff before a mission without one (ENU z)
        self.cur = self._resolve(start_index)
        self.finished = self.cur is None

    # -- what the flight shows ------------------------------------------------------------
    @property
    def current(self) -> int | None:
        return None if self.finished else self.cur

    @property
    def items_total(self) -> int:
        """The items the mission flies (DO_JUMPs are followed, not flown; nothing after the
        item that ends it)."""
        return len(self.seqs_flown)

    @property
    def items_reached(self) -> int:
        return len({s for s, _ in self.reached})

    @property
    def rtl_phase(self) -> int:
        """Return to launch: 0 not in one, 1 climbing or flying home, 2 descending
        (multirotor: landing)."""
        if self.finished or self.plan[self.cur].kind != "rtl":
            return 0
        return 2 if self._ph.get("phase") == "land" else 1

    @property
    def band(self) -> bool:
        """Flying the mission proper, where the altitude band and d_min apply: not the
        takeoff climb, a landing's descent (a fixed-wing's whole approach) or a multirotor
        return's landing; after the end, yes (the flight checks that it is in the air)."""
        if self.finished:
            return True
        m = self.plan[self.cur]
        if m.kind == "takeoff" or self._climb_to is not None:
            return self.kind == VehicleKind.FIXED_WING
        if m.kind == "land":
            return self.kind == VehicleKind.MULTIROTOR and self._ph.get("phase") != "down"
        return self.rtl_phase != 2

    @property
    def tracked(self) -> bool:
        """The track error is measured: the mission proper, not the hold after its end."""
        return self.band and not self.finished

    # -- the cycle ------------------------------------------------------------------------
    def update(self, s: State) -> Setpoint:
        """The setpoint for the vehicle now; advances past every item reached."""
        if self._last is None:
            self._last = s.enu
        if self._climb_to is not None:
            sp = self._implied_climb(s)
            if sp is not None:
                return self._keep(sp)
        for _ in range(PASSES):
            if self.finished:
                return self._keep(self._end(s))
            m = self.plan[self.cur]
            sp = getattr(self, f"_{m.kind}")(m, s)
            if sp is not None:
                return self._keep(sp)
        return self._keep(self._sp or Setpoint(LOITER, s.enu, speed=self.speed))

    def set_current(self, seq: int, s: State) -> None:
        """Fly item ``seq`` next (MISSION_SET_CURRENT) from where the vehicle is now; the
        jump counters are kept."""
        if not any(it.seq == seq for it in self.items):
            raise ValueError(f"no mission item {seq}")
        self._last = s.enu
        self._ph, self._final = {}, None
        self.cur = self._resolve(seq)
        self.finished = self.cur is None

    def _keep(self, sp: Setpoint) -> Setpoint:
        if sp != self._sp:
            self._sp = sp
        return self._sp

    def _resolve(self, seq: int) -> int | None:
        try:
            return self.sequencer.resolve(seq)
        except SequenceError as e:
            raise UserError(str(e)) from None

    def _advance(self, m: flown.Manoeuvre, s: State, last: Vec3 | None = None) -> None:
        self.reached.append((m.seq, s.t))
        if last is not None:
            self._last = last
        self._ph = {}
        self.cur = self._resolve(m.seq + 1)
        self.finished = self.cur is None

    def _finish(self, m: flown.Manoeuvre, s: State, last: Vec3 | None = None,
                hold: Setpoint | None = None) -> None:
        """``m`` is reached and ends the mission: nothing after it is flown."""
        self.reached.append((m.seq, s.t))
        if last is not None:
            self._last = last
        self._final = hold
        self.finished = True

    def _end(self, s: State) -> Setpoint:
        """After the mission: stay landed, or hold / circle where it ended."""
        if self._final is None:
            if s.on_ground and not s.armed:
                self._final = Setpoint(IDLE, s.enu)
            else:
                self._final = self._hold_at(self._last)
        return self._final

    def _hold_at(self, p: Vec3) -> Setpoint:
        r = loiter_radius(self.speed) if self.kind == VehicleKind.FIXED_WING else 0.0
        return Setpoint(LOITER, p, speed=self.speed, radius=r)

    # -- what comes next --------------------------------------------------------------------
    def _peek(self, seq: int) -> tuple[flown.Manoeuvre | None, float]:
        """The manoeuvre flown after item ``seq`` when only speed and marker items come
        between (None when the mission ends first), and the speed then."""
        sq, v = self.sequencer.copy(), self.speed
        try:
            nxt = sq.resolve(seq + 1)
            for _ in range(len(self.items) + 1):
                if nxt is None:
                    return None, v
                m = self.plan[nxt]
                if m.kind == "speed" and m.speed > 0:
                    v = nominal.leg_speed(self.kind, m.speed, self.limits.v_max)
                elif m.kind != "marker" and m.kind != "speed":
                    return m, v
                nxt = sq.resolve(nxt + 1)
        except SequenceError:
            pass
        return None, v

    def _leg_end(self, m: flown.Manoeuvre | None, v: float, at: Vec3) -> Vec3 | None:
        """Where the straight leg that starts at ``at`` for manoeuvre ``m`` ends: a multirotor
        flies on only to a waypoint; a fixed-wing onto any leg (a waypoint, a loiter circle's
        entry, a landing's approach, the return home)."""
        if m is None or m.kind == "goto":
            return None if m is None else m.target
        if self.kind == VehicleKind.MULTIROTOR:
            return None
        if m.kind == "loiter":
            r = max(m.radius, turn_radius_at(v))
            e = geo.circle_entry(at[:2], m.target[:2], r)
            return (e[0], e[1], at[2]) if e is not None else None
        if m.kind == "land":
            return (m.target[0], m.target[1], at[2])
        if m.kind == "rtl":
            return (self.home[0], self.home[1], at[2])
        return None

    # -- the manoeuvres -------------------------------------------------------------------
    def _speed(self, m: flown.Manoeuvre, s: State) -> None:
        if m.speed > 0:
            self.speed = nominal.leg_speed(self.kind, m.speed, self.limits.v_max)
        self._advance(m, s)

    def _marker(self, m: flown.Manoeuvre, s: State) -> None:
        self._advance(m, s)

    def _takeoff(self, m: flown.Manoeuvre, s: State) -> Setpoint | None:
        ph, tz = self._ph, m.target[2]
        if "as waypoint" not in ph and "at" not in ph:
            ph["as waypoint"] = self.kind == VehicleKind.MULTIROTOR and not s.on_ground
        if ph.get("as waypoint"):  # in the air already: PX4 flies it as a waypoint
            return self._goto(replace(m, kind="goto", accept=self.accept), s)
        if "at" not in ph:  # climb where the vehicle stands (PX4)
            ph["at"] = (s.x, s.y, tz)
            ph["z0"] = s.z
        if s.z >= tz - self.alt_accept:
            x, y, _ = ph["at"]
            z = tz if self.kind == VehicleKind.MULTIROTOR else max(tz, ph["z0"])
            self._advance(m, s, (x, y, z))
            return None
        return Setpoint(TAKEOFF, ph["at"], speed=0.0)

    def _implied_climb(self, s: State) -> Setpoint | None:
        """Climb where the vehicle stands to ``climb_to`` (flight.implied_takeoff); None
        once there (the first item is flown from the top of the climb, nothing reached)."""
        tz = self._climb_to
        at = self._ph.setdefault("climb at", (s.x, s.y, tz))
        if s.z >= tz - self.alt_accept:
            self._last, self._ph, self._climb_to = at, {}, None
            return None
        return Setpoint(TAKEOFF, at, speed=0.0)

    def _delay(self, m: flown.Manoeuvre, s: State) -> Setpoint | None:
        ph = self._ph
        ph.setdefault("until", s.t + m.hold_s)
        if s.t >= ph["until"]:
            self._advance(m, s)
            return None
        return self._hold_at(self._last)

    def _goto(self, m: flown.Manoeuvre, s: State) -> Setpoint | None:
        ph = self._ph
        if "until" in ph:  # holding at the waypoint (param1 seconds)
            if s.t >= ph["until"]:
                self._advance(m, s, m.target)
                return None
            return self._hold_at(m.target)
        if "sp" not in ph:
            self._plan_goto(m)
        if self._goto_reached(m, s):
            if m.hold_s > 0:
                ph["until"] = s.t + m.hold_s
                return self._hold_at(m.target)
            self._advance(m, s, ph.get("join", m.target))
            return None
        if ph.get("circling"):
            return self._hold_at(m.target)
        return ph["sp"]

    def _plan_goto(self, m: flown.Manoeuvre) -> None:
        """What stays fixed while flying to a waypoint: the setpoint, and for a fixed-wing
        the turn onto the next leg (the next leg starts where the turn joins it)."""
        ph, prev = self._ph, self._last
        nxt_m, v = (None, self.speed) if m.hold_s > 0 else self._peek(m.seq)
        nxt = self._leg_end(nxt_m, v, m.target)
        if self.kind == VehicleKind.MULTIROTOR:
            ph["sp"] = Setpoint(GOTO, m.target, prev, nxt, speed=self.speed, accept=m.accept)
            return
        r = turn_radius_at(v) if nxt is not None else 0.0
        arc = geo.fillet(prev[:2], m.target[:2], nxt[:2], r) if nxt is not None else None
        if arc is None:
            r = 0.0
        else:  # reached once through the turn: its path is followed as the aircraft does
            ph["join"] = (*arc.end, m.target[2])
            first = geo.line(prev[:2], arc.start)
            ph["turn"] = geo.Path([e for e in (first, arc) if e is not None] +
                                  [geo.line(arc.end, nxt[:2], beyond=True)])
        ph["sp"] = Setpoint(GOTO, m.target, prev, nxt, speed=self.speed, radius=r,
                            accept=m.accept)

    def _goto_reached(self, m: flown.Manoeuvre, s: State) -> bool:
        """Within the acceptance radius at the altitude; a fixed-wing: past where its turn
        joins the next leg, or past the waypoint (overflown) near it, at the altitude (else
        it circles the waypoint until it is)."""
        ph, t = self._ph, m.target
        dh = math.hypot(t[0] - s.x, t[1] - s.y)
        alt_ok = abs(t[2] - s.z) <= self.alt_accept
        if self.kind == VehicleKind.MULTIROTOR:
            return dh <= m.accept and alt_ok
        if "turn" in ph:
            turn = ph["turn"]
            turn.locate(s.x, s.y, 0.0)
            there = turn.last
        else:
            prev = self._last
            leg = geo.line(prev[:2], t[:2])
            past = leg is not None and leg.locate(s.x, s.y)[0] >= leg.length
            there = dh <= m.accept or (past and dh < 3.0 * max(m.accept,
                                                                 turn_radius_at(self.speed)))
        if there and not alt_ok:
            ph["circling"] = True
        return there and alt_ok

    def _loiter(self, m: flown.Manoeuvre, s: State) -> Setpoint | None:
        if self.kind == VehicleKind.MULTIROTOR:
            return self._mc_loiter(m, s)
        return self._fw_loiter(m, s)

    def _mc_loiter(self, m: flown.Manoeuvre, s: State) -> Setpoint | None:
        ph, c = self._ph, m.target
        if "phase" not in ph:
            z = self._last[2] if m.to_alt else c[2]
            ph["phase"], ph["to"] = "to", (c[0], c[1], z)
        if ph["phase"] == "to":
            to = ph["to"]
            if math.hypot(to[0] - s.x, to[1] - s.y) > self.accept or \
                    abs(to[2] - s.z) > self.alt_accept:
                return Setpoint(GOTO, to, self._last, speed=self.speed, accept=self.accept)
            if m.hold_s == flown.FOREVER:
                self._finish(m, s, c, Setpoint(LOITER, c, speed=self.speed))
                return None
            ph["phase"], ph["until"] = "hold", s.t + m.hold_s
        if ph["phase"] == "hold" and s.t >= ph["until"] and \
                abs(c[2] - s.z) <= self.alt_accept:
            self._advance(m, s, c)
            return None
        return Setpoint(LOITER, c, speed=self.speed)

    def _fw_loiter(self, m: flown.Manoeuvre, s: State) -> Setpoint | None:
        """Onto the circle on its tangent, round it (for the time, or on the spiral to the
        item's altitude), then off it on the tangent toward the next leg."""
        ph, c = self._ph, m.target
        if "phase" not in ph:
            self._enter_circle(c, max(m.radius, turn_radius_at(self.speed)),
                               self._last[2] if m.to_alt else c[2])
        if ph["phase"] == "to":
            if not self._on_circle(s):
                return self._circle_sp(c, s)
            if m.hold_s == flown.FOREVER:
                self._finish(m, s, c, self._circle_sp(c, s))
                return None
            z0 = ph["z_entry"]
            t_climb = abs(c[2] - z0) / (self.limits.climb if c[2] > z0 else self.limits.sink)
            lap = 2 * math.pi * ph["r"] / max(self.speed, 0.1)
            ph["phase"], ph["until"] = "hold", s.t + m.hold_s
            ph["turns"] = max(1.0, t_climb / lap) if m.to_alt else 0.0
            ph["turned"], ph["prev"] = 0.0, (s.x, s.y)
        self._count_turn(c, s)
        if ph["phase"] == "hold":
            spiral = ph["turns"] * 2 * math.pi
            if ph["turns"]:
                f = min(1.0, ph["turned"] / spiral)
                ph["z"] = ph["z_entry"] + f * (c[2] - ph["z_entry"])
            done = ph["turned"] >= spiral if ph["turns"] else s.t >= ph["until"]
            if done and abs(c[2] - s.z) <= self.alt_accept:
                self._exit_circle(m, c, s)
        if ph["phase"] == "exit" and ph["turned"] >= ph["exit_at"]:
            self._advance(m, s, ph["exit"])
            return None
        return self._circle_sp(c, s)

    def _enter_circle(self, c: Vec3, r: float, z: float) -> None:
        ph = self._ph
        ph["phase"], ph["r"], ph["z_entry"], ph["z"] = "to", r, z, z
        ph["from"], ph["c"] = self._last, c[:2]
        entry = geo.circle_entry(self._last[:2], c[:2], r)
        ph["entry"] = geo.line(self._last[:2], entry) if entry is not None else None

    def _on_circle(self, s: State) -> bool:
        """Arrived on the circle: past the tangent point, or (from inside) close to it."""
        ph = self._ph
        leg = ph["entry"]
        if leg is not None:
            return leg.locate(s.x, s.y)[0] >= leg.length
        cx, cy = ph["c"]
        return abs(math.hypot(s.x - cx, s.y - cy) - ph["r"]) <= 0.1 * ph["r"]

    def _circle_sp(self, c: Vec3, s: State) -> Setpoint:
        """The circle's setpoint, at the altitude of the present phase (on the entry leg:
        ramping from where it starts to the circle's height at the tangent point)."""
        ph = self._ph
        z = ph["z"]
        leg = ph["entry"]
        if ph["phase"] == "to" and leg is not None:
            f = min(1.0, max(0.0, (leg.locate(s.x, s.y)[0] + 3.0 * s.ground_speed)
                             / max(leg.length, 1.0)))
            z = ph["from"][2] + f * (ph["z_entry"] - ph["from"][2])
        prev = ph["from"] if leg is not None else None
        return Setpoint(LOITER, (c[0], c[1], z), prev, speed=self.speed, radius=ph["r"])

    def _count_turn(self, c: Vec3, s: State) -> None:
        """How far round the circle (clockwise, radians) the aircraft has gone."""
        ph = self._ph
        if "prev" in ph:
            step = geo.clockwise_angle(c[:2], ph["prev"], (s.x, s.y))
            ph["turned"] += step if step < math.pi else step - 2 * math.pi
            ph["prev"] = (s.x, s.y)

    def _exit_circle(self, m: flown.Manoeuvre, c: Vec3, s: State) -> None:
        """Leave on the tangent toward the next leg's end (at once when there is none)."""
        ph = self._ph
        nxt_m, v = self._peek(m.seq)
        q = None
        if nxt_m is not None and nxt_m.positional:
            q = nxt_m.target
        elif nxt_m is not None and nxt_m.kind == "rtl":
            q = self.home
        e = geo.circle_exit(c[:2], ph["r"], q[:2]) if q is not None else None
        ph["phase"], ph["z"] = "exit", c[2]
        if e is None:
            ph["exit"], ph["exit_at"] = (s.x, s.y, c[2]), ph["turned"]
            return
        ph["exit"] = (e[0], e[1], c[2])
        ph["exit_at"] = ph["turned"] + geo.clockwise_angle(c[:2], (s.x, s.y), e)

    def _land(self, m: flown.Manoeuvre, s: State) -> Setpoint | None:
        ph, (x, y, _) = self._ph, m.target
        if s.on_ground and not s.armed:
            self._finish(m, s, s.enu)
            return None
        if self.kind == VehicleKind.FIXED_WING:
            return Setpoint(LAND, (x, y, 0.0), self._last, speed=self.speed)
        above = (x, y, self._last[2])
        if ph.get("phase") != "down":
            if math.hypot(x - s.x, y - s.y) > self.accept or \
                    abs(above[2] - s.z) > self.alt_accept:
                return Setpoint(GOTO, above, self._last, speed=self.speed, accept=self.accept)
            ph["phase"] = "down"
        return Setpoint(LAND, (x, y, 0.0), above, speed=self.speed)

    def _rtl(self, m: flown.Manoeuvre, s: State) -> Setpoint | None:
        ph = self._ph
        hx, hy, hz = self.home
        if "zr" not in ph:
            ph["zr"] = max(self._last[2], hz + self.params["RTL_RETURN_ALT"])
        zr = ph["zr"]
        if self.kind == VehicleKind.FIXED_WING:
            return self._fw_rtl(m, s, zr)
        x, y, z = self._last
        if s.on_ground and not s.armed:
            self._finish(m, s, s.enu)
            return None
        legs = {"climb": ((x, y, z), (x, y, zr)), "return": ((x, y, zr), (hx, hy, zr))}
        ph.setdefault("phase", "climb" if zr > z + 1e-6 else "return")
        while ph["phase"] in legs:
            a, b = legs[ph["phase"]]
            if math.hypot(b[0] - s.x, b[1] - s.y) > self.accept or \
                    abs(b[2] - s.z) > self.alt_accept:
                return Setpoint(GOTO, b, a, speed=self.speed, accept=self.accept)
            ph["phase"] = "return" if ph["phase"] == "climb" else "land"
        return Setpoint(LAND, (hx, hy, 0.0), (hx, hy, zr), speed=self.speed)

    def _fw_rtl(self, m: flown.Manoeuvre, s: State, zr: float) -> Setpoint | None:
        """Home on the tangent of the circle over it (climbing on the way), one descending
        turn down to RTL_DESCEND_ALT above home, then round and round there."""
        ph = self._ph
        hx, hy, hz = self.home
        c = (hx, hy, zr)
        if "phase" not in ph:
            self._enter_circle(c, loiter_radius(self.speed), zr)
            ph["zd"] = min(zr, hz + self.params["RTL_DESCEND_ALT"])
        if ph["phase"] == "to":
            if not self._on_circle(s):
                return self._circle_sp(c, s)
            ph["phase"], ph["turned"], ph["prev"] = "descend", 0.0, (s.x, s.y)
        self._count_turn(c, s)
        f = min(1.0, ph["turned"] / (2 * math.pi))
        ph["z"] = zr + f * (ph["zd"] - zr)
        sp = self._circle_sp(c, s)
        if f >= 1.0 and abs(s.z - ph["zd"]) <= self.alt_accept:
            self._finish(m, s, (hx, hy, ph["zd"]), sp)
            return None
        return sp
