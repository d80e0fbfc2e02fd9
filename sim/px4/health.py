"""SYS_STATUS as PX4 fills it from its health report, and whether the vehicle may arm.

PX4 (src/modules/mavlink/streams/SYS_STATUS.hpp) reports a fixed list of components; for
each, the ``present`` bit when the component exists, the ``health`` bit when no arming
check or health check has an error or a warning about it (so a component that is absent
but not required reads healthy), and the ``enabled`` bit when it is present or unhealthy.
The simulated vehicle has perfect sensors: gyro, accelerometer, magnetometer, barometer and
GPS are present and healthy, as are the attitude and position estimates (AHRS, attitude
stabilisation, XY position control), the motors and the logger, and the fixed-wing's
airspeed sensor (differential pressure); there is no RC receiver and no parachute. The
battery is unhealthy below PX4's critical threshold.

MAV_SYS_STATUS_PREARM_CHECK is set, as PX4 sets it, when the vehicle could arm in its
present mode (:func:`armable`). The geofence (MAV_SYS_STATUS_GEOFENCE), which PX4 does not
report but ground stations watch (MAVProxy says "fence breach" when its health bit is
clear), is present and enabled when a fence is stored and healthy unless the vehicle is
outside it by PX4's rule.
"""

from __future__ import annotations

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from flight import mission as fm
from flight.geofence import Zone, fence_breach
from planner.errors import UserError
from sim.monitor import fences_from_items

S = mavlink  # the flags' names are pymavlink's (common.xml MAV_SYS_STATUS_SENSOR)
ALWAYS_PRESENT = (S.MAV_SYS_STATUS_SENSOR_3D_GYRO | S.MAV_SYS_STATUS_SENSOR_3D_ACCEL
                  | S.MAV_SYS_STATUS_SENSOR_3D_MAG | S.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
                  | S.MAV_SYS_STATUS_SENSOR_GPS | S.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
                  | S.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
                  | S.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL | S.MAV_SYS_STATUS_AHRS
                  | S.MAV_SYS_STATUS_LOGGING | S.MAV_SYS_STATUS_SENSOR_BATTERY)
REPORTED = (ALWAYS_PRESENT | S.MAV_SYS_STATUS_SENSOR_RC_RECEIVER
            | S.MAV_SYS_STATUS_RECOVERY_SYSTEM | S.MAV_SYS_STATUS_SENSOR_DIFFERENTIAL_PRESSURE)
AIRSPEED = S.MAV_SYS_STATUS_SENSOR_DIFFERENTIAL_PRESSURE


def sensor_words(kind: str, battery_critical: bool) -> tuple[int, int, int]:
    """(present, enabled, health) of the sensors and estimates, by PX4's rule (see the
    module docstring), geofence and pre-arm check aside."""
    present = ALWAYS_PRESENT | (AIRSPEED if kind == "fixed-wing" else 0)
    errors = S.MAV_SYS_STATUS_SENSOR_BATTERY if battery_critical else 0
    health = REPORTED & ~errors
    return present, present | (REPORTED & ~health), health


def armable(ap, battery_critical: bool) -> bool:
    """Whether PX4 would arm now (or could, when armed): not crashed, the battery above its
    critical level, and the mode one PX4 arms in (AUTO.MISSION only with a mission)."""
    if ap.crashed or battery_critical:
        return False
    return ap.mode != "AUTO.MISSION" or bool(ap.items)


class Health:
    """The SYS_STATUS sensor words of the vehicle ``ap`` (an :class:`Autopilot`)."""

    def __init__(self, ap) -> None:
        self.ap = ap
        self._fence_items: tuple = ()
        self._zones: list[Zone] = []

    def words(self, battery_critical: bool) -> tuple[int, int, int]:
        """(present, enabled, health) of onboard_control_sensors_*."""
        present, enabled, health = sensor_words(self.ap.kind, battery_critical)
        if self._fences_now():
            present |= S.MAV_SYS_STATUS_GEOFENCE
            enabled |= S.MAV_SYS_STATUS_GEOFENCE
        if not self.breaching():
            health |= S.MAV_SYS_STATUS_GEOFENCE
        if armable(self.ap, battery_critical):
            health |= S.MAV_SYS_STATUS_PREARM_CHECK
        return present, enabled, health

    def _fences_now(self) -> list[Zone]:
        items = self.ap.server.items(fm.FENCE)
        if items != self._fence_items:
            self._fence_items = items
            try:
                fences = fences_from_items(items, self.ap.geo) if items else []
            except UserError:  # not for a fence the upload check accepted
                fences = []
            self._zones = [f.zone for f in fences]
        return self._zones

    def breaching(self) -> bool:
        """The vehicle is outside every inclusion fence or inside an exclusion fence."""
        zones = self._fences_now()
        if not zones:
            return False
        s = self.ap.state
        return fence_breach(zones, np.array([s.x, s.y])) is not None
