"""PX4's follow-target mode (AUTO.FOLLOW_TARGET, after FlightTaskAutoFollowTarget and its
target estimator) as a setpoint law for :class:`sim.steered.SteeredGuidance`.

* The target: each FOLLOW_TARGET report (:mod:`sim.px4.setpoints`) corrects a constant-velocity
  estimate (PX4's alpha-beta gains from FLW_TGT_RS: a lower FLW_TGT_RS follows the reports
  more closely, and their noise with them); a reported velocity is blended in as it comes
  (a report repeated unchanged is not fused again). What is followed is that estimate
  through PX4's second-order filter (1 rad/s, damping 0.7). A velocity alone cannot place a
  target: until a position arrives the vehicle holds. Reports older than ``TARGET_TIMEOUT_S``
  are a lost target: the vehicle holds.
* Where to be: FLW_TGT_DST from the target at the orbit angle, FLW_TGT_HT above home
  (FLW_TGT_ALT_M 0, the mode simulated), facing the target. The orbit angle turns toward the
  target's course (known once it moves faster than ``COURSE_MIN_MPS``; north before) plus
  FLW_TGT_FA, clockwise from the course, at most FLW_TGT_MAX_VEL / FLW_TGT_DST rad/s (and no
  faster than the simulated airframe can turn on the circle, ``ORBIT_CENTRIPETAL``) and
  ``ORBIT_ACCEL`` / FLW_TGT_DST rad/s^2, the shorter way round (clockwise when both are as
  short). The vehicle first gets to the height,
  then follows with the target's velocity and the orbit's fed forward.
* Sticks, when a pilot sends them, adjust the follow height (throttle, 1.5 m/s), distance
  (pitch, 2 m/s) and angle (roll, clockwise, 1.5 rad/s at most FLW_TGT_MAX_VEL / distance),
  each only while the vehicle keeps up with the setting (within half a second of it), as PX4
  does. A parameter set in flight replaces the present setting.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from sim.px4.pilot import shaped
from sim.px4.setpoints import Inputs
from sim.vehicle import TRACK, Setpoint, State, Vec3

TARGET_TIMEOUT_S = 1.5
COURSE_MIN_MPS = 1.0  # the target's course is tracked above this speed (filtered and not)
FILTER_W, FILTER_DAMPING = 1.0, 0.7071  # rad/s, the second-order filter of the target
ORBIT_ACCEL = 2.0  # m/s^2 along the orbit
# m/s^2 toward the target the orbit may ask for: PX4's airframes tilt 45 degrees, the simulated
# F450 30 (5.7 m/s^2 in all); half of that is left for the target's own motion
ORBIT_CENTRIPETAL = 2.8
FUSE_EVERY_S = (0.5, 0.1)  # PX4's estimator: position, velocity fusions at most this often
ALT_FIRST_M = 3.0  # farther than this from the follow height: get to it first
HEIGHT_RATE, DISTANCE_RATE, ANGLE_RATE = 1.5, 2.0, 1.5  # full-stick adjustments
KEEP_UP_S = 0.5  # adjust only while the vehicle is within this much of the setting
HEIGHT_RANGE, DISTANCE_RANGE = (1.0, 150.0), (1.0, 100.0)


class FollowTarget:
    """The follow-target setpoint law (see the module docstring); ``home_z`` is home's height
    in the ENU frame (what FLW_TGT_HT counts from)."""

    def __init__(self, inputs: Inputs, params: Mapping[str, float], home_z: float,
                 s: State) -> None:
        self.inputs, self.params, self.home_z = inputs, params, home_z
        self._settings = self._from_params()
        self.angle, self.distance, self.height = self._settings
        self.orbit = 0.0  # radians clockwise from north, target -> vehicle
        self.course = 0.0
        self._pos: Vec3 | None = None  # the target's estimate at _t_est
        self._vel: Vec3 = (0.0, 0.0, 0.0)
        self._t_est = self._t_pos = -math.inf  # the estimate's time, the last position fused
        self._filtered: tuple[list[float], list[float]] | None = None  # position, velocity
        self._rate = 0.0  # of the orbit angle, rad/s
        self._last_meas: list = [(None, -math.inf), (None, -math.inf)]  # position, velocity
        self._seq = inputs.target_seq
        self._t = s.t
        self._hold = (s.x, s.y, s.z)
        self._yaw = s.yaw

    def _from_params(self) -> tuple[float, float, float]:
        p = self.params
        return math.radians(p["FLW_TGT_FA"]), p["FLW_TGT_DST"], p["FLW_TGT_HT"]

    # -- the target ------------------------------------------------------------------------------
    def _estimate(self, t: float) -> tuple[Vec3, Vec3] | None:
        inp = self.inputs
        if inp.target_seq != self._seq and inp.target is not None:
            self._seq = inp.target_seq
            r = inp.target
            self._correct(r.t, self._fusable(r.t, r.position, 0), self._fusable(r.t, r.velocity, 1))
        if self._pos is None or inp.age("target", t) > TARGET_TIMEOUT_S:
            return None
        dt = t - self._t_est
        p, v = self._pos, self._vel
        return (p[0] + v[0] * dt, p[1] + v[1] * dt, p[2] + v[2] * dt), v

    def _fusable(self, t: float, meas: Vec3 | None, kind: int) -> Vec3 | None:
        """``meas`` when PX4's estimator fuses it: a new value (MAVSDK repeats the last report),
        at most every ``FUSE_EVERY_S`` (a repeat once twice that has passed)."""
        last, at = self._last_meas[kind]
        if meas is None or (meas == last and t - at <= 2 * FUSE_EVERY_S[kind]) or \
                t - at < FUSE_EVERY_S[kind]:
            return None
        self._last_meas[kind] = (meas, t)
        return meas

    def _correct(self, t: float, pos: Vec3 | None, vel: Vec3 | None) -> None:
        """Fuse a report: PX4's estimator gains from FLW_TGT_RS (position 1 - RS, the
        velocity from the position innovation over the time since the last position fusion,
        a reported velocity slightly less than the position)."""
        if pos is None and vel is None:
            return
        if self._pos is None:
            if pos is not None:
                self._pos, self._vel = pos, vel or (0.0, 0.0, 0.0)
                self._t_est = self._t_pos = t
            return
        beta = min(max(self.params["FLW_TGT_RS"], 0.1), 1.0) ** (1.0 / 3.0)
        dt = t - self._t_est
        p = [q + v * dt for q, v in zip(self._pos, self._vel, strict=True)]
        v = list(self._vel)
        if pos is not None:
            g, h = 1.0 - beta ** 3, 1.5 * (1.0 - beta) ** 2 * (1.0 + beta)
            since = min(max(t - self._t_pos, 1e-3), 20.0)
            for i in range(3):
                r = pos[i] - p[i]
                p[i] += g * r
                v[i] += h * r / since
            self._t_pos = t
        if vel is not None:
            g = 1.0 - (0.9 * beta) ** 2
            v = [c + g * (m - c) for c, m in zip(v, vel, strict=True)]
        self._pos, self._vel, self._t_est = (p[0], p[1], p[2]), (v[0], v[1], v[2]), t

    # -- the law -----------------------------------------------------------------------------------
    def __call__(self, s: State) -> Setpoint:
        dt = max(0.0, s.t - self._t)
        self._t = s.t
        settings = self._from_params()
        if settings != self._settings:  # a parameter set in flight: the new setting
            self._settings = settings
            self.angle, self.distance, self.height = settings
        est = self._estimate(s.t)
        if est is None:
            self._filtered = None
            return Setpoint(TRACK, self._hold, velocity=(0.0, 0.0, 0.0), yaw=self._yaw)
        (tx, ty, _), (tve, tvn, _) = self._filter(est, dt)
        dx, dy = s.x - tx, s.y - ty
        rates = self._sticks(s, dx, dy, dt)
        if min(math.hypot(tve, tvn), math.hypot(est[1][0], est[1][1])) >= COURSE_MIN_MPS:
            self.course = math.atan2(tve, tvn)
        w = self._turn_orbit(dt)
        se, cn = math.sin(self.orbit), math.cos(self.orbit)
        z = self.home_z + self.height
        if math.hypot(dx, dy) > 1.0:
            self._yaw = math.atan2(-dx, -dy)
        self._hold = (s.x, s.y, z)
        if abs(z - s.z) > ALT_FIRST_M:  # the height first
            return Setpoint(TRACK, (math.nan, math.nan, z), velocity=(0.0, 0.0, math.nan),
                            yaw=self._yaw)
        d, d_rate, h_rate = self.distance, rates[0], rates[1]
        ve = tve + d * w * cn + d_rate * se
        vn = tvn - d * w * se + d_rate * cn
        return Setpoint(TRACK, (tx + d * se, ty + d * cn, z), velocity=(ve, vn, h_rate),
                        yaw=self._yaw)

    def _filter(self, est: tuple[Vec3, Vec3], dt: float) -> tuple[Vec3, Vec3]:
        """PX4's second-order filter of the target's position and velocity."""
        if self._filtered is None:
            self._filtered = (list(est[0]), list(est[1]))
        else:
            p, v = self._filtered
            w2, c = FILTER_W * FILTER_W, 2.0 * FILTER_DAMPING * FILTER_W
            for i in range(3):
                a = w2 * (est[0][i] - p[i]) + c * (est[1][i] - v[i])
                v[i] += a * dt
                p[i] += v[i] * dt
        p, v = self._filtered
        return (p[0], p[1], p[2]), (v[0], v[1], v[2])

    def _turn_orbit(self, dt: float) -> float:
        """Turn the orbit angle toward the course plus the follow angle, rate and acceleration
        limited (it brakes in time); its rate, rad/s."""
        d = max(self.distance, 0.1)
        top = min(self.params["FLW_TGT_MAX_VEL"] / d, math.sqrt(ORBIT_CENTRIPETAL / d))
        acc = ORBIT_ACCEL / d
        err = math.remainder(self.course + self.angle - self.orbit, 2.0 * math.pi)
        want = math.copysign(min(top, math.sqrt(2.0 * acc * abs(err))), err)
        step = acc * dt
        self._rate = min(max(want, self._rate - step), self._rate + step)
        self.orbit += self._rate * dt
        return self._rate

    def _sticks(self, s: State, dx: float, dy: float, dt: float) -> tuple[float, float]:
        """Apply the pilot's adjustments (when sticks are fresh); (distance, height) rates."""
        k = self.inputs.sticks
        if k is None or self.inputs.age("sticks", s.t) > self.params["COM_RC_LOSS_T"]:
            return 0.0, 0.0
        dz = self.params["MPC_HOLD_DZ"]
        h_rate = d_rate = 0.0
        if abs(self.home_z + self.height - s.z) < HEIGHT_RATE * KEEP_UP_S:
            h_rate = HEIGHT_RATE * shaped(2.0 * k.throttle - 1.0, dz)
            self.height = min(max(self.height + h_rate * dt, HEIGHT_RANGE[0]), HEIGHT_RANGE[1])
        if abs(math.hypot(dx, dy) - self.distance) < DISTANCE_RATE * KEEP_UP_S:
            d_rate = DISTANCE_RATE * shaped(k.pitch, dz)
            self.distance = min(max(self.distance + d_rate * dt, DISTANCE_RANGE[0]),
                                DISTANCE_RANGE[1])
        measured = math.atan2(dx, dy)
        if abs(math.remainder(measured - self.orbit, 2.0 * math.pi)) < ANGLE_RATE * KEEP_UP_S:
            top = min(ANGLE_RATE, self.params["FLW_TGT_MAX_VEL"] / max(self.distance, 0.1))
            self.angle = math.remainder(self.angle + top * shaped(k.roll, dz) * dt, 2.0 * math.pi)
        return d_rate, h_rate
