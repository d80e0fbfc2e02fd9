"""The endpoint under stress, with real clients on free loopback ports: two ground stations
at once (MAVSDK and pymavlink), a flood of HEARTBEAT and PARAM requests during an upload, a
ground station that starts an upload and vanishes, and missions beyond the vehicle's
capacity (MAV_MISSION_NO_SPACE). In every case the stored mission is the previous one or a
new one received whole. Every wait has a timeout."""

from __future__ import annotations

import socket
import threading
import time
from dataclasses import replace

import pytest

from flight import link as fl
from flight import mission as fm
from flight.errors import LinkError, MissionRejected
from flight.mission_protocol import (
    ITEM_TIMEOUT_S,
    NO_SPACE,
    OPERATION_CANCELLED,
    PROTOCOL_TIMEOUT_S,
    MissionClient,
    StatusTexts,
    connect,
    item_msg,
    mav,
)
from reliability.links import survey, survey_scenario
from sim.px4.endpoint import Endpoint

CAPACITY = 10_000  # MissionServer's default: the documented limit of the endpoint


@pytest.fixture(scope="module", autouse=True)
def quiet():
    fl.quiet_mavsdk_logs()


@pytest.fixture(scope="module")
def scn():
    return survey_scenario()


def _same(a, b) -> bool:
    return len(a) == len(b) and all(fm.same_on_wire(x, y, ignore_current=True)
                                    for x, y in zip(a, b, strict=True))


def _stored(ep):
    return ep.autopilot.server.items(fm.MISSION)


