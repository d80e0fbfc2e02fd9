"""A lossy UDP relay between ground stations and a vehicle: drops, duplicates, reorders and
delays datagrams at set rates, each direction on its own seeded random stream (the same
traffic meets the same faults).

Ground stations send to the relay's port; the relay forwards to ``target`` from its own
socket, and sends what comes back to the ground station heard last. Used by the endpoint's
tests and by reliability campaigns::

    python -m reliability.relay --to 127.0.0.1:14540 --listen 127.0.0.1:14541 --drop 0.1 --seed 3
"""

from __future__ import annotations

import argparse
import heapq
import random
import select
import socket
import sys
import threading
import time
from collections import Counter
from dataclasses import dataclass

MAX_QUEUE = 10_000  # datagrams held for delay or reordering; more are dropped
REORDER_HOLD_S = 0.05  # a held-back datagram goes out after the next one, or after this long


@dataclass(frozen=True)
class Faults:
    """What happens to the datagrams of one direction: each is dropped with probability
    ``drop``; a kept one is sent twice with probability ``duplicate`` and held back behind
    the next one with probability ``reorder``; every copy is delayed by ``delay_s`` plus a
    uniform ``jitter_s``."""

    drop: float = 0.0
    duplicate: float = 0.0
    reorder: float = 0.0
    delay_s: float = 0.0
    jitter_s: float = 0.0

    def __post_init__(self) -> None:
        for name in ("drop", "duplicate", "reorder"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise ValueError(f"{name} must be a probability in [0, 1], got {v:g}")
        if self.delay_s < 0 or self.jitter_s < 0:
            raise ValueError("delay and jitter must be >= 0 seconds")


class _Direction:
    def __init__(self, name: str, faults: Faults, seed: int) -> None:
        self.name, self.f = name, faults
        self.rng = random.Random(f"{seed}:{name}")
        self.held: tuple | None = None  # (time held, copies) waiting for the next datagram
        self.stats = Counter()

    def admit(self, data: bytes, addr, now: float) -> list[tuple[float, bytes, tuple]]:
        """(send time, data, address) copies of one datagram after the faults. A fixed number
        of draws per datagram keeps the fault pattern a function of the seed and the count."""
        f, r = self.f, self.rng
        u_drop, u_dup, u_ord, u_j1, u_j2 = (r.random() for _ in range(5))
        self.stats["in"] += 1
        if u_drop < f.drop:
            self.stats["dropped"] += 1
            return self._release(now, [])
        copies = [(now + f.delay_s + u_j1 * f.jitter_s, data, addr)]
        if u_dup < f.duplicate:
            self.stats["duplicated"] += 1
            copies.append((now + f.delay_s + u_j2 * f.jitter_s, data, addr))
        if u_ord < f.reorder and self.held is None:
            self.stats["reordered"] += 1
            self.held = (now, copies)
            return []
        return self._release(now, copies)

    def _release(self, now: float, copies: list) -> list:
        if self.held is not None:
            _, held = self.held
            self.held = None
            late = max((t for t, _, _ in copies), default=now) + 1e-6  # after this datagram
            copies = copies + [(max(t, late), d, a) for t, d, a in held]
        return copies

    def expire(self, now: float) -> list:
        if self.held is not None and now - self.held[0] >= REORDER_HOLD_S:
            return self._release(now, [])
        return []


class Relay:
    """The relay (see the module docstring); ``start()`` runs it in a thread, ``close()``
    stops it. :attr:`port` is where ground stations send; ``stats()`` counts per direction."""

    def __init__(self, target: tuple[str, int], *, listen: tuple[str, int] = ("127.0.0.1", 0),
                 up: Faults = Faults(), down: Faults | None = None, seed: int = 1) -> None:
        self.target = (socket.gethostbyname(target[0]), int(target[1]))
        self.front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.front.bind(listen)
        self.back = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.back.bind((listen[0] if listen[0] != "0.0.0.0" else "127.0.0.1", 0))
        for s in (self.front, self.back):
            s.setblocking(False)
        self.port = self.front.getsockname()[1]
        self.up = _Direction("up", up, seed)  # ground station -> vehicle
        self.down = _Direction("down", down if down is not None else up, seed)
        self.client: tuple | None = None
        self._queue: list = []  # heap of (send time, n, socket, data, address)
        self._n = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    @property
    def url(self) -> str:
        """Where a ground station connects (pymavlink URL)."""
        host = self.front.getsockname()[0]
        return f"udpout:{'127.0.0.1' if host == '0.0.0.0' else host}:{self.port}"

    def stats(self) -> dict[str, dict[str, int]]:
        return {"up": dict(self.up.stats), "down": dict(self.down.stats)}

    def start(self) -> Relay:
        self._thread = threading.Thread(target=self.run, name=f"relay-{self.port}",
                                        daemon=True)
        self._thread.start()
        return self

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)
        self.front.close()
        self.back.close()

    def __enter__(self) -> Relay:
        return self.start() if self._thread is None else self

    def __exit__(self, *exc) -> None:
        self.close()

    def run(self) -> None:
        """Relay until :meth:`close` (or Ctrl-C when run in this thread)."""
        while not self._stop.is_set():
            now = time.monotonic()
            wait = 0.05
            if self._queue:
                wait = max(0.0, min(wait, self._queue[0][0] - now))
            if self.up.held is not None or self.down.held is not None:
                wait = min(wait, REORDER_HOLD_S / 2)
            ready, _, _ = select.select([self.front, self.back], [], [], wait)
            now = time.monotonic()
            if self.front in ready:
                self._read(self.front, self.up, now)
            if self.back in ready:
                self._read(self.back, self.down, now)
            self._put(self.back, self.up.expire(now))
            self._put(self.front, self.down.expire(now))
            self._flush(time.monotonic())

    def _read(self, sock: socket.socket, d: _Direction, now: float) -> None:
        for _ in range(256):
            try:
                data, addr = sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError, ConnectionRefusedError):
                return
            if d is self.up:
                self.client = addr
                self._put(self.back, d.admit(data, self.target, now))
            elif addr == self.target and self.client is not None:
                self._put(self.front, d.admit(data, self.client, now))

    def _put(self, sock: socket.socket, copies: list) -> None:
        for t, data, addr in copies:
            if len(self._queue) >= MAX_QUEUE:
                continue
            self._n += 1
            heapq.heappush(self._queue, (t, self._n, sock, data, addr))

    def _flush(self, now: float) -> None:
        q = self._queue
        while q and q[0][0] <= now:
            _, _, sock, data, addr = heapq.heappop(q)
            d = self.up if sock is self.back else self.down
            try:
                sock.sendto(data, addr)
                d.stats["out"] += 1
            except OSError:
                d.stats["send_errors"] += 1


