"""The c172x shipped with JSBSim, flown like a PX4 fixed-wing: lines, loiters and a landing.

It starts airborne and trimmed (JSBSim's simple trim) at the airspeed of its first leg, in the
wind it will fly in. Lateral: it follows a path (:mod:`sim.path`) made of the leg, the fillet
arc of radius R = v^2 / (g tan 30 deg) onto the next leg (the turn the feasibility check
predicts, at the leg's airspeed) or a loiter circle entered on its tangent: the bank is the
path's curvature a little ahead (the roll-in starts before the arc does) plus a correction
toward the path's course and onto the path, limited to FW_R_LIM (in wind a turn needs more
bank downwind than the 30 deg it is drawn at) -> a roll PID on the ailerons (the shipped
heading hold lags by seconds). Longitudinal: altitude -> climb rate -> pitch -> elevator in
Python (the shipped altitude hold oscillates by +-15 m) and airspeed by a throttle PI (the
shipped ``ap/airspeed_hold`` does nothing); a rudder loop against sideslip keeps turns
coordinated. The loops run at 20 Hz (``outer_every`` = 6 steps of 1/120 s). Landing: a glide
slope to the touchdown point (after a loiter-down when the leg in is too short to glide; the
geometry is :mod:`sim.landing`'s), a flare, idle power and brakes on the roll-out.
"""

from __future__ import annotations

import math

import jsbsim

from flight import px4_params
from planner.scenario import VehicleKind
from planner.shaping import turn_radius
from planner.world import Origin
from sim import path as geo
from sim.fdm import FT, KT, Nodes
from sim.jsbsim_vehicle import JsbsimVehicle
from sim.landing import FLARE_FLOAT, GLIDE_DEG, LandingPlan, landing_plan
from sim.vehicle import (
    GOTO,
    IDLE,
    LAND,
    LOITER,
    TAKEOFF,
    G,
    Limits,
    Setpoint,
    State,
    Terrain,
    Vec3,
    clip,
    wrap_pi,
)

BANK_DEG = 30.0  # the bank a turn is drawn at (the feasibility check's FW_BANK_DEG)
BANK_LIMIT_DEG = 45.0  # the most the controller banks to hold a turn (PX4's FW_R_LIM is 50)
AIRSPEED_MIN, AIRSPEED_MAX = 28.0, 55.0  # m/s true airspeed kept in flight (stall ~ 24 m/s)
LAND_AIRSPEED = 30.0  # m/s on final approach
FLARE_HEIGHT = 8.0  # metres above ground where the flare starts
FLARE_TAU = 2.5  # seconds: time constant of the flare
GEAR_HEIGHT = 1.2  # height of the centre of gravity above the ground on the wheels, metres
PATTERN_AIRSPEED = 33.0  # m/s in the loiter-down


def fixed_wing_limits(v_max: float, cruise: float) -> Limits:
    """Limits for the c172x: its climb and sink rates, the bank its turns are drawn at."""
    return Limits(v_max=v_max, cruise=airspeed(cruise), climb=4.0, sink=4.0, tilt_deg=BANK_DEG)


def airspeed(v: float) -> float:
    """``v`` within the airspeeds the c172x flies (AIRSPEED_MIN..AIRSPEED_MAX)."""
    return min(max(v, AIRSPEED_MIN), AIRSPEED_MAX)


def turn_radius_at(v: float) -> float:
    """The radius of the turns drawn at airspeed ``v`` (m/s): R = v^2 / (g tan BANK_DEG)."""
    return turn_radius(max(v, 1e-3), BANK_DEG)


def loiter_radius(v: float, radius: float = 0.0) -> float:
    """The circle a hold at airspeed ``v`` flies: ``radius`` (NAV_LOITER_RAD when 0), at
    least the turn radius."""
    r = radius if radius > 0 else px4_params.defaults(VehicleKind.FIXED_WING)["NAV_LOITER_RAD"]
    return max(r, turn_radius_at(v))


