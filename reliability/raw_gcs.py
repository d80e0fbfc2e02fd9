"""A ground station at the frame level, for hostile-peer cases: its own UDP socket on the
loopback, its own ids and (optionally) signing key and link id, frames sent as given (forged,
replayed, future-dated, interleaved with another station's) and everything the vehicle sends
back kept in order. Also the waits the cases need: for the endpoint to have read what was
sent, and for a condition, each with a deadline (no sleeps that hope)."""

from __future__ import annotations

import socket
import time
from collections.abc import Callable

from flight.mission_protocol import mav
from sim.px4.signing import signing_timestamp

DEADLINE_S = 10.0


def wait_until(pred: Callable[[], bool], timeout: float = DEADLINE_S,
               step: float = 0.002) -> bool:
    """Poll ``pred`` until it holds or ``timeout`` s pass; its last value."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return True
        time.sleep(step)
    return pred()


def read_all(ep, sent_before: int, n: int, timeout: float = DEADLINE_S) -> bool:
    """The endpoint has handled (or dropped) the ``n`` datagrams sent after it had taken
    ``sent_before`` (see :func:`taken`)."""
    return wait_until(lambda: taken(ep) >= sent_before + n, timeout)


def taken(ep) -> int:
    """Datagrams the endpoint has taken from its socket: handled or dropped."""
    intake = getattr(ep, "intake", None)  # (also for an endpoint from before the intake)
    return ep.stats["datagrams"] + (intake.dropped if intake is not None else 0)


def pack_signed(msg, key: bytes, stamp: int, ids: tuple[int, int] = (255, 190),
                link_id: int = 0) -> bytes:
    """``msg`` as a frame from ``ids`` signed with ``key`` at timestamp ``stamp``."""
    packer = mav.MAVLink(None, *ids)
    packer.signing.secret_key, packer.signing.sign_outgoing = key, True
    packer.signing.link_id, packer.signing.timestamp = link_id, stamp
    return bytes(msg.pack(packer))


class RawGcs:
    """One ground station (see the module docstring). ``stamp`` overrides the signing
    timestamp of the next frames (None: the wall clock)."""

    def __init__(self, port: int, sysid: int = 255, compid: int = 190, *,
                 key: bytes | None = None, link_id: int = 0) -> None:
        self.vehicle = ("127.0.0.1", port)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 21)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.mav = mav.MAVLink(None, sysid, compid)
        if key is not None:
            self.mav.signing.secret_key = key
            self.mav.signing.sign_outgoing = True
            self.mav.signing.link_id = link_id
            self.mav.signing.timestamp = signing_timestamp()
        self.parser = mav.MAVLink(None)
        self.parser.robust_parsing = True
        self.got: list = []  # every message received, in order
        self.sent = 0

    @property
    def address(self) -> tuple[str, int]:
        return self.sock.getsockname()

    @property
    def ids(self) -> tuple[int, int]:
        return self.mav.srcSystem, self.mav.srcComponent

    def frame(self, msg, stamp: int | None = None) -> bytes:
        """``msg`` packed with our ids (signed with ``stamp``, or the clock, if we sign)."""
        if self.mav.signing.sign_outgoing:
            self.mav.signing.timestamp = stamp if stamp is not None else \
                max(self.mav.signing.timestamp, signing_timestamp())
        buf = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        return bytes(buf)

    def send(self, *msgs, stamp: int | None = None) -> None:
        self.send_frames([self.frame(m, stamp) for m in msgs])

    def send_frames(self, frames: list[bytes]) -> None:
        for f in frames:
            self.sock.sendto(f, self.vehicle)
            self.sent += 1

    def poll(self) -> list:
        """What arrived since the last poll (also appended to :attr:`got`)."""
        new = []
        while True:
            try:
                data = self.sock.recv(65535)
            except (BlockingIOError, InterruptedError, ConnectionRefusedError):
                break
            for m in self.parser.parse_buffer(data) or []:
                if m.get_type() != "BAD_DATA":
                    new.append(m)
        self.got += new
        return new

    def wait(self, pred: Callable, timeout: float = DEADLINE_S):
        """The first message from now on for which ``pred(msg)`` holds, or None."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for m in self.poll():
                if pred(m):
                    return m
            time.sleep(0.002)
        return None

    def command(self, command: int, *params: float, timeout: float = DEADLINE_S):
        """COMMAND_LONG to the vehicle; its COMMAND_ACK to us, or None."""
        p = list(params) + [0.0] * (7 - len(params))
        self.send(mav.MAVLink_command_long_message(1, 1, command, 0, *p))
        return self.wait(lambda m: m.get_type() == "COMMAND_ACK" and m.command == command,
                         timeout)

    def ping(self, timeout: float = DEADLINE_S) -> bool:
        """A REQUEST_MESSAGE(AUTOPILOT_VERSION) answered, its COMMAND_ACK and the message
        after it: the vehicle still serves us (and, the link being FIFO, everything it sent
        us before has arrived, its answer included)."""
        start = len(self.got)
        self.send(mav.MAVLink_command_long_message(1, 1, mav.MAV_CMD_REQUEST_MESSAGE, 0,
                                                   148.0, 0, 0, 0, 0, 0, 0))
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.poll()
            new = self.got[start:]
            ack = next((m for m in new if m.get_type() == "COMMAND_ACK"
                        and m.command == mav.MAV_CMD_REQUEST_MESSAGE), None)
            if ack is not None and ack.result != mav.MAV_RESULT_ACCEPTED:
                return False
            if ack is not None and any(m.get_type() == "AUTOPILOT_VERSION" for m in new):
                return True
            time.sleep(0.002)
        return False

    def close(self) -> None:
        self.sock.close()
