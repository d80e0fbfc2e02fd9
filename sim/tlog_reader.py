"""A telemetry log (``.tlog``) read back: what it says about the vehicle that flew.

:func:`read_tlog` reads a pymavlink telemetry log: ours (``uavtp fly --tlog``, with or without
the endpoint) or any PX4 / ArduPilot tlog with GLOBAL_POSITION_INT. The vehicle is the system
that sent the most positions; its HEARTBEATs give the armed intervals and the airframe, its
MISSION_ITEM_REACHED (or, failing those, MISSION_CURRENT) the items reached, and the last
complete mission, fence and rally transfers in the log (uploads or downloads) the mission.
:mod:`sim.replay` checks that flight again against a scenario.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from flight import mission as fm
from flight.mission_protocol import item_from_msg, mavutil
from flight.mission_wire import StatusTexts
from planner import files
from planner.errors import UserError
from planner.scenario import VehicleKind

MULTIROTOR_TYPES = frozenset({mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_TYPE_COAXIAL,
                              mavlink.MAV_TYPE_HELICOPTER, mavlink.MAV_TYPE_HEXAROTOR,
                              mavlink.MAV_TYPE_OCTOROTOR, mavlink.MAV_TYPE_TRICOPTER,
                              mavlink.MAV_TYPE_DODECAROTOR})
FIXED_WING_TYPES = frozenset({mavlink.MAV_TYPE_FIXED_WING})
ONBOARD = mavlink.MAV_COMP_ID_ONBOARD_COMPUTER  # a companion computer's component id
HDG_UNKNOWN = 65535  # GLOBAL_POSITION_INT.hdg when not known (UINT16_MAX, common.xml)
POS_COLS = 8  # t, lat, lon, alt (AMSL m), vn, ve, vd (m/s), heading (deg, NaN unknown)


@dataclass
class Tlog:
    """What a telemetry log says about one vehicle (times are the log's, in seconds)."""

    path: str
    system: tuple[int, int]  # (sysid, compid) of the vehicle
    vehicle: str | None  # "multirotor" | "fixed-wing" from its HEARTBEAT, None if unknown
    autopilot: int  # MAV_AUTOPILOT of its HEARTBEAT (MAV_AUTOPILOT_INVALID when none)
    pos: np.ndarray  # (N, POS_COLS) GLOBAL_POSITION_INT, time order
    att: np.ndarray  # (M, 4) t, roll, pitch, yaw (rad)
    heartbeats: np.ndarray  # (K, 3) t, armed, emergency
    reached: list[tuple[float, int]]  # MISSION_ITEM_REACHED (t, seq)
    current: list[tuple[float, int, int]]  # MISSION_CURRENT (t, seq, mission_state)
    texts: list[tuple[float, int, str]]  # STATUSTEXT (t, severity, text)
    home: tuple[float, float, float] | None  # HOME_POSITION (lat, lon, alt AMSL)
    lists: dict[int, tuple[fm.MissionItem, ...]]  # mission type -> last complete transfer
    messages: int = 0
    bad_bytes: int = 0
    # the vehicle's companion computer (MAV_COMP_ID_ONBOARD_COMPUTER): its whole STATUSTEXTs
    # (t, text) and ADSB_VEHICLE traffic (t, icao, lat, lon, alt AMSL m)
    companion: list[tuple[float, str]] = field(default_factory=list)
    traffic: list[tuple[float, int, float, float, float]] = field(default_factory=list)

    @property
    def mission(self) -> fm.Mission | None:
        """The mission found in the log (None when no complete transfer was logged)."""
        items = self.lists.get(fm.MISSION)
        if not items:
            return None
        home = self.home or (0.0, 0.0, 0.0)
        return fm.Mission(home, items, self.lists.get(fm.FENCE, ()),
                          self.lists.get(fm.RALLY, ()),
                          vehicle=self.vehicle or VehicleKind.MULTIROTOR)



class _Transfers:
    """Mission / fence / rally transfers seen in the log, either way (upload or download)."""

    def __init__(self) -> None:
        self.pending: dict[tuple, tuple[int, dict[int, fm.MissionItem]]] = {}
        self.done: dict[tuple, tuple[float, tuple[fm.MissionItem, ...]]] = {}

    @staticmethod
    def key(m, mission_type: int) -> tuple:
        # a transfer is between two systems; which one is the vehicle is decided later
        return mission_type, frozenset({m.get_srcSystem(), int(m.target_system)})

    def count(self, m, t: float) -> None:
        k = self.key(m, int(getattr(m, "mission_type", fm.MISSION)))
        self.pending[k] = (int(m.count), {})
        if m.count == 0:
            self.done[k] = (t, ())

    def clear(self, m, t: float) -> None:
        k = self.key(m, int(getattr(m, "mission_type", fm.MISSION)))
        self.pending.pop(k, None)
        self.done[k] = (t, ())

    def item(self, m, t: float) -> None:
        k = self.key(m, int(getattr(m, "mission_type", fm.MISSION)))
        if k not in self.pending:
            return
        n, got = self.pending[k]
        if 0 <= m.seq < n:
            got[int(m.seq)] = item_from_msg(m)  # a re-sent item replaces the first copy
            if len(got) == n:
                self.done[k] = (t, tuple(got[i] for i in range(n)))
                del self.pending[k]

    def for_system(self, sysid: int) -> dict[int, tuple[fm.MissionItem, ...]]:
        out: dict[int, tuple[float, tuple]] = {}
        for (mtype, pair), (t, items) in self.done.items():
            if sysid in pair and (mtype not in out or t >= out[mtype][0]):
                out[mtype] = (t, items)
        return {k: v for k, (_, v) in out.items()}


def read_tlog(path: str | Path) -> Tlog:
    """Read a pymavlink tlog (8-byte big-endian microsecond stamp + MAVLink frame, repeated).

    Bad input is a UserError naming the cause: no such file, empty, not MAVLink, truncated
    (the file ends inside a frame), or no GLOBAL_POSITION_INT to replay."""
    p = Path(path)
    size = _size(path, p)
    try:
        log = mavutil.mavlogfile(str(p))
    except OSError as e:
        raise UserError(f"{path}: cannot read: {e.strerror or e}") from None
    seen = _Seen()
    try:
        good, good_bytes, end = _read(log, path, seen)
    finally:
        log.close()
    left = max(size - end, len(log.mav.buf) - log.mav.buf_index)
    if good == 0:
        raise UserError(f"{path}: not a MAVLink telemetry log (no MAVLink message in "
                        f"{size} bytes)")
    if good_bytes < size / 2:  # random bytes make a valid frame now and then
        raise UserError(f"{path}: not a MAVLink telemetry log (only {good_bytes} of {size} "
                        "bytes are MAVLink messages)")
    if left > 0:
        raise UserError(f"{path}: truncated: the file ends inside a record (the last {left} "
                        "bytes are not a whole MAVLink message)")
    if not seen.pos:
        raise UserError(f"{path}: no GLOBAL_POSITION_INT in the log: no flight to replay")
    return seen.tlog(str(path), good, size - good_bytes)


def _size(path: str | Path, p: Path) -> int:
    """The size of the file at ``p``, which must be a non-empty regular file within the
    size of a telemetry log (:data:`planner.files.TLOG`: a device or a FIFO is never
    opened)."""
    size = files.check_input(p, files.TLOG, lambda src, key, why: UserError(f"{path}: {why}"))
    if size == 0:
        raise UserError(f"{path}: empty file, not a telemetry log")
    return size


def _read(log, path: str | Path, seen: _Seen) -> tuple[int, int, int]:
    """Every message of ``log`` into ``seen``: (messages, their bytes with the stamps, the
    offset after the last one)."""
    good = good_bytes = end = 0
    while True:
        try:
            m = log.recv_msg()
        except Exception as e:  # pymavlink raises bare errors on some broken frames
            raise UserError(f"{path}: unreadable MAVLink near byte {log.f.tell()}: "
                            f"{e}") from None
        if m is None:
            return good, good_bytes, end
        end = log.f.tell()
        name = m.get_type()
        if name == "BAD_DATA":
            continue
        good += 1
        good_bytes += 8 + len(m.get_msgbuf())
        seen.add(m, name)


class _Seen:
    """The messages of a log that tell about a flight, per sending system, as read."""

    def __init__(self) -> None:
        self.pos: list[tuple] = []
        self.att: list[tuple] = []
        self.beats: list[tuple] = []
        self.reached: list[tuple] = []
        self.current: list[tuple] = []
        self.texts: list[tuple] = []
        self.homes: dict[int, tuple] = {}
        self.xfer = _Transfers()
        self._read = {"GLOBAL_POSITION_INT": self._position, "ATTITUDE": self._attitude,
                      "HEARTBEAT": self._heartbeat, "MISSION_ITEM_REACHED": self._reached,
                      "MISSION_CURRENT": self._current, "STATUSTEXT": self._text,
                      "HOME_POSITION": self._home, "MISSION_COUNT": self._count,
                      "MISSION_CLEAR_ALL": self._clear, "MISSION_ITEM_INT": self._item,
                      "MISSION_ITEM": self._item, "ADSB_VEHICLE": self._adsb}
        self.onboard: list[tuple[int, float, str]] = []
        self.adsb: list[tuple] = []
        self._chunks = StatusTexts()

    def add(self, m, name: str) -> None:
        fn = self._read.get(name)
        if fn is None:
            return
        src = (m.get_srcSystem(), m.get_srcComponent())
        if src[1] == ONBOARD:  # the companion's: its words and its uploads are not the GCS's
            if name == "STATUSTEXT":
                text = self._chunks.add(m)
                if text is not None:
                    self.onboard.append((src[0], float(m._timestamp), text))
            return
        fn(m, float(m._timestamp), src)

    def _adsb(self, m, t: float, src: tuple[int, int]) -> None:
        self.adsb.append((src[0], t, int(m.ICAO_address), m.lat / 1e7, m.lon / 1e7,
                          m.altitude / 1000.0))

    def _position(self, m, t: float, src: tuple[int, int]) -> None:
        if m.lat == 0 and m.lon == 0:  # no fix yet (ArduPilot sends zeros)
            return
        hdg = m.hdg / 100.0 if m.hdg != HDG_UNKNOWN else math.nan
        self.pos.append((src, t, m.lat / 1e7, m.lon / 1e7, m.alt / 1000.0, m.vx / 100.0,
                         m.vy / 100.0, m.vz / 100.0, hdg))

    def _attitude(self, m, t: float, src: tuple[int, int]) -> None:
        self.att.append((src, t, m.roll, m.pitch, m.yaw))

    def _heartbeat(self, m, t: float, src: tuple[int, int]) -> None:
        armed = bool(m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
        self.beats.append((src, t, m.type, armed, m.system_status == mavlink.MAV_STATE_EMERGENCY,
                           m.autopilot))

    def _reached(self, m, t: float, src: tuple[int, int]) -> None:
        self.reached.append((src[0], t, int(m.seq)))

    def _current(self, m, t: float, src: tuple[int, int]) -> None:
        state = int(getattr(m, "mission_state", mavlink.MISSION_STATE_UNKNOWN))
        self.current.append((src[0], t, int(m.seq), state))

    def _text(self, m, t: float, src: tuple[int, int]) -> None:
        text = m.text if isinstance(m.text, str) else bytes(m.text).decode("utf-8", "replace")
        self.texts.append((src[0], t, int(m.severity), text.rstrip("\0")))

    def _home(self, m, t: float, src: tuple[int, int]) -> None:
        self.homes[src[0]] = (m.latitude / 1e7, m.longitude / 1e7, m.altitude / 1000.0)

    def _count(self, m, t: float, src: tuple[int, int]) -> None:
        self.xfer.count(m, t)

    def _clear(self, m, t: float, src: tuple[int, int]) -> None:
        self.xfer.clear(m, t)

    def _item(self, m, t: float, src: tuple[int, int]) -> None:
        self.xfer.item(m, t)

    def tlog(self, path: str, messages: int, bad_bytes: int) -> Tlog:
        """What the log says about the vehicle: the system that sent the most positions."""
        vehicle = Counter(r[0] for r in self.pos).most_common(1)[0][0]
        sysid = vehicle[0]
        posa = np.array([r[1:] for r in self.pos if r[0] == vehicle],
                        dtype=float).reshape(-1, POS_COLS)
        posa = posa[np.argsort(posa[:, 0], kind="stable")]
        atta = np.array([r[1:] for r in self.att if r[0] == vehicle], dtype=float).reshape(-1, 4)
        atta = atta[np.argsort(atta[:, 0], kind="stable")]
        own = [b for b in self.beats if b[0] == vehicle] or \
            [b for b in self.beats if b[0][0] == sysid and b[2] != mavlink.MAV_TYPE_GCS]
        autopilot = Counter(b[5] for b in own).most_common(1)[0][0] if own else \
            mavlink.MAV_AUTOPILOT_INVALID
        hb = np.array([(b[1], b[3], b[4]) for b in own], dtype=float).reshape(-1, 3)
        return Tlog(
            path=path, system=vehicle, vehicle=_airframe(own), autopilot=autopilot, pos=posa,
            att=atta, heartbeats=hb,
            reached=[(t, s) for sid, t, s in self.reached if sid == sysid],
            current=[(t, s, st) for sid, t, s, st in self.current if sid == sysid],
            texts=[(t, sev, x) for sid, t, sev, x in self.texts if sid == sysid],
            home=self.homes.get(sysid), lists=self.xfer.for_system(sysid), messages=messages,
            bad_bytes=bad_bytes,
            companion=[(t, x) for sid, t, x in self.onboard if sid == sysid],
            traffic=[r[1:] for r in self.adsb if r[0] == sysid])


def _airframe(beats: list[tuple]) -> str | None:
    """"multirotor" or "fixed-wing" from the MAV_TYPE the vehicle's HEARTBEATs give most."""
    types = Counter(b[2] for b in beats)
    if not types:
        return None
    mtype = types.most_common(1)[0][0]
    return VehicleKind.MULTIROTOR if mtype in MULTIROTOR_TYPES else \
        VehicleKind.FIXED_WING if mtype in FIXED_WING_TYPES else None
