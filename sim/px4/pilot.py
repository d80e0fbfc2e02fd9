"""The setpoints of PX4's manual and offboard multicopter modes, from what is steering
(:mod:`sim.px4.setpoints`), for :class:`sim.steered.SteeredGuidance`. After PX4's flight tasks
(FlightTaskManualAltitude / ManualPosition, the offboard handling of the position controller):

* POSCTL: the pitch and roll sticks ask for a horizontal velocity in the heading's frame
  (full stick MPC_VEL_MANUAL); centred, the vehicle brakes and holds where it stopped. The
  throttle stick asks for a climb (full up MPC_Z_VEL_MAX_UP) or a descent (full down
  MPC_Z_VEL_MAX_DN, slowing to MPC_LAND_SPEED near the ground as PX4 does); centred, the
  altitude is held. The yaw stick turns (full MPC_MAN_Y_MAX).
  Sticks inside MPC_HOLD_DZ count as centred; outside it they are shaped by PX4's expo.
* ALTCTL: the throttle and yaw sticks as in POSCTL; pitch and roll tilt the vehicle (full
  stick MPC_MAN_TILT_MAX) and nothing holds its position.
* MANUAL / STABILIZED: tilt as in ALTCTL, the throttle stick is the thrust (MPC_THR_HOVER at
  hover).
* OFFBOARD: a position setpoint is flown to and held, a velocity setpoint flown (both when
  both are given: the velocity fed forward), with the heading or the yaw rate asked for; an
  attitude setpoint is held with its thrust (MPC_THR_HOVER hovers).

On the ground the vehicle stays down until a climb is asked for. With nothing to follow
(inputs gone: :mod:`sim.px4.modes` decides what then) it holds where it is.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from sim.px4.setpoints import NAN3, AttitudeTarget, Inputs, Sticks, Trajectory
from sim.vehicle import ATTITUDE, TRACK, Setpoint, State, wrap_pi

EXPO = 0.6  # PX4's MPC_XY_MAN_EXPO / MPC_Z_MAN_EXPO / MPC_YAW_EXPO defaults
BRAKED_MPS = 0.5  # ground speed under which a centred stick holds the position
LAND_ALT1, LAND_ALT2 = 10.0, 5.0  # PX4's MPC_LAND_ALT1 / _ALT2 defaults: the descent slows
# from MPC_Z_VEL_MAX_DN to MPC_LAND_SPEED between these heights above the ground


def shaped(v: float, deadzone: float, expo: float = EXPO) -> float:
    """A stick value in [-1, 1] with the deadzone taken out and PX4's expo curve applied."""
    v = max(-1.0, min(1.0, v))
    if abs(v) <= deadzone:
        return 0.0
    v = math.copysign((abs(v) - deadzone) / (1.0 - deadzone), v)
    return (1.0 - expo) * v + expo * v * v * v