def _hostport(text: str) -> tuple[str, int]:
    host, _, port = text.rpartition(":")
    if not host or not port.isdigit():
        raise argparse.ArgumentTypeError(f"expected HOST:PORT, got {text!r}")
    return host, int(port)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m reliability.relay",
                                description=__doc__.split("\n")[0])
    p.add_argument("--to", type=_hostport, required=True, metavar="HOST:PORT",
                   help="the vehicle (e.g. uavtp serve's udpin address)")
    p.add_argument("--listen", type=_hostport, default=("127.0.0.1", 14541),
                   metavar="HOST:PORT", help="where ground stations send (default "
                   "127.0.0.1:14541)")
    for name, helptext in (("drop", "probability a datagram is lost"),
                           ("duplicate", "probability it arrives twice"),
                           ("reorder", "probability it arrives after the next one")):
        p.add_argument(f"--{name}", type=float, default=0.0, help=f"{helptext} (default 0)")
    p.add_argument("--delay", type=float, default=0.0, metavar="S", help="added latency, s")
    p.add_argument("--jitter", type=float, default=0.0, metavar="S",
                   help="uniform extra latency up to S seconds")
    p.add_argument("--seed", type=int, default=1)
    a = p.parse_args(argv)
    try:
        faults = Faults(a.drop, a.duplicate, a.reorder, a.delay, a.jitter)
        relay = Relay(a.to, listen=a.listen, up=faults, seed=a.seed)
    except (ValueError, OSError) as e:
        print(f"python -m reliability.relay: {e}", file=sys.stderr)
        return 2
    print(f"relaying {relay.url} -> {a.to[0]}:{a.to[1]} with {faults}", file=sys.stderr)
    try:
        relay.run()
    except KeyboardInterrupt:
        pass
    finally:
        relay.close()
        print(f"relay statistics: {relay.stats()}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
