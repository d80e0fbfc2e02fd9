"""A minimal PX4-like vehicle on a free loopback UDP port, for link tests.

It sends HEARTBEATs (QUADROTOR, PX4, custom mode enabled) at 5 Hz to every ground station it
has heard from, answers COMMAND_LONG/INT with an ACCEPTED COMMAND_ACK so MAVSDK's discovery
requests do not hang, and runs :class:`flight.mission_protocol.MissionServer` for the mission
protocol. ``drop(msg) -> bool`` can lose chosen outgoing or incoming messages.
"""

from __future__ import annotations

import select
import threading
import time
from collections.abc import Callable

from flight.mission_protocol import MissionServer, mav, mavutil


class VehiclePeer:
    def __init__(self, validator=None, *, drop_out: Callable | None = None,
                 drop_in: Callable | None = None, heartbeat_hz: float = 5.0,
                 **server_options) -> None:
        self.conn = mavutil.mavlink_connection("udpin:127.0.0.1:0", source_system=1,
                                               source_component=1)
        self.port = self.conn.port.getsockname()[1]
        self.server = MissionServer(validator, **server_options)
        self.drop_out, self.drop_in = drop_out, drop_in
        self.period = 1.0 / heartbeat_hz
        self.received: list[str] = []  # types of mission-protocol messages that arrived
        self.sent: list[str] = []
        self.errors: list[BaseException] = []
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._run, name=f"vehicle-{self.port}",
                                        daemon=True)
        self._thread.start()

    @property
    def url(self) -> str:
        return f"udpout:127.0.0.1:{self.port}"

    def __enter__(self) -> VehiclePeer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        self.conn.close()
        if self.errors:
            raise self.errors[0]

    def _send(self, msgs: list) -> None:
        for m in msgs:
            if self.drop_out and self.drop_out(m):
                continue
            if m.get_type().startswith("MISSION"):
                self.sent.append(m.get_type())
            self.conn.mav.send(m)

    def _run(self) -> None:
        try:
            next_beat = 0.0
            while not self._stop.is_set():
                now = time.monotonic()
                if now >= next_beat and self.conn.clients:
                    self.conn.mav.heartbeat_send(mav.MAV_TYPE_QUADROTOR,
                                                 mav.MAV_AUTOPILOT_PX4,
                                                 mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                                                 0x03040000, mav.MAV_STATE_STANDBY)
                    next_beat = now + self.period
                deadline = self.server.next_deadline()
                wait = min(0.02, max(0.0, (deadline or now + 1) - now))
                select.select([self.conn.port], [], [], wait)
                while True:
                    m = self.conn.recv_msg()
                    if m is None:
                        break
                    self._handle(m)
                with self._lock:
                    self._send(self.server.tick(time.monotonic()))
        except BaseException as e:  # surfaced by close()
            self.errors.append(e)

    def _handle(self, m) -> None:
        t = m.get_type()
        if t == "BAD_DATA":
            return
        if self.drop_in and self.drop_in(m):
            return
        if t in ("COMMAND_LONG", "COMMAND_INT"):
            self.conn.mav.command_ack_send(m.command, mav.MAV_RESULT_ACCEPTED, 0, 0,
                                           m.get_srcSystem(), m.get_srcComponent())
            return
        if t.startswith("MISSION"):
            self.received.append(t)
        with self._lock:
            self._send(self.server.handle(m, time.monotonic()))
