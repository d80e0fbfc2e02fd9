"""Loopback unless told (issue 15, point 5): every UDP socket uavtp opens toward a vehicle or a
ground station on this machine is bound to 127.0.0.1, not to every address (0.0.0.0), where
anyone on the network could feed it forged messages: the clients of ``upload`` and ``fly``
(MAVSDK and pymavlink), the endpoint listening (``udpin``) or sending (``udpout``) to one
ground station. Read from /proc: the sockets this process holds and their local addresses."""

from __future__ import annotations

import os
import socket
import sys

import pytest

from flight import link as fl
from reliability.raw_gcs import wait_until
from sim.px4.endpoint import Endpoint
from sim.px4.ground_station import fly_through_endpoint
from tests.sim.helpers import mission, scenario

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")


@pytest.fixture(scope="module", autouse=True)
def quiet():
    fl.quiet_mavsdk_logs()


def udp_sockets() -> dict[str, tuple[str, int]]:
    """This process's IPv4 UDP sockets: inode -> (local address, port)."""
    mine = set()
    for fd in os.listdir("/proc/self/fd"):
        try:
            target = os.readlink(f"/proc/self/fd/{fd}")
        except OSError:
            continue
        if target.startswith("socket:["):
            mine.add(target[8:-1])
    out = {}
    with open("/proc/self/net/udp") as f:
        for line in f.readlines()[1:]:
            cols = line.split()
            if cols[9] in mine:
                addr, port = cols[1].split(":")
                ip = socket.inet_ntoa(bytes.fromhex(addr)[::-1])
                out[cols[9]] = (ip, int(port, 16))
    return out


@pytest.mark.parametrize("client", ["mavsdk", "pymavlink"])
def test_a_links_sockets_are_bound_to_the_loopback(client):
    with Endpoint(scenario()) as ep:
        before = udp_sockets()
        link = fl.open_link(ep.url, client, timeout_s=10)
        try:
            new = {k: v for k, v in udp_sockets().items() if k not in before}
        finally:
            link.close()
    assert new and all(ip == "127.0.0.1" for ip, _ in new.values()), new


def test_fly_through_the_endpoint_opens_only_loopback_sockets():
    scn = scenario()
    m = mission(scn, [(20.0, 20.0, 20.0), (60.0, 20.0, 20.0)])
    seen: list[dict] = []
    report, run = fly_through_endpoint(m, scn, "mavsdk",
                                       progress=lambda k, n: seen.append(udp_sockets()))
    assert run.finished and seen
    addresses = {v for s in seen for v in s.values()}
    assert addresses and all(ip == "127.0.0.1" for ip, _ in addresses), addresses


def test_an_endpoint_sending_to_one_ground_station_is_bound_to_the_loopback():
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gcs.bind(("127.0.0.1", 0))
    gcs.settimeout(5.0)
    try:
        with Endpoint(scenario(), listen=f"udpout:127.0.0.1:{gcs.getsockname()[1]}") as ep:
            assert wait_until(lambda: ep.stats["sent"] > 0)
            data, sender = gcs.recvfrom(65535)  # its heartbeat
            assert ep.sock.getsockname()[0] == "127.0.0.1" == sender[0]
            assert data[0] == 0xFD
    finally:
        gcs.close()
