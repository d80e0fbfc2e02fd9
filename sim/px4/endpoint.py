"""The mock MAVLink endpoint: a PX4-like vehicle (sysid 1, compid 1) on UDP that ground
stations (MAVSDK, pymavlink, QGroundControl, MAVProxy) talk to unchanged, and that flies the
missions it accepts in JSBSim (:mod:`sim.px4.autopilot` decides, this module does the I/O).

* Link: MAVLink 2 on UDP. ``udpin:HOST:PORT`` (the default, ``udpin:127.0.0.1:14540``:
  loopback only) waits for ground stations: every address it hears valid MAVLink from asks
  for a place in the client table (:mod:`sim.px4.clients`: at most ``MAX_CLIENTS``, silent
  ones expire, no flood displaces a client still talking). ``udpout:HOST:PORT`` sends to one
  ground station (QGroundControl listens on 14550) from a socket connected to it
  (:mod:`flight.udp`: bound to the address that reaches it, deaf to anyone else).
* Addressing: heartbeats, telemetry and what the vehicle says of itself (MISSION_CURRENT,
  MISSION_ITEM_REACHED, STATUSTEXTs of the flight) go to every client; answers (COMMAND_ACK,
  the messages a command asks for, every mission-protocol message, the STATUSTEXT that says
  why) go to the address that asked only.
* Time: HEARTBEATs go out at ``HEARTBEAT_HZ`` in wall time (and at once when the armed flag
  or the mode changes). The simulation runs in lockstep at ``speedup`` times real time, or as
  fast as the machine allows (``math.inf``, ``--speedup max``) while the vehicle is on its
  way somewhere; holding or standing it runs at real time then, so an idle server does not
  race its clock. Telemetry streams follow :mod:`sim.px4.streams`. A flight depends
  only on the mission and the seed, never on the I/O. Nothing stops the loop for long: the
  check of an uploaded mission runs in a worker thread (answered within
  ``CHECK_BUDGET_S``, :mod:`flight.mission_server`), and :attr:`Endpoint.longest_round_s`
  keeps the longest time between two looks at the socket and the timers.
* Robustness: datagrams are read into fair per-sender queues (:mod:`sim.px4.intake`) and each
  is parsed on its own; garbage, wrong target ids, unknown messages and floods are counted and
  dropped, never fatal.
* Security: with a signing key every message out is signed (MAVLink 2, timestamps following
  the wall clock) and unsigned or badly signed messages in are refused, unsigned HEARTBEATs
  and RADIO_STATUS excepted (:mod:`sim.px4.signing`: a refused frame changes no state, and
  timestamps more than a minute ahead are refused); :attr:`Endpoint.refused` counts the
  refusals by message name, :attr:`Endpoint.refused_why` by reason.
* ``tlog``: every message in and out as it went, with its sequence number (recording makes
  every telemetry stream go out at its nominal rate in simulated time, :mod:`sim.px4.streams`),
  in pymavlink's tlog format stamped with the vehicle's UTC clock (``start_time``, default
  now, plus the simulated time: :mod:`sim.px4.clock`); recorded into ``TLOG.part`` and
  flushed as it goes (a killed server leaves the log up to the kill), renamed to ``TLOG`` on
  close (:class:`planner.files.Recording`).

In process (``uavtp fly``, ``uavtp demo``)::

    with Endpoint(scenario, speedup=math.inf, tlog="f.tlog") as ep:   # starts a thread
        ...connect a client to ep.url ("udpout:127.0.0.1:PORT")...
        report = ep.autopilot.report("mavsdk")

As a server (``uavtp serve``): ``Endpoint(...).serve_forever()`` until Ctrl-C.

(Over 450 lines: the loop, its input and its output share the socket, the clients and the
clock; what can live apart does: :mod:`sim.px4.clients`, :mod:`sim.px4.intake`,
:mod:`sim.px4.signing`, :mod:`sim.px4.streams`, :mod:`sim.px4.commands`.)
"""

from __future__ import annotations

import math
import select
import socket
import struct
import threading
import time
from collections import Counter
from collections.abc import Hashable, Mapping
from pathlib import Path