def _wait(pred, timeout: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return True
        time.sleep(0.02)
    return pred()


def test_mavsdk_is_denied_while_pymavlink_uploads_then_both_get_through(scn):
    old, a, b = survey(scn, 20, 20.0), survey(scn, 30, 25.0), survey(scn, 40, 30.0)
    with Endpoint(scn) as ep:
        ep.autopilot.server.stored[fm.MISSION] = old.items
        conn, target = connect(ep.url, timeout_s=5)
        sdk = fl.open_link(ep.url, "mavsdk", timeout_s=10)
        try:
            # pymavlink starts its upload: the count and the first 5 items, then pauses
            conn.mav.send(mav.MAVLink_mission_count_message(*target, len(a.items), 0))
            for it in a.items[:5]:
                conn.mav.send(item_msg(it, target))
            assert _wait(lambda: ep.autopilot.server.upload is not None and
                         len(ep.autopilot.server.upload.items) == 5)
            with pytest.raises(MissionRejected) as e:  # one transfer at a time
                sdk.upload(fm.MISSION, b.items)
            assert "MAVSDK DENIED" in str(e.value) and _same(_stored(ep), old.items)
            # pymavlink finishes (the vehicle re-requests item 5 and goes on from there)
            MissionClient(conn, target).upload(a.items)
            assert _same(_stored(ep), a.items)
            sdk.upload(fm.MISSION, b.items)  # now MAVSDK gets through
            assert _same(_stored(ep), b.items)
            assert _same(sdk.download(fm.MISSION), b.items)
            assert _same(MissionClient(conn, target).download(), b.items)
        finally:
            sdk.close()
            conn.close()
        assert ep.alive and ep.error is None


def test_two_clients_uploading_together_never_leave_a_mixed_mission(scn):
    missions = {"mavsdk": [survey(scn, 60, 20.0 + k) for k in range(3)],
                "pymavlink": [survey(scn, 60, 30.0 + k) for k in range(3)]}
    done: dict[str, list] = {"mavsdk": [], "pymavlink": []}
    seen: list[tuple] = []
    with Endpoint(scn) as ep:
        stop = threading.Event()

        def watch() -> None:  # the stored list, as often as it can be looked at
            while not stop.is_set():
                seen.append(_stored(ep))
                time.sleep(0.001)

        def client(name: str) -> None:
            link = fl.open_link(ep.url, name, timeout_s=10)
            try:
                for m in missions[name]:
                    for _ in range(20):  # as a user does: again after a refusal
                        try:
                            link.upload(fm.MISSION, m.items)
                            done[name].append(m.items)
                            break
                        except LinkError:  # DENIED while the other one uploads or checks
                            time.sleep(0.05)
            finally:
                link.close()

        threads = [threading.Thread(target=watch)] + \
            [threading.Thread(target=client, args=(n,)) for n in missions]
        for t in threads:
            t.start()
        for t in threads[1:]:
            t.join(timeout=60)
        stop.set()
        threads[0].join(timeout=5)
        assert not any(t.is_alive() for t in threads)
        final = _stored(ep)
    uploaded = done["mavsdk"] + done["pymavlink"]
    assert done["mavsdk"] and done["pymavlink"]  # both got some uploads through
    whole = [m.items for ms in missions.values() for m in ms]
    assert all(s == () or any(_same(s, w) for w in whole) for s in seen)  # never a mix
    assert any(_same(final, u) for u in uploaded)


def test_a_flood_of_heartbeats_and_param_requests_does_not_stop_an_upload(scn):
    m = survey(scn, 200)
    stop = threading.Event()
    sent = [0]
    with Endpoint(scn) as ep:
        def flood() -> None:
            socks = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(4)]
            packers = [mav.MAVLink(None, 200 + k, 1) for k in range(4)]
            msgs = [mav.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3),
                    mav.MAVLink_param_request_list_message(1, 1),
                    mav.MAVLink_param_request_read_message(1, 1, b"MPC_XY_CRUISE", -1),
                    mav.MAVLink_param_set_message(1, 1, b"NAV_ACC_RAD", 2.0, 9)]
            try:
                while not stop.is_set():
                    for s, p in zip(socks, packers, strict=True):
                        for msg in msgs:
                            s.sendto(msg.pack(p), ("127.0.0.1", ep.port))
                            sent[0] += 1
                    time.sleep(0.0005)
            finally:
                for s in socks:
                    s.close()

        t = threading.Thread(target=flood)
        t.start()
        try:
            # the upload starts only once the flood is really arriving (counted, not timed)
            deadline = time.monotonic() + 120
            while ep.stats["received"] < 2000 and time.monotonic() < deadline:
                time.sleep(0.02)
            before = ep.stats["received"]
            link = fl.open_link(ep.url, "mavsdk", timeout_s=10)
            try:
                t0 = time.perf_counter()
                link.upload(fm.MISSION, m.items)
                got = link.download(fm.MISSION)
                elapsed = time.perf_counter() - t0
            finally:
                link.close()
        finally:
            stop.set()
            t.join(timeout=5)
        assert _same(_stored(ep), m.items) and _same(got, m.items)
        assert before >= 2000 and ep.stats["received"] > before  # it flooded throughout
        assert ep.alive and ep.error is None
    assert elapsed < 60  # a hang guard, not a speed test


def test_a_client_that_vanishes_mid_upload_is_timed_out_and_the_old_mission_stays(scn):
    old, new = survey(scn, 20, 20.0), survey(scn, 25, 30.0)
    with Endpoint(scn) as ep:
        server = ep.autopilot.server
        server.stored[fm.MISSION] = old.items
        conn, target = connect(ep.url, timeout_s=5, source_system=240)
        conn.mav.send(mav.MAVLink_mission_count_message(*target, len(new.items), 0))
        for it in new.items[:3]:
            conn.mav.send(item_msg(it, target))
        assert _wait(lambda: server.upload is not None and len(server.upload.items) == 3)
        before, heard = server.rerequests, server.upload.heard  # the endpoint's monotonic
        conn.close()  # gone without a word
        assert _wait(lambda: server.upload is None, timeout=20)
        # asked again every 250 ms, given up 5 s after the last item came (PX4's timers)
        assert time.monotonic() - heard >= PROTOCOL_TIMEOUT_S
        assert 1 <= server.rerequests - before <= PROTOCOL_TIMEOUT_S / ITEM_TIMEOUT_S
        assert _same(_stored(ep), old.items)
        # another ground station is served at once (not DENIED by the dead transfer)
        link = fl.open_link(ep.url, "pymavlink", timeout_s=5)
        try:
            link.upload(fm.MISSION, new.items)
        finally:
            link.close()
        assert _same(_stored(ep), new.items)
        assert ep.alive and ep.error is None


