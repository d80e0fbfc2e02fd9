"""The simulated vehicle's telemetry as PX4 streams it, and the rates in simulated and wall time.

Each stream has a nominal rate (``STREAM_HZ``: PX4's on a normal UDP link for the messages
PX4 streams by default, src/modules/mavlink/mavlink_main.cpp ``streams_mode_normal``; the
position and attitude streams faster; 0 for those PX4 sends only when asked, by
SET_MESSAGE_INTERVAL or REQUEST_MESSAGE). A message is due at every multiple of its interval
in *simulated* time. Without a tlog it goes out on the link only when its interval has also
passed in *wall* time: at 500x real time a ground station still sees positions at 10 Hz (not
5 kHz), in slow motion it sees them at 10 Hz of simulated time. With a tlog (``log=True``)
every due message goes out, as from PX4 SITL in lockstep, whose streams run on simulated time:
the log holds what was sent, every stream at its nominal rate in simulated time, and a
HEARTBEAT each simulated second besides the endpoint's own in wall time.

The battery (:mod:`sim.px4.battery`) is drawn as simulated time passes; SYS_STATUS's sensor
words come from :mod:`sim.px4.health`; the vehicle's UTC clock starts at ``start_time``
(:mod:`sim.px4.clock`).
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink

from flight.mission import MAV_TYPE
from sim.px4 import messages as msgs
from sim.px4.autopilot import IN_MISSION_MODE, MISSION_SUSPENDED, Autopilot, custom_mode
from sim.px4.battery import Battery
from sim.px4.clock import unix_us
from sim.px4.flight_info import FlightInfo
from sim.px4.health import Health
from sim.px4.messages import cm, e7
from sim.vehicle import wrap_pi

M = mavlink
STREAM_HZ = {  # nominal rates, Hz; 0: only when asked for
    M.MAVLINK_MSG_ID_HEARTBEAT: 1.0,  # logged (the link gets heartbeats in wall time)
    M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 10.0,
    M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 10.0,
    M.MAVLINK_MSG_ID_ATTITUDE: 10.0,
    M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 50.0,  # PX4 onboard link (14540); clients pace on it
    M.MAVLINK_MSG_ID_GPS_RAW_INT: 5.0,
    M.MAVLINK_MSG_ID_VFR_HUD: 4.0,
    M.MAVLINK_MSG_ID_SYS_STATUS: 1.0,
    M.MAVLINK_MSG_ID_BATTERY_STATUS: 0.5,
    M.MAVLINK_MSG_ID_ALTITUDE: 1.0,
    M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 2.0,
    M.MAVLINK_MSG_ID_HOME_POSITION: 0.5,
    M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN: 1.0,
    M.MAVLINK_MSG_ID_MISSION_CURRENT: 1.0,
    M.MAVLINK_MSG_ID_HIL_STATE_QUATERNION: 0.0,
    M.MAVLINK_MSG_ID_ODOMETRY: 0.0,
    M.MAVLINK_MSG_ID_SYSTEM_TIME: 0.0,
    M.MAVLINK_MSG_ID_FLIGHT_INFORMATION: 0.0,
    M.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS: 0.0,
}
LOG_ONLY = {M.MAVLINK_MSG_ID_HEARTBEAT}  # streamed only with a tlog
# traffic: one ADSB_VEHICLE per moving obstacle each period (sim.traffic), as PX4 forwards
# its transponder's reports; only in a scenario with moving obstacles
ADSB_HZ = 2.0
PROTOCOL_VERSION = msgs.ProtocolVersion.id  # not in pymavlink's dialects (messages.py)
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

    def __init__(self, autopilot: Autopilot, *, log: bool = False,
                 start_time: float = 0.0) -> None:
        self.ap = autopilot
        self.log = log
        self.start_time = start_time  # UTC seconds at simulated time 0
        self.battery = Battery(autopilot.kind)
        self.health = Health(autopilot)
        self.flight_info = FlightInfo(autopilot)
        self._drawn_to = autopilot.t  # simulated time the battery has been drawn to
        self.streams = [Stream(i, hz) for i, hz in STREAM_HZ.items()]
        if autopilot.traffic is not None:
            self.streams.append(Stream(M.MAVLINK_MSG_ID_ADSB_VEHICLE, ADSB_HZ))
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
            M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION:
                lambda: msgs.attitude_quaternion(self._ms(), self.ap.state),
            M.MAVLINK_MSG_ID_GPS_RAW_INT: lambda: msgs.gps_raw_int(self._us(), self.ap.state),
            M.MAVLINK_MSG_ID_BATTERY_STATUS: self.battery.battery_status,
            M.MAVLINK_MSG_ID_ALTITUDE: self._altitude,
            M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN: self._origin,
            M.MAVLINK_MSG_ID_HIL_STATE_QUATERNION:
                lambda: msgs.hil_state_quaternion(self._us(), self.ap.state),
            M.MAVLINK_MSG_ID_ODOMETRY: lambda: msgs.odometry(
                self._us(), self.ap.state, self.ap.homes.local_ned(
                    self.ap.state.lat, self.ap.state.lon, self.ap.state.alt)),
            M.MAVLINK_MSG_ID_SYSTEM_TIME:
                lambda: msgs.system_time(unix_us(self.start_time, self.ap.t), self._ms()),
            PROTOCOL_VERSION: msgs.ProtocolVersion,
            M.MAVLINK_MSG_ID_FLIGHT_INFORMATION: self.flight_info.message,
            M.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS: lambda: self.ap.actuators.status(
                self._us(), self.ap.armed, getattr(self.ap.vehicle, "throttle", 0.0)),
            M.MAVLINK_MSG_ID_ADSB_VEHICLE: self._traffic,
        }

    # -- scheduling ---------------------------------------------------------------------
    def due(self, wall: float) -> list:
        """The messages to send now."""
        t = self.ap.t
        if t < self._next:
            return []
        self._observe()
        out = []
        nxt = math.inf
        for st in self.streams:
            if st.interval <= 0:
                continue
            if t >= st.next_t - 1e-9:
                st.next_t = (math.floor(t / st.interval + 1e-9) + 1) * st.interval
                # with a tlog every due message goes out (see the module docstring)
                if self.log or (st.wire and wall - st.last_wall >= 0.9 * st.interval):
                    st.last_wall = wall
                    m = self._build[st.msg_id]()
                    out.extend(m) if isinstance(m, list) else out.append(m)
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
        elif interval_us == 0:  # the default: off for a message sent only when asked for
            hz = STREAM_HZ[msg_id]
            st.interval = 1.0 / hz if hz > 0 else 0.0
        else:
            st.interval = max(interval_us * 1e-6, 0.01)  # at most 100 Hz
        st.next_t = self.ap.t
        self._next = self.ap.t
        return mavlink.MAV_RESULT_ACCEPTED

    def message(self, msg_id: int):
        """One message of ``msg_id`` now (REQUEST_MESSAGE), or None when not produced."""
        fn = self._build.get(msg_id)
        if fn is None or (msg_id == M.MAVLINK_MSG_ID_ADSB_VEHICLE and self.ap.traffic is None):
            return None
        self._observe()
        m = fn()
        return (m[0] if m else None) if isinstance(m, list) else m

    def timesync(self, msg) -> list:
        """The answer to a TIMESYNC (PX4's: its boot clock in nanoseconds)."""
        m = msgs.timesync_answer(msg, int(self.ap.t * 1e9))
        return [m] if m is not None else []

    def battery_critical(self) -> bool:
        """The battery, drawn up to now, is below PX4's critical level."""
        self._observe()
        return self.battery.critical

    def new_battery(self) -> None:
        """A full battery (the vehicle rebooted on the ground with a fresh pack)."""
        self._observe()
        self.battery = Battery(self.ap.kind)

    def _observe(self) -> None:
        """Draw the battery for the time since the last look, note arming and takeoff."""
        self.flight_info.watch()
        t = self.ap.t
        if t > self._drawn_to:
            self.battery.draw(t - self._drawn_to, self.ap.state, self.ap.armed)
        self._drawn_to = t

    # -- messages -----------------------------------------------------------------------
    def _ms(self) -> int:
        return int(self.ap.t * 1000.0) & 0xFFFFFFFF

    def _us(self) -> int:
        return int(self.ap.t * 1e6)

    def _traffic(self) -> list:
        """ADSB_VEHICLE of every moving obstacle at the obstacles' time (since arming; where
        they stand at time 0 before the first arming)."""
        ap = self.ap
        return ap.traffic.adsb(max(ap.t - ap.armed_at, 0.0) if ap.armed_at or ap.armed
                               else 0.0)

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
        n, e, d = self.ap.homes.local_ned(s.lat, s.lon, s.alt)  # from where it started
        return mavlink.MAVLink_local_position_ned_message(self._ms(), n, e, d, s.vn, s.ve,
                                                          -s.vu)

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
        critical = self.battery.critical
        present, enabled, health = self.health.words(critical)
        volt, amps, left = self.battery.sys_status_fields()
        return mavlink.MAVLink_sys_status_message(present, enabled, health, 0, volt, amps,
                                                  left, 0, 0, 0, 0, 0, 0)

    def _altitude(self):
        ap = self.ap
        return msgs.altitude(self._us(), ap.state, ap.home[2], ap.homes.local_origin[2])

    def _origin(self):
        lat, lon, alt = self.ap.homes.local_origin  # the local NED frame's origin
        return msgs.gps_global_origin(lat, lon, alt, self._us())

    def _extended_sys_state(self):
        return mavlink.MAVLink_extended_sys_state_message(mavlink.MAV_VTOL_STATE_UNDEFINED,
                                                          self.ap.landed_state)

    def _home_position(self):
        lat, lon, alt = self.ap.home
        n, e, d = self.ap.homes.local_ned(lat, lon, alt)  # home in the local NED frame
        return mavlink.MAVLink_home_position_message(e7(lat), e7(lon), msgs.mm(alt),
                                                     n, e, d, [1.0, 0.0, 0.0, 0.0], 0.0,
                                                     0.0, 0.0, self._us())

    def _mission_current(self):
        ap = self.ap
        mode = IN_MISSION_MODE if ap.mode == "AUTO.MISSION" else MISSION_SUSPENDED
        return mavlink.MAVLink_mission_current_message(ap.server.current, len(ap.items),
                                                       ap.mission_state, mode)

    def _autopilot_version(self):
        return mavlink.MAVLink_autopilot_version_message(CAPABILITIES, PX4_VERSION, 0, 0, 0,
                                                         list(b"uavtp\0\0\0"), [0] * 8,
                                                         [0] * 8, 0, 0, 1)
