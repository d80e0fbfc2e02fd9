"""COMMAND_LONG and COMMAND_INT as a PX4 answers them: every command gets a COMMAND_ACK
(MAV_RESULT_UNSUPPORTED for one not simulated), preceded by a STATUSTEXT when it is refused
or changed (e.g. a speed capped at v_max) and followed by the message a REQUEST_MESSAGE asks
for.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mavlink

from flight import mission as fm
from flight.mission_protocol import statustext_msgs
from sim.px4.autopilot import Autopilot, mode_name, mode_of
from sim.px4.streams import PROTOCOL_VERSION, Telemetry


@dataclass(frozen=True)
class Command:
    """A command's fields, whichever message carried it. ``lat``/``lon`` in degrees (NaN when
    not given), ``alt`` in ``frame`` (COMMAND_LONG: AMSL)."""

    command: int
    params: tuple[float, float, float, float]
    lat: float
    lon: float
    alt: float
    frame: int
    partner: tuple[int, int]

    @classmethod
    def of(cls, msg) -> Command:
        p = (float(msg.param1), float(msg.param2), float(msg.param3), float(msg.param4))
        partner = (msg.get_srcSystem(), msg.get_srcComponent())
        if msg.get_type() == "COMMAND_INT":
            lat = msg.x / 1e7 if msg.x else math.nan
            lon = msg.y / 1e7 if msg.y else math.nan
            return cls(int(msg.command), p, lat, lon, float(msg.z), int(msg.frame), partner)
        return cls(int(msg.command), p, float(msg.param5), float(msg.param6),
                   float(msg.param7), fm.FRAME_GLOBAL, partner)


class Commands:
    """Answers commands addressed to the vehicle (see the module docstring)."""

    def __init__(self, autopilot: Autopilot, telemetry: Telemetry) -> None:
        self.ap = autopilot
        self.tm = telemetry
        self._text_id = 0
        self.table = {
            mavlink.MAV_CMD_COMPONENT_ARM_DISARM: self._arm_disarm,
            mavlink.MAV_CMD_DO_SET_MODE: self._set_mode,
            mavlink.MAV_CMD_NAV_TAKEOFF: self._takeoff,
            mavlink.MAV_CMD_NAV_LAND: self._land,
            mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH: lambda c: (*self.ap.rtl(), []),
            mavlink.MAV_CMD_DO_CHANGE_SPEED: self._change_speed,
            mavlink.MAV_CMD_DO_REPOSITION: self._reposition,
            mavlink.MAV_CMD_REQUEST_MESSAGE: self._request_message,
            mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
                lambda c: self._send(mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION),
            mavlink.MAV_CMD_GET_HOME_POSITION:
                lambda c: self._send(mavlink.MAVLINK_MSG_ID_HOME_POSITION),
            mavlink.MAV_CMD_SET_MESSAGE_INTERVAL: self._set_interval,
            mavlink.MAV_CMD_REQUEST_PROTOCOL_VERSION:  # acked, then PROTOCOL_VERSION
                lambda c: self._send(PROTOCOL_VERSION),
            mavlink.MAV_CMD_MISSION_START: self._mission_start,
            mavlink.MAV_CMD_DO_SET_MISSION_CURRENT: self._set_current,
        }

    def handle(self, msg) -> list:
        """The answer to one COMMAND_LONG / COMMAND_INT: [STATUSTEXT], COMMAND_ACK, [message]."""
        c = Command.of(msg)
        fn = self.table.get(c.command)
        if fn is None:
            result, reason, extra = mavlink.MAV_RESULT_UNSUPPORTED, "", []
        else:
            result, reason, extra = fn(c)
        out = []
        if reason:
            severity = (mavlink.MAV_SEVERITY_INFO if result == mavlink.MAV_RESULT_ACCEPTED
                        else mavlink.MAV_SEVERITY_CRITICAL)
            self._text_id = self._text_id % 65535 + 1
            out += statustext_msgs(reason, severity, self._text_id)
        out.append(mavlink.MAVLink_command_ack_message(c.command, result, 0, 0, *c.partner))
        return out + extra

    def set_mode_message(self, msg) -> list:
        """The legacy SET_MODE message (no acknowledgement but the next HEARTBEAT)."""
        if not msg.base_mode & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return []
        name = mode_of(int(msg.custom_mode))
        if name is None:
            return []
        self.ap.set_mode(name)
        return []

    # -- the commands: each returns (MAV_RESULT, reason, messages to send after the ACK) --
    def _arm_disarm(self, c: Command):
        if c.params[0] == 1.0:
            return (*self.ap.arm(), [])
        if c.params[0] == 0.0:
            return (*self.ap.disarm(), [])
        return (mavlink.MAV_RESULT_DENIED,
                f"arm/disarm: param1 must be 0 or 1, got {c.params[0]:g}", [])

    def _set_mode(self, c: Command):
        base, main, sub = (_whole(v) for v in c.params[:3])
        if base is None or main is None or sub is None:
            return (mavlink.MAV_RESULT_DENIED,
                    "set mode: the base, main and sub modes must be numbers", [])
        if not base & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return mavlink.MAV_RESULT_DENIED, "set mode: only PX4 custom modes are simulated", []
        name = mode_name(main, sub)
        if name is None:
            return (mavlink.MAV_RESULT_DENIED,
                    f"set mode: PX4 mode {main}.{sub} is not simulated", [])
        return (*self.ap.set_mode(name), [])

    def _takeoff(self, c: Command):
        return (*self.ap.takeoff(self._amsl(c)), [])

    def _land(self, c: Command):
        return (*self.ap.land(c.lat, c.lon), [])

    def _change_speed(self, c: Command):
        kind, speed = c.params[0], c.params[1]
        if kind not in (0.0, 1.0):  # climb and descent speeds are the airframe's
            return mavlink.MAV_RESULT_ACCEPTED, "", []
        return (*self.ap.change_speed(speed), [])

    def _reposition(self, c: Command):
        s = self.ap.state
        x, y, z = s.x, s.y, s.z
        if math.isfinite(c.lat) and math.isfinite(c.lon):
            x, y, _ = self.ap.geo.enu(c.lat, c.lon, self.ap.home[2])
        alt = self._amsl(c)
        if math.isfinite(alt):
            z = alt - self.ap.geo.origin.alt
        return (*self.ap.reposition(x, y, z, c.params[0]), [])

    def _request_message(self, c: Command):
        msg_id = _whole(c.params[0])
        return self._send(msg_id) if msg_id is not None else (mavlink.MAV_RESULT_DENIED, "", [])

    def _send(self, msg_id: int):
        m = self.tm.message(msg_id)
        if m is None:
            return mavlink.MAV_RESULT_DENIED, "", []
        return mavlink.MAV_RESULT_ACCEPTED, "", [m]

    def _set_interval(self, c: Command):
        msg_id = _whole(c.params[0])
        if msg_id is None:
            return mavlink.MAV_RESULT_DENIED, "", []
        return self.tm.set_interval(msg_id, c.params[1]), "", []

    def _mission_start(self, c: Command):
        first = c.params[0]
        return (*self.ap.mission_start(int(first) if math.isfinite(first) else 0), [])

    def _set_current(self, c: Command):
        seq = c.params[0]
        if not math.isfinite(seq) or seq < 0:
            return mavlink.MAV_RESULT_ACCEPTED, "", []  # -1: unchanged
        return (*self.ap.set_current(int(seq)), [])

    def _amsl(self, c: Command) -> float:
        """The command's altitude as AMSL metres (NaN when not given)."""
        if not math.isfinite(c.alt):
            return math.nan
        if c.frame in fm.RELATIVE_FRAMES or c.frame in fm.TERRAIN_FRAMES:
            return c.alt + self.ap.home[2]
        if c.frame in fm.AMSL_FRAMES:
            return c.alt
        return math.nan


def _whole(v: float) -> int | None:
    """A float parameter that names a number (a mode, a message id) as an int; None for NaN
    and infinities, which a hostile or broken ground station may send."""
    return int(v) if math.isfinite(v) else None
