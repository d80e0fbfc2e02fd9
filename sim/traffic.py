"""The scenario's moving obstacles in simulated time: where each is, what the vehicle's sensor
sees, and the ADSB_VEHICLE traffic reports the simulated PX4 sends for them.

Time: ``t`` is seconds since the vehicle armed for the flight (``t = 0`` is the arming,
docs/formats.md §3 "Moving obstacles"); the kinematics are :class:`planner.moving.MovingObstacle`'s.
The position reported for an obstacle is its reference point: ``path[0]`` moved by its offset
(its track's point at ``t``), at the height of the path (a 2-D path: the middle of the shape's
vertical extent, or the ground for a shape without one).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from sim.vehicle import GeoFrame

# ADSB_VEHICLE.flags of a report that carries everything the simulator knows (common.xml
# ADSB_FLAGS); the emitter is an unmanned aerial vehicle (ADSB_EMITTER_TYPE)
FLAGS = (mavlink.ADSB_FLAGS_VALID_COORDS | mavlink.ADSB_FLAGS_VALID_ALTITUDE |
         mavlink.ADSB_FLAGS_VALID_HEADING | mavlink.ADSB_FLAGS_VALID_VELOCITY |
         mavlink.ADSB_FLAGS_VALID_CALLSIGN)
EMITTER = mavlink.ADSB_EMITTER_TYPE_UAV
SQUAWK_VFR = 1200  # the code a traffic report carries when no controller assigned one


def reference_height(ob) -> float:
    """The height (ENU z) of an obstacle's reported reference point when its path is 2-D."""
    shape = ob.shape
    z = getattr(shape, "z", None)
    if z is not None:
        return 0.5 * (float(z[0]) + float(z[1]))
    if shape.kind == "sphere" and len(shape.center) == 3:
        return float(shape.center[2])
    if shape.kind == "box" and len(shape.min) == 3:
        return 0.5 * (float(shape.min[2]) + float(shape.max[2]))
    return 0.0


class Traffic:
    """The moving obstacles of a scenario at simulated time (see the module docstring)."""

    def __init__(self, moving: Sequence, geo: GeoFrame, sensor_range: float) -> None:
        self.moving = tuple(moving)
        self.geo = geo
        self.sensor_range = float(sensor_range)
        self._p0 = np.array([_start(ob) for ob in self.moving]).reshape(-1, 3)

    def __len__(self) -> int:
        return len(self.moving)

    def positions(self, t: float) -> np.ndarray:
        """(k, 3) ENU reference points of every obstacle at ``t``."""
        if not self.moving:
            return np.zeros((0, 3))
        return self._p0 + np.array([np.asarray(ob.offset(t), dtype=float).reshape(3)
                                    for ob in self.moving])

    def velocities(self, t: float) -> np.ndarray:
        """(k, 3) ENU velocities, m/s."""
        if not self.moving:
            return np.zeros((0, 3))
        return np.array([np.asarray(ob.velocity(t), dtype=float).reshape(3)
                         for ob in self.moving])

    def clearance(self, points: np.ndarray, t: float | np.ndarray) -> np.ndarray:
        """(n,) distance of each point (n, 3) to the nearest obstacle's surface at ``t``
        (scalar or (n,)); inf without obstacles."""
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        out = np.full(len(pts), math.inf)
        for ob in self.moving:
            out = np.minimum(out, ob.distance(pts, t))
        return out

    def nearest(self, point: np.ndarray, t: float) -> tuple[float, str]:
        """(distance, name) of the obstacle nearest ``point`` at ``t``."""
        p = np.asarray(point, dtype=float).reshape(1, 3)
        best = (math.inf, "")
        for k, ob in enumerate(self.moving, start=1):
            d = float(ob.distance(p, t)[0])
            if d < best[0]:
                best = (d, ob.name or f"moving #{k}")
        return best

    def sensed(self, point: np.ndarray, t: float) -> list[int]:
        """Indices of the obstacles the vehicle's sensor sees from ``point`` at ``t``: those
        whose surface is within ``sensor_range``."""
        p = np.asarray(point, dtype=float).reshape(1, 3)
        return [k for k, ob in enumerate(self.moving)
                if float(ob.distance(p, t)[0]) <= self.sensor_range]

    def adsb(self, t: float, home_alt: float | None = None) -> list:
        """One ADSB_VEHICLE per obstacle at ``t`` (geometric altitude AMSL; heading and
        speeds from its velocity)."""
        out = []
        pos, vel = self.positions(t), self.velocities(t)
        for ob, p, v in zip(self.moving, pos, vel, strict=True):
            lat, lon, alt = self.geo.geodetic(float(p[0]), float(p[1]), float(p[2]))
            hdg = math.degrees(math.atan2(v[0], v[1])) % 360.0
            name = (ob.name or f"M{ob.icao:06X}")[:8].encode()
            out.append(mavlink.MAVLink_adsb_vehicle_message(
                int(ob.icao), round(lat * 1e7), round(lon * 1e7),
                mavlink.ADSB_ALTITUDE_TYPE_GEOMETRIC, round(alt * 1000.0),
                round(hdg * 100.0) % 36000, min(round(math.hypot(v[0], v[1]) * 100.0), 65535),
                max(-32768, min(32767, round(v[2] * 100.0))), name, EMITTER, 0, FLAGS,
                SQUAWK_VFR))
        return out


def traffic_of(scenario, geo: GeoFrame) -> Traffic | None:
    """The scenario's moving obstacles as :class:`Traffic`, or None when it has none."""
    moving = getattr(scenario, "moving", ())
    if not moving:
        return None
    return Traffic(moving, geo, scenario.mission.sensor_range)


def _start(ob) -> tuple[float, float, float]:
    p = np.asarray(ob.path, dtype=float)
    z = float(p[0, 2]) if p.shape[1] == 3 else reference_height(ob)
    return float(p[0, 0]), float(p[0, 1]), z
