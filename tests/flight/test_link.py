"""Real clients (MAVSDK 4 and our pymavlink client) against a loopback vehicle that runs the
sans-IO mission server: uploads, downloads, losses, rejections, and MAVSDK's .plan importer."""

from __future__ import annotations

import socket
import time
from dataclasses import replace

import pytest

from flight import link as fl
from flight import mission as fm
from flight.errors import LinkError, MissionRejected
from flight.feasibility import validator
from flight.mission import from_plan, mission_differences
from flight.mission_protocol import MissionClient, connect
from flight.plan_file import read_plan, write_plan
from tests.flight.helpers import (
    PAPER_3D_PATH,
    QGC,
    box_scenario,
    known_result,
    paper_2d,
    paper_3d,
)
from tests.flight.test_plan_file import rich_mission
from tests.flight.vehicle_peer import VehiclePeer

CLIENTS = ["mavsdk", "pymavlink"]


@pytest.fixture(scope="module")
def m3():
    return from_plan(known_result(PAPER_3D_PATH), paper_3d())


@pytest.fixture
def peer():
    with VehiclePeer() as p:
        yield p


def stored(peer) -> fm.Mission:
    s = peer.server
    return fm.Mission((0.0, 0.0, 0.0), s.items(fm.MISSION), s.items(fm.FENCE), s.items(fm.RALLY))


def test_mavsdk_imports_our_plan_files_identically(tmp_path, peer, m3):
    missions = [m3, rich_mission(m3), from_plan(known_result([[0, 0], [290, 290]]), paper_2d())]
    link = fl.open_link(peer.url, "mavsdk", timeout_s=5)
    try:
        for k, m in enumerate(missions):
            p = tmp_path / f"m{k}.plan"
            write_plan(m, p)
            imported = link.import_qgc(str(p))
            # mission items field for field (current too); fence and rally except 'current',
            # which MAVSDK sets on their first item
            assert mission_differences(m, imported, home=False) == []
            assert [len(imported.of_type(t)) for t in fl.TYPES] == \
                [len(m.of_type(t)) for t in fl.TYPES]
        for name in ("simple_square.plan", "PX4SITL-PX4-MultiRotor.plan"):
            ours = read_plan(QGC / name)
            assert mission_differences(ours, link.import_qgc(str(QGC / name)),
                                       home=False) == []
        # QGroundControl's geofence file has rally version 1: MAVSDK refuses it, we read it
        with pytest.raises(LinkError, match="FAILED_TO_PARSE_QGC_PLAN"):
            link.import_qgc(str(QGC / "ce_geofence_home_base.plan"))
        assert len(read_plan(QGC / "ce_geofence_home_base.plan").fence) == 8
    finally:
        link.close()


@pytest.mark.parametrize("client", CLIENTS)
def test_upload_download_round_trip(peer, m3, client):
    m = rich_mission(m3)
    t = fl.upload_and_verify(m, peer.url, client, timeout_s=5)
    assert t.ok and t.differences == []
    assert fl.verify(m, stored(peer)) == []
    assert [len(peer.server.items(k)) for k in fl.TYPES] == [11, 15, 2]
    assert set(t.upload_s) == {"mission", "fence", "rally"}
    assert 0 < sum(t.upload_s.values()) < 5 and 0 < sum(t.download_s.values()) < 5
    # a second upload without rally points clears the vehicle's
    t = fl.upload_and_verify(m3, peer.url, client, timeout_s=5)
    assert t.ok and peer.server.items(fm.RALLY) == ()


@pytest.mark.parametrize("client", CLIENTS)
def test_lost_item_and_lost_final_ack(m3, client):
    lost = {"item": 0, "ack": 0}

    def drop_in(msg):
        if msg.get_type() == "MISSION_ITEM_INT" and msg.mission_type == 0 and msg.seq == 3 \
                and not lost["item"]:
            lost["item"] += 1
            return True
        return False

    def drop_out(msg):
        if msg.get_type() == "MISSION_ACK" and msg.mission_type == 0 and not lost["ack"]:
            lost["ack"] += 1
            return True
        return False

    with VehiclePeer(drop_in=drop_in, drop_out=drop_out) as peer:
        t0 = time.monotonic()
        t = fl.upload_and_verify(m3, peer.url, client, timeout_s=5)
        assert t.ok
        assert lost == {"item": 1, "ack": 1}
        assert peer.server.rerequests >= 1  # the vehicle asked again after 250 ms of silence
        assert time.monotonic() - t0 < 5


@pytest.mark.parametrize("client", CLIENTS)
def test_lost_first_message_of_the_next_transfer(m3, client):
    """MAVSDK takes any MISSION_ACK as the answer to its upload: a repeated final ACK of the
    mission must not land while the fence upload's lost MISSION_COUNT is being re-sent."""
    lost = []

    def drop_in(msg):
        if msg.get_type() == "MISSION_COUNT" and msg.mission_type == fm.FENCE and not lost:
            lost.append(msg)
            return True
        return False

    with VehiclePeer(drop_in=drop_in) as peer:
        assert fl.upload_and_verify(m3, peer.url, client, timeout_s=5).ok
        assert len(lost) == 1 and peer.received.count("MISSION_COUNT") == 2


