"""The simulated vehicle's small interface, shared by the multirotor and the fixed-wing.

A vehicle owns one JSBSim executive and its own inner controller. It is driven in two
separate, cheap calls so that any loop (``sim.flight.fly`` or the MAVLink endpoint) can own
the clock:

* ``vehicle.command(setpoint)`` says where to go (a :class:`Setpoint`, normally from
  :class:`sim.guidance.MissionGuidance`); it costs nothing and may be called at any rate;
* ``vehicle.step(n)`` advances the dynamics by ``n * vehicle.dt`` seconds, running the
  controller toward the last setpoint;
* ``vehicle.read()`` refreshes and returns :class:`State` (ENU, geodetic, velocity, attitude).

ENU is the scenario's frame: x east and y north on the tangent plane at home, z the altitude
above home (altitude, not the tangent-plane "up", so heights stay right over kilometres).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass

from planner.obstacles import Hill
from planner.world import Origin, World

# Setpoint modes, after PX4's position-setpoint types
IDLE = "idle"  # on the ground, motors off
TAKEOFF = "takeoff"  # climb to target's altitude (multirotor: straight up where it stands)
GOTO = "goto"  # fly the leg previous -> target (a fixed-wing: and on, or onto the next leg)
LOITER = "loiter"  # hold at target (multirotor) or circle it clockwise at ``radius``
# (fixed-wing: joining the circle on its tangent from ``previous`` when given)
LAND = "land"  # multirotor: go above target, descend, touch down; fixed-wing: approach and land
MODES = (IDLE, TAKEOFF, GOTO, LOITER, LAND)

G = 9.80665

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class Setpoint:
    """Where the vehicle should go; PX4's setpoint triplet (previous, current, next)."""

    mode: str
    target: Vec3 = (0.0, 0.0, 0.0)  # ENU metres
    previous: Vec3 | None = None  # start of the leg; None: from where the vehicle is
    next: Vec3 | None = None  # end of the following leg (corner speed, turn anticipation)
    speed: float = 0.0  # m/s along the leg; 0 = the vehicle's cruise speed
    # fixed-wing: LOITER's circle; GOTO's turn onto the leg to ``next`` (0: none, fly on)
    radius: float = 0.0
    accept: float = 0.0  # the guidance moves on within this distance of target (corner speed)


@dataclass(frozen=True)
class Limits:
    """What the vehicle may do: the scenario's v_max plus airframe limits (PX4 defaults)."""

    v_max: float = 12.0  # ground speed cap, m/s (scenario's Eq. 21)
    cruise: float = 10.0  # default speed along legs, m/s
    climb: float = 3.0  # m/s (PX4 MPC_Z_VEL_MAX_UP)
    sink: float = 1.5  # m/s (PX4 MPC_Z_VEL_MAX_DN)
    tilt_deg: float = 30.0  # multirotor tilt / fixed-wing bank limit
    land_speed: float = 0.7  # m/s final descent (PX4 MPC_LAND_SPEED)
    takeoff_speed: float = 1.5  # m/s (PX4 MPC_TKO_SPEED)


@dataclass(slots=True)
class State:
    """The vehicle's state at time ``t`` (seconds since reset); mutated in place by read()."""

    t: float = 0.0
    x: float = 0.0  # ENU metres
    y: float = 0.0
    z: float = 0.0  # altitude above home, metres
    lat: float = 0.0  # degrees
    lon: float = 0.0
    alt: float = 0.0  # metres AMSL
    ve: float = 0.0  # m/s east, north, up
    vn: float = 0.0
    vu: float = 0.0
    roll: float = 0.0  # radians
    pitch: float = 0.0
    yaw: float = 0.0  # true heading, radians, 0 north, clockwise
    airspeed: float = 0.0  # true airspeed, m/s
    h_agl: float = 0.0  # height of the centre of gravity above the ground, metres
    on_ground: bool = True
    armed: bool = False

    @property
    def enu(self) -> Vec3:
        return (self.x, self.y, self.z)

    @property
    def ground_speed(self) -> float:
        return math.hypot(self.ve, self.vn)

    def finite(self) -> bool:
        return math.isfinite(self.x + self.y + self.z + self.ve + self.vn + self.vu
                             + self.roll + self.pitch + self.yaw)


class Vehicle(ABC):
    """One simulated airframe: JSBSim dynamics plus the controller that follows setpoints."""

    kind: str  # "multirotor" | "fixed-wing"
    dt: float  # seconds per step
    state: State
    limits: Limits

    @abstractmethod
    def reset(self, position: Vec3, heading_deg: float = 0.0,
              speed: float | None = None) -> State:
        """Start again at ENU ``position`` (multirotor: on the ground below it; fixed-wing:
        flying at its altitude and airspeed ``speed``) heading ``heading_deg`` (true), in the
        wind last set."""

    @abstractmethod
    def command(self, setpoint: Setpoint) -> None:
        """Follow ``setpoint`` from the next step on."""

    @abstractmethod
    def step(self, n: int = 1) -> None:
        """Advance the dynamics and the controller by ``n`` steps of ``dt``."""

    @abstractmethod
    def read(self) -> State:
        """Refresh :attr:`state` from the dynamics and return it."""

    @abstractmethod
    def health(self) -> str | None:
        """Why the airframe is lost (crashed, out of control), or None; call after read()."""

    @property
    @abstractmethod
    def landed(self) -> bool:
        """On the ground, at rest, motors off (after a landing or before takeoff)."""

    @abstractmethod
    def set_wind(self, east: float, north: float, turbulence: str = "none",
                 seed: int = 0) -> None:
        """Steady wind (m/s toward east and north) and Dryden turbulence of a MIL-F-8785C
        severity ("none", "light", "moderate", "severe"), seeded; kept across resets."""


