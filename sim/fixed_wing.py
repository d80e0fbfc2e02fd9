"""The c172x shipped with JSBSim, flown like a PX4 fixed-wing: lines, loiters and a landing.

It starts airborne and trimmed (JSBSim's simple trim). Lateral: PX4's L1 guidance on the leg
(lateral acceleration ``4 zeta^2 V^2 / L1 sin(eta)``) -> bank angle, limited to 30 deg, which
sets the turn radius R = v^2 / (g tan 30 deg) -> a roll PID on the ailerons (the shipped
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

from planner.scenario import VehicleKind
from planner.shaping import turn_radius
from planner.world import Origin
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

BANK_DEG = 30.0  # bank limit (the same as the model's own heading hold)
AIRSPEED_MIN, AIRSPEED_MAX = 28.0, 55.0  # m/s true airspeed kept in flight (stall ~ 24 m/s)
LAND_AIRSPEED = 30.0  # m/s on final approach
FLARE_HEIGHT = 8.0  # metres above ground where the flare starts
FLARE_TAU = 2.5  # seconds: time constant of the flare
GEAR_HEIGHT = 1.2  # height of the centre of gravity above the ground on the wheels, metres
PATTERN_AIRSPEED = 33.0  # m/s in the loiter-down


def fixed_wing_limits(v_max: float, cruise: float) -> Limits:
    """Limits for the c172x: its climb and sink rates, the heading hold's bank."""
    return Limits(v_max=v_max, cruise=min(max(cruise, AIRSPEED_MIN), AIRSPEED_MAX),
                  climb=4.0, sink=4.0, tilt_deg=BANK_DEG)


