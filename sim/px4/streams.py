"""The simulated vehicle's telemetry as PX4 streams it, and the rates in simulated and wall time.

Each stream has a nominal rate (``STREAM_HZ``, changeable by SET_MESSAGE_INTERVAL). A message
is due at every multiple of its interval in *simulated* time, and goes out on the link only
when its interval has also passed in *wall* time: at 500x real time a ground station still
sees positions at 10 Hz (not 5 kHz), in slow motion it sees them at 10 Hz of simulated time.
With ``log=True`` every due message is also produced for the tlog, so the log holds the
streams at their nominal rates in simulated time, whatever the speed-up.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink

from flight.mission import MAV_TYPE
from sim.px4.autopilot import IN_MISSION_MODE, MISSION_SUSPENDED, Autopilot, custom_mode
from sim.vehicle import wrap_pi

STREAM_HZ = {  # nominal rates, Hz
    mavlink.MAVLINK_MSG_ID_HEARTBEAT: 1.0,  # in the log (the link gets heartbeats in wall time)
    mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 10.0,
    mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 10.0,
    mavlink.MAVLINK_MSG_ID_ATTITUDE: 10.0,
    mavlink.MAVLINK_MSG_ID_VFR_HUD: 4.0,
    mavlink.MAVLINK_MSG_ID_SYS_STATUS: 1.0,
    mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 2.0,
    mavlink.MAVLINK_MSG_ID_HOME_POSITION: 0.5,
    mavlink.MAVLINK_MSG_ID_MISSION_CURRENT: 1.0,
}
LOG_ONLY = {mavlink.MAVLINK_MSG_ID_HEARTBEAT}
SENSORS = (mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO
           | mavlink.MAV_SYS_STATUS_SENSOR_3D_ACCEL
           | mavlink.MAV_SYS_STATUS_SENSOR_3D_MAG
           | mavlink.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
           | mavlink.MAV_SYS_STATUS_SENSOR_GPS
           | mavlink.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
           | mavlink.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
           | mavlink.MAV_SYS_STATUS_SENSOR_YAW_POSITION
           | mavlink.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
           | mavlink.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
           | mavlink.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS)
CAPABILITIES = (mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
                | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
                | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                | mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
                | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
                | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY)
# reported as PX4 v1.15.0 (official): major << 24 | minor << 16 | patch << 8 | FIRMWARE_VERSION_TYPE
PX4_VERSION = (1 << 24) | (15 << 16) | (0 << 8) | mavlink.FIRMWARE_VERSION_TYPE_OFFICIAL
MAVLINK_VERSION = 3  # HEARTBEAT.mavlink_version: the protocol's version number (common.xml)


def global_position_int(ms: int, lat: float, lon: float, alt: float, home_alt: float,
                        vn: float, ve: float, vu: float,
                        yaw: float) -> mavlink.MAVLink_global_position_int_message:
    """GLOBAL_POSITION_INT of a position (degrees, metres AMSL), its velocity (m/s north,
    east, up) and heading (radians true), at ``ms`` milliseconds of simulated time."""
    return mavlink.MAVLink_global_position_int_message(
        ms, e7(lat), e7(lon), int(round(alt * 1000)), int(round((alt - home_alt) * 1000)),
        cm(vn), cm(ve), cm(-vu), heading_cdeg(yaw))


def attitude(ms: int, roll: float, pitch: float,
             yaw: float) -> mavlink.MAVLink_attitude_message:
    """ATTITUDE (radians; yaw wrapped to [-pi, pi)) without body rates."""
    return mavlink.MAVLink_attitude_message(ms, roll, pitch, wrap_pi(yaw), 0.0, 0.0, 0.0)


def heading_cdeg(yaw: float) -> int:
    """A heading in radians as MAVLink's centidegrees, 0..35999."""
    return int(round(math.degrees(yaw) % 360.0 * 100)) % 36000


def e7(deg: float) -> int:
    """Degrees as MAVLink's degE7 integer."""
    return int(round(deg * 1e7))


def cm(v: float) -> int:
    """Metres per second as MAVLink's int16 cm/s, saturated."""
    return int(max(-32768, min(32767, round(v * 100))))


class Stream:
    __slots__ = ("msg_id", "interval", "next_t", "last_wall", "wire")

    def __init__(self, msg_id: int, hz: float) -> None:
        self.msg_id = msg_id
        self.interval = 1.0 / hz if hz > 0 else 0.0
        self.next_t = 0.0
        self.last_wall = -math.inf
        self.wire = msg_id not in LOG_ONLY


