"""The mock MAVLink endpoint: a PX4-like vehicle (sysid 1, compid 1) on UDP that ground
stations (MAVSDK, pymavlink, QGroundControl, MAVProxy) talk to unchanged, and that flies the
missions it accepts in JSBSim (:mod:`sim.px4.autopilot` decides, this module does the I/O).

* Link: pymavlink ``mavutil`` UDP, MAVLink 2. ``udpin:HOST:PORT`` (the default,
  ``udpin:127.0.0.1:14540``: loopback only) waits for ground stations and answers every
  address it has heard valid MAVLink from (at most ``MAX_CLIENTS``, silent ones expire);
  ``udpout:HOST:PORT`` sends to one ground station (QGroundControl listens on 14550).
* Time: HEARTBEATs go out at ``HEARTBEAT_HZ`` in wall time (and at once when the armed flag
  or the mode changes). The simulation runs in lockstep at ``speedup`` times real time, or as
  fast as the machine allows (``math.inf``, ``--speedup max``) while the vehicle is on its
  way somewhere; holding or standing it runs at real time then, so an idle server does not
  race its clock. Telemetry streams follow :mod:`sim.px4.streams`. A flight depends
  only on the mission and the seed, never on the I/O.
* Robustness: each datagram is parsed on its own; garbage, wrong target ids, unknown
  messages and floods are counted and dropped (at most ``MAX_DATAGRAMS`` per round, bounded
  queues), never fatal.
* Security: with a signing key every message out is signed (MAVLink 2) and unsigned or badly
  signed messages in are refused, HEARTBEATs excepted; :attr:`Endpoint.stats` counts the
  refusals by message name.
* ``tlog``: every message in and out, plus the telemetry streams at their nominal rates, in
  pymavlink's tlog format with simulated-time stamps.

In process (``uavtp fly``, ``uavtp demo``)::

    with Endpoint(scenario, speedup=math.inf, tlog="f.tlog") as ep:   # starts a thread
        ...connect a client to ep.url ("udpout:127.0.0.1:PORT")...
        report = ep.autopilot.report("mavsdk")

As a server (``uavtp serve``): ``Endpoint(...).serve_forever()`` until Ctrl-C.
"""

from __future__ import annotations

import errno
import math
import select
import socket
import struct
import threading
import time
from collections import Counter
from pathlib import Path

from pymavlink.dialects.v20 import common as mavlink

from flight.mission_protocol import mavutil
from planner.errors import UserError
from planner.scenario import Scenario
from sim.flight import Wind
from sim.px4.autopilot import Autopilot
from sim.px4.commands import Commands
from sim.px4.streams import Telemetry

SYSTEM, COMPONENT = 1, mavlink.MAV_COMP_ID_AUTOPILOT1
DEFAULT_LISTEN = "udpin:127.0.0.1:14540"
HEARTBEAT_HZ = 4.0
MAX_CLIENTS = 8
CLIENT_TIMEOUT_S = 30.0
MAX_DATAGRAMS = 256  # read per round before the simulation gets its turn
SLICE_S = 0.01  # wall seconds of simulation between looks at the socket
UNSIGNED_OK = {mavlink.MAVLINK_MSG_ID_HEARTBEAT, mavlink.MAVLINK_MSG_ID_RADIO_STATUS}
SIGNING_EPOCH = 1420070400  # 2015-01-01, MAVLink 2 signing timestamps count 10 us from it


def parse_listen(text: str) -> tuple[str, str, int]:
    """``udpin:HOST:PORT`` / ``udpout:HOST:PORT`` (``udp:`` = ``udpin:``) -> (kind, host,
    port); a UserError otherwise."""
    kind, _, rest = text.partition(":")
    host, _, port = rest.rpartition(":")
    kind = "udpin" if kind == "udp" else kind
    if kind not in ("udpin", "udpout") or not host or not port.isdigit() or \
            not 0 <= int(port) <= 65535 or (kind == "udpout" and int(port) == 0):
        raise UserError(f"--listen {text!r}: expected udpin:HOST:PORT (wait for ground "
                        "stations) or udpout:HOST:PORT (send to one), e.g. "
                        f"{DEFAULT_LISTEN}")
    return kind, host, int(port)