# ---------------------------------------------------------------------------------------------
# WGS-84, as pymap3d and JSBSim use it
_A = 6378137.0
_F = 1.0 / 298.257223563
_E2 = _F * (2.0 - _F)


class GeoFrame:
    """Geodetic <-> scenario ENU in plain scalar arithmetic (the per-step hot path).

    Agrees with :meth:`planner.world.World.from_geodetic` / ``to_geodetic``: x, y are the
    tangent-plane coordinates at home of the point whose geodetic position is (lat, lon) on
    that plane, z = altitude - home altitude.
    """

    def __init__(self, origin: Origin) -> None:
        self.origin = origin
        p0, l0 = math.radians(origin.lat), math.radians(origin.lon)
        self._sp0, self._cp0 = math.sin(p0), math.cos(p0)
        self._sl0, self._cl0 = math.sin(l0), math.cos(l0)
        self._ecef0 = _ecef(p0, l0, origin.alt)
        sp, cp, sl, cl = self._sp0, self._cp0, self._sl0, self._cl0
        # rows: east, north, up unit vectors in ECEF
        self._r = ((-sl, cl, 0.0), (-sp * cl, -sp * sl, cp), (cp * cl, cp * sl, sp))

    def enu(self, lat: float, lon: float, alt: float) -> Vec3:
        """(lat deg, lon deg, alt m AMSL) -> ENU metres."""
        p, lam = math.radians(lat), math.radians(lon)
        sp, cp, sl, cl = math.sin(p), math.cos(p), math.sin(lam), math.cos(lam)
        n = _A / math.sqrt(1.0 - _E2 * sp * sp)
        x0, y0, z0 = self._ecef0
        dx, dy, dz = n * cp * cl - x0, n * cp * sl - y0, n * (1.0 - _E2) * sp - z0
        (ex, ey, _), (nx, ny, nz), (ux, uy, uz) = self._r
        # ecef(lat, lon, h) = ecef(lat, lon, 0) + h * normal(lat, lon): pick h on the plane u = 0
        nrm = (cp * cl, cp * sl, sp)
        u0 = ux * dx + uy * dy + uz * dz
        h = -u0 / (ux * nrm[0] + uy * nrm[1] + uz * nrm[2])
        dx, dy, dz = dx + h * nrm[0], dy + h * nrm[1], dz + h * nrm[2]
        return (ex * dx + ey * dy, nx * dx + ny * dy + nz * dz, alt - self.origin.alt)

    def geodetic(self, x: float, y: float, z: float) -> Vec3:
        """ENU metres -> (lat deg, lon deg, alt m AMSL), the inverse of :meth:`enu`."""
        (ex, ey, _), (nx, ny, nz), (ux, uy, uz) = self._r
        x0, y0, z0 = self._ecef0
        px, py, pz = x0 + ex * x + nx * y, y0 + ey * x + ny * y, z0 + nz * y
        lat, lon = _geodetic(px, py, pz)
        return (lat, lon, self.origin.alt + z)


def _ecef(p: float, lam: float, h: float) -> Vec3:
    sp, cp = math.sin(p), math.cos(p)
    n = _A / math.sqrt(1.0 - _E2 * sp * sp)
    return ((n + h) * cp * math.cos(lam), (n + h) * cp * math.sin(lam), (n * (1.0 - _E2) + h) * sp)


def _geodetic(x: float, y: float, z: float) -> tuple[float, float]:
    # Bowring's iteration converges to well below a micrometre in three rounds near the surface
    lam = math.atan2(y, x)
    r = math.hypot(x, y)
    p = math.atan2(z, r * (1.0 - _E2))
    for _ in range(4):
        sp = math.sin(p)
        n = _A / math.sqrt(1.0 - _E2 * sp * sp)
        p = math.atan2(z + _E2 * n * sp, r)
    return (math.degrees(p), math.degrees(lam))


Terrain = Callable[[float, float], float]


def terrain_of(world: World) -> Terrain | None:
    """The ground height (metres above home) at (x, y) made by the world's hills, or None for
    flat ground. Vehicles feed it to JSBSim as the terrain elevation under them."""
    hills = tuple((h.center[0], h.center[1], h.height, 2.0 * h.sigma * h.sigma)
                  for h in world.obstacles if isinstance(h, Hill))
    if not hills:
        return None
    exp = math.exp

    def ground(x: float, y: float) -> float:
        return max(h * exp(-((x - cx) ** 2 + (y - cy) ** 2) / s2) for cx, cy, h, s2 in hills)

    return ground


def heading_deg(dx: float, dy: float) -> float:
    """True heading (degrees, 0 north, clockwise) of an ENU direction."""
    return math.degrees(math.atan2(dx, dy)) % 360.0


def clip(v: float, lo: float, hi: float) -> float:
    """v limited to [lo, hi] (scalar, for the control loops)."""
    return lo if v < lo else hi if v > hi else v


def wrap_pi(a: float) -> float:
    """Angle wrapped to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi
