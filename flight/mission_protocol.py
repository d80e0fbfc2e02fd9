"""The ground station's half of the MAVLink mission protocol
(https://mavlink.io/en/services/mission.html), over a pymavlink connection:
:func:`connect` and :class:`MissionClient` (upload, download, clear and set-current, with the
protocol's timeouts: 1500 ms for a handshake and for the final ACK, 250 ms per item; 5
retries; whatever the vehicle asks for again is resent, and MISSION_ACK codes become one-line
errors).

The vehicle's half is :class:`flight.mission_server.MissionServer`, what both share
:mod:`flight.mission_wire`; both are importable from here too, as they always were. Messages
are MAVLink 2 (the ``mission_type`` extension field is needed for fence and rally).
"""

from __future__ import annotations

import time

from flight.errors import LinkError, MissionRejected
from flight.mission import MISSION, MISSION_TYPE_NAMES, MissionItem
from flight.mission_server import CHECK_PENDING, MissionServer, Validator, check_pending
from flight.mission_wire import (
    ACCEPTED,
    ACK_REPEAT_S,
    DENIED,
    ERROR,
    HANDSHAKE_TIMEOUT_S,
    INVALID,
    INVALID_PARAM1,
    INVALID_PARAM2,
    INVALID_PARAM3,
    INVALID_PARAM4,
    INVALID_PARAM5_X,
    INVALID_PARAM6_Y,
    INVALID_PARAM7,
    INVALID_SEQUENCE,
    ITEM_TIMEOUT_S,
    MISSION_TYPE_ALL,
    NO_SPACE,
    OPERATION_CANCELLED,
    PROTOCOL_TIMEOUT_S,
    REPEAT_WINDOW_S,
    RESULT_NAMES,
    RESULT_TEXT,
    RETRIES,
    UNSUPPORTED,
    UNSUPPORTED_FRAME,
    StatusTexts,
    item_from_msg,
    item_msg,
    mav,
    mavutil,
    result_text,
    statustext_msgs,
)
from flight.udp import connect_to

__all__ = [
    "ACCEPTED", "ACK_REPEAT_S", "CHECK_PENDING", "DENIED", "ERROR", "GCS_COMPONENT",
    "GCS_SYSTEM", "HANDSHAKE_TIMEOUT_S", "INVALID", "INVALID_PARAM1", "INVALID_PARAM2",
    "INVALID_PARAM3", "INVALID_PARAM4", "INVALID_PARAM5_X", "INVALID_PARAM6_Y",
    "INVALID_PARAM7", "INVALID_SEQUENCE", "ITEM_TIMEOUT_S", "MISSION_TYPE_ALL",
    "NO_SPACE", "OPERATION_CANCELLED", "PROTOCOL_TIMEOUT_S", "REPEAT_WINDOW_S",
    "RESULT_NAMES", "RESULT_TEXT",
    "RETRIES", "UNSUPPORTED", "UNSUPPORTED_FRAME", "MissionClient", "MissionServer",
    "StatusTexts", "Validator", "check_pending", "connect", "item_from_msg", "item_msg", "mav",
    "mavutil", "result_text", "statustext_msgs",
]

GCS_SYSTEM, GCS_COMPONENT = 255, mav.MAV_COMP_ID_MISSIONPLANNER


def connect(url: str, *, timeout_s: float = 10.0, source_system: int = GCS_SYSTEM,
            source_component: int = GCS_COMPONENT):
    """Open a pymavlink connection and wait for a vehicle's heartbeat.

    Returns ``(connection, (target_system, target_component))``. Heartbeats go out while
    waiting, so a vehicle listening with ``udpin`` learns where to answer. A ``udpout``
    socket is connected to the vehicle first (:func:`flight.udp.connect_to`): bound to the
    address that reaches it, not to every address, and deaf to other senders.
    """
    try:
        conn = mavutil.mavlink_connection(url, source_system=source_system,
                                          source_component=source_component)
    except Exception as e:  # pymavlink raises bare exceptions for bad URLs and sockets
        raise LinkError(f"cannot open {url}: {e}") from None
    if isinstance(conn, mavutil.mavudp) and not conn.udp_server and not conn.broadcast:
        try:  # loopback unless told: bound to the address that reaches the vehicle
            connect_to(conn.port, *conn.destination_addr)
        except (OSError, OverflowError) as e:
            conn.close()
            raise LinkError(f"cannot reach {url}: {e}") from None
    deadline = time.monotonic() + timeout_s
    next_beat = 0.0
    while True:
        now = time.monotonic()
        if now >= deadline:
            conn.close()
            raise LinkError(f"no vehicle heartbeat on {url} within {timeout_s:g} s")
        if now >= next_beat:
            conn.mav.heartbeat_send(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0,
                                    mav.MAV_STATE_ACTIVE)
            next_beat = now + 0.5
        m = conn.recv_match(type="HEARTBEAT", blocking=True,
                            timeout=min(0.1, max(0.0, deadline - now)))
        if m is not None and m.autopilot != mav.MAV_AUTOPILOT_INVALID:
            return conn, (m.get_srcSystem(), m.get_srcComponent())


