"""The vehicle's half of the MAVLink mission protocol (https://mavlink.io/en/services/mission.html)
for mission, fence and rally items, without I/O: :class:`MissionServer`.

Feed it incoming messages (:meth:`~MissionServer.handle`) and clock ticks
(:meth:`~MissionServer.tick_addressed`); it returns the pymavlink messages to send. It
re-requests an item every 250 ms of silence (MAVSDK never re-sends on its own), gives up 5 s
after the partner last sent a part of the list (PX4's two timers), repeats the final ACK, and
stores a new list only when it is complete and a pluggable validator accepts it (atomic
replacement).

* A transfer's partner is the sender's address (``source``, which the caller knows and MAVLink
  does not carry) *and* its system and component ids: two ground stations behind one pair of
  ids are two partners, and one transfer runs at a time (the second uploader is DENIED, never
  mixed in). Replies go to the partner only (the caller sends them to ``source``).
* With ``check_budget_s`` the validator runs in a worker thread (:mod:`flight.background_check`)
  and the final ACK goes out when it returns, so a slow check never stops the caller's loop.
  While it runs the old list stays in force and other uploads are DENIED. A check that takes
  longer than the budget (kept below the clients' wait for a final ACK: MAVSDK gives up about
  2 s after its last item) is answered MAV_MISSION_DENIED with a STATUSTEXT saying the list is
  :data:`CHECK_PENDING`; the check goes on, and its verdict answers an upload of the same list
  within :data:`VERDICT_KEEP_S`. The list is stored only if its uploader is told ACCEPTED.
* Every per-peer table is bounded (download snapshots: :data:`MAX_DOWNLOADS`) and no message
  costs work proportional to the size of the stored list.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Hashable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field, replace

from flight.background_check import BackgroundCheck, Validator
from flight.mission import FENCE, MISSION, MISSION_TYPE_NAMES, RALLY, MissionItem
from flight.mission_wire import (
    ACCEPTED,
    ACK_REPEAT_S,
    DENIED,
    INVALID_SEQUENCE,
    ITEM_TIMEOUT_S,
    MISSION_TYPE_ALL,
    NO_SPACE,
    OPERATION_CANCELLED,
    PROTOCOL_TIMEOUT_S,
    UNSUPPORTED,
    item_from_msg,
    item_msg,
    mav,
    statustext_msgs,
)

Partner = tuple[Hashable, int, int]  # (the sender's address or None, system id, component id)
Addressed = list[tuple[Hashable, object]]  # (whom to send it to, message)

MAX_DOWNLOADS = 16  # download snapshots kept, whoever asks (the oldest goes first)
DOWNLOAD_IDLE_S = 5.0  # a snapshot nobody asked from this long is dropped
VERDICT_KEEP_S = 60.0  # a verdict that came after the budget answers the same list this long
CHECK_POLL_S = 0.005  # how often a caller looks for the verdict of a running check
CHECK_PENDING = "still being checked"  # in the STATUSTEXT of a too-slow check's DENIED
_ITEM_KEY = struct.Struct("<qqqqqddddqqd")


def check_pending(reason: str) -> bool:
    """A refusal that means "checking takes long: upload the same list again for the
    verdict" (the STATUSTEXT that came with MAV_MISSION_DENIED)."""
    return CHECK_PENDING in reason


def list_key(mission_type: int, items: tuple[MissionItem, ...]) -> bytes:
    """The bytes that identify an uploaded list (NaN-safe, unlike comparing the items)."""
    return bytes([mission_type & 0xFF]) + b"".join(
        _ITEM_KEY.pack(it.seq, it.frame, it.command, it.current, it.autocontinue, it.param1,
                       it.param2, it.param3, it.param4, it.x, it.y, it.z) for it in items)


@dataclass
class _Upload:
    partner: Partner
    mission_type: int
    count: int
    items: list = field(default_factory=list)
    deadline: float = 0.0
    heard: float = 0.0  # when the partner last sent a part of this list


@dataclass
class _FinalAck:
    partner: Partner
    mission_type: int
    count: int
    result: int
    repeats_left: int
    next_time: float
    until: float


@dataclass
class _Download:
    items: tuple[MissionItem, ...]
    current: int
    last: float


@dataclass
class _Check:
    """A complete upload under the validator; ``waiting`` gets the verdict (None once it was
    told DENIED because the check ran over ``deadline``)."""

    job: BackgroundCheck
    key: bytes
    waiting: Partner | None
    deadline: float


