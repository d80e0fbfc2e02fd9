"""MAVSDK's UDP link to a vehicle through a socket of ours: MAVSDK's own ``udpout://`` socket is
bound to every address (0.0.0.0) and cannot be told otherwise, so for a ``udpout`` URL MAVSDK
gets a ``raw://`` connection and :class:`RawUdpBridge` carries its bytes over a UDP socket
connected to the vehicle (:mod:`flight.udp`: bound to the loopback for a vehicle on this
machine, deaf to anyone else).
"""

from __future__ import annotations

import os
import socket
import threading

from flight.mission_wire import mav
from flight.udp import udp_to

RECV_TIMEOUT_S = 0.1  # how often the receiving thread looks whether it should stop


class RawUdpBridge:
    """Datagrams between a MAVSDK instance with a ``raw://`` connection (``sdk``: the
    synchronous ``mavsdk.mavsdk.Mavsdk``) and the vehicle at ``(host, port)``. A thread feeds
    what arrives to MAVSDK; MAVSDK's outgoing bytes are sent from its own thread. At the start
    a ground-station HEARTBEAT with MAVSDK's ids goes out, so that a vehicle waiting for
    ground stations answers at once (MAVSDK's first one comes a second later)."""

    def __init__(self, sdk, host: str, port: int, ids: tuple[int, int]) -> None:
        self.sock = udp_to(host, port)
        self.sent = self.received = 0
        self._sdk = sdk
        # a blocking twin of the socket for the reader (the sender must never block)
        self._reader = socket.socket(fileno=os.dup(self.sock.fileno()))
        self._reader.settimeout(RECV_TIMEOUT_S)
        self._stop = threading.Event()
        self._handle = sdk.subscribe_raw_bytes_to_be_sent(self._send)
        self._thread = threading.Thread(target=self._pump, name="mavsdk-udp", daemon=True)
        self._thread.start()
        hello = mav.MAVLink_heartbeat_message(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0,
                                              mav.MAV_STATE_ACTIVE, 3)
        self._send(hello.pack(mav.MAVLink(None, *ids)))

    @property
    def local_address(self) -> tuple[str, int]:
        return self.sock.getsockname()

    def _send(self, data: bytes) -> None:
        try:
            self.sock.send(data)
            self.sent += 1
        except OSError:  # a full buffer or an ICMP error of an earlier datagram: UDP loses it
            pass

    def _pump(self) -> None:
        while not self._stop.is_set():
            try:
                data = self._reader.recv(65535)
            except (TimeoutError, ConnectionRefusedError, InterruptedError):
                continue
            except OSError:  # closed under us
                return
            self.received += 1
            self._sdk.pass_received_raw_bytes(data)

    def close(self) -> None:
        """Stop the thread and close the socket (before MAVSDK is destroyed)."""
        self._stop.set()
        self._thread.join(2 * RECV_TIMEOUT_S + 1.0)
        self._sdk.unsubscribe_raw_bytes_to_be_sent(self._handle)
        self._reader.close()
        self.sock.close()