@pytest.mark.parametrize("client", CLIENTS)
def test_rejected_upload_keeps_the_previous_mission(client):
    scn = box_scenario()
    good = from_plan(known_result([[0, 0, 20], [0, 80, 40], [100, 100, 20]]), scn)
    items = list(good.items)
    items[3] = replace(items[3], z=60.0)
    bad = replace(good, items=tuple(items))
    with VehiclePeer(validator=validator(good.home, scn)) as peer:
        assert fl.upload_and_verify(good, peer.url, client, timeout_s=5).ok
        link = fl.open_link(peer.url, client, timeout_s=5)
        try:
            with pytest.raises(MissionRejected) as e:
                link.upload(fm.MISSION, bad.items)
            msg = str(e.value)
            assert msg.endswith(": item 3: the leg to item 3 reaches 60 m, above h_max 50 m")
            assert e.value.exit_status == 1 and "\n" not in msg
            if client == "pymavlink":
                assert e.value.result == 12 and "MAV_MISSION_INVALID_PARAM7" in msg
            else:
                assert "MAVSDK INVALID_ARGUMENT" in msg
            back = link.download(fm.MISSION)
        finally:
            link.close()
        assert all(fm.same_on_wire(a, b) for a, b in zip(good.items, back, strict=True))


@pytest.mark.parametrize("client", CLIENTS)
def test_slow_repeated_final_acks_and_a_long_mission(client):
    """200 waypoints; the vehicle repeats final ACKs 0.2 s apart, so copies of them arrive
    while the next list transfers."""
    scn = box_scenario()
    path = [[0.0, 0.0, 20.0]] + [[float(k % 2) * 30, 70 + k * 0.15, 20.0] for k in range(200)]
    m = from_plan(known_result(path), scn)
    assert len(m.items) == 204
    with VehiclePeer(ack_interval_s=0.2, ack_repeats=4) as peer:
        t = fl.upload_and_verify(m, peer.url, client, timeout_s=5)
        assert t.ok, t.differences
        assert t.upload_s["mission"] < 2.0 and t.download_s["mission"] < 2.0
        assert fl.verify(m, stored(peer)) == []


@pytest.mark.parametrize("client", CLIENTS)
def test_a_stale_final_ack_during_the_next_transfer_is_ignored(m3, client):
    box = {}

    def stale_first(msg):
        # a late copy of the upload's final ACK overtakes the answer to the download
        if msg.get_type() == "MISSION_COUNT" and msg.mission_type == fm.MISSION:
            box["peer"].conn.mav.send(fl_ack(msg))
        return False

    with VehiclePeer(drop_out=stale_first) as peer:
        box["peer"] = peer
        assert fl.upload_and_verify(m3, peer.url, client, timeout_s=5).ok


def fl_ack(count_msg):
    from flight.mission_protocol import mav

    return mav.MAVLink_mission_ack_message(count_msg.target_system, count_msg.target_component,
                                           0, fm.MISSION)


def test_pymavlink_client_gives_up_after_its_retries(m3):
    def silent(msg):
        return msg.get_type() == "MISSION_REQUEST_INT"

    with VehiclePeer(drop_out=silent) as peer:
        conn, target = connect(peer.url, timeout_s=5)
        try:
            client = MissionClient(conn, target, handshake_timeout_s=0.1, item_timeout_s=0.05,
                                   retries=2)
            t0 = time.monotonic()
            with pytest.raises(LinkError, match="timed out waiting for the first item "
                                                "request \\(2 retries\\)"):
                client.upload(m3.items)
            assert 0.25 < time.monotonic() - t0 < 2.0
            assert client.resends == 2
            assert peer.received.count("MISSION_COUNT") == 3
        finally:
            conn.close()
        assert peer.server.items(fm.MISSION) == ()


def test_pymavlink_clear_and_set_current(peer, m3):
    conn, target = connect(peer.url, timeout_s=5)
    try:
        client = MissionClient(conn, target)
        client.upload(m3.items)
        client.set_current(3)
        assert peer.server.current == 3
        assert [it.current for it in client.download()] == [0, 0, 0, 1, 0, 0, 0, 0, 0]
        client.clear()
        assert client.download() == ()
    finally:
        conn.close()


@pytest.mark.parametrize("client", CLIENTS)
def test_no_vehicle_is_a_quick_one_line_error(client):
    silent = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    silent.bind(("127.0.0.1", 0))
    try:
        port = silent.getsockname()[1]
        t0 = time.monotonic()
        with pytest.raises(LinkError, match=f"no vehicle heartbeat on udpout:127.0.0.1:{port} "
                                            "within 0.3 s"):
            fl.open_link(f"udpout:127.0.0.1:{port}", client, timeout_s=0.3)
        assert time.monotonic() - t0 < 3
    finally:
        silent.close()


def test_mavsdk_urls():
    assert fl.mavsdk_url("udpout:127.0.0.1:14540") == "udpout://127.0.0.1:14540"
    assert fl.mavsdk_url("udpin:0.0.0.0:14540") == "udpin://0.0.0.0:14540"
    assert fl.mavsdk_url("udp:0.0.0.0:14550") == "udpin://0.0.0.0:14550"
    assert fl.mavsdk_url("tcp:localhost:5760") == "tcpout://localhost:5760"
    assert fl.mavsdk_url("/dev/ttyACM0,921600") == "serial:///dev/ttyACM0:921600"
    with pytest.raises(LinkError, match="cannot use 'bogus'"):
        fl.mavsdk_url("bogus")
    with pytest.raises(LinkError, match="unknown client 'qgc'"):
        fl.open_link("udpout:127.0.0.1:1", "qgc")
