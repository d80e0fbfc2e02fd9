"""The F450 quadcopter shipped with JSBSim, flown by a PX4-like cascaded controller in Python.

The model's own flight control is only a body-rate loop (``fcs/ScasEngage``): the aileron,
elevator and rudder commands are roll, pitch and yaw rate demands of 0.75 rad/s per unit and
``fcs/throttle-cmd-norm`` is the collective. Everything above it is here, as in PX4's
multicopter stack: position -> velocity (PID) -> acceleration -> tilt and collective thrust ->
attitude (P) -> the rate inputs, with yaw toward the direction of flight. The outer loops run
every ``outer_every`` steps (20 Hz by default; 40 Hz flies the same tracks within 1 cm), the
attitude loop every step; JSBSim needs dt <= 1/120 s here.

Legs are tracked as lines (PX4 mission mode): the velocity setpoint is the leg direction times
an along-track speed that brakes for the end of the leg, plus a correction toward the line.
"""

from __future__ import annotations

import math

from planner.scenario import VehicleKind
from planner.world import Origin
from sim.fdm import FT
from sim.jsbsim_vehicle import JsbsimVehicle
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

RATE_PER_UNIT = 0.75  # rad/s of body rate per unit of the model's stick inputs
HOVER_THROTTLE = 0.417  # collective that holds 1 g, measured on the model
THRUST_EXPONENT = 0.6  # collective ~ hover * (thrust / weight) ** 0.6, measured on the model
CG_ON_GROUND = 0.155  # height of the centre of gravity when standing on the gear, metres


