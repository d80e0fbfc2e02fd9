"""What ground stations and companion computers send to steer the vehicle, as the simulated PX4
keeps it: the latest sticks (MANUAL_CONTROL), the latest offboard setpoint
(SET_POSITION_TARGET_LOCAL_NED / _GLOBAL_INT, SET_ATTITUDE_TARGET) and the followed target's
reports (FOLLOW_TARGET), each stamped with the simulated time it arrived, in the scenario's ENU
frame (x east, y north, z metres above the world origin; the local NED frame of
LOCAL_POSITION_NED is that frame turned, its origin where the vehicle started).

What a message leaves out stays out: a position target's ignored axes (``type_mask``) are
NaN, a FOLLOW_TARGET without a usable position (MAVSDK marks a NaN latitude as a position,
so a latitude or longitude out of range counts as none) or velocity carries None. Offboard
accelerations and body rates are not simulated: a setpoint that gives nothing else is
ignored. :mod:`sim.px4.modes` decides whether what is held is fresh enough to fly.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mavlink

from sim.vehicle import GeoFrame, State, Vec3

NAN3 = (math.nan, math.nan, math.nan)
MESSAGES = ("MANUAL_CONTROL", "SET_POSITION_TARGET_LOCAL_NED",
            "SET_POSITION_TARGET_GLOBAL_INT", "SET_ATTITUDE_TARGET", "FOLLOW_TARGET")
M = mavlink
_POS = (M.POSITION_TARGET_TYPEMASK_X_IGNORE, M.POSITION_TARGET_TYPEMASK_Y_IGNORE,
        M.POSITION_TARGET_TYPEMASK_Z_IGNORE)
_VEL = (M.POSITION_TARGET_TYPEMASK_VX_IGNORE, M.POSITION_TARGET_TYPEMASK_VY_IGNORE,
        M.POSITION_TARGET_TYPEMASK_VZ_IGNORE)
_OFFSET_FRAMES = (M.MAV_FRAME_LOCAL_OFFSET_NED, M.MAV_FRAME_BODY_NED, M.MAV_FRAME_BODY_OFFSET_NED)
_BODY_FRAMES = (M.MAV_FRAME_BODY_NED, M.MAV_FRAME_BODY_OFFSET_NED)
_LOCAL_FRAMES = (M.MAV_FRAME_LOCAL_NED, *_OFFSET_FRAMES)
# relative altitudes count from home (terrain frames too: the simulated ground is home's)
_RELATIVE_FRAMES = (M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT)
_GLOBAL_FRAMES = (M.MAV_FRAME_GLOBAL_INT, *_RELATIVE_FRAMES)
INT16_UNUSED = 32767  # MANUAL_CONTROL: an axis not sent


@dataclass(frozen=True)
class Sticks:
    """MANUAL_CONTROL as PX4 reads it: pitch (forward +), roll (right +), yaw (right +) in
    [-1, 1], throttle in [0, 1] (0.5: hold the altitude)."""

    t: float
    pitch: float
    roll: float
    throttle: float
    yaw: float


@dataclass(frozen=True)
class Trajectory:
    """An offboard position / velocity setpoint: ENU position and velocity (NaN where
    ignored), heading and yaw rate (NaN where ignored), radians and rad/s."""

    t: float
    position: Vec3
    velocity: Vec3
    yaw: float
    yaw_rate: float


@dataclass(frozen=True)
class AttitudeTarget:
    """An offboard attitude setpoint: roll, pitch, heading (radians) and thrust in [0, 1]
    (NaN where ignored)."""

    t: float
    roll: float
    pitch: float
    yaw: float
    thrust: float


@dataclass(frozen=True)
class TargetReport:
    """A FOLLOW_TARGET: the target's ENU position and velocity (None when not given)."""

    t: float
    position: Vec3 | None
    velocity: Vec3 | None