def test_the_vanished_clients_transfer_ends_with_operation_cancelled(scn):
    # what the vehicle says when it gives up, as a ground station that comes back sees it
    m = survey(scn, 10)
    with Endpoint(scn) as ep:
        conn, target = connect(ep.url, timeout_s=5)
        try:
            conn.mav.send(mav.MAVLink_mission_count_message(*target, len(m.items), 0))
            texts, ack = StatusTexts(), None
            deadline = time.monotonic() + 20
            while ack is None and time.monotonic() < deadline:
                msg = conn.recv_match(type=["MISSION_ACK", "STATUSTEXT"], blocking=True,
                                      timeout=0.5)
                if msg is not None and msg.get_type() == "STATUSTEXT":
                    texts.add(msg)
                elif msg is not None:
                    ack = msg
        finally:
            conn.close()
    assert ack is not None and ack.type == OPERATION_CANCELLED
    assert texts.texts == [f"mission upload cancelled: no item 0 in {PROTOCOL_TIMEOUT_S:g} s"]


@pytest.mark.parametrize("client", ["pymavlink", "mavsdk"])
def test_a_mission_beyond_the_capacity_is_no_space_and_changes_nothing(scn, client):
    base = survey(scn, 20)
    filler = base.items[2]
    items = fm.resequence(list(base.items[:2]) + [filler] * (CAPACITY - 2), fm.MISSION)
    items += (replace(filler, seq=CAPACITY, current=0),)  # one more than the vehicle holds
    with Endpoint(scn) as ep:
        ep.autopilot.server.stored[fm.MISSION] = base.items
        assert ep.autopilot.server.capacity == CAPACITY
        link = fl.open_link(ep.url, client, timeout_s=10)
        try:
            t0 = time.perf_counter()
            with pytest.raises(MissionRejected) as e:
                link.upload(fm.MISSION, items)
            refused_s = time.perf_counter() - t0
        finally:
            link.close()
        assert _same(_stored(ep), base.items)
        assert ep.alive and ep.error is None
    if client == "pymavlink":
        assert e.value.result == NO_SPACE and "MAV_MISSION_NO_SPACE" in str(e.value)
    else:
        assert "TOO_MANY_MISSION_ITEMS" in str(e.value) or "NO_SPACE" in str(e.value)
    assert refused_s < 10  # answered at the count, not after 10 001 items


@pytest.mark.parametrize("op", ["upload", "download"])
def test_a_mavsdk_transfer_that_runs_out_of_time_is_cancelled_not_left_busy(scn, op):
    # was: the abandoned MAVSDK call went on in the executor, every later transfer answered
    # BUSY and closing the link hung for ever (found at 30 % loss by the links campaign,
    # reliability/links.py)
    from reliability.relay import Faults, Relay

    big, small = survey(scn, 500), survey(scn, 20, 30.0)
    with Endpoint(scn) as ep:
        direct = fl.open_link(ep.url, "pymavlink", timeout_s=10)
        try:
            direct.upload(fm.MISSION, big.items)
        finally:
            direct.close()
        lossy = Faults(drop=0.3)
        with Relay(("127.0.0.1", ep.port), up=lossy, down=lossy, seed=3) as relay:
            link = fl.open_link(relay.url, "mavsdk", timeout_s=30)
            closer = threading.Thread(target=link.close, daemon=True)
            try:
                link.op_timeout_s = 1.0  # far too short for 500 items at 30 % loss
                with pytest.raises(LinkError, match="did not finish within 1 s"):
                    if op == "upload":
                        link.upload(fm.MISSION, survey(scn, 500, 25.0).items)
                    else:
                        link.download(fm.MISSION)
                relay.up.f = relay.down.f = Faults()  # the link heals
                link.op_timeout_s = 30.0
                assert _wait(lambda: ep.autopilot.server.upload is None, 15.0)
                link.upload(fm.MISSION, small.items)  # not BUSY
                assert _same(_stored(ep), small.items)
            finally:
                closer.start()
                closer.join(15.0)
            assert not closer.is_alive()