class FixedWing(JsbsimVehicle):
    """The c172x with course, altitude and airspeed loops (see the module docstring)."""

    kind = VehicleKind.FIXED_WING
    model = "c172x"
    ROLL_LOST_DEG, PITCH_LOST_DEG = 70.0, 45.0

    T_LOOK = 4.0  # s: the cross-track error is closed over this far ahead (at ground speed)
    K_COURSE = 0.8  # course error -> course rate (1/s)
    T_ANTICIPATE = 1.0  # s: the curvature this far ahead is flown now (roll-in, roll-out)
    KP_ROLL, KI_ROLL, KD_ROLL = 8.0, 4.0, 1.5  # bank -> ailerons
    BANK_RATE = math.radians(40.0)  # rad/s: slew of the bank command (PX4's FW_R_RMAX: 70)
    K_BETA = -3.0  # sideslip -> rudder
    K_TURN = 0.15  # rad of extra pitch per unit of extra load factor in a turn
    K_ALT = 0.25  # altitude error -> climb rate (1/s)
    K_GAMMA = 0.9  # climb-rate error -> pitch (rad per (m/s) / airspeed)
    KI_PITCH = 0.02
    KP_THETA, KD_Q = 2.0, 0.6  # pitch -> elevator
    KP_THR, KI_THR = 0.08, 0.02  # airspeed -> throttle

    def __init__(self, origin: Origin | None = None, limits: Limits | None = None,
                 dt: float = 1.0 / 120.0, outer_every: int = 6,
                 terrain: Terrain | None = None) -> None:
        super().__init__(origin, limits or fixed_wing_limits(60.0, 40.0), dt, outer_every,
                         terrain)
        self._bank_max = math.radians(BANK_LIMIT_DEG)
        self._path: geo.Path | None = None
        self._path_key: tuple | None = None
        self._leg_len = 0.0
        self._land_path: geo.Path | None = None

    # -- JSBSim plumbing -----------------------------------------------------------------
    def _bind(self) -> Nodes:
        n = super()._bind()
        g, s = n.get, n.set
        self._q = g("velocities/q-rad_sec")
        self._p = g("velocities/p-rad_sec")
        self._beta = g("aero/beta-rad")
        self._brake_l, self._brake_r = s("fcs/left-brake-cmd-norm"), s("fcs/right-brake-cmd-norm")
        return n

    def reset(self, position: Vec3 = (0.0, 0.0, 100.0), heading_deg: float = 0.0,
              speed: float | None = None) -> State:
        """Fly level and trimmed at ENU ``position`` (its z is the altitude above home) at the
        airspeed ``speed`` (default: the cruise airspeed), on the ground course ``heading_deg``
        in the wind last set (:meth:`set_wind`): heading into a crosswind, the airspeed the
        one asked for (a tailwind does not take it below the stall)."""
        v = airspeed(self.limits.cruise if speed is None else speed)
        we, wn = self._wind[0], self._wind[1]
        chi = math.radians(heading_deg)
        cross = we * math.cos(chi) - wn * math.sin(chi)  # wind blowing to the right of it
        psi = chi - math.asin(clip(cross / v, -0.9, 0.9))
        ground = self._start_over(position[0], position[1])
        self._trim(max(position[2] - ground, 30.0), v, math.degrees(psi))
        if we or wn:
            self._into_wind(v, psi)
        self._apply_wind()
        if self._wind[:2] != (0.0, 0.0):
            self._fdm.run()  # the airspeed JSBSim reports is the one in the wind from here
        self._i_roll = 0.0
        self._bank_cmd = 0.0
        self._k = 0
        self._i_pitch = 0.0
        self._i_thr = 0.0
        self._flare = False
        self._on_runway = False
        self._landing: LandingPlan | None = None
        self._land_phase = 1
        self._land_z0 = position[2]
        self._path = self._path_key = None
        self._t0 = self._simt()
        self.read()
        # until told otherwise: straight on at this altitude
        self._setpoint = Setpoint(GOTO, self._ahead(position, heading_deg), position, speed=v)
        return self.state

    def _trim(self, h_agl: float, v: float, psi_deg: float) -> None:
        """JSBSim's simple trim in still air at ``h_agl`` m, airspeed ``v``, heading
        ``psi_deg``; the trimmed controls are kept as the loops' trim."""
        fdm = self._fdm
        fdm["ic/h-agl-ft"] = h_agl / FT
        fdm["ic/vt-kts"] = v / KT
        fdm["ic/psi-true-deg"] = psi_deg
        fdm["ic/gamma-deg"] = 0.0
        fdm.run_ic()
        fdm["propulsion/set-running"] = -1
        fdm["fcs/mixture-cmd-norm"] = 1.0
        fdm["fcs/throttle-cmd-norm"] = 0.7
        self._ele(0.0)
        fdm.run()
        try:
            fdm["simulation/do_simple_trim"] = 1
        except jsbsim.TrimFailureError:
            pass  # untrimmed: the loops below find the trim themselves, a little later
        self._thr_trim = fdm["fcs/throttle-cmd-norm"]
        self._ele_trim = fdm["fcs/elevator-cmd-norm"] + fdm["fcs/pitch-trim-cmd-norm"]
        fdm["fcs/pitch-trim-cmd-norm"] = 0.0
        self._ele(self._ele_trim)
        self._theta_trim = fdm["attitude/theta-rad"]
        self._ail_trim = fdm["fcs/aileron-cmd-norm"] + fdm["fcs/roll-trim-cmd-norm"]
        self._ail(self._ail_trim)
        fdm["fcs/roll-trim-cmd-norm"] = 0.0

    def _into_wind(self, v: float, psi: float) -> None:
        """Start again from the trimmed attitude with the ground velocity that gives the
        airspeed ``v`` on heading ``psi`` in the wind (JSBSim trims, and re-initialises its
        winds from the initial conditions, in still air only)."""
        fdm = self._fdm
        we, wn = self._wind[0], self._wind[1]
        fdm["ic/theta-rad"] = self._theta_trim
        fdm["ic/phi-deg"] = 0.0
        fdm["ic/psi-true-rad"] = psi
        fdm["ic/vn-fps"] = (v * math.cos(psi) + wn) / FT
        fdm["ic/ve-fps"] = (v * math.sin(psi) + we) / FT
        fdm["ic/vd-fps"] = 0.0
        for k in ("ic/p-rad_sec", "ic/q-rad_sec", "ic/r-rad_sec"):
            fdm[k] = 0.0
        fdm.run_ic()
        fdm["propulsion/set-running"] = -1

    @staticmethod
    def _ahead(p: Vec3, hdg: float, dist: float = 1e5) -> Vec3:
        a = math.radians(hdg)
        return (p[0] + dist * math.sin(a), p[1] + dist * math.cos(a), p[2])

    # -- interface -------------------------------------------------------------------------
    def command(self, setpoint: Setpoint) -> None:
        if setpoint.mode == IDLE:  # a fixed-wing in the air cannot idle: keep its heading
            s = self.state
            setpoint = Setpoint(GOTO, self._ahead(s.enu, math.degrees(s.yaw)), s.enu)
        elif setpoint.mode == TAKEOFF:  # airborne start: climb on the present course
            s = self.state
            tz = setpoint.target[2]
            setpoint = Setpoint(GOTO, self._ahead((s.x, s.y, tz), math.degrees(s.yaw)),
                                (s.x, s.y, tz), speed=setpoint.speed)
        if setpoint.mode != LAND:
            self._flare = False
            self._landing = None
        elif self._setpoint.mode != LAND or setpoint.target != self._setpoint.target:
            s = self.state
            tx, ty, _ = setpoint.target
            ground = self.terrain(tx, ty) if self.terrain is not None else 0.0
            last = setpoint.previous if setpoint.previous is not None else s.enu
            course = math.atan2(s.ve, s.vn) if s.ground_speed > 1.0 else s.yaw
            plan = self._landing = landing_plan(last, (tx, ty, ground), course)
            self._land_z0 = last[2]
            self._land_phase = 0 if plan.loiter is not None else 1
            self._land_path = geo.Path([geo.orbit(plan.loiter[:2], plan.radius, s.enu[:2])]) \
                if plan.loiter is not None else \
                geo.Path([geo.Line(plan.start[:2], plan.u, math.inf)])
        self._setpoint = setpoint

    def _armed_now(self) -> bool:
        return not (self._on_runway and self.state.ground_speed < 1.0)

    @property
    def landed(self) -> bool:
        s = self.state
        return self._on_runway and s.on_ground and s.ground_speed < 1.0

    def _contact(self, s: State) -> str | None:
        if s.on_ground or s.h_agl < 0.5:
            landing = self._setpoint.mode == LAND and self._flare
            v = -s.vu
            if not landing:
                return f"hit the ground at {math.hypot(s.ground_speed, v):.1f} m/s"
            if v > 3.0:
                return f"hit the ground at a sink rate of {v:.1f} m/s"
        elif s.airspeed < 20.0:
            return f"stalled (airspeed {s.airspeed:.1f} m/s)"
        return None

    def step(self, n: int = 1) -> None:
        run, every = self._run, self.outer_every
        for _ in range(n):
            if self._k % every == 0:
                self._control()
            run()
            self._k += 1

    # -- control ---------------------------------------------------------------------------
    def _control(self) -> None:
        lim = self.limits
        sp = self._setpoint
        x, y, z = self._position()
        ve, vn, vu = self._ve() * FT, self._vn() * FT, -self._vd() * FT
        vt = self._vt() * FT
        psi = self._psi()
        gs = math.hypot(ve, vn)
        course = math.atan2(ve, vn) if gs > 1.0 else psi
        v_sp = airspeed(sp.speed or lim.cruise)
        mode = sp.mode
        if mode == LAND:
            bank, z_sp, v_sp = self._approach(sp, x, y, z, ve, vn, gs, course)
        elif mode == LOITER:
            bank, z_sp = self._circle(sp, x, y, ve, vn, gs), sp.target[2]
        else:
            bank, z_sp = self._line(sp, x, y, ve, vn, gs)
        h = self.dt * self.outer_every
        if self._on_runway:  # rolling out: wings level, idle, brakes
            self._ail(clip(-2.0 * self._phi(), -1.0, 1.0))
            self._thr(0.0)
            self._ele(0.0)
            self._brake_l(1.0)
            self._brake_r(1.0)
            return
        phi = self._roll(bank, h)
        self._pitch_and_power(z_sp, z, vu, vt, v_sp, phi, h)

    def _roll(self, bank: float, h: float) -> float:
        """Bank -> ailerons (the trimmed aileron plus a PID whose integral takes out what a
        turn adds: the c172x overbanks), the command slewed as PX4 limits the roll rate;
        rudder against sideslip keeps the turns coordinated. Returns the roll angle now."""
        step = self.BANK_RATE * h
        bank = clip(bank, self._bank_cmd - step, self._bank_cmd + step)
        self._bank_cmd = bank
        phi = self._phi()
        e_phi = bank - phi
        self._i_roll = clip(self._i_roll + self.KI_ROLL * e_phi * h, -0.5, 0.5)
        self._ail(clip(self._ail_trim + self.KP_ROLL * e_phi - self.KD_ROLL * self._p()
                       + self._i_roll, -1.0, 1.0))
        self._rud(clip(self.K_BETA * self._beta(), -1.0, 1.0))
        return phi

    def _pitch_and_power(self, z_sp: float, z: float, vu: float, vt: float, v_sp: float,
                         phi: float, h: float) -> None:
        """Altitude -> climb rate -> pitch -> elevator, and airspeed -> throttle."""
        lim = self.limits
        if self._flare:  # exponential flare: the sink rate shrinks with the height
            hdot_sp = -max(0.3, (self._hagl() * FT - GEAR_HEIGHT) / FLARE_TAU)
        else:
            hdot_sp = clip(self.K_ALT * (z_sp - z), -lim.sink, lim.climb)
        e_hdot = hdot_sp - vu
        self._i_pitch = clip(self._i_pitch + self.KI_PITCH * e_hdot * h, -0.15, 0.15)
        theta_sp = self._theta_trim + self.K_GAMMA * e_hdot / max(vt, 10.0) + self._i_pitch
        theta_sp += hdot_sp / max(vt, 10.0) + self.K_TURN * (1.0 / max(math.cos(phi), 0.5) - 1.0)
        theta_sp = clip(theta_sp, math.radians(-15), math.radians(20))
        theta = self._theta()
        # damp the pitch rate beyond what a level turn needs (q = g sin^2(phi) / (v cos(phi)))
        cphi = max(math.cos(phi), 0.5)
        q_turn = G * (1.0 - cphi * cphi) / (max(vt, 10.0) * cphi)
        ele = self._ele_trim - self.KP_THETA * (theta_sp - theta) + self.KD_Q * (self._q() - q_turn)
        self._ele(clip(ele, -1.0, 1.0))
        # airspeed -> throttle (with a feed-forward for the climb)
        e_v = v_sp - vt
        self._i_thr = clip(self._i_thr + self.KI_THR * e_v * h, -0.5, 0.5)
        thr = self._thr_trim + self.KP_THR * e_v + self._i_thr + 0.05 * hdot_sp
        if self._flare:
            thr = 0.0
        self._thr(clip(thr, 0.0, 1.0))

    # -- lateral: following a path ----------------------------------------------------------
    def _goto_path(self, sp: Setpoint, x: float, y: float) -> tuple[geo.Path, float]:
        """The path of a GOTO: the leg from previous (or here) to the target, then either the
        fillet of ``sp.radius`` onto the leg to ``next`` and on along it, or on past the
        target; and the length of the leg flown before the turn (its altitude ramps over it)."""
        tx, ty, _ = sp.target
        px, py = sp.previous[:2] if sp.previous is not None else (x, y)
        arc = geo.fillet((px, py), (tx, ty), sp.next[:2], sp.radius) \
            if sp.next is not None and sp.radius > 0 else None
        if arc is not None:
            first = geo.line((px, py), arc.start)
            after = geo.line(arc.end, sp.next[:2], beyond=True)
            els = [e for e in (first, arc, after) if e is not None]
            return geo.Path(els), first.length if first is not None else 0.0
        leg = geo.line((px, py), (tx, ty), beyond=True) or \
            geo.line((x, y), (tx, ty), beyond=True)
        if leg is None:  # on the target already: straight on along the present course
            c = self._psi()
            leg = geo.Line((x, y), (math.sin(c), math.cos(c)), math.inf)
        return geo.Path([leg]), math.hypot(tx - px, ty - py)

    def _loiter_path(self, sp: Setpoint, x: float, y: float, r: float) -> geo.Path:
        """A LOITER's path: the tangent from previous onto the clockwise circle, then the
        circle; from inside it (or without previous), the circle alone, converged onto."""
        c = sp.target[:2]
        if sp.previous is not None:
            entry = geo.circle_entry(sp.previous[:2], c, r)
            if entry is not None:
                leg = geo.line(sp.previous[:2], entry)
                if leg is not None:
                    return geo.Path([leg, geo.orbit(c, r, entry)])
        return geo.Path([geo.orbit(c, r, (x, y))])

    def _path_for(self, sp: Setpoint, x: float, y: float) -> geo.Path:
        """The path of the present setpoint, built again only when its geometry changes (a
        new altitude or speed keeps the aircraft's place on it)."""
        key = (sp.mode, sp.target[:2], sp.previous, sp.next, sp.radius)
        if key != self._path_key or self._path is None:
            if sp.mode == LOITER:
                self._path = self._loiter_path(sp, x, y, self._loiter_r(sp))
                self._leg_len = 0.0
            else:
                self._path, self._leg_len = self._goto_path(sp, x, y)
            self._path_key = key
        return self._path

    def _loiter_r(self, sp: Setpoint) -> float:
        return sp.radius if sp.radius > 0 else loiter_radius(sp.speed or self.limits.cruise)

    def _line(self, sp: Setpoint, x: float, y: float, ve: float, vn: float,
              gs: float) -> tuple[float, float]:
        """Bank and altitude setpoints on a GOTO's path: the leg's height ramps from the
        previous point's to the target's over the leg (followed a little ahead of the
        aircraft), then stays at the target's."""
        path = self._path_for(sp, x, y)
        bank = self._follow(path, x, y, ve, vn, gs)
        tz = sp.target[2]
        pz = sp.previous[2] if sp.previous is not None else tz
        n = self._leg_len
        if path.index > 0 or n < 1.0:
            return bank, tz
        along, _, _ = path.elements[0].locate(x, y)
        f = clip((along + 3.0 * gs) / n, 0.0, 1.0)
        return bank, pz + f * (tz - pz)

    def _circle(self, sp: Setpoint, x: float, y: float, ve: float, vn: float,
                gs: float) -> float:
        """Bank on a LOITER's path (onto the clockwise circle of ``radius``, and round)."""
        return self._follow(self._path_for(sp, x, y), x, y, ve, vn, gs)

    def _follow(self, path: geo.Path, x: float, y: float, ve: float, vn: float,
                gs: float) -> float:
        """The bank that keeps the aircraft on ``path``: the lateral acceleration of the
        path's curvature a little ahead (the bank takes a second to build up), plus a course
        rate toward the course that closes the cross-track error over ``T_LOOK`` seconds."""
        v = max(gs, 5.0)
        psi = self._psi()
        course = math.atan2(ve, vn) if gs > 1.0 else psi
        place = path.locate(x, y, v * self.T_ANTICIPATE)
        look = max(self.T_LOOK * v, 20.0)
        chi_d = place.course - math.atan2(place.error, look)
        crab = max(math.cos(wrap_pi(course - psi)), 0.5)
        a = v * v * place.curvature_ahead / crab + v * self.K_COURSE * wrap_pi(chi_d - course)
        return clip(math.atan(a / G), -self._bank_max, self._bank_max)

    def _approach(self, sp: Setpoint, x: float, y: float, z: float, ve: float, vn: float,
                  gs: float, course: float) -> tuple[float, float, float]:
        """Loiter down if needed, glide along the final approach, flare and roll out."""
        plan = self._landing
        ux, uy = plan.u
        px, py, pz = plan.start
        if self._land_phase == 0:  # loiter down to the final approach height
            cx, cy, cz = plan.loiter
            bank = self._follow(self._land_path, x, y, ve, vn, gs)
            if math.hypot(x - cx, y - cy) > 1.5 * plan.radius:  # not on the circle yet
                return bank, max(cz, self._land_z0), PATTERN_AIRSPEED
            near = math.hypot(x - px, y - py) < 0.4 * plan.radius
            aligned = abs(wrap_pi(course - math.atan2(ux, uy))) < math.radians(25)
            if abs(z - cz) < 15.0 and near and aligned:
                self._land_phase = 1
                self._land_path = geo.Path([geo.Line((px, py), (ux, uy), math.inf)])
            return bank, cz, PATTERN_AIRSPEED
        tx, ty, tz = plan.touchdown
        to_go = (tx - x) * ux + (ty - y) * uy  # distance to touchdown along the approach
        bank = self._follow(self._land_path, x, y, ve, vn, gs)
        # aim the glide slope short of the point by what the flare floats
        aim = to_go - FLARE_FLOAT
        z_sp = min(tz + max(aim, 0.0) * math.tan(math.radians(GLIDE_DEG)), pz)
        if self._hagl() * FT < FLARE_HEIGHT and to_go < 600.0:
            self._flare = True
        if self._flare:
            bank = clip(bank, -0.1, 0.1)  # wings nearly level for the touchdown
            if self._wow() > 0.5:
                self._on_runway = True
        return bank, z_sp, LAND_AIRSPEED


__all__ = ["FixedWing", "fixed_wing_limits", "turn_radius_at", "loiter_radius", "airspeed"]
