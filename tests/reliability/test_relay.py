"""The lossy UDP relay: drop, duplicate, reorder and delay rates, both directions, seeded."""

from __future__ import annotations

import math
import socket
import threading
import time

import pytest

from reliability.relay import Faults, Relay, main

N = 2000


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


def _exchange(relay: Relay, n: int = N, gap_s: float = 0.0) -> list[bytes]:
    """Send n numbered datagrams through the relay; what came back, in arrival order."""
    c = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    c.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
    c.settimeout(0.3)
    back = []
    try:
        for k in range(n):
            c.sendto(k.to_bytes(4, "big"), ("127.0.0.1", relay.port))
            if gap_s:
                time.sleep(gap_s)
            elif k % 50 == 49:
                time.sleep(0.002)  # stay below the socket buffers
        while True:
            try:
                back.append(c.recv(65535))
            except TimeoutError:
                return back
    finally:
        c.close()


@pytest.fixture
def echo():
    e = Echo()
    yield e
    e.close()


def _binomial_ok(count: int, n: int, p: float) -> bool:
    return abs(count - n * p) <= 4.5 * math.sqrt(n * p * (1 - p)) + 1


def test_drops_each_way_at_the_set_rate(echo):
    with Relay(("127.0.0.1", echo.port), up=Faults(drop=0.1), seed=3) as r:
        back = _exchange(r)
        st = r.stats()
    up_lost = N - len(echo.got)
    assert st["up"]["dropped"] == up_lost and _binomial_ok(up_lost, N, 0.1)
    assert st["down"]["dropped"] == len(echo.got) - len(back)
    assert _binomial_ok(st["down"]["dropped"], len(echo.got), 0.1)
    assert len(set(back)) == len(back)  # no duplicates without duplicate faults


def test_the_fault_pattern_is_a_function_of_the_seed(echo):
    runs = []
    for seed in (5, 5, 6):
        echo.got.clear()
        with Relay(("127.0.0.1", echo.port), up=Faults(drop=0.3), down=Faults(),
                   seed=seed) as r:
            _exchange(r, 300)
        runs.append(sorted(int.from_bytes(d, "big") for d in echo.got))
    assert runs[0] == runs[1] != runs[2]
    assert _binomial_ok(300 - len(runs[0]), 300, 0.3)


def test_duplicates_and_reorders(echo):
    up = Faults(duplicate=0.2, reorder=0.2)
    with Relay(("127.0.0.1", echo.port), up=up, down=Faults(), seed=11) as r:
        _exchange(r, 500, gap_s=0.0005)
        st = r.stats()
    seq = [int.from_bytes(d, "big") for d in echo.got]
    assert sorted(set(seq)) == list(range(500))  # nothing lost
    assert len(seq) - 500 == st["up"]["duplicated"] and _binomial_ok(len(seq) - 500, 500, 0.2)
    inversions = sum(1 for a, b in zip(seq, seq[1:], strict=False) if b < a)
    assert inversions >= 0.5 * st["up"]["reordered"] > 0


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
