"""The vehicle's state as the MAVLink messages PX4 fills from its estimator and sensors.

Pure functions of a :class:`sim.vehicle.State` (and the time, in microseconds of simulated
time since boot, as PX4 stamps its messages with ``hrt_absolute_time``), shared by the
endpoint's streams (:mod:`sim.px4.streams`) and the log written after a ``--link none``
flight (:mod:`sim.telemetry`). The simulated sensors are perfect: positions are the
simulator's, the GPS reports what PX4's simulated receiver does (a 3D fix, ``SIM_GPS_USED``'s
10 satellites, SIH's dilutions of precision and accuracies).

PROTOCOL_VERSION (id 300) is deprecated in MAVLink's common.xml (since 2025-11) and gone from
pymavlink's dialects, but PX4 still answers MAV_CMD_REQUEST_PROTOCOL_VERSION with it: it is
built here from its last definition (crc_extra 217, checked against pymavlink's CRC in the
tests).
"""

from __future__ import annotations

import math
import struct

from pymavlink.dialects.v20 import common as mavlink

from sim.vehicle import State, wrap_pi

# PX4's simulated GPS (src/modules/simulation: SIH's gps_fix, SIM_GPS_USED default 10)
GPS_SATELLITES = 10
GPS_HDOP, GPS_VDOP = 0.7, 1.1
GPS_EPH_M, GPS_EPV_M = 0.9, 1.78  # horizontal / vertical position accuracy, metres
GPS_SPEED_ACC_MPS = 0.5
UINT16_UNKNOWN = 0xFFFF  # "unknown" of MAVLink's uint16 fields (cog, hdg)
G = 9.80665  # m/s^2
MAVLINK_VERSION_X100 = 200  # PROTOCOL_VERSION.version: MAVLink 2
MAVLINK_MIN_X100, MAVLINK_MAX_X100 = 100, 200


def e7(deg: float) -> int:
    """Degrees as MAVLink's degE7 integer."""
    return int(round(deg * 1e7))


def mm(m: float) -> int:
    """Metres as MAVLink's int32 millimetres."""
    return int(round(m * 1000.0))


def cm(v: float) -> int:
    """Metres per second as MAVLink's int16 cm/s, saturated."""
    return int(max(-32768, min(32767, round(v * 100))))