class MissionClient:
    """Ground-station mission transfers over a pymavlink connection, following the spec."""

    def __init__(self, conn, target: tuple[int, int] = (1, 1), *,
                 handshake_timeout_s: float = HANDSHAKE_TIMEOUT_S,
                 item_timeout_s: float = ITEM_TIMEOUT_S, retries: int = RETRIES) -> None:
        self.conn = conn
        self.target = target
        self.handshake_timeout_s, self.item_timeout_s = handshake_timeout_s, item_timeout_s
        self.retries = retries
        self.texts = StatusTexts()
        self.resends = 0  # messages sent again (timeouts and re-requests), for statistics
        self._finals: dict[int, tuple[int, float]] = {}  # mission_type -> (result, time)

    # -- plumbing -----------------------------------------------------------------------------
    def _send(self, msg) -> None:
        self.conn.mav.send(msg)

    def _repeat_of_final(self, m) -> bool:
        """Vehicles send the final ACK of an upload more than once; a copy that arrives
        after we moved on is not an answer to the next request."""
        f = self._finals.get(int(getattr(m, "mission_type", MISSION)))
        return f is not None and int(m.type) == f[0] and \
            time.monotonic() - f[1] < REPEAT_WINDOW_S

    def _recv(self, types: list[str], mt: int | None, timeout: float,
              final_expected: bool = False):
        """The next message of ``types`` from the target (for ``mt`` where it applies)."""
        downloading = "MISSION_COUNT" in types or "MISSION_ITEM_INT" in types
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            m = self.conn.recv_match(type=types + ["STATUSTEXT"], blocking=True, timeout=left)
            if m is None:
                return None
            if (m.get_srcSystem(), m.get_srcComponent()) != self.target:
                continue
            if m.get_type() == "STATUSTEXT":
                self.texts.add(m)
                continue
            ts = getattr(m, "target_system", 0)
            if ts not in (0, self.conn.mav.srcSystem):
                continue
            if mt is not None and int(getattr(m, "mission_type", MISSION)) != mt:
                continue
            if m.get_type() == "MISSION_ACK" and not final_expected and \
                    (self._repeat_of_final(m) or (downloading and m.type == ACCEPTED)):
                continue
            return m

    def _rejected(self, what: str, result: int) -> MissionRejected:
        reason = self.texts.texts[-1] if self.texts.texts else ""
        msg = f"{what} rejected by the vehicle: {result_text(result)}"
        return MissionRejected(msg + (f": {reason}" if reason else ""), result, reason)

    # -- operations ---------------------------------------------------------------------------
    def upload(self, items: tuple[MissionItem, ...] | list[MissionItem],
               mission_type: int = MISSION) -> None:
        """Send ``items`` (seq 0..n-1, all of ``mission_type``); returns when ACCEPTED."""
        items = tuple(items)
        label = f"{MISSION_TYPE_NAMES[mission_type]} upload"
        for n, it in enumerate(items):
            if it.seq != n or it.mission_type != mission_type:
                raise LinkError(f"{label}: item {n} has seq {it.seq} and mission_type "
                                f"{it.mission_type}; expected seq {n}, type {mission_type}")
        tsys, tcomp = self.target
        last = mav.MAVLink_mission_count_message(tsys, tcomp, len(items), mission_type)
        self.texts.texts.clear()
        self._send(last)
        timeout, tries, sent = self.handshake_timeout_s, 0, -1
        while True:
            m = self._recv(["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"],
                           mission_type, timeout, final_expected=sent == len(items) - 1)
            if m is None:
                tries += 1
                if tries > self.retries:
                    waiting = ("the first item request" if sent < 0 else
                               "the final acknowledgement" if sent == len(items) - 1 else
                               f"a request for item {sent + 1}")
                    raise LinkError(f"{label}: timed out waiting for {waiting} "
                                    f"({self.retries} retries)")
                self.resends += 1
                self._send(last)
                continue
            if m.get_type() == "MISSION_ACK":
                if sent == len(items) - 1:
                    self._finals[mission_type] = (int(m.type), time.monotonic())
                if m.type != ACCEPTED:
                    raise self._rejected(label, m.type)
                if sent < len(items) - 1:
                    raise LinkError(f"{label}: the vehicle acknowledged after {sent + 1} of "
                                    f"{len(items)} items")
                return
            seq = int(m.seq)
            if not 0 <= seq < len(items):
                raise LinkError(f"{label}: the vehicle asked for item {seq} of {len(items)}")
            if seq <= sent:
                self.resends += 1
            last = item_msg(items[seq], self.target, legacy=m.get_type() == "MISSION_REQUEST")
            self._send(last)
            sent = max(sent, seq)
            tries = 0
            # the final ACK comes after the vehicle's check: a handshake, not an item
            timeout = self.handshake_timeout_s if sent == len(items) - 1 else \
                self.item_timeout_s

    def download(self, mission_type: int = MISSION) -> tuple[MissionItem, ...]:
        """Fetch the vehicle's list of ``mission_type`` items."""
        label = f"{MISSION_TYPE_NAMES[mission_type]} download"
        tsys, tcomp = self.target
        self.texts.texts.clear()
        count = self._exchange(mav.MAVLink_mission_request_list_message(tsys, tcomp,
                                                                        mission_type),
                               ["MISSION_COUNT", "MISSION_ACK"], mission_type,
                               self.handshake_timeout_s, f"{label}: no item count")
        if count.get_type() == "MISSION_ACK":
            raise self._rejected(label, count.type)
        items = []
        for seq in range(int(count.count)):
            req = mav.MAVLink_mission_request_int_message(tsys, tcomp, seq, mission_type)
            m = self._exchange(req, ["MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_ACK"],
                               mission_type, self.item_timeout_s, f"{label}: no item {seq}",
                               want_seq=seq)
            if m.get_type() == "MISSION_ACK":
                raise self._rejected(label, m.type)
            items.append(item_from_msg(m))
        if items or count.count == 0:
            self._send(mav.MAVLink_mission_ack_message(tsys, tcomp, ACCEPTED, mission_type))
        return tuple(items)

    def clear(self, mission_type: int = MISSION) -> None:
        """Delete the vehicle's list of ``mission_type`` items (255: all of them)."""
        label = f"{MISSION_TYPE_NAMES.get(mission_type, 'all')} clear"
        tsys, tcomp = self.target
        self.texts.texts.clear()
        m = self._exchange(mav.MAVLink_mission_clear_all_message(tsys, tcomp, mission_type),
                           ["MISSION_ACK"], mission_type, self.handshake_timeout_s,
                           f"{label}: no acknowledgement", final_expected=True)
        if m.type != ACCEPTED:
            raise self._rejected(label, m.type)

    def set_current(self, seq: int) -> None:
        """Make mission item ``seq`` the current one (answered by MISSION_CURRENT)."""
        tsys, tcomp = self.target
        self._exchange(mav.MAVLink_mission_set_current_message(tsys, tcomp, seq),
                       ["MISSION_CURRENT"], None, self.handshake_timeout_s,
                       f"set current item {seq}: no MISSION_CURRENT", want_seq=seq)

    def _exchange(self, msg, types: list[str], mt: int | None, timeout: float, what: str,
                  want_seq: int | None = None, final_expected: bool = False):
        """Send ``msg`` and wait for an answer, resending on timeout up to ``retries`` times."""
        for attempt in range(self.retries + 1):
            if attempt:
                self.resends += 1
            self._send(msg)
            deadline = time.monotonic() + timeout
            while True:
                m = self._recv(types, mt, max(0.0, deadline - time.monotonic()),
                               final_expected)
                if m is None:
                    break
                if want_seq is not None and m.get_type() != "MISSION_ACK" and \
                        int(m.seq) != want_seq:
                    continue  # a late answer to an earlier request
                return m
        raise LinkError(f"{what} after {self.retries} retries")