class Multirotor(JsbsimVehicle):
    """The F450 with its cascaded position controller (see the module docstring)."""

    kind = VehicleKind.MULTIROTOR
    model = "F450"
    ROLL_LOST_DEG = PITCH_LOST_DEG = 80.0

    # gains (per second), after PX4's MPC_* defaults tuned to this airframe
    KP_XY = 0.95  # position -> velocity
    KP_Z = 1.0
    KV_XY, KI_XY, KD_XY = 1.8, 0.4, 0.2  # velocity -> acceleration
    KV_Z, KI_Z = 4.0, 2.0
    KP_ATT = 4.0  # attitude -> body rate
    KP_YAW = 1.5
    K_TRACK = 1.2  # cross-track error -> velocity toward the line
    ACC_BRAKE = 2.5  # m/s^2 used to plan braking at the end of a leg
    ACC_GAIN = 3.0  # m/s^2 along a leg at most (PX4's MPC_ACC_HOR)
    LAT_JUMP = 1.5  # m/s of sideways velocity allowed at a corner
    YAW_RATE = 1.0  # rad/s
    ACCEPT_XY = 0.3  # metres: close enough above the landing point to descend

    def __init__(self, origin: Origin | None = None, limits: Limits | None = None,
                 dt: float = 1.0 / 120.0, outer_every: int = 6,
                 terrain: Terrain | None = None) -> None:
        if dt > 1.0 / 120.0 + 1e-12:
            raise ValueError(f"the F450 needs dt <= 1/120 s (got {dt:g})")
        super().__init__(origin, limits or Limits(), dt, outer_every, terrain)
        self._tilt_max = math.radians(self.limits.tilt_deg)
        self._a_max = G * math.tan(self._tilt_max)
        self._armed = False

    def reset(self, position: Vec3 = (0.0, 0.0, 0.0), heading_deg: float = 0.0,
              speed: float | None = None) -> State:
        """Stand on the ground below ``position``, disarmed, heading ``heading_deg``, in the
        wind last set (``speed`` is the fixed-wing's: a multirotor starts at rest)."""
        self._start_over(position[0], position[1])
        fdm = self._fdm
        fdm["ic/h-agl-ft"] = 0.55  # on the gear (the shipped initGrnd.xml is ~285 m up)
        fdm["ic/psi-true-deg"] = heading_deg
        for k in ("ic/u-fps", "ic/v-fps", "ic/w-fps", "ic/p-rad_sec", "ic/q-rad_sec",
                  "ic/r-rad_sec", "ic/phi-deg", "ic/theta-deg"):
            fdm[k] = 0.0
        fdm.run_ic()
        self._apply_wind()
        fdm["fcs/ScasEngage"] = 1.0
        for f in (self._ail, self._ele, self._rud, self._thr):
            f(0.0)
        self._armed = False
        self._airborne = False  # has left the ground since the last touchdown
        self._setpoint = Setpoint(IDLE)
        self._k = 0
        self._ivx = self._ivy = 0.0
        self._ivz = 0.0
        self._pvx = self._pvy = 0.0
        self._roll_sp = self._pitch_sp = 0.0
        self._yaw_sp = math.radians(heading_deg)
        self._collective = 0.0
        self._takeoff_xy: tuple[float, float] | None = None  # where the climb started
        self._v_ramp: float | None = None  # the along-leg speed asked for so far
        self._a_ff = (0.0, 0.0, 0.0)  # m/s^2 fed forward to the velocity loop
        self._land_z: float | None = None  # the altitude the landing started at
        self._land_phase = 0
        self._t0 = self._simt()
        return self.read()

    # -- interface -------------------------------------------------------------------------
    def command(self, setpoint: Setpoint) -> None:
        old = self._setpoint
        self._setpoint = setpoint
        if setpoint.mode != old.mode or setpoint.target != old.target:
            self._takeoff_xy = self._land_z = None
            self._land_phase = 0
        self._a_ff = (0.0, 0.0, 0.0)
        if setpoint.mode == GOTO:
            self._legc = self._leg_geometry(setpoint)
            self._v_ramp = None
        if setpoint.mode in (TAKEOFF, GOTO, LOITER, LAND) and not self._armed:
            self._armed = True
            self._ivz = 0.0

    def _armed_now(self) -> bool:
        return self._armed

    @property
    def landed(self) -> bool:
        return not self._armed and self.state.on_ground

    def _contact(self, s: State) -> str | None:
        if s.on_ground or s.h_agl < CG_ON_GROUND + 0.05:
            v = math.sqrt(s.ve * s.ve + s.vn * s.vn + s.vu * s.vu)
            if v > 2.0:
                return f"hit the ground at {v:.1f} m/s"
            if self._airborne and self._setpoint.mode in (GOTO, LOITER):
                return f"flew into the ground at {v:.1f} m/s"
        elif s.h_agl > CG_ON_GROUND + 0.5:
            self._airborne = True
        return None

    def step(self, n: int = 1) -> None:
        # the attitude loop is inlined: it runs every step and is the hot path
        run, every, outer = self._run, self.outer_every, self._outer
        get_phi, get_theta, ail, ele = self._phi, self._theta, self._ail, self._ele
        k_att = self.KP_ATT / RATE_PER_UNIT
        k = self._k
        for _ in range(n):
            if k % every == 0:
                outer()
            if self._armed:
                a = k_att * (self._roll_sp - get_phi())
                ail(-1.0 if a < -1.0 else 1.0 if a > 1.0 else a)
                e = k_att * (self._pitch_sp - get_theta())
                ele(-1.0 if e < -1.0 else 1.0 if e > 1.0 else e)
            run()
            k += 1
        self._k = k

    # -- control ---------------------------------------------------------------------------
    def _outer(self) -> None:
        """Position and velocity loops: setpoint -> tilt, yaw and collective."""
        sp = self._setpoint
        if sp.mode == IDLE or not self._armed:
            self._collective = 0.0
            self._roll_sp = self._pitch_sp = 0.0
            self._thr(0.0)
            return
        lim = self.limits
        x, y, z = self._position()
        vx, vy, vz = self._ve() * FT, self._vn() * FT, -self._vd() * FT
        mode = sp.mode
        tx, ty, tz = sp.target
        if mode == TAKEOFF:
            if self._takeoff_xy is None:
                self._takeoff_xy = (x, y)
            hx, hy = self._takeoff_xy
            vsx, vsy = self.KP_XY * (hx - x), self.KP_XY * (hy - y)
            vsz = clip(self.KP_Z * (tz - z), -lim.sink, sp.speed or lim.takeoff_speed)
        elif mode == LAND:
            vsx, vsy, vsz = self._land(x, y, z, tx, ty)
        elif mode == GOTO:
            vsx, vsy, vsz = self._leg(sp, x, y, z, vx, vy, vz)
        else:  # LOITER: hold the target
            vsx, vsy = self.KP_XY * (tx - x), self.KP_XY * (ty - y)
            vsz = self.KP_Z * (tz - z)
        # speed limits: horizontal v_max, climb and sink rates
        vh = math.hypot(vsx, vsy)
        vcap = min(lim.v_max, sp.speed or lim.cruise) if mode == GOTO else lim.v_max
        if vh > vcap:
            vsx, vsy = vsx * vcap / vh, vsy * vcap / vh
        vsz = clip(vsz, -lim.sink, lim.climb)
        self._velocity(vsx, vsy, vsz, vx, vy, vz)

    def _leg_geometry(self, sp: Setpoint) -> tuple:
        """What stays fixed along a leg: its start, unit direction, length, the fastest speed
        along it within the horizontal, climb and sink limits, and the corner speed."""
        lim = self.limits
        tx, ty, tz = sp.target
        s = self.state
        px, py, pz = sp.previous if sp.previous is not None else (s.x, s.y, s.z)
        dx, dy, dz = tx - px, ty - py, tz - pz
        length = math.sqrt(dx * dx + dy * dy + dz * dz)
        if length < 1e-6:
            return (px, py, pz, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        ux, uy, uz = dx / length, dy / length, dz / length
        v_leg = min(lim.v_max, sp.speed or lim.cruise)
        uh = math.hypot(ux, uy)
        if uh > 1e-9:
            v_leg = v_leg / uh
        if uz > 1e-9:
            v_leg = min(v_leg, lim.climb / uz)
        elif uz < -1e-9:
            v_leg = min(v_leg, lim.sink / -uz)
        v_end = 0.0
        stop = length
        if sp.next is not None:
            nx, ny, nz = sp.next[0] - tx, sp.next[1] - ty, sp.next[2] - tz
            nl = math.sqrt(nx * nx + ny * ny + nz * nz)
            if nl > 1e-6:
                c = (ux * nx + uy * ny + uz * nz) / nl
                sn = math.sqrt(max(0.0, 1.0 - c * c))
                v_end = v_leg if sn < 1e-6 else min(v_leg, self.LAT_JUMP / sn)
                if c < 0.0:
                    v_end = min(v_end, self.LAT_JUMP)
                # reach the corner speed where the guidance switches to the next leg
                stop = max(0.0, length - sp.accept)
        return (px, py, pz, ux, uy, uz, length, v_leg, v_end, stop)

    def _leg(self, sp: Setpoint, x: float, y: float, z: float, vx: float, vy: float,
             vz: float) -> tuple[float, float, float]:
        """Velocity setpoint along the line previous -> target: gaining speed at MPC_ACC_HOR
        (so that a climbing leg is climbed as fast as it is flown along, not first climbed:
        the collective answers faster than the tilt), braking for its end."""
        px, py, pz, ux, uy, uz, length, v_leg, v_end, stop = self._legc
        tx, ty, tz = sp.target
        if length == 0.0:
            return self.KP_XY * (tx - x), self.KP_XY * (ty - y), self.KP_Z * (tz - z)
        s = (x - px) * ux + (y - py) * uy + (z - pz) * uz
        s = 0.0 if s < 0.0 else length if s > length else s
        ex, ey, ez = px + s * ux - x, py + s * uy - y, pz + s * uz - z
        rem = stop - s
        v_al = min(v_leg, math.sqrt(v_end * v_end + 2.0 * self.ACC_BRAKE * max(rem, 0.0)))
        if self._v_ramp is None:  # the leg starts at the speed the vehicle has along it
            self._v_ramp = max(vx * ux + vy * uy + vz * uz, 0.0)
        gain = self.ACC_GAIN * self.dt * self.outer_every
        ramping = self._v_ramp + gain < v_al
        self._v_ramp = min(v_al, self._v_ramp + gain)
        v_al = self._v_ramp
        # while gaining speed, the acceleration asked for is fed forward (PX4's trajectory
        # generator does): the velocity loop does not lag behind the ramp, nor overshoot it
        a = self.ACC_GAIN if ramping else 0.0
        self._a_ff = (ux * a, uy * a, uz * a)
        if v_end == 0.0 and length - s < 1.0:  # settle on the end point with the position loop
            v_al = 0.0
            ex, ey, ez = tx - x, ty - y, tz - z
            self._a_ff = (0.0, 0.0, 0.0)
        k = self.K_TRACK
        return (ux * v_al + k * ex, uy * v_al + k * ey, uz * v_al + k * ez)

    def _land(self, x: float, y: float, z: float, tx: float,
              ty: float) -> tuple[float, float, float]:
        lim = self.limits
        if self._land_z is None:
            self._land_z = z
            self._land_phase = 0
        vsx, vsy = self.KP_XY * (tx - x), self.KP_XY * (ty - y)
        if self._land_phase == 0:  # go above the landing point first
            vsz = self.KP_Z * (self._land_z - z)
            if math.hypot(tx - x, ty - y) < self.ACCEPT_XY:
                self._land_phase = 1
            return vsx, vsy, vsz
        h = self._hagl() * FT - CG_ON_GROUND
        vsz = -lim.sink if h > 5.0 else -lim.land_speed
        s = self.state
        if self._wow() > 0.5 and -self._vd() * FT > -1.0:
            # touched down gently (PX4's land detector): motors off before any thrust on the
            # gear can make it skid
            self._armed = False
            self._airborne = False
            self._collective = 0.0
            self._thr(0.0)
            s.armed = False
        return vsx, vsy, vsz

    def _velocity(self, vsx: float, vsy: float, vsz: float, vx: float, vy: float,
                  vz: float) -> None:
        """Velocity PID -> acceleration -> tilt and collective (PX4's thrust vector)."""
        if not self._armed:
            return
        h = self.dt * self.outer_every
        evx, evy, evz = vsx - vx, vsy - vy, vsz - vz
        dvx, dvy = (vx - self._pvx) / h, (vy - self._pvy) / h
        self._pvx, self._pvy = vx, vy
        fx, fy, fz = self._a_ff
        ax = self.KV_XY * evx + self._ivx - self.KD_XY * dvx + fx
        ay = self.KV_XY * evy + self._ivy - self.KD_XY * dvy + fy
        az = self.KV_Z * evz + self._ivz + fz
        a_max = self._a_max
        ah = math.hypot(ax, ay)
        sat = ah > a_max
        if sat:
            ax, ay = ax * a_max / ah, ay * a_max / ah
        else:  # integrate only while unsaturated (anti-windup)
            self._ivx = clip(self._ivx + self.KI_XY * evx * h, -2.0, 2.0)
            self._ivy = clip(self._ivy + self.KI_XY * evy * h, -2.0, 2.0)
        self._ivz = clip(self._ivz + self.KI_Z * evz * h, -4.0, 4.0)
        az = clip(az, -0.7 * G, 1.5 * G)
        # tilt in the heading frame: forward (psi) and right
        psi = self._psi()
        sps, cps = math.sin(psi), math.cos(psi)
        af = ax * sps + ay * cps
        ar = ax * cps - ay * sps
        gz = G + az
        pitch = -math.atan2(af, gz)
        roll = math.atan2(ar * math.cos(pitch), gz)
        tmax = self._tilt_max
        self._pitch_sp = clip(pitch, -tmax, tmax)
        self._roll_sp = clip(roll, -tmax, tmax)
        # collective: thrust / weight along the body axis, through the measured thrust curve
        ratio = math.sqrt(ax * ax + ay * ay + gz * gz) / G
        self._collective = clip(HOVER_THROTTLE * ratio ** THRUST_EXPONENT, 0.05, 1.0)
        self._thr(self._collective)
        # yaw: face along the horizontal velocity setpoint when moving
        if math.hypot(vsx, vsy) > 1.0 and self._setpoint.mode == GOTO:
            self._yaw_sp = math.atan2(vsx, vsy)
        self._yaw()

    def _yaw(self) -> None:
        """Yaw P loop -> the model's yaw-rate input (roll and pitch are in :meth:`step`)."""
        r = clip(self.KP_YAW * wrap_pi(self._yaw_sp - self._psi()), -self.YAW_RATE,
                  self.YAW_RATE)
        self._rud(clip(r * math.cos(self._phi()) / RATE_PER_UNIT, -1.0, 1.0))