def quaternion(roll: float, pitch: float, yaw: float) -> list[float]:
    """The attitude (radians, ZYX Euler: yaw true from north) as PX4's quaternion
    [w, x, y, z] rotating the body FRD frame into the local NED frame."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return [cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy]


def _ned_to_body(s: State, n: float, e: float, d: float) -> tuple[float, float, float]:
    """A NED vector in the body FRD frame of attitude ``s``."""
    cr, sr = math.cos(s.roll), math.sin(s.roll)
    cp, sp = math.cos(s.pitch), math.sin(s.pitch)
    cy, sy = math.cos(s.yaw), math.sin(s.yaw)
    x = cp * cy * n + cp * sy * e - sp * d
    y = (sr * sp * cy - cr * sy) * n + (sr * sp * sy + cr * cy) * e + sr * cp * d
    z = (cr * sp * cy + sr * sy) * n + (cr * sp * sy - sr * cy) * e + cr * cp * d
    return x, y, z


def gps_raw_int(us: int, s: State) -> mavlink.MAVLink_gps_raw_int_message:
    """GPS_RAW_INT: a 3D fix at the simulated position (altitude AMSL; the ellipsoid height
    is given the same, the simulator having no geoid), ground speed and course over ground
    (UINT16_MAX when standing still, as MAVLink asks for an unknown course)."""
    gs = s.ground_speed
    cog = int(round(math.degrees(math.atan2(s.ve, s.vn)) % 360.0 * 100)) % 36000 \
        if gs > 0.1 else UINT16_UNKNOWN
    return mavlink.MAVLink_gps_raw_int_message(
        us, mavlink.GPS_FIX_TYPE_3D_FIX, e7(s.lat), e7(s.lon), mm(s.alt),
        int(round(GPS_HDOP * 100)), int(round(GPS_VDOP * 100)),
        int(min(round(gs * 100), UINT16_UNKNOWN - 1)), cog, GPS_SATELLITES,
        alt_ellipsoid=mm(s.alt), h_acc=mm(GPS_EPH_M), v_acc=mm(GPS_EPV_M),
        vel_acc=mm(GPS_SPEED_ACC_MPS), hdg_acc=0, yaw=0)


def attitude_quaternion(ms: int, s: State) -> mavlink.MAVLink_attitude_quaternion_message:
    """ATTITUDE_QUATERNION (no body rates, as ATTITUDE)."""
    return mavlink.MAVLink_attitude_quaternion_message(
        ms, *quaternion(s.roll, s.pitch, wrap_pi(s.yaw)), 0.0, 0.0, 0.0, [0.0] * 4)


def specific_force(s: State) -> tuple[float, float, float]:
    """What an accelerometer reads in unaccelerated flight at attitude ``s`` (m/s^2, FRD)."""
    return _ned_to_body(s, 0.0, 0.0, -G)


def hil_state_quaternion(us: int, s: State) -> mavlink.MAVLink_hil_state_quaternion_message:
    """HIL_STATE_QUATERNION, the simulator's ground truth (PX4 SITL sends it on request:
    its integration tests read home and position from it)."""
    ax, ay, az = specific_force(s)
    mg = 1000.0 / G
    return mavlink.MAVLink_hil_state_quaternion_message(
        us, quaternion(s.roll, s.pitch, wrap_pi(s.yaw)), 0.0, 0.0, 0.0, e7(s.lat), e7(s.lon),
        mm(s.alt), cm(s.vn), cm(s.ve), cm(-s.vu),
        int(min(round(s.airspeed * 100), UINT16_UNKNOWN - 1)),
        int(min(round(s.airspeed * 100), UINT16_UNKNOWN - 1)),
        int(round(ax * mg)), int(round(ay * mg)), int(round(az * mg)))


def altitude(us: int, s: State, home_alt: float,
             origin_alt: float) -> mavlink.MAVLink_altitude_message:
    """ALTITUDE: AMSL, local (above the local frame's origin), relative (above home), above
    the terrain (the world's); no rangefinder, so no bottom clearance (NaN)."""
    return mavlink.MAVLink_altitude_message(
        us, s.alt, s.alt, s.alt - origin_alt, s.alt - home_alt, s.h_agl, math.nan)


def odometry(us: int, s: State) -> mavlink.MAVLink_odometry_message:
    """ODOMETRY as PX4 sends it: position in the local NED frame, velocity in body FRD, no
    covariances (NaN in their first element, as MAVLink says for unknown)."""
    vx, vy, vz = _ned_to_body(s, s.vn, s.ve, -s.vu)
    unknown = [math.nan] + [0.0] * 20
    return mavlink.MAVLink_odometry_message(
        us, mavlink.MAV_FRAME_LOCAL_NED, mavlink.MAV_FRAME_BODY_FRD, s.y, s.x, -s.z,
        quaternion(s.roll, s.pitch, wrap_pi(s.yaw)), vx, vy, vz, 0.0, 0.0, 0.0, unknown,
        list(unknown), reset_counter=0, estimator_type=mavlink.MAV_ESTIMATOR_TYPE_GPS_INS,
        quality=100)


def system_time(unix_us: int, ms: int) -> mavlink.MAVLink_system_time_message:
    """SYSTEM_TIME: the vehicle's UTC clock and its time since boot."""
    return mavlink.MAVLink_system_time_message(unix_us, ms & 0xFFFFFFFF)


def gps_global_origin(lat: float, lon: float, alt: float,
                      us: int) -> mavlink.MAVLink_gps_global_origin_message:
    """GPS_GLOBAL_ORIGIN: where the local NED frame's origin is (degrees, metres AMSL)."""
    return mavlink.MAVLink_gps_global_origin_message(e7(lat), e7(lon), mm(alt), us)


class ProtocolVersion(mavlink.MAVLink_message):
    """PROTOCOL_VERSION (id 300), as last defined in MAVLink's common.xml: see the module
    docstring."""

    id = 300
    msgname = "PROTOCOL_VERSION"
    fieldnames = ["version", "min_version", "max_version", "spec_version_hash",
                  "library_version_hash"]
    ordered_fieldnames = fieldnames
    fieldtypes = ["uint16_t", "uint16_t", "uint16_t", "uint8_t", "uint8_t"]
    crc_extra = 217
    unpacker = struct.Struct("<HHH8s8s")

    def __init__(self, version: int = MAVLINK_VERSION_X100, min_version: int = MAVLINK_MIN_X100,
                 max_version: int = MAVLINK_MAX_X100, spec_version_hash: bytes = bytes(8),
                 library_version_hash: bytes = bytes(8)) -> None:
        mavlink.MAVLink_message.__init__(self, self.id, self.msgname)
        self._fieldnames = self.fieldnames
        self.version, self.min_version, self.max_version = version, min_version, max_version
        self.spec_version_hash = spec_version_hash
        self.library_version_hash = library_version_hash

    def pack(self, mav: mavlink.MAVLink, force_mavlink1: bool = False) -> bytes:
        payload = self.unpacker.pack(self.version, self.min_version, self.max_version,
                                     self.spec_version_hash, self.library_version_hash)
        return self._pack(mav, self.crc_extra, payload, force_mavlink1=force_mavlink1)


def timesync_answer(msg, now_ns: int):
    """PX4's answer to a TIMESYNC request (tc1 == 0): tc1 = its clock in nanoseconds since
    boot, ts1 echoed; None for an answer (tc1 != 0), which needs none."""
    if int(msg.tc1) != 0:
        return None
    return mavlink.MAVLink_timesync_message(now_ns, int(msg.ts1))