from pymavlink.dialects.v20 import common as mavlink

from flight.mission_protocol import mavutil
from flight.udp import connect_to
from planner.errors import UserError
from planner.files import Recording
from planner.scenario import Scenario
from sim.flight import Wind
from sim.px4 import ftp, onboard
from sim.px4.autopilot import Autopilot
from sim.px4.clients import CLIENT_TIMEOUT_S, MAX_CLIENTS, ClientTable
from sim.px4.clock import unix_us
from sim.px4.commands import Commands
from sim.px4.intake import Intake
from sim.px4.params import Parameters
from sim.px4.setpoints import MESSAGES as STEERING
from sim.px4.signing import OK, UNSIGNED, SignatureCheck, signing_timestamp
from sim.px4.streams import Telemetry

SYSTEM, COMPONENT = 1, mavlink.MAV_COMP_ID_AUTOPILOT1
DEFAULT_LISTEN = "udpin:127.0.0.1:14540"
HEARTBEAT_HZ = 4.0
SLICE_S = 0.01  # wall seconds of simulation between looks at the socket
RCVBUF = 1 << 21  # bytes the kernel may hold for the socket (it caps this at rmem_max)
UNSIGNED_OK = {mavlink.MAVLINK_MSG_ID_HEARTBEAT, mavlink.MAVLINK_MSG_ID_RADIO_STATUS}
# answered, but not what makes a sender a served client (sim.px4.clients): anyone may flood
# parameter and FTP requests
UNRANKED = {"PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET", "FILE_TRANSFER_PROTOCOL"}
# The verdict on an upload must reach the client before it stops waiting for the final ACK:
# MAVSDK gives up about 2 s after its last item (1.5 s after a lost one), our client after
# 1.5 s per try; a check that takes longer is answered DENIED ("still being checked").
CHECK_BUDGET_S = 1.0
__all__ = ["CLIENT_TIMEOUT_S", "DEFAULT_LISTEN", "MAX_CLIENTS", "Endpoint", "parse_key",
           "parse_listen", "parse_speedup", "signing_timestamp"]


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