class Telemetry:
    """Builds the vehicle's messages from the :class:`sim.px4.autopilot.Autopilot` and schedules the
    streams (see the module docstring)."""

    def __init__(self, autopilot: Autopilot, *, log: bool = False) -> None:
        self.ap = autopilot
        self.log = log
        self.streams = [Stream(i, hz) for i, hz in STREAM_HZ.items()]
        self._next = 0.0  # earliest next_t of any stream
        self._build = {
            mavlink.MAVLINK_MSG_ID_HEARTBEAT: self.heartbeat,
            mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: self._global_position,
            mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED: self._local_position,
            mavlink.MAVLINK_MSG_ID_ATTITUDE: self._attitude,
            mavlink.MAVLINK_MSG_ID_VFR_HUD: self._vfr_hud,
            mavlink.MAVLINK_MSG_ID_SYS_STATUS: self._sys_status,
            mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: self._extended_sys_state,
            mavlink.MAVLINK_MSG_ID_HOME_POSITION: self._home_position,
            mavlink.MAVLINK_MSG_ID_MISSION_CURRENT: self._mission_current,
            mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION: self._autopilot_version,
        }

    # -- scheduling ---------------------------------------------------------------------
    def due(self, wall: float) -> list[tuple[object, bool]]:
        """The messages due now: (message, goes on the link) pairs."""
        t = self.ap.t
        if t < self._next:
            return []
        out = []
        nxt = math.inf
        for st in self.streams:
            if st.interval <= 0:
                continue
            if t >= st.next_t - 1e-9:
                st.next_t = (math.floor(t / st.interval + 1e-9) + 1) * st.interval
                wire = st.wire and wall - st.last_wall >= 0.9 * st.interval
                if wire:
                    st.last_wall = wall
                if wire or self.log:
                    out.append((self._build[st.msg_id](), wire))
            nxt = min(nxt, st.next_t)
        self._next = nxt
        return out

    @property
    def next_due(self) -> float:
        """Simulated time of the next due message."""
        return self._next

    def set_interval(self, msg_id: int, interval_us: float) -> int:
        """SET_MESSAGE_INTERVAL: -1 stops a stream, 0 restores its default (MAV_RESULT)."""
        st = next((s for s in self.streams if s.msg_id == msg_id and s.wire), None)
        if st is None or not math.isfinite(interval_us):
            return mavlink.MAV_RESULT_DENIED
        if interval_us < 0:
            st.interval = 0.0
        elif interval_us == 0:
            st.interval = 1.0 / STREAM_HZ[msg_id]
        else:
            st.interval = max(interval_us * 1e-6, 0.01)  # at most 100 Hz
        st.next_t = self.ap.t
        self._next = self.ap.t
        return mavlink.MAV_RESULT_ACCEPTED

    def message(self, msg_id: int):
        """One message of ``msg_id`` now (REQUEST_MESSAGE), or None when not produced."""
        fn = self._build.get(msg_id)
        return fn() if fn is not None else None

    # -- messages -----------------------------------------------------------------------
    def _ms(self) -> int:
        return int(self.ap.t * 1000.0) & 0xFFFFFFFF

    def heartbeat(self):
        ap = self.ap
        base = (mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mavlink.MAV_MODE_FLAG_AUTO_ENABLED
                | mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED | mavlink.MAV_MODE_FLAG_GUIDED_ENABLED)
        if ap.armed:
            base |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        status = mavlink.MAV_STATE_EMERGENCY if ap.crashed else \
            mavlink.MAV_STATE_ACTIVE if ap.armed else mavlink.MAV_STATE_STANDBY
        return mavlink.MAVLink_heartbeat_message(MAV_TYPE[ap.kind], mavlink.MAV_AUTOPILOT_PX4,
                                                 base, custom_mode(ap.mode), status,
                                                 MAVLINK_VERSION)

    def _global_position(self):
        s = self.ap.state
        return global_position_int(self._ms(), s.lat, s.lon, s.alt, self.ap.home[2], s.vn, s.ve,
                                   s.vu, s.yaw)

    def _local_position(self):
        s = self.ap.state
        return mavlink.MAVLink_local_position_ned_message(self._ms(), s.y, s.x, -s.z, s.vn,
                                                          s.ve, -s.vu)

    def _attitude(self):
        s = self.ap.state
        return attitude(self._ms(), s.roll, s.pitch, s.yaw)

    def _vfr_hud(self):
        s = self.ap.state
        hdg = int(round(math.degrees(s.yaw))) % 360
        throttle = 0 if s.on_ground and not self.ap.armed else 50
        return mavlink.MAVLink_vfr_hud_message(s.airspeed, s.ground_speed, hdg, throttle, s.alt,
                                               s.vu)

    def _sys_status(self):
        # no battery model: voltage (UINT16_MAX), current and remaining (-1) are "unknown"
        return mavlink.MAVLink_sys_status_message(SENSORS, SENSORS, SENSORS, 0, 0xFFFF, -1, -1,
                                                  0, 0, 0, 0, 0, 0)

    def _extended_sys_state(self):
        return mavlink.MAVLink_extended_sys_state_message(mavlink.MAV_VTOL_STATE_UNDEFINED,
                                                          self.ap.landed_state)

    def _home_position(self):
        lat, lon, alt = self.ap.home
        return mavlink.MAVLink_home_position_message(e7(lat), e7(lon), int(round(alt * 1000)),
                                                     0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0], 0.0,
                                                     0.0, 0.0, int(self.ap.t * 1e6))

    def _mission_current(self):
        ap = self.ap
        mode = IN_MISSION_MODE if ap.mode == "AUTO.MISSION" else MISSION_SUSPENDED
        return mavlink.MAVLink_mission_current_message(ap.server.current, len(ap.items),
                                                       ap.mission_state, mode)

    def _autopilot_version(self):
        return mavlink.MAVLink_autopilot_version_message(CAPABILITIES, PX4_VERSION, 0, 0, 0,
                                                         list(b"uavtp\0\0\0"), [0] * 8,
                                                         [0] * 8, 0, 0, 1)