class FixedWing(JsbsimVehicle):
    """The c172x with course, altitude and airspeed loops (see the module docstring)."""

    kind = VehicleKind.FIXED_WING
    model = "c172x"
    ROLL_LOST_DEG, PITCH_LOST_DEG = 70.0, 45.0

    L1_RATIO = 0.75 * 16.0 / math.pi  # PX4: L1 distance = damping * period / pi * speed
    K_L1 = 4.0 * 0.75 ** 2  # PX4: 4 damping^2
    K_CHI = 0.1  # loiter course error -> lateral acceleration (1/s)
    KP_ROLL, KI_ROLL, KD_ROLL = 3.0, 1.0, 0.5  # bank -> ailerons
    BANK_RATE = math.radians(20.0)  # rad/s: slew of the bank command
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
        self._bank_max = math.radians(self.limits.tilt_deg)

    @property
    def turn_radius(self) -> float:
        """Radius of a full-bank level turn at the cruise airspeed, metres."""
        return turn_radius(self.limits.cruise, BANK_DEG)

    # -- JSBSim plumbing -----------------------------------------------------------------
    def _bind(self) -> Nodes:
        n = super()._bind()
        g, s = n.get, n.set
        self._q = g("velocities/q-rad_sec")
        self._p = g("velocities/p-rad_sec")
        self._beta = g("aero/beta-rad")
        self._brake_l, self._brake_r = s("fcs/left-brake-cmd-norm"), s("fcs/right-brake-cmd-norm")
        return n

    def reset(self, position: Vec3 = (0.0, 0.0, 100.0), heading_deg: float = 0.0) -> State:
        """Fly level and trimmed at ENU ``position`` (its z is the altitude above home),
        heading ``heading_deg`` at the cruise airspeed."""
        ground = self._start_over(position[0], position[1])
        fdm = self._fdm
        fdm["ic/h-agl-ft"] = max(position[2] - ground, 30.0) / FT
        fdm["ic/vt-kts"] = self.limits.cruise / KT
        fdm["ic/psi-true-deg"] = heading_deg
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
        self._ail(fdm["fcs/aileron-cmd-norm"] + fdm["fcs/roll-trim-cmd-norm"])
        fdm["fcs/roll-trim-cmd-norm"] = 0.0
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
        self._t0 = self._simt()
        self.read()
        # until told otherwise: straight on at this altitude
        self._setpoint = Setpoint(GOTO, self._ahead(position, heading_deg), position)
        return self.state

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
            self._landing = landing_plan(last, (tx, ty, ground), course)
            self._land_z0 = last[2]
            self._land_phase = 0 if self._landing.loiter is not None else 1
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
        v_sp = min(max(sp.speed or lim.cruise, AIRSPEED_MIN), AIRSPEED_MAX)
        mode = sp.mode
        if mode == LAND:
            bank, z_sp, v_sp = self._approach(sp, x, y, z, ve, vn, gs, course)
        elif mode == LOITER:
            bank, z_sp = self._circle(sp, x, y, ve, vn, gs, course), sp.target[2]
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
        """Bank -> ailerons (PID; the integral trims out the engine's torque), the command
        slewed as PX4 limits the roll rate; rudder against sideslip keeps the turns
        coordinated. Returns the roll angle now."""
        step = self.BANK_RATE * h
        bank = clip(bank, self._bank_cmd - step, self._bank_cmd + step)
        self._bank_cmd = bank
        phi = self._phi()
        e_phi = bank - phi
        self._i_roll = clip(self._i_roll + self.KI_ROLL * e_phi * h, -0.3, 0.3)
        self._ail(clip(self.KP_ROLL * e_phi - self.KD_ROLL * self._p() + self._i_roll,
                        -1.0, 1.0))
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

    def _line(self, sp: Setpoint, x: float, y: float, ve: float, vn: float,
              gs: float) -> tuple[float, float]:
        """Bank and altitude setpoints on the leg previous -> target (L1 guidance)."""
        tx, ty, tz = sp.target
        px, py, pz = sp.previous if sp.previous is not None else self.state.enu
        dx, dy = tx - px, ty - py
        length = math.hypot(dx, dy)
        if length < 1.0:
            return self._l1_point(tx, ty, x, y, ve, vn, gs), tz
        along = ((x - px) * dx + (y - py) * dy) / length
        bank = self._l1_line(px, py, dx / length, dy / length, x, y, ve, vn, gs)
        # the planned leg is a 3-D line: follow its height a little ahead of the aircraft
        f = clip((along + 3.0 * gs) / length, 0.0, 1.0)
        return bank, pz + f * (tz - pz)

    def _l1_line(self, px: float, py: float, ux: float, uy: float, x: float, y: float,
                 ve: float, vn: float, gs: float) -> float:
        """PX4's L1 law on the line through (px, py) along (ux, uy) -> bank angle (rad,
        positive right)."""
        v = max(gs, 1.0)
        l1 = self.L1_RATIO * v
        ax, ay = x - px, y - py
        # (east, north) cross products: positive when the second vector is to the right
        xtrack = ax * uy - ay * ux  # positive: right of the line
        if math.hypot(ax, ay) > l1 and (ax * ux + ay * uy) < -0.7071 * math.hypot(ax, ay):
            # far behind the start of the leg: head for it first
            return self._l1_point(px, py, x, y, ve, vn, gs)
        eta2 = math.atan2(ve * uy - vn * ux, ve * ux + vn * uy)  # velocity right of the line
        eta1 = math.asin(clip(xtrack / l1, -0.7071, 0.7071))
        eta = clip(-(eta1 + eta2), -math.pi / 2, math.pi / 2)
        return self._bank(self.K_L1 * v * v / l1 * math.sin(eta))

    def _l1_point(self, tx: float, ty: float, x: float, y: float, ve: float, vn: float,
                  gs: float) -> float:
        """Bank to head straight for (tx, ty)."""
        bearing = math.atan2(tx - x, ty - y)
        course = math.atan2(ve, vn) if gs > 1.0 else self._psi()
        eta = clip(wrap_pi(bearing - course), -math.pi / 2, math.pi / 2)
        v = max(gs, 1.0)
        return self._bank(self.K_L1 * v * v / (self.L1_RATIO * v) * math.sin(eta))

    def _bank(self, a_lat: float) -> float:
        lim = self._bank_max
        return clip(math.atan(a_lat / G), -lim, lim)

    def _circle(self, sp: Setpoint, x: float, y: float, ve: float, vn: float, gs: float,
                course: float) -> float:
        """Bank on a clockwise circle of ``radius`` around the target."""
        r = max(sp.radius, 1.2 * self.turn_radius)
        return self._circle_at(sp.target[0], sp.target[1], r, x, y, ve, vn, gs, course)

    def _circle_at(self, tx: float, ty: float, r: float, x: float, y: float, ve: float,
                   vn: float, gs: float, course: float) -> float:
        """Bank on a clockwise circle of radius ``r`` around (tx, ty): the circle's own bank
        plus a correction toward the course that converges on it."""
        dx, dy = x - tx, y - ty
        d = math.hypot(dx, dy)
        if d < 1e-6:
            return 0.0
        if d > 2.0 * r:  # far away: fly toward the circle's centre first
            return self._l1_point(tx, ty, x, y, ve, vn, gs)
        tangent = math.atan2(dx, dy) + math.pi / 2.0  # clockwise
        chi = tangent + math.atan((d - r) / (0.5 * self.L1_RATIO * max(gs, 1.0)))
        ff = math.atan(gs * gs / (G * r))
        return self._bank(G * math.tan(ff) + self.K_CHI * gs * wrap_pi(chi - course))

    def _approach(self, sp: Setpoint, x: float, y: float, z: float, ve: float, vn: float,
                  gs: float, course: float) -> tuple[float, float, float]:
        """Loiter down if needed, glide along the final approach, flare and roll out."""
        plan = self._landing
        ux, uy = plan.u
        px, py, pz = plan.start
        if self._land_phase == 0:  # loiter down to the final approach height
            cx, cy, cz = plan.loiter
            bank = self._circle_at(cx, cy, plan.radius, x, y, ve, vn, gs, course)
            if math.hypot(x - cx, y - cy) > 1.5 * plan.radius:  # not on the circle yet
                return bank, max(cz, self._land_z0), PATTERN_AIRSPEED
            near = math.hypot(x - px, y - py) < 0.4 * plan.radius
            aligned = abs(wrap_pi(course - math.atan2(ux, uy))) < math.radians(25)
            if abs(z - cz) < 15.0 and near and aligned:
                self._land_phase = 1
            return bank, cz, PATTERN_AIRSPEED
        tx, ty, tz = plan.touchdown
        to_go = (tx - x) * ux + (ty - y) * uy  # distance to touchdown along the approach
        bank = self._l1_line(px, py, ux, uy, x, y, ve, vn, gs)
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


__all__ = ["FixedWing", "fixed_wing_limits"]
