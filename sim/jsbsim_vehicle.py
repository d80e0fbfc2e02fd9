"""What the two JSBSim airframes share: one executive and its property nodes, the state read
back from it, the wind, the terrain fed to it under the vehicle, and the checks of a lost
airframe every vehicle makes first. :mod:`sim.multirotor` and :mod:`sim.fixed_wing` add their
airframe's controller (``command``, ``step``, the rest of ``reset`` and of ``health``).
"""

from __future__ import annotations

import math
from abc import abstractmethod

from planner.world import Origin
from sim import fdm as jsb
from sim.fdm import FT
from sim.vehicle import IDLE, GeoFrame, Limits, Setpoint, State, Terrain, Vec3, Vehicle

CALM = (0.0, 0.0, "none", 0)  # east, north (m/s), turbulence, seed


class JsbsimVehicle(Vehicle):
    """A :class:`sim.vehicle.Vehicle` flown in JSBSim's aircraft ``model``."""

    model: str  # the JSBSim aircraft flown
    ROLL_LOST_DEG: float  # roll beyond which the airframe is out of control
    PITCH_LOST_DEG: float

    def __init__(self, origin: Origin | None, limits: Limits, dt: float, outer_every: int,
                 terrain: Terrain | None) -> None:
        self.origin = origin or Origin()
        self.geo = GeoFrame(self.origin)
        self.limits = limits
        self.dt = dt
        self.outer_every = max(1, int(outer_every))  # steps per run of the outer loops
        self.terrain = terrain
        self.state = State()
        self._fdm = jsb.load_aircraft(self.model, dt)
        self._bind()
        self._fresh = True
        self._setpoint = Setpoint(IDLE)
        self._wind: tuple[float, float, str, int] = CALM

    # -- JSBSim plumbing -----------------------------------------------------------------
    def _bind(self) -> jsb.Nodes:
        """Cache the property nodes both airframes use; returns the nodes for a subclass's."""
        n = jsb.Nodes(self._fdm)
        g = n.get
        self._lat, self._lon, self._hsl = (g("position/lat-geod-deg"),
                                           g("position/long-gc-deg"), g("position/h-sl-ft"))
        self._hagl = g("position/h-agl-ft")
        self._vn, self._ve, self._vd = (g("velocities/v-north-fps"), g("velocities/v-east-fps"),
                                        g("velocities/v-down-fps"))
        self._phi, self._theta, self._psi = (g("attitude/phi-rad"), g("attitude/theta-rad"),
                                             g("attitude/psi-rad"))
        self._vt = g("velocities/vtrue-fps")
        self._wow = g("gear/wow")
        self._simt = g("simulation/sim-time-sec")
        s = n.set
        self._terrain_ft = s("position/terrain-elevation-asl-ft")
        self._ail, self._ele, self._rud = (s("fcs/aileron-cmd-norm"), s("fcs/elevator-cmd-norm"),
                                           s("fcs/rudder-cmd-norm"))
        self._thr = s("fcs/throttle-cmd-norm")
        self._run = self._fdm.run
        return n

    def _start_over(self, x: float, y: float) -> float:
        """The first part of every reset: an executive that has not flown yet, its initial
        position over ENU (x, y) with the terrain there; returns the ground height at (x, y)
        (metres above home). The caller sets the rest of the initial conditions."""
        # JSBSim's logger is per thread: the thread that flies may not be the one that built
        # the vehicle, and run_ic() logs (the c172x's CSV output it may not open)
        jsb.quiet()
        if not self._fresh:  # a new executive: a used one does not repeat itself bit for bit
            self._fdm = jsb.load_aircraft(self.model, self.dt)
            self._bind()
        self._fresh = False
        fdm = self._fdm
        lat, lon, _ = self.geo.geodetic(x, y, 0.0)
        fdm["ic/lat-geod-deg"] = lat
        fdm["ic/long-gc-deg"] = lon
        ground = self.terrain(x, y) if self.terrain else 0.0
        fdm["ic/terrain-elevation-ft"] = (self.origin.alt + ground) / FT
        return ground

    def _position(self) -> Vec3:
        """ENU position now, for the outer loops; tells JSBSim the terrain height under it."""
        x, y, z = self.geo.enu(self._lat(), self._lon(), self._hsl() * FT)
        if self.terrain is not None:
            self._terrain_ft((self.origin.alt + self.terrain(x, y)) / FT)
        return x, y, z

    # -- interface -------------------------------------------------------------------------
    def read(self) -> State:
        s = self.state
        s.t = self._simt() - self._t0
        s.lat, s.lon = self._lat(), self._lon()
        s.alt = self._hsl() * FT
        s.x, s.y, s.z = self.geo.enu(s.lat, s.lon, s.alt)
        s.vn, s.ve, s.vu = self._vn() * FT, self._ve() * FT, -self._vd() * FT
        s.roll, s.pitch, s.yaw = self._phi(), self._theta(), self._psi()
        s.airspeed = self._vt() * FT
        s.h_agl = self._hagl() * FT
        s.on_ground = self._wow() > 0.5
        s.armed = self._armed_now()
        return s

    @property
    def throttle(self) -> float:
        """The throttle command (0..1; a multicopter's collective): what the motors run at."""
        return float(self._fdm["fcs/throttle-cmd-norm"])

    @abstractmethod
    def _armed_now(self) -> bool:
        """The armed flag of the state just read (its other fields are up to date)."""

    def health(self) -> str | None:
        s = self.state
        if not s.finite():
            return "non-finite state (the dynamics diverged)"
        if abs(s.roll) > math.radians(self.ROLL_LOST_DEG) or \
                abs(s.pitch) > math.radians(self.PITCH_LOST_DEG):
            return (f"lost attitude control (roll {math.degrees(s.roll):.0f} deg, "
                    f"pitch {math.degrees(s.pitch):.0f} deg)")
        return self._contact(s)

    @abstractmethod
    def _contact(self, s: State) -> str | None:
        """The airframe's own health checks (the ground, a stall), after the shared ones."""

    def set_wind(self, east: float, north: float, turbulence: str = "none",
                 seed: int = 0) -> None:
        """The wind from now on, also after the next :meth:`reset` (which starts the airframe
        in it)."""
        jsb.set_wind(self._fdm, east, north, turbulence, seed)
        self._wind = (float(east), float(north), turbulence, int(seed))

    def _apply_wind(self) -> None:
        """The wind last set, on an executive just initialised (JSBSim's initial conditions
        reset the atmosphere's wind)."""
        if self._wind != CALM:
            jsb.set_wind(self._fdm, *self._wind)
