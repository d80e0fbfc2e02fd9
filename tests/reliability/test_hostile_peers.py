"""Hostile and careless peers (issue 15, points 2, 3 and 7): two ground stations behind the same
ids never mix one mission, answers reach only the station that asked, and no flood of
heartbeats takes the place of a client the vehicle serves. Frame-level stations on their own
loopback ports; every wait has a deadline and the checks are on the endpoint's counters."""

from __future__ import annotations

import socket
import threading

import pytest

from flight import link as fl
from flight import mission as fm
from flight.mission_protocol import ACCEPTED, DENIED, OPERATION_CANCELLED, item_msg, mav
from reliability.links import survey, survey_scenario
from reliability.raw_gcs import RawGcs, read_all, taken, wait_until
from sim.px4.endpoint import MAX_CLIENTS, Endpoint

KEY = bytes(range(7, 39))


@pytest.fixture(scope="module", autouse=True)
def quiet():
    fl.quiet_mavsdk_logs()


@pytest.fixture(scope="module")
def scn():
    return survey_scenario()


def _stored(ep):
    return ep.autopilot.server.items(fm.MISSION)


def _same(a, b) -> bool:
    return len(a) == len(b) and all(fm.same_on_wire(x, y, ignore_current=True)
                                    for x, y in zip(a, b, strict=True))


def _acks(gcs: RawGcs) -> list[int]:
    return [m.type for m in gcs.got if m.get_type() == "MISSION_ACK"]


# -- point 2: a transfer's partner is its address and its ids ------------------------------
def test_two_stations_with_the_same_ids_never_mix_one_mission(scn):
    a_items, b_items = survey(scn, 8, 20.0).items, survey(scn, 8, 30.0).items
    with Endpoint(scn) as ep:
        a, b = RawGcs(ep.port, 255, 190), RawGcs(ep.port, 255, 190)  # two ports, one pair of ids
        try:
            steps = [(a, [mav.MAVLink_mission_count_message(1, 1, 8, 0)]),
                     (a, [item_msg(it, (1, 1)) for it in a_items[:4]]),
                     (b, [mav.MAVLink_mission_count_message(1, 1, 8, 0)]),
                     (b, [item_msg(it, (1, 1)) for it in b_items[:4]]),
                     (a, [item_msg(it, (1, 1)) for it in a_items[4:]])]
            for gcs, msgs in steps:  # interleaved, each step read before the next
                before = taken(ep)
                gcs.send(*msgs)
                assert read_all(ep, before, len(msgs))
            assert a.wait(lambda m: m.get_type() == "MISSION_ACK") is not None
            assert b.ping() and a.ping()
        finally:
            a.close()
            b.close()
        assert _same(_stored(ep), a_items)
        assert _acks(a) == [ACCEPTED] and _acks(b) == [DENIED]
        assert ep.autopilot.server.busy_refusals == 1


# -- point 3: answers go to the station that asked -----------------------------------------
def test_a_command_ack_reaches_only_the_station_that_sent_the_command(scn):
    with Endpoint(scn) as ep:
        a, b = RawGcs(ep.port, 250, 190), RawGcs(ep.port, 251, 190)
        try:
            assert b.ping()  # both are clients
            # DENIED, with a STATUSTEXT for a only (PX4 arms without a mission: take off)
            takeoff = a.command(mav.MAV_CMD_NAV_TAKEOFF)
            assert takeoff is not None and takeoff.result == mav.MAV_RESULT_DENIED
            a.send(mav.MAVLink_mission_request_list_message(1, 1, 0))
            assert a.wait(lambda m: m.get_type() == "MISSION_COUNT") is not None
            assert b.ping()  # FIFO: what the vehicle sent b before its own answer has arrived
        finally:
            a.close()
            b.close()
        answers = [m for m in b.got if m.get_type() in ("COMMAND_ACK", "MISSION_COUNT",
                                                         "STATUSTEXT")]
        assert [m.get_type() for m in answers] == ["COMMAND_ACK", "COMMAND_ACK"]  # its pings
        assert all((m.target_system, m.target_component) == (251, 190) for m in answers)
        assert any(m.get_type() == "HEARTBEAT" for m in b.got)  # broadcasts still reach it


