"""The endpoint's receive queue: fair turns per sender, so that no flood delays a client the
vehicle serves.

Each round first reads everything waiting in the socket (reading costs microseconds, parsing
tens of them) into a bounded queue per sender, then hands out at most :data:`PER_ROUND`
datagrams, at most :data:`SOURCE_ROUND` from any one sender, the favoured senders (the clients
the vehicle serves) first and the others in turns from a rotating start. A flood from a few
addresses overflows only its own queues (what does not fit is dropped and counted: the
per-sender rate limit), and a flood from many addresses waits behind the served clients. The
kernel's socket buffer, which drops whatever arrives when it is full, is emptied every round,
so the datagrams of a served client are no longer lost behind a flood.
"""

from __future__ import annotations

import errno
import socket
from collections import deque
from collections.abc import Callable, Hashable

READ_MAX = 4096  # datagrams read from the socket per round
PER_SOURCE = 1024  # datagrams queued per sender
MAX_SOURCES = 4096  # senders with datagrams queued
MAX_BYTES = 8 << 20  # bytes queued in all
PER_ROUND = 64  # datagrams handed out per round (a served client waits at most this many)
SOURCE_ROUND = 16  # ... of them from one sender


class Intake:
    """The queue in front of ``sock`` (non-blocking); see the module docstring."""

    def __init__(self, sock: socket.socket) -> None:
        self.sock = sock
        self.read = 0  # datagrams read from the socket
        self.dropped = 0  # ... and dropped because their sender's queue (or all) was full
        self._queues: dict[Hashable, deque[bytes]] = {}
        self._bytes = 0
        self._turn = 0

    @property
    def pending(self) -> bool:
        return bool(self._queues)

    @property
    def queued(self) -> int:
        return sum(len(q) for q in self._queues.values())

    def fill(self) -> None:
        """Read what waits in the socket (at most READ_MAX datagrams) into the queues."""
        for _ in range(READ_MAX):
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
            self.read += 1
            q = self._queues.get(addr)
            if q is None and len(self._queues) < MAX_SOURCES:
                q = self._queues[addr] = deque()
            if q is None or len(q) >= PER_SOURCE or self._bytes + len(data) > MAX_BYTES:
                self.dropped += 1
                continue
            q.append(data)
            self._bytes += len(data)

    def take(self, favoured: Callable[[Hashable], bool]) -> list[tuple[bytes, Hashable]]:
        """This round's datagrams, ``(data, sender)``: favoured senders first, then the others
        from a start that moves on every round; in the order each sender sent them."""
        senders = list(self._queues)
        if len(senders) > 1:
            k = self._turn % len(senders)
            self._turn += 1
            senders = senders[k:] + senders[:k]
            senders.sort(key=lambda a: not favoured(a))  # stable: the turns stay in order
        out: list[tuple[bytes, Hashable]] = []
        for addr in senders:
            q = self._queues[addr]
            for _ in range(min(SOURCE_ROUND, len(q), PER_ROUND - len(out))):
                data = q.popleft()
                self._bytes -= len(data)
                out.append((data, addr))
            if not q:
                del self._queues[addr]
            if len(out) >= PER_ROUND:
                break
        return out
