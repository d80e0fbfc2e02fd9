"""MAVLink 2 signature checks (https://mavlink.io/en/guide/message_signing.html) that change no
state for a frame that fails them.

pymavlink's own check stores a stream's timestamp *before* it verifies the signature, so frames
forged without the key (a timestamp near 2**48 for every link id) lock the real sender's
streams out; and it moves its own clock to the newest timestamp it accepts, so one correctly
signed frame dated a day ahead makes every new stream look a day old. Here a frame must verify
(SHA-256 over the frame, truncated to 48 bits, compared in constant time) before anything
looks at its timestamp, and only a verified frame moves the timestamp of its stream
``(link id, system id, component id)``. The clock is the wall clock, never an incoming
timestamp. The spec's rules:

* a stream's timestamps must increase (older or equal: a replay);
* a new stream may be at most :data:`NEW_STREAM_BEHIND_S` behind our clock;
* and, as the guidance asks of a timestamp "not too far in the future", at most
  :data:`MAX_AHEAD_S` ahead. 60 s: the same one-minute window the spec gives a new stream
  behind us. A sender's timestamps run ahead of its clock only when it sends more than
  100 000 frames a second (one 10 us tick each), and two hosts kept by NTP differ by far less
  than a minute; a frame further ahead is either forged with the key or from a clock that is
  wrong, and accepting it would lock that stream's real sender out until our clock caught up.
"""

from __future__ import annotations

import hashlib
import hmac
import time
from collections import OrderedDict
from collections.abc import Callable

SIGNING_EPOCH = 1420070400  # 2015-01-01: MAVLink 2 signing timestamps count 10 us from it
TICKS_PER_S = 100_000
MAX_AHEAD_S = 60.0
NEW_STREAM_BEHIND_S = 60.0  # the spec's one minute
MAX_STREAMS = 1024  # streams remembered (only verified frames make one)
SIGNATURE_LEN = 13  # link id (1), timestamp (6), signature (6)

OK, UNSIGNED, MALFORMED, BAD_SIGNATURE, REPLAYED, TOO_OLD, FUTURE = (
    "ok", "unsigned", "malformed", "bad signature", "replayed", "too old", "future")


def signing_timestamp(now: float | None = None) -> int:
    """The MAVLink 2 signing timestamp of ``now`` (wall seconds; default: the time now)."""
    return int(((time.time() if now is None else now) - SIGNING_EPOCH) * TICKS_PER_S)


def signed(frame: bytes | bytearray) -> bool:
    """A MAVLink 2 frame with the signed flag (incompatibility flag 0x01)."""
    return len(frame) > 2 and frame[0] == 0xFD and bool(frame[2] & 0x01)


class SignatureCheck:
    """Verifies signed frames with ``key`` (see the module docstring). :meth:`verify` answers
    :data:`OK` or why not; :attr:`streams` holds the last timestamp of each verified stream."""

    def __init__(self, key: bytes, clock: Callable[[], float] = time.time) -> None:
        self.key = bytes(key)
        self.clock = clock
        self.streams: OrderedDict[tuple[int, int, int], int] = OrderedDict()

    def verify(self, frame: bytes | bytearray) -> str:
        if not signed(frame):
            return UNSIGNED
        if len(frame) < 12 + SIGNATURE_LEN:
            return MALFORMED
        frame = bytes(frame)
        digest = hashlib.sha256(self.key + frame[:-6]).digest()[:6]
        if not hmac.compare_digest(digest, frame[-6:]):
            return BAD_SIGNATURE
        stamp = int.from_bytes(frame[-12:-6], "little")
        now = signing_timestamp(self.clock())
        if stamp > now + MAX_AHEAD_S * TICKS_PER_S:
            return FUTURE
        stream = (frame[-13], frame[5], frame[6])
        last = self.streams.get(stream)
        if last is None and stamp < now - NEW_STREAM_BEHIND_S * TICKS_PER_S:
            return TOO_OLD
        if last is not None and stamp <= last:
            return REPLAYED
        self.streams[stream] = stamp
        self.streams.move_to_end(stream)
        if len(self.streams) > MAX_STREAMS:
            self.streams.popitem(last=False)
        return OK
