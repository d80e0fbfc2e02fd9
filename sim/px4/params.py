"""The vehicle's parameters and the MAVLink parameter microservice, as PX4's
``mavlink_parameters.cpp`` answers it.

* The store holds every parameter of :mod:`flight.px4_params` (PX4's names, types and
  defaults, a ``.params`` file's values over them); :attr:`Parameters.values` is the live
  mapping the autopilot, its guidance and its feasibility check read.
* PARAM_REQUEST_LIST: every parameter once, as PARAM_VALUE with ``param_count`` and its
  ``param_index``, streamed :data:`BURST` at a time per round of the endpoint's loop (PX4
  sends up to 20 per turn on UDP), so a list never holds up heartbeats or other answers. A
  new request from the same ground station starts its list again. (PX4's first reply is a
  ``_HASH_CHECK`` pseudo-parameter for QGroundControl's cache; it is not sent: a ground
  station without it loads the list, which is the same answer.)
* PARAM_REQUEST_READ by name (``param_index`` -1) or by index: that PARAM_VALUE.
* PARAM_SET: stored and echoed with the value now stored. Values travel as PX4 puts them:
  REAL32 as the float, INT32 bytewise in the float's four bytes (MAVLink's "param union";
  MAVSDK decodes PX4's values so). A type other than the parameter's gets no answer (PX4
  logs it and ignores the set); a value outside what the vehicle flies (NaN, a negative
  radius, beyond PX4's range) is refused: the echo carries the old value, and a STATUSTEXT
  says why.
* An unknown name or index (read or set) is answered with PARAM_ERROR
  MAV_PARAM_ERROR_DOES_NOT_EXIST, as PX4 does.
"""

from __future__ import annotations

import struct
from collections import OrderedDict
from collections.abc import Hashable, Mapping

from pymavlink.dialects.v20 import common as mavlink

from flight import px4_params
from flight.mission_protocol import statustext_msgs
from flight.px4_params import INT32
from planner.errors import UserError

BURST = 10  # PARAM_VALUEs sent to one ground station per round of the loop
# at most this many parameter messages a second to one ground station (a bucket of
# BUCKET): PX4 sends parameters only while its link has room, so a station that floods
# requests gets some answers, not a stream that crowds out heartbeats and other answers
RATE_HZ, BUCKET = 200.0, 40.0
MAV_TYPE = {px4_params.INT32: mavlink.MAV_PARAM_TYPE_INT32,
            px4_params.REAL32: mavlink.MAV_PARAM_TYPE_REAL32}


def encode(value: float, type_: str) -> float:
    """The PARAM_VALUE float of ``value``: INT32 bytewise (PX4's encoding), REAL32 as is."""
    if type_ == INT32:
        return struct.unpack("<f", struct.pack("<i", int(value)))[0]
    return float(value)


def decode(wire: float, mav_type: int) -> float:
    """The value a PARAM_SET carries: INT32 read from the float's bytes, REAL32 as float32."""
    raw = struct.pack("<f", wire)
    if mav_type == mavlink.MAV_PARAM_TYPE_INT32:
        return float(struct.unpack("<i", raw)[0])
    return struct.unpack("<f", raw)[0]


def _name(raw: str | bytes) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", "replace")
    return raw.split("\0", 1)[0][:16]


class Parameters:
    """The parameter store of one vehicle and its microservice (see the module docstring)."""

    def __init__(self, vehicle: str, values: Mapping[str, float] | None = None) -> None:
        try:
            self.values: dict[str, float] = px4_params.with_values(vehicle, values)
        except ValueError as e:
            raise UserError(f"parameters: {e}") from None
        self.names = px4_params.names()
        self._index = {n: i for i, n in enumerate(self.names)}
        self._lists: OrderedDict[Hashable, int] = OrderedDict()  # requester -> next index
        self._tokens: dict[Hashable, tuple[float, float]] = {}  # requester -> (tokens, when)
        self._text_id = 0

    @property
    def streaming(self) -> bool:
        """A parameter list is still being sent."""
        return bool(self._lists)

    def value_message(self, name: str) -> mavlink.MAVLink_param_value_message:
        p = px4_params.spec(name)
        assert p is not None
        return mavlink.MAVLink_param_value_message(
            name.encode("ascii"), encode(self.values[name], p.type), MAV_TYPE[p.type],
            len(self.names), self._index[name])

    def handle(self, msg, addr: Hashable, wall: float) -> list:
        """The immediate answer to one PARAM_* message (a list starts streaming instead); a
        PARAM_SET is applied even when the answer is over the sender's rate."""
        kind = msg.get_type()
        if kind == "PARAM_REQUEST_LIST":
            self._lists[addr] = 0
            self._lists.move_to_end(addr)
            return []
        if kind == "PARAM_REQUEST_READ":
            out = self._read(msg)
        elif kind == "PARAM_SET":
            out = self._set(msg)
        else:
            return []
        return out if self._take(addr, wall, 1) else []

    def _take(self, addr: Hashable, wall: float, n: int) -> int:
        """How many of ``n`` messages ``addr`` may be sent now (its token bucket)."""
        tokens, when = self._tokens.get(addr, (BUCKET, wall))
        tokens = min(BUCKET, tokens + (wall - when) * RATE_HZ)
        k = min(n, int(tokens))
        self._tokens[addr] = (tokens - k, wall)
        if len(self._tokens) > 256:  # forget stations long gone
            self._tokens = {a: v for a, v in self._tokens.items() if wall - v[1] < 10.0}
        return k

    def due(self, wall: float) -> list[tuple[Hashable, object]]:
        """The next PARAM_VALUEs of the lists being sent: (address, message), at most
        :data:`BURST` per ground station and round, within its rate."""
        out = []
        for addr in list(self._lists):
            start = self._lists[addr]
            stop = min(start + self._take(addr, wall, BURST), len(self.names))
            out += [(addr, self.value_message(self.names[i])) for i in range(start, stop)]
            if stop >= len(self.names):
                del self._lists[addr]
            else:
                self._lists[addr] = stop
        return out

    def forget(self, addr: Hashable) -> None:
        """A ground station that has gone: stop its list."""
        self._lists.pop(addr, None)

    def _error(self, msg, name: str, index: int) -> list:
        return [mavlink.MAVLink_param_error_message(
            msg.get_srcSystem(), msg.get_srcComponent(), name.encode("ascii", "replace"),
            index, mavlink.MAV_PARAM_ERROR_DOES_NOT_EXIST)]

    def _read(self, msg) -> list:
        index = int(msg.param_index)
        if index >= 0:
            if index >= len(self.names):
                return self._error(msg, "", index)
            return [self.value_message(self.names[index])]
        name = _name(msg.param_id)
        if name not in self._index:
            return self._error(msg, name, -1)
        return [self.value_message(name)]

    def _set(self, msg) -> list:
        name = _name(msg.param_id)
        p = px4_params.spec(name)
        if p is None:
            return self._error(msg, name, -1)
        if int(msg.param_type) != MAV_TYPE[p.type]:
            return []  # PX4: "param types mismatch", no answer
        value = decode(float(msg.param_value), int(msg.param_type))
        why = px4_params.value_problem(name, value)
        if why:
            self._text_id = self._text_id % 65535 + 1
            return statustext_msgs(f"Param not set: {why}",
                                   mavlink.MAV_SEVERITY_WARNING, self._text_id) + \
                [self.value_message(name)]
        self.values[name] = int(value) if p.type == INT32 else value
        return [self.value_message(name)]
