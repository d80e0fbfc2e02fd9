"""The simulated PX4's home position (PX4's commander ``HomePosition``).

Disarmed on the ground, home follows the vehicle: it is where it stands (the scenario's start,
a mission's takeoff point once the mission is uploaded, where it last landed). Arming sets it
where the vehicle is; a mission flown from the ground sets it where that flight starts (the
simulator starts it there). MAV_CMD_DO_SET_HOME with param1 = 1 sets it where the vehicle is
now; with a position, there, and such a manual home is kept through arming until the next
DO_SET_HOME, as PX4 keeps it. Relative altitudes, the takeoff altitude, RTL_RETURN_ALT and the
return to launch count from home; HOME_POSITION reports it.

The local NED frame (LOCAL_POSITION_NED, ODOMETRY, HOME_POSITION's x/y/z) has its origin
where the vehicle stood when it started, as PX4's estimator takes its first position for it
(GPS_GLOBAL_ORIGIN reports it): the scenario's start, not the world's origin.
"""

from __future__ import annotations

import math

import numpy as np

from flight.home import Home, home_at, scenario_start, vehicle_home
from flight.mission import MissionItem
from planner.scenario import Scenario
from planner.world import Origin
from sim.vehicle import GeoFrame


class VehicleHome:
    """Where home is, and what it will be for a mission flown from the ground."""

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self._armed: Home | None = None  # set when the vehicle armed or a flight started
        self._manual: Home | None = None  # set by DO_SET_HOME with a position
        self.local_origin = home_at(scenario.world, *scenario_start(scenario))
        self._local = GeoFrame(Origin(*self.local_origin))

    def local_ned(self, lat: float, lon: float, alt: float) -> tuple[float, float, float]:
        """A position in the local NED frame (metres north, east, down of its origin)."""
        e, n, u = self._local.enu(lat, lon, alt)
        return n, e, -u

    @property
    def manual(self) -> bool:
        return self._manual is not None

    def position(self, standing: tuple[float, float]) -> Home:
        """Home now, the vehicle standing (or last parked) at ENU ``standing``."""
        if self._manual is not None:
            return self._manual
        if self._armed is not None:
            return self._armed
        return home_at(self.scenario.world, *standing)

    def for_flight(self, items: tuple[MissionItem, ...], standing: tuple[float, float],
                   on_ground: bool) -> Home:
        """The home ``items`` are flown against: from the ground, where that flight starts
        (its takeoff point, else where the vehicle stands) unless home was set by hand; in
        the air, home as it is."""
        if self._manual is not None or not on_ground:
            return self.position(standing)
        return vehicle_home(items, self.scenario, standing)

    def arm(self, at: Home) -> None:
        """Armed, or a flight from the ground started, at ``at`` (kept when set by hand)."""
        self._armed = at

    def disarm(self) -> None:
        """Disarmed: home follows the vehicle again (unless set by hand)."""
        self._armed = None

    def set(self, lat: float, lon: float, alt: float) -> tuple[bool, str]:
        """DO_SET_HOME at a position (degrees, AMSL metres); False and why when it is not
        one inside the scenario's world."""
        if not all(math.isfinite(v) for v in (lat, lon, alt)) or \
                not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
            return False, f"set home: ({lat:g}, {lon:g}, {alt:g}) is not a position"
        w = self.scenario.world
        x, y, _ = w.from_geodetic(np.array([[lat, lon, alt]]))[0]
        if not w.in_bounds(np.array([x, y, 0.0][:w.ndim]))[0]:
            return False, (f"set home: ({lat:.7f}, {lon:.7f}) is outside the scenario's world "
                           f"(at x {x:.0f} m, y {y:.0f} m)")
        self._manual = (float(lat), float(lon), float(alt))
        return True, ""

    def set_here(self, here: Home, armed: bool) -> None:
        """DO_SET_HOME param1 = 1: home where the vehicle is (disarmed, it follows the
        vehicle from there); no longer a manual home, as in PX4."""
        self._manual = None
        self._armed = here if armed else None
