"""Large uploads timed against the heartbeats (issue 15, points 4 and 6): the check of an upload
runs without stopping the vehicle's loop, the old mission stays in force and other uploads are
DENIED while it runs, and a check that outlasts the client's wait for the final ACK is
answered DENIED ("still being checked") and stores nothing until an upload of the same list
gets the verdict: the vehicle never stores a mission its client was told failed."""

from __future__ import annotations

import threading

import pytest

from flight import link as fl
from flight import mission as fm
from flight.errors import MissionRejected
from flight.mission_protocol import DENIED, MissionClient, check_pending, item_msg, mav
from reliability.heartbeat_watch import GAP_LIMIT_S, HeartbeatWatch
from reliability.links import survey, survey_scenario
from reliability.peer_load import busy_for, long_survey
from reliability.raw_gcs import RawGcs, taken, wait_until
from sim.px4.endpoint import Endpoint

SLOW_S = 6.0  # a check six times longer than the budget, twice GAP_LIMIT_S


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


def gated(gate: threading.Event, validator):
    """``validator`` once ``gate`` is set (at most 60 s)."""
    def held(mt, items):
        gate.wait(60.0)
        return validator(mt, items)
    return held


@pytest.mark.parametrize("client", ["pymavlink", "mavsdk"])
def test_a_slow_check_stops_no_heartbeat_and_the_client_gets_the_verdict(scn, client):
    m = survey(scn, 40)
    with Endpoint(scn) as ep:
        server = ep.autopilot.server
        server.validator = busy_for(SLOW_S, server.validator)
        link = fl.open_link(ep.url, client, timeout_s=10)
        try:
            with HeartbeatWatch(ep.url) as watch:
                watch.mark()
                link.upload(fm.MISSION, m.items)  # told "still being checked", then again
            assert _same(_stored(ep), m.items) and _same(link.download(fm.MISSION), m.items)
        finally:
            link.close()
        assert server.slow_checks >= 1
        assert watch.longest_gap < GAP_LIMIT_S, watch.longest_gap
        assert ep.longest_round_s < GAP_LIMIT_S, ep.longest_round_s


def test_while_a_check_runs_the_old_mission_stays_and_other_uploads_are_denied(scn):
    old, mine, other = survey(scn, 20, 20.0), survey(scn, 30, 25.0), survey(scn, 25, 30.0)
    gate = threading.Event()
    with Endpoint(scn) as ep:
        server = ep.autopilot.server
        server.stored[fm.MISSION] = old.items
        server.validator = gated(gate, server.validator)
        a = RawGcs(ep.port, 250, 190)
        link = fl.open_link(ep.url, "pymavlink", timeout_s=10)
        try:
            a.send(mav.MAVLink_mission_count_message(1, 1, len(mine.items), 0),
                   *[item_msg(it, (1, 1)) for it in mine.items])
            assert wait_until(lambda: server.checking)
            with pytest.raises(MissionRejected) as e:
                link.upload(fm.MISSION, other.items)
            assert e.value.result == DENIED and "a check runs" in e.value.reason
            assert _same(link.download(fm.MISSION), old.items)  # the old one is in force
            told = a.wait(lambda x: x.get_type() == "MISSION_ACK")  # after the budget
            assert told is not None and told.type == DENIED
            gate.set()
            assert wait_until(lambda: not server.checking)
            assert _same(_stored(ep), old.items)  # its uploader was told DENIED: not stored
            MissionClient(link.conn, link.client.target).upload(mine.items)  # the same list
            assert _same(_stored(ep), mine.items)  # ... gets the verdict at once
        finally:
            gate.set()
            link.close()
            a.close()
        assert server.slow_checks == 1 and server.busy_refusals == 1


def test_a_client_told_still_being_checked_leaves_the_old_mission(scn):
    old, new = survey(scn, 20, 20.0), survey(scn, 30, 25.0)
    with Endpoint(scn) as ep:
        server = ep.autopilot.server
        server.stored[fm.MISSION] = old.items
        server.validator = busy_for(SLOW_S, server.validator)
        link = fl.open_link(ep.url, "pymavlink", timeout_s=10)
        try:
            with pytest.raises(MissionRejected) as e:  # no second upload: the client gives up
                MissionClient(link.conn, link.client.target).upload(new.items)
            assert e.value.result == DENIED and check_pending(e.value.reason)
            assert wait_until(lambda: not server.checking, 30.0)
            assert _same(_stored(ep), old.items)
        finally:
            link.close()


@pytest.mark.parametrize("client", ["pymavlink", "mavsdk"])
def test_a_large_feasible_mission_is_stored_and_the_client_says_so(scn, client):
    # issue 15 point 6: 2 506 items on a clean link were stored while the client said
    # "timed out waiting for the final acknowledgement" (its check takes seconds)
    m = long_survey(scn, 1200)
    with Endpoint(scn) as ep:
        link = fl.open_link(ep.url, client, timeout_s=10)
        try:
            with HeartbeatWatch(ep.url) as watch:
                watch.mark()
                link.upload(fm.MISSION, m.items)
            assert _same(_stored(ep), m.items)
        finally:
            link.close()
        assert watch.longest_gap < GAP_LIMIT_S, watch.longest_gap


def test_item_requests_for_a_large_mission_cost_no_copy_of_it(scn):
    # each MISSION_REQUEST_INT without a list request copied the whole stored list (0.16 s for
    # 10 000 items): 2 000 of them stopped the loop for minutes
    big = long_survey(scn, 10_000)
    with Endpoint(scn) as ep:
        ep.autopilot.server.stored[fm.MISSION] = big.items
        gcs = RawGcs(ep.port, 250, 190)
        try:
            before, handled = taken(ep), ep.stats["datagrams"]
            for k in range(2000):
                gcs.send(mav.MAVLink_mission_request_int_message(1, 1, k * 5, 0))
                if k % 50 == 0:
                    gcs.poll()  # (its socket buffer holds a few hundred answers)
            assert wait_until(lambda: not gcs.poll() and taken(ep) >= before + 2000, 60.0)
            handled = ep.stats["datagrams"] - handled  # (the rest: beyond its sender's share)
            assert gcs.ping()
        finally:
            gcs.close()
        items = [m for m in gcs.got if m.get_type() == "MISSION_ITEM_INT"]
        assert len(items) == handled > 500 and items[7].seq == 35
        assert ep.longest_round_s < GAP_LIMIT_S, ep.longest_round_s
