"""The ground stations a vehicle listening on ``udpin`` sends its heartbeats and telemetry to:
a table of at most :data:`MAX_CLIENTS` addresses where no flood takes a client's place.

Every address that sends valid MAVLink asks for a place. A client ranks by what the vehicle
knows of it: signed (its frames verified with the signing key) above unsigned, and served (it
sent a command or a mission message that the vehicle answered) above heard only. When the
table is full a newcomer takes the place of the lowest-ranked, least recently heard client
only if that one ranks below it or has been silent for :data:`STALE_S`; otherwise it is turned
away (counted), and still gets the answers to what it asks (they are addressed, not
broadcast). So unsigned traffic never displaces a signed client, a flood of heartbeats from
any number of addresses displaces nobody who is still talking, and a client that falls silent
for :data:`CLIENT_TIMEOUT_S` is dropped.
"""

from __future__ import annotations

from collections.abc import Hashable
from dataclasses import dataclass

MAX_CLIENTS = 8
CLIENT_TIMEOUT_S = 30.0
STALE_S = 5.0  # a ground station heartbeats at 1 Hz; MAVSDK drops a link after 3 s of silence


@dataclass
class Client:
    last: float  # wall time last heard
    signed: bool = False
    served: bool = False

    @property
    def rank(self) -> tuple[bool, bool]:
        return self.signed, self.served


class ClientTable:
    """The table (see the module docstring); addresses are whatever ``recvfrom`` gives."""

    def __init__(self, capacity: int = MAX_CLIENTS, *, stale_s: float = STALE_S,
                 timeout_s: float = CLIENT_TIMEOUT_S) -> None:
        self.capacity, self.stale_s, self.timeout_s = capacity, stale_s, timeout_s
        self.turned_away = 0  # newcomers refused a place
        self.evicted = 0  # clients whose place a newcomer took
        self._clients: dict[Hashable, Client] = {}

    def __len__(self) -> int:
        return len(self._clients)

    def __contains__(self, addr: Hashable) -> bool:
        return addr in self._clients

    def addresses(self) -> list[Hashable]:
        return list(self._clients)

    def favoured(self, addr: Hashable) -> bool:
        """A client whose datagrams are read first: signed, or served."""
        c = self._clients.get(addr)
        return c is not None and (c.signed or c.served)

    def heard(self, addr: Hashable, wall: float, *, signed: bool = False,
              served: bool = False) -> bool:
        """``addr`` sent valid MAVLink (``signed``: verified; ``served``: answered). True when
        it is new in the table (the caller shows it a heartbeat at once)."""
        c = self._clients.get(addr)
        if c is not None:
            c.last = wall
            c.signed, c.served = c.signed or signed, c.served or served
            return False
        rank = (signed, served)
        if len(self._clients) >= self.capacity:
            victims = [a for a, v in self._clients.items()
                       if v.rank < rank or wall - v.last > self.stale_s]
            if not victims:
                self.turned_away += 1
                return False
            victim = min(victims, key=lambda a: (self._clients[a].rank, self._clients[a].last))
            del self._clients[victim]
            self.evicted += 1
        self._clients[addr] = Client(wall, signed, served)
        return True

    def expire(self, wall: float) -> list[Hashable]:
        """Drop the clients silent for ``timeout_s``; returns them."""
        gone = [a for a, c in self._clients.items() if wall - c.last > self.timeout_s]
        for a in gone:
            del self._clients[a]
        return gone