class Pilot:
    """The setpoint law of one steered ``mode`` (see the module docstring); a callable
    :class:`sim.vehicle.State` -> :class:`sim.vehicle.Setpoint` that keeps what it holds."""

    def __init__(self, mode: str, inputs: Inputs, params: Mapping[str, float],
                 s: State) -> None:
        self.mode, self.inputs, self.params = mode, inputs, params
        self._yaw = s.yaw
        self._hold_xy: tuple[float, float] | None = (s.x, s.y)
        self._hold_z: float | None = s.z
        self._t = s.t

    def __call__(self, s: State) -> Setpoint:
        dt = max(0.0, s.t - self._t)
        self._t = s.t
        if self.mode == "OFFBOARD":
            return self._offboard(s, dt)
        sticks = self.inputs.sticks
        if sticks is None:
            return self._hold(s)
        if self.mode == "POSCTL":
            return self._position(sticks, s, dt)
        return self._tilted(sticks, s, dt)

    # -- manual modes ---------------------------------------------------------------------------
    def _position(self, k: Sticks, s: State, dt: float) -> Setpoint:
        p = self.params
        dz = p["MPC_HOLD_DZ"]
        fwd = shaped(k.pitch, dz) * p["MPC_VEL_MANUAL"]
        right = shaped(k.roll, dz) * p["MPC_VEL_MANUAL"]
        if fwd or right:
            self._hold_xy = None
            c, sn = math.cos(s.yaw), math.sin(s.yaw)
            ve, vn = fwd * sn + right * c, fwd * c - right * sn
            tx = ty = math.nan
        else:  # brake, then hold where it stopped
            ve = vn = 0.0
            if self._hold_xy is None and (s.ground_speed < BRAKED_MPS or s.on_ground):
                self._hold_xy = (s.x, s.y)
            tx, ty = self._hold_xy if self._hold_xy is not None else (math.nan, math.nan)
        tz, vu = self._climb(k, s)
        return Setpoint(TRACK, (tx, ty, tz), velocity=(ve, vn, vu), yaw=self._turn(k, dt))

    def _tilted(self, k: Sticks, s: State, dt: float) -> Setpoint:
        p = self.params
        dz = p["MPC_HOLD_DZ"]
        tilt = math.radians(p["MPC_MAN_TILT_MAX"])
        att = (shaped(k.roll, dz) * tilt, -shaped(k.pitch, dz) * tilt)  # nose down: forward
        yaw = self._turn(k, dt)
        if self.mode == "ALTCTL":
            tz, vu = self._climb(k, s)
            return Setpoint(ATTITUDE, (math.nan, math.nan, tz), velocity=(math.nan, math.nan, vu),
                            attitude=att, yaw=yaw)
        return Setpoint(ATTITUDE, NAN3, attitude=att, yaw=yaw,
                        thrust=k.throttle / self.params["MPC_THR_HOVER"])

    def _climb(self, k: Sticks, s: State) -> tuple[float, float]:
        """(height to hold or NaN, climb rate) of the throttle stick."""
        p = self.params
        v = shaped(2.0 * k.throttle - 1.0, p["MPC_HOLD_DZ"])
        if v:
            self._hold_z = None
            if v > 0:
                return math.nan, v * p["MPC_Z_VEL_MAX_UP"]
            f = min(max((s.h_agl - LAND_ALT2) / (LAND_ALT1 - LAND_ALT2), 0.0), 1.0)
            down = p["MPC_LAND_SPEED"] + f * (p["MPC_Z_VEL_MAX_DN"] - p["MPC_LAND_SPEED"])
            return math.nan, v * down
        if self._hold_z is None or s.on_ground:
            self._hold_z = s.z
        return self._hold_z, 0.0

    def _turn(self, k: Sticks, dt: float) -> float:
        p = self.params
        rate = shaped(k.yaw, p["MPC_HOLD_DZ"]) * math.radians(p["MPC_MAN_Y_MAX"])
        self._yaw = wrap_pi(self._yaw + rate * dt)
        return self._yaw

    # -- offboard ---------------------------------------------------------------------------------
    def _offboard(self, s: State, dt: float) -> Setpoint:
        sp = self.inputs.offboard
        if isinstance(sp, AttitudeTarget):
            self._hold_xy, self._hold_z = None, None
            thrust = sp.thrust / self.params["MPC_THR_HOVER"] if math.isfinite(sp.thrust) \
                else math.nan
            z = (math.nan, math.nan, s.z) if not math.isfinite(thrust) else NAN3
            return Setpoint(ATTITUDE, z, attitude=(sp.roll, sp.pitch), yaw=sp.yaw,
                            thrust=thrust)
        if isinstance(sp, Trajectory):
            if math.isfinite(sp.yaw):
                self._yaw = sp.yaw
            elif math.isfinite(sp.yaw_rate):
                self._yaw = wrap_pi(self._yaw + sp.yaw_rate * dt)
            self._hold_xy = self._hold_z = None
            return Setpoint(TRACK, sp.position, velocity=sp.velocity, yaw=self._yaw)
        return self._hold(s)

    def _hold(self, s: State) -> Setpoint:
        if self._hold_xy is None:
            self._hold_xy = (s.x, s.y)
        if self._hold_z is None:
            self._hold_z = s.z
        return Setpoint(TRACK, (*self._hold_xy, self._hold_z), velocity=(0.0, 0.0, 0.0),
                        yaw=self._yaw)