class MissionServer:
    """The vehicle's half of the mission protocol, without I/O (see the module docstring).

    ``handle(msg, now, source)`` returns the messages to send back to ``source``;
    ``tick_addressed(now)`` the timers' messages, each with its destination (``tick(now)``:
    the messages alone, for a single-partner caller). The caller packs them with its own
    system/component id; ``now`` is any monotonic clock in seconds. The final ACK goes out
    ``ack_repeats`` times, ``ack_interval_s`` apart, until the partner sends anything else.
    ``validator(mission_type, items) -> (MAV_MISSION_RESULT, reason)`` decides on a complete
    upload, inline or (``check_budget_s`` set) in a worker thread; a rejected upload leaves the
    stored list untouched, and a non-empty reason goes out as a STATUSTEXT before the
    MISSION_ACK. ``on_change(mission_type, items)`` is called (from handle or tick) after a list
    is replaced or cleared.
    """

    def __init__(self, validator: Validator | None = None, *, system: int = 1,
                 component: int = 1, capacity: int = 10_000,
                 rerequest_s: float = ITEM_TIMEOUT_S, timeout_s: float = PROTOCOL_TIMEOUT_S,
                 ack_repeats: int = 3, ack_interval_s: float = ACK_REPEAT_S,
                 on_change: Callable[[int, tuple[MissionItem, ...]], None] | None = None,
                 check_budget_s: float | None = None) -> None:
        self.validator = validator
        self.system, self.component = system, component
        self.capacity = capacity
        self.rerequest_s, self.timeout_s = rerequest_s, timeout_s
        self.ack_repeats, self.ack_interval_s = ack_repeats, ack_interval_s
        self.on_change = on_change
        self.check_budget_s = check_budget_s
        self.stored: dict[int, tuple[MissionItem, ...]] = {MISSION: (), FENCE: (), RALLY: ()}
        self.current = 0
        self.upload: _Upload | None = None
        self.rerequests = 0  # re-requests sent after silence, for tests and statistics
        self.slow_checks = 0  # checks that ran over the budget (their uploader told DENIED)
        self.busy_refusals = 0  # uploads and clears DENIED because another transfer runs
        self._check: _Check | None = None
        self._late: tuple[bytes, int, str, float] | None = None  # key, result, reason, until
        self._final: _FinalAck | None = None
        self._downloads: dict[tuple[Partner, int], _Download] = {}
        self._source: Hashable = None
        self._last_tick = 0.0
        self._text_id = 0

    # -- queries ------------------------------------------------------------------------------
    def items(self, mission_type: int = MISSION) -> tuple[MissionItem, ...]:
        return self.stored[mission_type]

    @property
    def checking(self) -> bool:
        """A check of a complete upload is running (the old list is still in force)."""
        return self._check is not None

    def next_deadline(self) -> float | None:
        """The earliest time at which :meth:`tick` has something to do, if any."""
        times = []
        if self.upload:
            times.append(self.upload.deadline)
        if self._check:
            times.append(self._last_tick + CHECK_POLL_S)
        if self._final:
            times.append(self._final.next_time if self._final.repeats_left else
                         self._final.until)
        if self._downloads:
            times.append(min(d.last for d in self._downloads.values()) + DOWNLOAD_IDLE_S)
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
    @contextmanager
    def heard_from(self, source: Hashable) -> Iterator[None]:
        """Messages handled inside come from ``source``: for callers that reach
        :meth:`handle` through another object (the autopilot) and cannot pass it."""
        old, self._source = self._source, source
        try:
            yield
        finally:
            self._source = old

    def handle(self, msg, now: float, source: Hashable = None) -> list:
        """React to one incoming message from ``source``; returns the messages to send it."""
        name = msg.get_type()
        fn = getattr(self, "_on_" + name.lower(), None)
        if fn is None:
            return []
        ts = getattr(msg, "target_system", 0)
        tc = getattr(msg, "target_component", 0)
        if ts not in (0, self.system) or tc not in (0, self.component):
            return []
        partner = (self._source if source is None else source, msg.get_srcSystem(),
                   msg.get_srcComponent())
        fa = self._final
        if fa and fa.partner == partner and not name.startswith("MISSION_ITEM"):
            fa.repeats_left = 0  # the partner moved on, so it has the ACK
        return fn(msg, partner, now)

    def tick(self, now: float) -> list:
        """:meth:`tick_addressed` without the destinations."""
        return [m for _, m in self.tick_addressed(now)]

    def tick_addressed(self, now: float) -> Addressed:
        """Timers: re-requests after silence, a check's verdict, repeated final ACKs, stale
        downloads; each message with the source it goes to."""
        self._last_tick = now
        out: Addressed = []
        up = self.upload
        if up and now >= up.deadline:
            if now - up.heard >= self.timeout_s:
                self.upload = None
                msgs = self._text(f"{MISSION_TYPE_NAMES[up.mission_type]} upload cancelled: "
                                  f"no item {len(up.items)} in {self.timeout_s:g} s")
                out += _to(up.partner, msgs + [self._ack(up.partner, OPERATION_CANCELLED,
                                                         up.mission_type)])
            else:
                self.rerequests += 1
                up.deadline = min(now + self.rerequest_s, up.heard + self.timeout_s)
                out += _to(up.partner, [self._request(up)])
        if self._check:
            out += self._check_timers(now)
        fa = self._final
        if fa:
            while fa.repeats_left and now >= fa.next_time:
                out += _to(fa.partner, [self._ack(fa.partner, fa.result, fa.mission_type)])
                fa.repeats_left -= 1
                fa.next_time += self.ack_interval_s
            if now >= fa.until:
                self._final = None
        for key in [k for k, d in self._downloads.items() if now - d.last > DOWNLOAD_IDLE_S]:
            del self._downloads[key]
        return out

    # -- upload -------------------------------------------------------------------------------
    def _on_mission_count(self, msg, partner, now) -> list:
        mt = int(getattr(msg, "mission_type", MISSION))
        if mt not in self.stored:
            return [self._ack(partner, UNSUPPORTED, mt)]
        up, chk = self.upload, self._check
        if up and up.partner != partner:
            return self._busy(partner, mt, "upload", "another upload runs")
        if chk and chk.waiting not in (None, partner):
            return self._busy(partner, mt, "upload", "a check runs")
        if chk and (chk.job.mission_type, len(chk.job.items)) != (mt, msg.count):
            return self._busy(partner, mt, "upload", "a check runs")
        if chk:
            chk.waiting = None  # its uploader starts over: it gets the verdict by re-uploading
        self._final = None
        if msg.count > self.capacity:
            self.upload = None
            return [self._ack(partner, NO_SPACE, mt)]
        self.upload = _Upload(partner, mt, int(msg.count), deadline=now + self.rerequest_s,
                              heard=now)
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
            return []  # (a last item sent again while its check runs: the verdict answers it)
        up.heard = now  # any part of the list: the partner is still there
        if msg.seq != len(up.items):
            return []  # a duplicate or a skip: the re-request timer asks for the right one
        up.items.append(item_from_msg(msg))
        up.deadline = now + self.rerequest_s
        if len(up.items) == up.count:
            return self._finish(now)
        return [self._request(up)]

    _on_mission_item = _on_mission_item_int

    def _finish(self, now: float) -> list:
        up = self.upload
        assert up is not None
        self.upload = None
        mt, items = up.mission_type, tuple(up.items)
        if self.validator is None:
            return self._conclude(up.partner, mt, items, ACCEPTED, "", now)
        key = list_key(mt, items)
        late = self._late
        if late is not None and late[0] == key and now < late[3]:
            return self._conclude(up.partner, mt, items, late[1], late[2], now)
        chk = self._check
        if chk is not None:
            if chk.key == key and chk.waiting is None:  # the same list again: its verdict
                chk.waiting, chk.deadline = up.partner, now + (self.check_budget_s or 0.0)
                return []
            return self._busy(up.partner, mt, "upload", "a check runs")
        if self.check_budget_s is None:
            return self._conclude(up.partner, mt, items, *self.validator(mt, items), now)
        self._check = _Check(BackgroundCheck(self.validator, mt, items), key, up.partner,
                             now + self.check_budget_s)
        return []  # the verdict goes out from tick_addressed

    def _check_timers(self, now: float) -> Addressed:
        chk = self._check
        assert chk is not None
        job = chk.job
        if job.result is not None:
            self._check = None
            result, reason = job.result
            if chk.waiting is None:
                self._late = (chk.key, result, reason, now + VERDICT_KEEP_S)
                return []
            return _to(chk.waiting, self._conclude(chk.waiting, job.mission_type, job.items,
                                                   result, reason, now))
        if chk.waiting is None or now < chk.deadline:
            return []
        partner, chk.waiting = chk.waiting, None
        self.slow_checks += 1
        kind = MISSION_TYPE_NAMES[job.mission_type]
        text = f"{kind} {CHECK_PENDING}: upload it again"  # one chunk: MAVSDK keeps the last
        return _to(partner, self._conclude(partner, job.mission_type, job.items, DENIED, text,
                                           now))

    def _conclude(self, partner: Partner, mt: int, items: tuple[MissionItem, ...],
                  result: int, reason: str, now: float) -> list:
        """Store ``items`` if ``result`` accepts them; [STATUSTEXT], the final MISSION_ACK."""
        out = []
        if result == ACCEPTED:
            self.stored[mt] = items
            if mt == MISSION:
                self.current = 0
            if self.on_change:
                self.on_change(mt, items)
        elif reason:
            out += self._text(reason)
        out.append(self._ack(partner, result, mt))
        self._final = _FinalAck(partner, mt, len(items), result, self.ack_repeats - 1,
                                now + self.ack_interval_s,
                                now + self.ack_interval_s * self.ack_repeats + 1.0)
        return out

    def _busy(self, partner: Partner, mt: int, what: str, why: str) -> list:
        """DENIED, after a STATUSTEXT (one chunk: MAVSDK keeps the last) that says why."""
        self.busy_refusals += 1
        kind = MISSION_TYPE_NAMES.get(mt, "all")
        return self._text(f"{kind} {what} denied: {why}") + [self._ack(partner, DENIED, mt)]

    def _partner_moved_on(self, partner: Partner, mt: int | None = None) -> None:
        """The partner cancelled or started something else: its upload ends without a word
        (a late OPERATION_CANCELLED would be taken for the answer to what it does now), and
        a verdict it waited for is no longer its (nor stored)."""
        up, chk = self.upload, self._check
        if up and up.partner == partner and mt in (None, up.mission_type):
            self.upload = None
        if chk and chk.waiting == partner:
            chk.waiting = None

    # -- download, clear, set current ---------------------------------------------------------
    def _on_mission_request_list(self, msg, partner, now) -> list:
        mt = int(getattr(msg, "mission_type", MISSION))
        if mt not in self.stored:
            return [self._ack(partner, UNSUPPORTED, mt)]
        self._partner_moved_on(partner)
        key = (partner, mt)
        self._downloads.pop(key, None)
        self._downloads[key] = _Download(self.stored[mt], self.current, now)
        while len(self._downloads) > MAX_DOWNLOADS:
            del self._downloads[next(iter(self._downloads))]
        return [mav.MAVLink_mission_count_message(partner[1], partner[2],
                                                  len(self.stored[mt]), mt)]

    def _on_mission_request_int(self, msg, partner, now) -> list:
        mt = int(getattr(msg, "mission_type", MISSION))
        if mt not in self.stored:
            return [self._ack(partner, UNSUPPORTED, mt)]
        d = self._downloads.get((partner, mt))
        if d:
            d.last = now
        items, current = (d.items, d.current) if d else (self.stored[mt], self.current)
        seq = int(msg.seq)
        if not 0 <= seq < len(items):
            return [self._ack(partner, INVALID_SEQUENCE, mt)]
        it = items[seq]
        if mt == MISSION:  # as PX4: the current flag tells which item the vehicle is on
            it = replace(it, current=int(seq == current))
        return [item_msg(it, partner[1:], legacy=msg.get_type() == "MISSION_REQUEST")]

    _on_mission_request = _on_mission_request_int

    def _on_mission_ack(self, msg, partner, now) -> list:
        mt = int(getattr(msg, "mission_type", MISSION))
        if int(msg.type) != ACCEPTED:  # MAVSDK's cancel: OPERATION_CANCELLED
            self._partner_moved_on(partner, mt)
        self._downloads.pop((partner, mt), None)
        return []

    def _on_mission_clear_all(self, msg, partner, now) -> list:
        mt = int(getattr(msg, "mission_type", MISSION))
        types = list(self.stored) if mt == MISSION_TYPE_ALL else [mt]
        if any(t not in self.stored for t in types):
            return [self._ack(partner, UNSUPPORTED, mt)]
        up, chk = self.upload, self._check
        if up and up.mission_type in types and up.partner != partner:
            return self._busy(partner, mt, "clear", "an upload runs")
        if chk and chk.job.mission_type in types and chk.waiting not in (None, partner):
            return self._busy(partner, mt, "clear", "a check runs")
        self._partner_moved_on(partner)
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
    def _request(self, up: _Upload):
        return mav.MAVLink_mission_request_int_message(up.partner[1], up.partner[2],
                                                       len(up.items), up.mission_type)

    def _ack(self, partner: Partner, result: int, mt: int):
        return mav.MAVLink_mission_ack_message(partner[1], partner[2], result, mt)

    def _text(self, text: str) -> list:
        self._text_id = self._text_id % 65535 + 1
        return statustext_msgs(text, mav.MAV_SEVERITY_ERROR, self._text_id)


def _to(partner: Partner, msgs: list) -> Addressed:
    return [(partner[0], m) for m in msgs]