def test_an_abandoned_upload_ends_without_a_stale_ack_to_anyone_else(scn):
    with Endpoint(scn) as ep:
        server = ep.autopilot.server
        gone, other = RawGcs(ep.port, 240, 190), RawGcs(ep.port, 241, 190)
        try:
            assert other.ping()
            gone.send(mav.MAVLink_mission_count_message(1, 1, 5, 0))
            assert wait_until(lambda: server.upload is not None)
            assert wait_until(lambda: server.upload is None, 15.0)  # re-requests, then gives up
            told = gone.wait(lambda m: m.get_type() == "MISSION_ACK")
            assert told is not None and told.type == OPERATION_CANCELLED  # as the spec says
            link = fl.open_link(ep.url, "mavsdk", timeout_s=10)
            try:
                assert link.download(fm.MISSION) == ()
            finally:
                link.close()
            assert other.ping()
        finally:
            gone.close()
            other.close()
        assert _acks(other) == []


def test_a_cancelled_upload_ends_at_once(scn):
    # MAVSDK's cancel is a MISSION_ACK OPERATION_CANCELLED: the vehicle stops asking for items
    # (and sends no OPERATION_CANCELLED of its own later, which the station's next transfer
    # would take for its answer)
    with Endpoint(scn) as ep:
        server = ep.autopilot.server
        gcs = RawGcs(ep.port, 242, 190)
        try:
            gcs.send(mav.MAVLink_mission_count_message(1, 1, 5, 0))
            assert wait_until(lambda: server.upload is not None)
            gcs.send(mav.MAVLink_mission_ack_message(1, 1, OPERATION_CANCELLED, 0))
            assert gcs.ping()
            assert server.upload is None
        finally:
            gcs.close()


# -- point 7: client-table floods ----------------------------------------------------------
HEARTBEAT = mav.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3)


class Flood:
    """Unsigned HEARTBEATs from ``n`` addresses, in passes, until stopped; ``keep()`` runs
    before each pass (the clients that go on talking). Each pass waits until the endpoint has
    read it, so the flood measures the endpoint, not the socket buffer."""

    def __init__(self, ep, n: int, keep=lambda: None) -> None:
        self.ep, self.keep = ep, keep
        self.frame = HEARTBEAT.pack(mav.MAVLink(None, 200, 1))
        self.socks = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(n)]
        for sock in self.socks:
            sock.bind(("127.0.0.1", 0))
        self.passes = 0
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self.run)

    def one_pass(self) -> None:
        self.keep()
        for k in range(0, len(self.socks), 50):
            before = taken(self.ep)
            for sock in self.socks[k:k + 50]:
                sock.sendto(self.frame, ("127.0.0.1", self.ep.port))
            assert read_all(self.ep, before, len(self.socks[k:k + 50]), timeout=30.0)
        self.passes += 1

    def run(self) -> None:
        while not self.stop.is_set() or self.passes < 2:
            self.one_pass()

    def __enter__(self) -> Flood:
        self.thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop.set()
        self.thread.join(60.0)
        self.close()
        assert not self.thread.is_alive()

    def close(self) -> None:
        for sock in self.socks:
            sock.close()


def test_a_heartbeat_flood_from_300_addresses_takes_no_clients_place(scn):
    m = survey(scn, 106)
    with Endpoint(scn) as ep:
        watcher = RawGcs(ep.port, 230, 190)  # a ground station that only watches
        link = fl.open_link(ep.url, "pymavlink", timeout_s=10)  # ... and one that uploads
        try:
            address = link.conn.port.getsockname()
            with Flood(ep, 300, keep=lambda: watcher.send(HEARTBEAT)) as flood:
                link.upload(fm.MISSION, m.items)  # during the flood
                assert wait_until(lambda: flood.passes >= 2, 60.0)
            assert _same(_stored(ep), m.items)
            assert watcher.address in ep.clients and address in ep.clients
            assert ep.clients.turned_away >= 300 - MAX_CLIENTS and ep.clients.evicted == 0
            watcher.poll()
            assert watcher.wait(lambda x: x.get_type() == "GLOBAL_POSITION_INT") is not None
        finally:
            link.close()
            watcher.close()


def test_unsigned_heartbeats_never_displace_a_signed_client(scn):
    with Endpoint(scn, signing_key=KEY) as ep:
        signed = RawGcs(ep.port, 232, 190, key=KEY)
        late = RawGcs(ep.port, 233, 190, key=KEY)
        try:
            signed.send(HEARTBEAT)  # signed, watching only
            assert wait_until(lambda: signed.address in ep.clients)
            flood = Flood(ep, 300, keep=lambda: signed.send(HEARTBEAT))
            try:
                flood.one_pass()
                flood.one_pass()
            finally:
                flood.close()
            assert signed.address in ep.clients and len(ep.clients) == MAX_CLIENTS
            late.send(HEARTBEAT)  # a signed newcomer takes an unsigned client's place
            assert wait_until(lambda: late.address in ep.clients)
            assert signed.address in ep.clients and ep.clients.evicted == 1
            assert signed.ping()
        finally:
            signed.close()
            late.close()