class Inputs:
    """The latest of each input (None until one arrives), see the module docstring."""

    def __init__(self, geo: GeoFrame, home_alt: Callable[[], float], system: int = 1,
                 local_origin: Vec3 = (0.0, 0.0, 0.0)) -> None:
        self.geo = geo
        self.home_alt = home_alt  # home's AMSL altitude now: what relative altitudes count from
        # the local NED frame's origin (where the vehicle started, as LOCAL_POSITION_NED
        # counts) in the world's ENU frame; the two frames' axes differ by the Earth's
        # curvature between the origins, under 1 mm over a 5 m setpoint 1 km away
        self.local_origin = local_origin
        self.system = system
        self.sticks: Sticks | None = None
        self.offboard: Trajectory | AttitudeTarget | None = None
        self.target: TargetReport | None = None
        self.target_seq = 0  # FOLLOW_TARGET reports taken (a new one is a new measurement)
        self.ignored = 0  # messages for another vehicle, or that say nothing simulated

    def take(self, msg, t: float, s: State) -> None:
        """Keep ``msg`` (one of :data:`MESSAGES`) received at simulated time ``t``; ``s`` is
        the vehicle's state (offsets and body frames count from it)."""
        name = msg.get_type()
        target = getattr(msg, "target_system", getattr(msg, "target", self.system))
        if name != "FOLLOW_TARGET" and target not in (0, self.system):
            self.ignored += 1
            return
        got = {"MANUAL_CONTROL": _sticks, "SET_POSITION_TARGET_LOCAL_NED": self._local,
               "SET_POSITION_TARGET_GLOBAL_INT": self._global,
               "SET_ATTITUDE_TARGET": _attitude, "FOLLOW_TARGET": self._report}[name](msg, t, s)
        if got is None:
            self.ignored += 1
        elif isinstance(got, Sticks):
            self.sticks = got
        elif isinstance(got, TargetReport):
            self.target = got
            self.target_seq += 1
        else:
            self.offboard = got

    def age(self, what: str, t: float) -> float:
        """Seconds since the latest ``sticks`` / ``offboard`` / ``target`` (inf: never)."""
        x = getattr(self, what)
        return math.inf if x is None else t - x.t

    # -- parsing ------------------------------------------------------------------------------
    def _local(self, msg, t: float, s: State) -> Trajectory | None:
        frame = int(msg.coordinate_frame)
        if frame not in _LOCAL_FRAMES:
            return None
        mask = int(msg.type_mask)
        n, e, d = (math.nan if mask & b else float(v) for v, b in zip((msg.x, msg.y, msg.z),
                                                                       _POS, strict=True))
        vn, ve, vd = _masked((msg.vx, msg.vy, msg.vz), mask, _VEL)
        if frame in _BODY_FRAMES:  # forward / right / down -> north / east / down
            n, e = _turn(n, e, s.yaw)
            vn, ve = _turn(vn, ve, s.yaw)
        pos = (e, n, -d)
        if frame in _OFFSET_FRAMES:
            pos = (pos[0] + s.x, pos[1] + s.y, pos[2] + s.z)
        else:  # MAV_FRAME_LOCAL_NED: from where the vehicle started
            o = self.local_origin
            pos = (pos[0] + o[0], pos[1] + o[1], pos[2] + o[2])
        return _trajectory(msg, t, pos, (ve, vn, -vd), mask)

    def _global(self, msg, t: float, s: State) -> Trajectory | None:
        frame = int(msg.coordinate_frame)
        if frame not in _GLOBAL_FRAMES:
            return None
        mask = int(msg.type_mask)
        o = self.geo.origin
        x = y = z = math.nan
        if not mask & (_POS[0] | _POS[1]):
            x, y, _ = self.geo.enu(msg.lat_int / 1e7, msg.lon_int / 1e7, o.alt)
        if not mask & _POS[2]:
            base = self.home_alt() if frame in _RELATIVE_FRAMES else 0.0
            z = float(msg.alt) + base - o.alt
        vn, ve, vd = _masked((msg.vx, msg.vy, msg.vz), mask, _VEL)
        return _trajectory(msg, t, (x, y, z), (ve, vn, -vd), mask)

    def _report(self, msg, t: float, s: State) -> TargetReport | None:
        pos = vel = None
        lat, lon = msg.lat / 1e7, msg.lon / 1e7
        if msg.est_capabilities & 1 and abs(lat) <= 90.0 and abs(lon) <= 180.0 and \
                (lat or lon):  # bit 0: POS
            x, y, _ = self.geo.enu(lat, lon, self.geo.origin.alt)
            z = float(msg.alt) - self.geo.origin.alt if math.isfinite(msg.alt) else s.z
            pos = (x, y, z)
        v = [float(c) for c in msg.vel]
        if all(math.isfinite(c) for c in v):  # PX4 takes a finite velocity whatever the bits
            vel = (v[1], v[0], -v[2])
        if pos is None and vel is None:
            return None
        return TargetReport(t, pos, vel)


def _sticks(msg, t: float, s: State) -> Sticks | None:
    axes = [int(v) for v in (msg.x, msg.y, msg.z, msg.r)]
    if any(a == INT16_UNUSED for a in axes):
        return None
    x, y, z, r = (max(-1000, min(1000, a)) for a in axes)
    # PX4 reads z 0..1000 as the throttle stick (500: centred)
    return Sticks(t, x / 1000.0, y / 1000.0, max(0.0, z / 1000.0), r / 1000.0)


def _attitude(msg, t: float, s: State) -> AttitudeTarget | None:
    mask = int(msg.type_mask)
    roll = pitch = yaw = thrust = math.nan
    if not mask & M.ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE:
        roll, pitch, yaw = euler(*(float(c) for c in msg.q))
    if not mask & M.ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE:
        thrust = min(max(float(msg.thrust), 0.0), 1.0)
    if not all(math.isfinite(v) for v in (roll, pitch, yaw)):
        return None  # body rates alone are not simulated
    return AttitudeTarget(t, roll, pitch, yaw, thrust)


def _trajectory(msg, t: float, pos: Vec3, vel: Vec3, mask: int) -> Trajectory | None:
    yaw = math.nan if mask & M.POSITION_TARGET_TYPEMASK_YAW_IGNORE else float(msg.yaw)
    rate = math.nan if mask & M.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE else \
        float(msg.yaw_rate)
    if not any(math.isfinite(v) for v in (*pos, *vel)):
        return None  # accelerations alone are not simulated
    return Trajectory(t, pos, vel, yaw, rate)


def _masked(values, mask: int, bits) -> Vec3:
    a, b, c = (math.nan if mask & bit else float(v) for v, bit in zip(values, bits, strict=True))
    return a, b, c


def _turn(forward: float, right: float, heading: float) -> tuple[float, float]:
    """Body forward / right -> north / east at ``heading`` (radians from north)."""
    c, s = math.cos(heading), math.sin(heading)
    return forward * c - right * s, forward * s + right * c


def euler(w: float, x: float, y: float, z: float) -> tuple[float, float, float]:
    """Roll, pitch, yaw (radians; yaw from north, clockwise) of a NED attitude quaternion."""
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw
