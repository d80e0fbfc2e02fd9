"""What the reliability tests share: waiting for a vehicle's answer with a deadline."""

from __future__ import annotations

import time


def command_ack(conn, command: int, timeout: float):
    """The COMMAND_ACK for ``command`` on a pymavlink connection, or None after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while (left := deadline - time.monotonic()) > 0:
        m = conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=left)
        if m is not None and m.command == command:
            return m
    return None
