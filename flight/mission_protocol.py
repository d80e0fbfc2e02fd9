"""The MAVLink mission protocol (https://mavlink.io/en/services/mission.html) for mission,
fence and rally items, in both roles.

* :class:`MissionClient`: the ground station, over a pymavlink connection. Upload, download,
  clear and set-current, with the protocol's timeouts (1500 ms for a handshake, 250 ms per
  item), 5 retries, resending whatever the vehicle asks for again, and MISSION_ACK codes turned
  into one-line errors.
* :class:`MissionServer`: the vehicle, sans-IO. Feed it incoming messages
  (:meth:`~MissionServer.handle`) and clock ticks (:meth:`~MissionServer.tick`); it returns
  the pymavlink messages to send. It re-requests an item after 250 ms of silence (MAVSDK never
  re-sends on its own), gives up after bounded retries, repeats the final ACK, and stores a new
  list only when it is complete and a pluggable validator accepts it (atomic replacement).

Messages are MAVLink 2 (the ``mission_type`` extension field is needed for fence and rally).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil  # noqa: E402  (MAVLink 2 must be chosen before the import)

from flight.errors import LinkError, MissionRejected  # noqa: E402
from flight.mission import (  # noqa: E402
    FENCE,
    FRAME_MISSION,
    MISSION,
    MISSION_TYPE_NAMES,
    RALLY,
    MissionItem,
)

if mavutil.mavlink.WIRE_PROTOCOL_VERSION != "2.0":  # imported earlier without MAVLINK20
    mavutil.set_dialect(mavutil.current_dialect)
mav = mavutil.mavlink

MISSION_TYPE_ALL = mav.MAV_MISSION_TYPE_ALL
HANDSHAKE_TIMEOUT_S = 1.5
ITEM_TIMEOUT_S = 0.25
RETRIES = 5
REPEAT_WINDOW_S = 2.5  # how long a copy of a final MISSION_ACK is taken for a repeat
# Vehicle: a lost final ACK is repeated after this long. MAVSDK never re-sends its last item
# (so it needs the repeat) and takes ANY MISSION_ACK as the answer to its current upload or
# clear, whatever its mission_type: a repeat must come after MAVSDK's own 0.5 s re-send of
# the next transfer's first message, which stops the repeats, so that a stale ACK reaches it
# only when that message is lost twice.
ACK_REPEAT_S = 0.75

# MAV_MISSION_RESULT, by pymavlink's names without the prefix
ACCEPTED, ERROR, UNSUPPORTED_FRAME, UNSUPPORTED, NO_SPACE, INVALID = (
    mav.MAV_MISSION_ACCEPTED, mav.MAV_MISSION_ERROR, mav.MAV_MISSION_UNSUPPORTED_FRAME,
    mav.MAV_MISSION_UNSUPPORTED, mav.MAV_MISSION_NO_SPACE, mav.MAV_MISSION_INVALID)
INVALID_PARAM1, INVALID_PARAM2, INVALID_PARAM3, INVALID_PARAM4 = (
    mav.MAV_MISSION_INVALID_PARAM1, mav.MAV_MISSION_INVALID_PARAM2,
    mav.MAV_MISSION_INVALID_PARAM3, mav.MAV_MISSION_INVALID_PARAM4)
INVALID_PARAM5_X, INVALID_PARAM6_Y, INVALID_PARAM7 = (
    mav.MAV_MISSION_INVALID_PARAM5_X, mav.MAV_MISSION_INVALID_PARAM6_Y,
    mav.MAV_MISSION_INVALID_PARAM7)
INVALID_SEQUENCE, DENIED, OPERATION_CANCELLED = (
    mav.MAV_MISSION_INVALID_SEQUENCE, mav.MAV_MISSION_DENIED, mav.MAV_MISSION_OPERATION_CANCELLED)
RESULT_TEXT = {
    ACCEPTED: "accepted",
    ERROR: "generic error",
    UNSUPPORTED_FRAME: "a coordinate frame is not supported",
    UNSUPPORTED: "a command is not supported",
    NO_SPACE: "the mission has more items than the vehicle can store",
    INVALID: "a parameter is invalid",
    INVALID_PARAM1: "param1 is invalid",
    INVALID_PARAM2: "param2 is invalid",
    INVALID_PARAM3: "param3 is invalid",
    INVALID_PARAM4: "param4 is invalid",
    INVALID_PARAM5_X: "x / latitude is invalid",
    INVALID_PARAM6_Y: "y / longitude is invalid",
    INVALID_PARAM7: "z / altitude is invalid",
    INVALID_SEQUENCE: "an item arrived out of sequence",
    DENIED: "the vehicle is not accepting missions now",
    OPERATION_CANCELLED: "the transfer was cancelled",
}
RESULT_NAMES = {v: k for k, v in vars(mav).items()
                if k.startswith("MAV_MISSION_") and not k.startswith("MAV_MISSION_TYPE")
                and k != "MAV_MISSION_RESULT_ENUM_END" and isinstance(v, int)}


def result_text(result: int) -> str:
    """``MAV_MISSION_INVALID_PARAM7 (z / altitude is invalid)`` for a MAV_MISSION_RESULT."""
    return f"{RESULT_NAMES.get(result, f'result {result}')} " \
           f"({RESULT_TEXT.get(result, 'unknown result')})"


# -- conversions -------------------------------------------------------------------------------
def item_from_msg(msg) -> MissionItem:
    """A MissionItem from a MISSION_ITEM_INT (or legacy float MISSION_ITEM) message."""
    x, y = msg.x, msg.y
    if msg.get_type() == "MISSION_ITEM":
        scale = msg.frame != FRAME_MISSION
        x = round(x * 1e7) if scale else int(x)
        y = round(y * 1e7) if scale else int(y)
    return MissionItem(int(msg.seq), int(msg.frame), int(msg.command), int(msg.current),
                       int(msg.autocontinue), float(msg.param1), float(msg.param2),
                       float(msg.param3), float(msg.param4), int(x), int(y), float(msg.z),
                       int(getattr(msg, "mission_type", MISSION)))


def item_msg(it: MissionItem, target: tuple[int, int], *, legacy: bool = False,
             current: int | None = None):
    """The MISSION_ITEM_INT (or legacy MISSION_ITEM) message that carries ``it``."""
    cur = it.current if current is None else current
    if legacy:
        scale = it.frame != FRAME_MISSION
        return mav.MAVLink_mission_item_message(
            target[0], target[1], it.seq, it.frame, it.command, cur, it.autocontinue,
            it.param1, it.param2, it.param3, it.param4, it.x / 1e7 if scale else it.x,
            it.y / 1e7 if scale else it.y, it.z, it.mission_type)
    return mav.MAVLink_mission_item_int_message(
        target[0], target[1], it.seq, it.frame, it.command, cur, it.autocontinue,
        it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z, it.mission_type)


def statustext_msgs(text: str, severity: int, chunk_id: int) -> list:
    """STATUSTEXT messages for ``text`` (MAVLink 2 chunks of 50 bytes when it is longer)."""
    raw = text.encode("utf-8")
    if len(raw) <= 50:
        return [mav.MAVLink_statustext_message(severity, raw)]
    chunks = [raw[i:i + 50] for i in range(0, len(raw), 50)]
    if len(chunks[-1]) == 50:
        chunks.append(b"")  # a short chunk ends the text
    return [mav.MAVLink_statustext_message(severity, c, chunk_id, n)
            for n, c in enumerate(chunks)]


class StatusTexts:
    """Joins STATUSTEXT chunks (by id) into whole texts."""

    def __init__(self) -> None:
        self.texts: list[str] = []
        self._parts: dict[int, list[bytes]] = {}

    def add(self, msg) -> str | None:
        raw = msg.text if isinstance(msg.text, bytes) else str(msg.text).encode("utf-8")
        raw = raw.split(b"\0", 1)[0]
        cid = int(getattr(msg, "id", 0))
        if cid == 0:
            return self._done(raw)
        parts = self._parts.setdefault(cid, [])
        parts.append(raw)
        if len(raw) < 50:
            return self._done(b"".join(self._parts.pop(cid)))
        return None

    def _done(self, raw: bytes) -> str:
        text = raw.decode("utf-8", errors="replace")
        self.texts.append(text)
        return text


# =============================================================================================
# Vehicle side (sans-IO)
# =============================================================================================
Validator = Callable[[int, tuple[MissionItem, ...]], tuple[int, str]]


@dataclass
class _Upload:
    partner: tuple[int, int]
    mission_type: int
    count: int
    items: list = field(default_factory=list)
    deadline: float = 0.0
    retries: int = 0


@dataclass
class _FinalAck:
    partner: tuple[int, int]
    mission_type: int
    count: int
    result: int
    repeats_left: int
    next_time: float
    until: float


@dataclass
class _Download:
    items: tuple[MissionItem, ...]
    last: float


class MissionServer:
    """The vehicle's half of the mission protocol, without I/O.

    ``handle(msg, now)`` and ``tick(now)`` return lists of pymavlink messages to send (the
    caller packs them with its own system/component id). ``now`` is any monotonic clock in
    seconds. The final ACK goes out ``ack_repeats`` times, ``ack_interval_s`` apart, until
    the partner sends anything else. ``validator(mission_type, items) -> (MAV_MISSION_RESULT,
    reason)`` decides on a
    complete upload; a rejected upload leaves the stored list untouched, and a non-empty reason
    goes out as a STATUSTEXT before the MISSION_ACK. ``on_change(mission_type, items)`` is
    called after a list is replaced or cleared.
    """

    def __init__(self, validator: Validator | None = None, *, system: int = 1,
                 component: int = 1, capacity: int = 10_000,
                 rerequest_s: float = ITEM_TIMEOUT_S, retries: int = RETRIES,
                 ack_repeats: int = 3, ack_interval_s: float = ACK_REPEAT_S,
                 on_change: Callable[[int, tuple[MissionItem, ...]], None] | None = None
                 ) -> None:
        self.validator = validator
        self.system, self.component = system, component
        self.capacity = capacity
        self.rerequest_s, self.retries = rerequest_s, retries
        self.ack_repeats, self.ack_interval_s = ack_repeats, ack_interval_s
        self.on_change = on_change
        self.stored: dict[int, tuple[MissionItem, ...]] = {MISSION: (), FENCE: (), RALLY: ()}
        self.current = 0
        self.upload: _Upload | None = None
        self.rerequests = 0  # re-requests sent after silence, for tests and statistics
        self._final: _FinalAck | None = None
        self._downloads: dict[tuple[tuple[int, int], int], _Download] = {}
        self._text_id = 0

    # -- queries ------------------------------------------------------------------------------
    def items(self, mission_type: int = MISSION) -> tuple[MissionItem, ...]:
        return self.stored[mission_type]

    def next_deadline(self) -> float | None:
        """The earliest time at which :meth:`tick` has something to do, if any."""
        times = []
        if self.upload:
            times.append(self.upload.deadline)
        if self._final:
            times.append(self._final.next_time if self._final.repeats_left else
                         self._final.until)
        if self._downloads:
            times.append(min(d.last for d in self._downloads.values()) + 5.0)
        return min(times) if times else None

    def set_current(self, seq: int) -> list:
        """Make ``seq`` the current mission item; answers MISSION_CURRENT (or a STATUSTEXT
        error when there is no such item)."""
        n = len(self.stored[MISSION])
        if not 0 <= seq < n:
            return self._text(f"set current: no mission item {seq} (mission has {n})")
        self.current = seq
        return [mav.MAVLink_mission_current_message(seq, n)]

    # -- input --------------------------------------------------------------------------------
    def handle(self, msg, now: float) -> list:
        """React to one incoming message; returns the messages to send."""
        name = msg.get_type()
        fn = getattr(self, "_on_" + name.lower(), None)
        if fn is None:
            return []
        ts = getattr(msg, "target_system", 0)
        tc = getattr(msg, "target_component", 0)
        if ts not in (0, self.system) or tc not in (0, self.component):
            return []
        partner = (msg.get_srcSystem(), msg.get_srcComponent())
        fa = self._final
        if fa and fa.partner == partner and not name.startswith("MISSION_ITEM"):
            fa.repeats_left = 0  # the partner moved on, so it has the ACK
        return fn(msg, partner, now)

    def tick(self, now: float) -> list:
        """Timers: re-requests after silence, repeated final ACKs, stale downloads."""
        out = []
        up = self.upload
        if up and now >= up.deadline:
            up.retries += 1
            if up.retries > self.retries:
                self.upload = None
                out += self._text(f"{MISSION_TYPE_NAMES[up.mission_type]} upload cancelled: "
                                  f"no item {len(up.items)} after {self.retries} requests")
                out.append(self._ack(up.partner, OPERATION_CANCELLED, up.mission_type))
            else:
                self.rerequests += 1
                up.deadline = now + self.rerequest_s
                out.append(self._request(up))
        fa = self._final
        if fa:
            while fa.repeats_left and now >= fa.next_time:
                out.append(self._ack(fa.partner, fa.result, fa.mission_type))
                fa.repeats_left -= 1
                fa.next_time += self.ack_interval_s
            if now >= fa.until:
                self._final = None
        for key in [k for k, d in self._downloads.items() if now - d.last > 5.0]:
            del self._downloads[key]
        return out

    # -- upload -------------------------------------------------------------------------------
    def _on_mission_count(self, msg, partner, now) -> list:
        mt = int(getattr(msg, "mission_type", MISSION))
        if mt not in self.stored:
            return [self._ack(partner, UNSUPPORTED, mt)]
        up = self.upload
        if up and up.partner != partner:
            return [self._ack(partner, DENIED, mt)]  # one transfer at a time
        self._final = None
        if msg.count > self.capacity:
            self.upload = None
            return [self._ack(partner, NO_SPACE, mt)]
        self.upload = _Upload(partner, mt, int(msg.count), deadline=now + self.rerequest_s)
        if msg.count == 0:
            return self._finish(now)
        return [self._request(self.upload)]

    def _on_mission_item_int(self, msg, partner, now) -> list:
        mt = int(getattr(msg, "mission_type", MISSION))
        up = self.upload
        if up is None or up.partner != partner or up.mission_type != mt:
            fa = self._final
            if fa and fa.partner == partner and fa.mission_type == mt and \
                    msg.seq == fa.count - 1:
                return [self._ack(partner, fa.result, mt)]  # our final ACK was lost
            return []
        if msg.seq != len(up.items):
            return []  # a duplicate or a skip: the re-request timer asks for the right one
        up.items.append(item_from_msg(msg))
        up.retries = 0
        up.deadline = now + self.rerequest_s
        if len(up.items) == up.count:
            return self._finish(now)
        return [self._request(up)]

    _on_mission_item = _on_mission_item_int

    def _finish(self, now: float) -> list:
        up = self.upload
        assert up is not None
        self.upload = None
        items = tuple(up.items)
        result, reason = ACCEPTED, ""
        if self.validator is not None:
            result, reason = self.validator(up.mission_type, items)
        out = []
        if result == ACCEPTED:
            self.stored[up.mission_type] = items
            if up.mission_type == MISSION:
                self.current = 0
            if self.on_change:
                self.on_change(up.mission_type, items)
        elif reason:
            out += self._text(reason)
        out.append(self._ack(up.partner, result, up.mission_type))
        self._final = _FinalAck(up.partner, up.mission_type, up.count, result,
                                self.ack_repeats - 1, now + self.ack_interval_s,
                                now + self.ack_interval_s * self.ack_repeats + 1.0)
        return out

    # -- download, clear, set current ---------------------------------------------------------
    def _on_mission_request_list(self, msg, partner, now) -> list:
        mt = int(getattr(msg, "mission_type", MISSION))
        if mt not in self.stored:
            return [self._ack(partner, UNSUPPORTED, mt)]
        snap = self._served(mt)
        self._downloads[(partner, mt)] = _Download(snap, now)
        return [mav.MAVLink_mission_count_message(partner[0], partner[1], len(snap), mt)]

    def _on_mission_request_int(self, msg, partner, now) -> list:
        mt = int(getattr(msg, "mission_type", MISSION))
        if mt not in self.stored:
            return [self._ack(partner, UNSUPPORTED, mt)]
        d = self._downloads.get((partner, mt))
        items = d.items if d else self._served(mt)
        if d:
            d.last = now
        if not 0 <= msg.seq < len(items):
            return [self._ack(partner, INVALID_SEQUENCE, mt)]
        return [item_msg(items[msg.seq], partner, legacy=msg.get_type() == "MISSION_REQUEST")]

    _on_mission_request = _on_mission_request_int

    def _on_mission_ack(self, msg, partner, now) -> list:
        self._downloads.pop((partner, int(getattr(msg, "mission_type", MISSION))), None)
        return []

    def _on_mission_clear_all(self, msg, partner, now) -> list:
        mt = int(getattr(msg, "mission_type", MISSION))
        types = list(self.stored) if mt == MISSION_TYPE_ALL else [mt]
        if any(t not in self.stored for t in types):
            return [self._ack(partner, UNSUPPORTED, mt)]
        if self.upload and self.upload.mission_type in types:
            self.upload = None
        for t in types:
            self.stored[t] = ()
            if t == MISSION:
                self.current = 0
            if self.on_change:
                self.on_change(t, ())
        return [self._ack(partner, ACCEPTED, mt)]

    def _on_mission_set_current(self, msg, partner, now) -> list:
        return self.set_current(int(msg.seq))

    # -- output -------------------------------------------------------------------------------
    def _served(self, mt: int) -> tuple[MissionItem, ...]:
        items = self.stored[mt]
        if mt != MISSION:
            return items
        # as PX4: the current flag tells which item the vehicle is on
        return tuple(replace(it, current=int(it.seq == self.current)) for it in items)

    def _request(self, up: _Upload):
        return mav.MAVLink_mission_request_int_message(up.partner[0], up.partner[1],
                                                       len(up.items), up.mission_type)

    def _ack(self, partner: tuple[int, int], result: int, mt: int):
        return mav.MAVLink_mission_ack_message(partner[0], partner[1], result, mt)

    def _text(self, text: str) -> list:
        self._text_id = self._text_id % 65535 + 1
        return statustext_msgs(text, mav.MAV_SEVERITY_ERROR, self._text_id)


# =============================================================================================
# Ground-station side (pymavlink)
# =============================================================================================
GCS_SYSTEM, GCS_COMPONENT = 255, mav.MAV_COMP_ID_MISSIONPLANNER


def connect(url: str, *, timeout_s: float = 10.0, source_system: int = GCS_SYSTEM,
            source_component: int = GCS_COMPONENT):
    """Open a pymavlink connection and wait for a vehicle's heartbeat.

    Returns ``(connection, (target_system, target_component))``. Heartbeats go out while
    waiting, so a vehicle listening with ``udpin`` learns where to answer.
    """
    try:
        conn = mavutil.mavlink_connection(url, source_system=source_system,
                                          source_component=source_component)
    except Exception as e:  # pymavlink raises bare exceptions for bad URLs and sockets
        raise LinkError(f"cannot open {url}: {e}") from None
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
            timeout = self.item_timeout_s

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