def parse_speedup(text: str | float) -> float:
    """``max`` -> inf, or a positive number of times real time."""
    if isinstance(text, str) and text.strip().lower() == "max":
        return math.inf
    try:
        v = float(text)
    except (TypeError, ValueError):
        v = math.nan
    if not (v > 0 and math.isfinite(v)):
        raise UserError(f"--speedup {text!r}: expected a number > 0 or 'max'")
    return v


def parse_key(text: str) -> bytes:
    """A MAVLink 2 signing key: 64 hex digits (32 bytes)."""
    try:
        key = bytes.fromhex(text)
    except ValueError:
        key = b""
    if len(key) != 32:
        raise UserError("--signing-key: expected 64 hex digits (a 32-byte MAVLink 2 key)")
    return key


def signing_timestamp() -> int:
    return int((time.time() - SIGNING_EPOCH) * 100_000)


class Endpoint:
    """The vehicle on UDP (see the module docstring). ``url`` is the pymavlink URL a ground
    station connects with; :attr:`autopilot` the vehicle's state and flights."""

    def __init__(self, scenario: Scenario, *, listen: str = "udpin:127.0.0.1:0",
                 vehicle: str | None = None, speedup: float = math.inf,
                 tlog: str | Path | None = None, signing_key: bytes | None = None,
                 wind: Wind | None = None) -> None:
        kind, host, port = parse_listen(listen)
        self.speedup = parse_speedup(speedup) if isinstance(speedup, str) else float(speedup)
        if not self.speedup > 0:
            raise UserError(f"speed-up must be > 0, got {speedup}")
        self.autopilot = Autopilot(scenario, vehicle, wind)
        self.telemetry = Telemetry(self.autopilot, log=tlog is not None)
        self.commands = Commands(self.autopilot, self.telemetry)
        try:
            self.conn = mavutil.mavlink_connection(f"{kind}:{host}:{port}",
                                                   source_system=SYSTEM,
                                                   source_component=COMPONENT)
        except OSError as e:
            raise UserError(f"cannot listen on {listen}: {e.strerror or e}") from None
        self.kind = kind
        self.sock: socket.socket = self.conn.port
        self.host, self.port = (host, self.sock.getsockname()[1]) if kind == "udpin" \
            else (host, port)
        self.stats: Counter = Counter()
        self.refused: Counter = Counter()  # unsigned / badly signed messages, by name
        self.clients: dict[tuple, float] = {}  # address -> wall time last heard
        self._signing = None
        if signing_key is not None:
            self._setup_signing(signing_key)
        self._tlog = None
        self._log_mav = mavlink.MAVLink(None, SYSTEM, COMPONENT)  # packs log-only frames
        if tlog is not None:
            try:
                self._tlog = open(tlog, "wb")  # noqa: SIM115 (closed by close())
            except OSError as e:
                self.conn.close()
                raise UserError(f"{tlog}: cannot write: {e.strerror or e}") from None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.error: BaseException | None = None
        self._closed = False
        self._pace = 0.0
        self._sim0 = self._wall0 = 0.0
        self._next_beat = 0.0
        self._next_expiry = 0.0
        self._beat_key: tuple | None = None

    # -- public -------------------------------------------------------------------------
    @property
    def url(self) -> str:
        """How a ground station reaches this vehicle (pymavlink URL)."""
        if self.kind == "udpin":
            host = "127.0.0.1" if self.host in ("0.0.0.0", "") else self.host
            return f"udpout:{host}:{self.port}"
        return f"udpin:{self.host}:{self.port}"

    @property
    def listen(self) -> str:
        return f"{self.kind}:{self.host}:{self.port}"

    def start(self) -> Endpoint:
        """Run the vehicle in a background thread (stop with :meth:`close`)."""
        self._thread = threading.Thread(target=self._run, name=f"endpoint-{self.port}",
                                        daemon=True)
        self._thread.start()
        return self

    @property
    def alive(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def serve_forever(self) -> None:
        """Run the vehicle in this thread until :meth:`stop` (or Ctrl-C)."""
        self._loop()

    def stop(self) -> None:
        self._stop.set()

    def close(self) -> None:
        """Stop, close the socket and the tlog; re-raise what failed in the thread."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=10)
        if not self._closed:
            self._closed = True
            self.conn.close()
            if self._tlog is not None:
                self._tlog.close()
        if self.error is not None:
            err, self.error = self.error, None
            raise err

    def __enter__(self) -> Endpoint:
        if self._thread is None:
            self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- the loop -----------------------------------------------------------------------
    def _run(self) -> None:
        try:
            self._loop()
        except BaseException as e:  # surfaced by close()
            self.error = e

    def _loop(self) -> None:
        ap = self.autopilot
        self._anchor(time.monotonic())
        while not self._stop.is_set():
            wall = time.monotonic()
            self._receive(wall)
            self._timers(wall)
            if ap.simulating:
                self._simulate(wall)
            else:
                self._idle(wall)
            self._wait(time.monotonic())

    def _pace_now(self) -> float:
        if self.autopilot.busy or math.isfinite(self.speedup):
            return self.speedup
        return 1.0

    def _anchor(self, wall: float) -> None:
        self._pace = self._pace_now()
        self._sim0, self._wall0 = self.autopilot.t, wall

    def _target(self, wall: float) -> float:
        """Where the simulated clock should be at ``wall``."""
        if self._pace_now() != self._pace:
            self._anchor(wall)
        if math.isinf(self._pace):
            return math.inf
        return self._sim0 + (wall - self._wall0) * self._pace

    def _simulate(self, wall: float) -> None:
        ap, tm = self.autopilot, self.telemetry
        end = wall + SLICE_S
        target = self._target(wall)
        pace = self._pace
        while ap.simulating and ap.t < target:
            ap.step()
            now = time.monotonic()
            if ap.outbox:
                self._send_outbox()
            if ap.t >= tm.next_due:
                self._stream(now)
            if now >= end or self._pace_now() != pace:
                break
        if math.isfinite(target) and target - ap.t > 0.5 * pace:  # cannot keep up: no burst
            self._anchor(time.monotonic())

    def _idle(self, wall: float) -> None:
        ap = self.autopilot
        target = self._target(wall)
        if target > ap.t:
            ap.idle(target - ap.t)
        if ap.outbox:
            self._send_outbox()
        if ap.t >= self.telemetry.next_due:
            self._stream(wall)

    def _wait(self, now: float) -> None:
        ap = self.autopilot
        if ap.simulating and math.isinf(self._pace):
            return  # as fast as possible: the socket is polled between slices
        nxt = ap.t + (ap.flight.every * ap.vehicle.dt if ap.simulating else 0.0)
        if not ap.simulating:
            nxt = self.telemetry.next_due
        wake = self._wall0 + (nxt - self._sim0) / self._pace
        deadline = ap.server.next_deadline()
        wake = min(wake, self._next_beat, deadline if deadline is not None else math.inf,
                   now + 0.05)
        timeout = max(0.0, wake - now)
        if timeout > 0:
            select.select([self.sock], [], [], timeout)

    def _timers(self, wall: float) -> None:
        ap = self.autopilot
        key = (ap.armed, ap.mode, ap.crashed is not None)
        if wall >= self._next_beat or key != self._beat_key:
            self._beat_key = key
            self._next_beat = wall + 1.0 / HEARTBEAT_HZ
            self._send([self.telemetry.heartbeat()])
        out = ap.server.tick(wall)
        if out:
            self._send(out)
        if wall >= self._next_expiry:
            self._next_expiry = wall + 1.0
            for addr in [a for a, t in self.clients.items() if wall - t > CLIENT_TIMEOUT_S]:
                self._drop_client(addr)

    # -- input --------------------------------------------------------------------------
    def _receive(self, wall: float) -> None:
        for _ in range(MAX_DATAGRAMS):
            try:
                data, addr = self.sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                return
            except ConnectionRefusedError:  # an ICMP "port unreachable" for an earlier send
                continue
            except OSError as e:
                if e.errno in (errno.EAGAIN, errno.EWOULDBLOCK):
                    return
                raise
            self.stats["datagrams"] += 1
            for m in self._parse(data):
                self._dispatch(m, addr, wall)

    def _parse(self, data: bytes) -> list:
        """The messages of one datagram (a fresh parser each: a broken frame cannot swallow
        the next datagram), in the dialect of the connection (it knows every message)."""
        p = mavutil.mavlink.MAVLink(None, SYSTEM, COMPONENT)
        p.robust_parsing = True
        if self._signing is not None:
            p.signing = self._signing
        try:
            return p.parse_buffer(data) or []
        except Exception:  # pymavlink raises bare errors on some malformed frames
            self.stats["bad_data"] += 1
            return []

    def _dispatch(self, m, addr: tuple, wall: float) -> None:
        """Handle one message; the sender of valid MAVLink becomes a client (answers go to
        it)."""
        name = m.get_type()
        if name == "BAD_DATA":
            self.stats["bad_data"] += 1
            return
        self._heard(addr, wall)
        if name.startswith("UNKNOWN"):
            self.stats["unknown"] += 1
            return
        self.stats["received"] += 1
        self._record(m.get_msgbuf())
        if name in ("COMMAND_LONG", "COMMAND_INT"):
            if not self._for_us(m):
                self.stats["wrong_target"] += 1
                return
            self.stats["commands"] += 1
            self._send(self.commands.handle(m))
        elif name.startswith("MISSION_"):
            self._send(self.autopilot.handle_mission(m, wall))
        elif name == "SET_MODE":
            if m.target_system == SYSTEM:
                self._send(self.commands.set_mode_message(m))
            else:
                self.stats["wrong_target"] += 1

    @staticmethod
    def _for_us(m) -> bool:
        return m.target_system in (0, SYSTEM) and m.target_component in (0, COMPONENT)

    def _heard(self, addr: tuple, wall: float) -> None:
        if self.kind != "udpin":
            return
        if addr not in self.clients:
            if len(self.clients) >= MAX_CLIENTS:
                self._drop_client(min(self.clients, key=self.clients.get))
            self._next_beat = 0.0  # a new ground station: show it a heartbeat at once
        self.clients[addr] = wall
        self.conn.clients.add(addr)

    def _drop_client(self, addr: tuple) -> None:
        self.clients.pop(addr, None)
        self.conn.clients.discard(addr)

    def _setup_signing(self, key: bytes) -> None:
        ts = signing_timestamp()
        self.conn.setup_signing(key, sign_outgoing=True, initial_timestamp=ts)
        s = mavutil.mavlink.MAVLinkSigning()
        s.secret_key = key
        s.timestamp = ts
        s.allow_unsigned_callback = self._allow_unsigned
        self._signing = s

    def _allow_unsigned(self, _mav, msg_id: int) -> bool:
        if msg_id in UNSIGNED_OK:
            return True
        cls = mavutil.mavlink.mavlink_map.get(msg_id)
        self.refused[cls.msgname if cls is not None else "UNKNOWN"] += 1  # bounded keys
        return False

    # -- output -------------------------------------------------------------------------
    def _send(self, msgs: list) -> None:
        for m in msgs:
            self.conn.mav.send(m)
            self.stats["sent"] += 1
            self._record(m.get_msgbuf())

    def _send_outbox(self) -> None:
        box = self.autopilot.outbox
        msgs = list(box)
        box.clear()
        self._send(msgs)

    def _stream(self, wall: float) -> None:
        for m, wire in self.telemetry.due(wall):
            if wire:
                self._send([m])
            else:
                self._record(m.pack(self._log_mav))

    def _record(self, buf: bytes | bytearray) -> None:
        if self._tlog is not None:
            self._tlog.write(struct.pack(">Q", int(self.autopilot.t * 1e6)) + bytes(buf))