class Endpoint:
    """The vehicle on UDP (see the module docstring). ``url`` is the pymavlink URL a ground
    station connects with; :attr:`autopilot` the vehicle's state and flights."""

    def __init__(self, scenario: Scenario, *, listen: str = "udpin:127.0.0.1:0",
                 vehicle: str | None = None, speedup: float = math.inf,
                 tlog: str | Path | None = None, signing_key: bytes | None = None,
                 wind: Wind | None = None, start_time: float | None = None,
                 params: Mapping[str, float] | None = None, replan: str | None = None) -> None:
        kind, host, port = parse_listen(listen)
        self.speedup = parse_speedup(speedup) if isinstance(speedup, str) else float(speedup)
        if not self.speedup > 0:
            raise UserError(f"speed-up must be > 0, got {speedup}")
        self.params = Parameters(vehicle or scenario.mission.vehicle, params)
        self.ftp = ftp.FtpServer(SYSTEM, self.params)
        self.autopilot = Autopilot(scenario, vehicle, wind, params=self.params.values)
        # the companion re-planner (sim.px4.onboard): moving obstacles and replan != "none"
        self.onboard = onboard.onboard_for(self.autopilot, scenario, replan)
        self.autopilot.companion = self.onboard
        self.telemetry = Telemetry(self.autopilot, log=tlog is not None)
        self.commands = Commands(self.autopilot, self.telemetry)
        self.autopilot.server.check_budget_s = CHECK_BUDGET_S  # checks in a worker thread
        self.kind = kind
        self.conn = self._open(kind, host, port, listen)
        self.sock: socket.socket = self.conn.port
        self.host, self.port = (host, self.sock.getsockname()[1]) if kind == "udpin" \
            else (host, port)
        self.stats: Counter = Counter()
        self.refused: Counter = Counter()  # unsigned / badly signed messages, by name
        self.refused_why: Counter = Counter()  # ... by reason (sim.px4.signing's verdicts)
        self.clients = ClientTable(MAX_CLIENTS)
        self.intake = Intake(self.sock)
        self.longest_round_s = 0.0  # the longest time between two rounds of the loop
        self._signature: SignatureCheck | None = None
        if signing_key is not None:
            self._signature = SignatureCheck(signing_key)
            self.conn.setup_signing(signing_key, sign_outgoing=True,
                                    initial_timestamp=signing_timestamp())
        self._tlog: Recording | None = None
        if tlog is not None:
            try:  # TLOG.part, flushed as it goes: a killed server leaves a readable log
                self._tlog = Recording(tlog)
            except UserError:
                self.conn.close()
                raise
        # the vehicle's UTC clock (SYSTEM_TIME, the tlog's stamps): sim.px4.clock
        self.telemetry.start_time = time.time() if start_time is None else start_time
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.error: BaseException | None = None
        self._closed = False
        self._pace = 0.0
        self._sim0 = self._wall0 = 0.0
        self._next_beat = 0.0
        self._next_expiry = 0.0
        self._beat_key: tuple | None = None

    @staticmethod
    def _open(kind: str, host: str, port: int, listen: str):
        """The pymavlink connection (used to pack and sign; the socket is read and written
        here). A ``udpout`` socket is connected to its ground station first."""
        try:
            conn = mavutil.mavlink_connection(f"{kind}:{host}:{port}", source_system=SYSTEM,
                                              source_component=COMPONENT)
        except OSError as e:
            raise UserError(f"cannot listen on {listen}: {e.strerror or e}") from None
        try:  # room for a burst: the intake empties the socket every round
            conn.port.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RCVBUF)
        except OSError:
            pass
        if kind == "udpout":
            try:
                connect_to(conn.port, host, port)
            except OSError as e:
                conn.close()
                raise UserError(f"cannot send to {listen}: {e.strerror or e}") from None
        return conn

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
        last = time.monotonic()
        while not self._stop.is_set():
            wall = time.monotonic()
            self.longest_round_s = max(self.longest_round_s, wall - last)
            last = wall
            self._receive(wall)
            self._timers(wall)
            if self.onboard is not None:
                onboard.pump(self, wall)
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
        if self.onboard is not None:  # the companion's planner or upload holds the clock
            target = min(target, self.onboard.limit(wall))
            if ap.t >= target:
                time.sleep(0.001)
        while ap.simulating and ap.t < target:
            ap.step()
            if self.onboard is not None and self.onboard.busy:
                break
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
        if (ap.simulating and math.isinf(self._pace)) or self.intake.pending:
            return  # as fast as possible (the socket is polled between slices), or work queued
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
        for addr, m in ap.server.tick_addressed(wall):
            self._send([m], addr)
        for addr, m in self.params.due(wall):  # parameter lists, a burst per round
            self._send([m], addr)
        if wall >= self._next_expiry:
            self._next_expiry = wall + 1.0
            self.clients.expire(wall)

    # -- input --------------------------------------------------------------------------
    def _receive(self, wall: float) -> None:
        self.intake.fill()
        self.stats["shed"] = self.intake.dropped
        for data, addr in self.intake.take(self.clients.favoured):
            self.stats["datagrams"] += 1
            for m in self._parse(data):
                self._dispatch(m, addr, wall)

    def _parse(self, data: bytes) -> list:
        """The messages of one datagram (a fresh parser each: a broken frame cannot swallow
        the next datagram), in the dialect of the connection (it knows every message).
        Signatures are checked afterwards, by :meth:`_verified`."""
        p = mavutil.mavlink.MAVLink(None, SYSTEM, COMPONENT)
        p.robust_parsing = True
        try:
            return p.parse_buffer(data) or []
        except Exception:  # pymavlink raises bare errors on some malformed frames
            self.stats["bad_data"] += 1
            return []

    def _verified(self, m, name: str) -> bool | None:
        """With signing on: True for a verified frame, False for an unsigned one that may
        pass, None (counted) for one refused. Without signing: False."""
        if self._signature is None:
            return False
        verdict = self._signature.verify(m.get_msgbuf())
        if verdict == OK:
            return True
        if verdict == UNSIGNED and m.get_msgId() in UNSIGNED_OK:
            return False
        self.refused[name if not name.startswith("UNKNOWN") else "UNKNOWN"] += 1
        self.refused_why[verdict] += 1
        return None

    def _dispatch(self, m, addr: Hashable, wall: float) -> None:
        """Handle one message; answers go to its sender ``addr``, which asks for a place
        among the clients."""
        name = m.get_type()
        if name == "BAD_DATA":
            self.stats["bad_data"] += 1
            return
        signed = self._verified(m, name)
        if signed is None:
            return
        self._heard(addr, wall, signed)
        if name.startswith("UNKNOWN"):
            self.stats["unknown"] += 1
            return
        self.stats["received"] += 1
        self._record(m.get_msgbuf())
        out = None
        if name in ("COMMAND_LONG", "COMMAND_INT"):
            if self._for_us(m):
                self.stats["commands"] += 1
                out = self.commands.handle(m)
            else:
                self.stats["wrong_target"] += 1
        elif name.startswith("MISSION_"):
            with self.autopilot.server.heard_from(addr):  # a partner is address and ids
                out = self.autopilot.handle_mission(m, wall)
        elif name.startswith("PARAM_"):
            if self._for_us(m):
                out = self.params.handle(m, addr, wall)
        elif name == "FILE_TRANSFER_PROTOCOL":
            out = self.ftp.answer(m)
        elif name == "SET_MODE":
            if m.target_system == SYSTEM:
                out = self.commands.set_mode_message(m)
            else:
                self.stats["wrong_target"] += 1
        elif name == "TIMESYNC":
            out = self.telemetry.timesync(m)
        elif name in STEERING:  # sticks, offboard setpoints, a followed target (no answer)
            ap = self.autopilot
            ap.inputs.take(m, ap.t, ap.state)
        if out:
            if name not in UNRANKED:
                self._heard(addr, wall, signed, served=True)
            self._send(out, addr)

    @staticmethod
    def _for_us(m) -> bool:
        return m.target_system in (0, SYSTEM) and m.target_component in (0, COMPONENT)

    def _heard(self, addr: Hashable, wall: float, signed: bool, served: bool = False) -> None:
        if self.kind == "udpin" and self.clients.heard(addr, wall, signed=signed,
                                                        served=served):
            self._next_beat = 0.0  # a new ground station: show it a heartbeat at once

    # -- output -------------------------------------------------------------------------
    def _send(self, msgs: list, to: Hashable = None) -> None:
        """Pack and send ``msgs`` to ``to`` (an answer), or to every client (None)."""
        mav = self.conn.mav
        for m in msgs:
            if mav.signing.sign_outgoing:  # keep up with the wall clock (pymavlink adds 1)
                mav.signing.timestamp = max(mav.signing.timestamp, signing_timestamp())
            buf = m.pack(mav)
            mav.seq = (mav.seq + 1) % 256
            if to == onboard.ADDRESS:
                self.onboard.receive(buf)
            elif self.kind == "udpout":
                self._sendto(buf, None)
            elif to is not None:
                self._sendto(buf, to)
            else:
                for addr in self.clients.addresses():
                    self._sendto(buf, addr)
            self.stats["sent"] += 1
            self._record(buf)

    def _sendto(self, buf: bytes, addr: Hashable) -> None:
        try:
            if addr is None:
                self.sock.send(buf)  # connected (udpout)
            else:
                self.sock.sendto(buf, addr)
        except OSError:  # a full buffer, an ICMP error of an earlier send: UDP loses it
            self.stats["send_errors"] += 1

    def _send_outbox(self) -> None:
        box = self.autopilot.outbox
        msgs = list(box)
        box.clear()
        self._send(msgs)

    def _stream(self, wall: float) -> None:
        self._send(self.telemetry.due(wall))

    def _record(self, buf: bytes | bytearray) -> None:
        if self._tlog is not None:  # stamped with the vehicle's UTC clock
            stamp = unix_us(self.telemetry.start_time, self.autopilot.t)
            self._tlog.write(struct.pack(">Q", stamp) + bytes(buf))
