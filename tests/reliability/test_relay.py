"""The lossy UDP relay: drop, duplicate, reorder and delay rates, both directions, seeded."""

from __future__ import annotations

import itertools
import math
import socket
import threading
import time

import pytest

from reliability.relay import Faults, Relay, main

N = 2000
WINDOW = 20  # datagrams in flight at a time: far below any socket buffer


class Echo:
    """A UDP server that sends every datagram back, and remembers what arrived."""

    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.port = self.sock.getsockname()[1]
        self.got: list[bytes] = []
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._run, daemon=True)
        self._t.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                data, addr = self.sock.recvfrom(65535)
            except TimeoutError:
                continue
            self.got.append(data)
            self.sock.sendto(data, addr)

    def close(self) -> None:
        self._stop.set()
        self._t.join(timeout=2)
        self.sock.close()


def _exchange(relay: Relay, echo: Echo, n: int = N, timeout_s: float = 60.0) -> list[bytes]:
    """Send n numbered datagrams through the relay to the echo, WINDOW at a time: a window
    goes out once everything before it has gone the whole way, so at most WINDOW datagrams
    wait in any socket buffer and none is lost there however loaded the machine is (the
    relay is the only one that drops). What came back, in arrival order."""
    c = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    c.setblocking(False)
    back: list[bytes] = []
    deadline = time.monotonic() + timeout_s
    try:
        for start in range(0, n, WINDOW):
            sent = min(n, start + WINDOW)
            for k in range(start, sent):
                c.sendto(k.to_bytes(4, "big"), ("127.0.0.1", relay.port))
            while not _settled(relay, echo, sent, back):
                assert time.monotonic() < deadline, (sent, relay.stats(), len(echo.got))
                time.sleep(0.001)
                while True:
                    try:
                        back.append(c.recv(65535))
                    except BlockingIOError:
                        break
        return back
    finally:
        c.close()


def _settled(relay: Relay, echo: Echo, sent: int, back: list[bytes]) -> bool:
    """Every datagram sent has been read by the relay, and every copy the relay kept has
    been sent on, reached the echo, come back through the relay and reached the client."""
    up, down = relay.up.stats, relay.down.stats
    kept_up = up["in"] - up["dropped"] + up["duplicated"]
    kept_down = down["in"] - down["dropped"] + down["duplicated"]
    return (up["in"] == sent and up["out"] == kept_up and len(echo.got) == kept_up
            and down["in"] == len(echo.got) and down["out"] == kept_down
            and len(back) == kept_down)


@pytest.fixture
def echo():
    e = Echo()
    yield e
    e.close()


def _binomial_ok(count: int, n: int, p: float) -> bool:
    return abs(count - n * p) <= 4.5 * math.sqrt(n * p * (1 - p)) + 1


def test_drops_each_way_at_the_set_rate(echo):
    with Relay(("127.0.0.1", echo.port), up=Faults(drop=0.1), seed=3) as r:
        back = _exchange(r, echo)
        up, down = r.stats()["up"], r.stats()["down"]
    # the relay read every datagram and dropped a tenth of each direction, no more
    assert up["in"] == N and _binomial_ok(up["dropped"], N, 0.1)
    assert down["in"] == len(echo.got) and _binomial_ok(down["dropped"], len(echo.got), 0.1)
    # what it dropped is exactly what is missing: in order, once each, no other loss
    seq = [int.from_bytes(d, "big") for d in echo.got]
    assert seq == sorted(set(seq)) and len(seq) == N - up["dropped"]
    came_back = [int.from_bytes(d, "big") for d in back]
    assert came_back == sorted(set(came_back)) and set(came_back) <= set(seq)
    assert len(came_back) == len(seq) - down["dropped"]


def test_the_fault_pattern_is_a_function_of_the_seed(echo):
    runs = []
    for seed in (5, 5, 6):
        echo.got.clear()
        with Relay(("127.0.0.1", echo.port), up=Faults(drop=0.3), down=Faults(),
                   seed=seed) as r:
            _exchange(r, echo, 300)
        runs.append(sorted(int.from_bytes(d, "big") for d in echo.got))
    assert runs[0] == runs[1] != runs[2]
    assert _binomial_ok(300 - len(runs[0]), 300, 0.3)


def test_duplicates_and_reorders(echo):
    up = Faults(duplicate=0.2, reorder=0.2)
    with Relay(("127.0.0.1", echo.port), up=up, down=Faults(), seed=11) as r:
        _exchange(r, echo, 500)
        st = r.stats()
    seq = [int.from_bytes(d, "big") for d in echo.got]
    assert sorted(set(seq)) == list(range(500))  # nothing lost
    assert len(seq) - 500 == st["up"]["duplicated"] and _binomial_ok(len(seq) - 500, 500, 0.2)
    # a held-back datagram arrives after a later one (the relay may read a whole window at
    # once and put every held one behind it, so count late arrivals, not adjacent swaps)
    late = sum(1 for k, before in zip(seq[1:], itertools.accumulate(seq, max), strict=False)
               if k < before)
    assert late >= 0.5 * st["up"]["reordered"] > 0


def test_delay(echo):
    with Relay(("127.0.0.1", echo.port), up=Faults(delay_s=0.05), down=Faults(delay_s=0.05),
               seed=1) as r:
        c = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        c.settimeout(2)
        try:
            t0 = time.monotonic()
            c.sendto(b"ping", ("127.0.0.1", r.port))
            assert c.recv(100) == b"ping"
            rtt = time.monotonic() - t0
        finally:
            c.close()
    assert 0.1 <= rtt < 0.3


def test_bad_rates_are_refused(capsys):
    with pytest.raises(ValueError, match="drop must be a probability"):
        Faults(drop=1.5)
    assert main(["--to", "127.0.0.1:9", "--drop", "-0.1"]) == 2
    assert "drop must be a probability" in capsys.readouterr().err
