"""What both ends of the MAVLink mission protocol share: MAVLink 2 chosen before pymavlink
loads, the MAV_MISSION_RESULT codes and their one-line texts, mission items to and from
MISSION_ITEM(_INT) messages, and STATUSTEXT chunks (:mod:`flight.mission_protocol` is the
ground station, :mod:`flight.mission_server` the vehicle).
"""

from __future__ import annotations

import os

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil  # noqa: E402  (MAVLink 2 must be chosen before the import)

from flight.mission import FRAME_MISSION, MISSION, MissionItem  # noqa: E402

if mavutil.mavlink.WIRE_PROTOCOL_VERSION != "2.0":  # imported earlier without MAVLINK20
    mavutil.set_dialect(mavutil.current_dialect)
mav = mavutil.mavlink

MISSION_TYPE_ALL = mav.MAV_MISSION_TYPE_ALL
HANDSHAKE_TIMEOUT_S = 1.5
ITEM_TIMEOUT_S = 0.25  # PX4's MAVLINK_MISSION_RETRY_TIMEOUT_DEFAULT: re-request after this
RETRIES = 5  # the ground station's re-sends of a handshake message
# Vehicle: an upload is given up this long after its partner last sent a part of it (PX4's
# MAVLINK_MISSION_PROTOCOL_TIMEOUT_DEFAULT), re-requesting every ITEM_TIMEOUT_S meanwhile.
PROTOCOL_TIMEOUT_S = 5.0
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


