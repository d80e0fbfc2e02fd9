"""Moving obstacles through the mock PX4 endpoint with a MAVSDK 4 ground station: the
collision without re-planning, the companion's replan over MAVLink (its packets, from the
onboard computer's component, in the tlog), ADSB_VEHICLE traffic as a pymavlink reader of the
tlog sees it, and the mission replaced in flight continued from its current item."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink import mavutil

from sim.px4.ground_station import fly_through_endpoint
from sim.replay import replay
from sim.vehicle import GeoFrame
from tests.sim.moving_helpers import crossing, straight

mav = mavutil.mavlink
ONBOARD = mav.MAV_COMP_ID_ONBOARD_COMPUTER


def _fly(tmp_path_factory, replan: str):
    scn = crossing()
    tlog = tmp_path_factory.mktemp(f"moving-{replan}") / "flight.tlog"
    report, _ = fly_through_endpoint(straight(scn), scn, "mavsdk", tlog=str(tlog),
                                     replan=replan)
    return scn, report, tlog


@pytest.fixture(scope="module")
def unplanned(tmp_path_factory):
    return _fly(tmp_path_factory, "none")


@pytest.fixture(scope="module")
def replanned(tmp_path_factory):
    return _fly(tmp_path_factory, "astar")


def _messages(tlog) -> list:
    log = mavutil.mavlink_connection(str(tlog))
    out = []
    while (m := log.recv_match()) is not None:
        if m.get_type() != "BAD_DATA":
            out.append(m)
    return out


def _armed_at(msgs) -> float:
    return next(m._timestamp for m in msgs if m.get_type() == "HEARTBEAT" and
                m.get_srcComponent() == 1 and m.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)


def test_through_mavsdk_without_replanning_the_crosser_hits(unplanned):
    scn, r, _ = unplanned
    assert r.link == "mavsdk" and r.crashed and not r.ok and r.replans == []
    assert [v["kind"] for v in r.violations] == ["moving_clearance", "collision"]
    assert r.min_moving_clearance_m == 0.0


def test_through_mavsdk_the_companion_replans_and_the_flight_is_clean(replanned):
    scn, r, _ = replanned
    assert r.ok and r.completed and r.violations == []
    assert r.replans and r.replans[0]["action"] == "mission"
    assert r.min_moving_clearance_m >= scn.mission.d_min


def test_adsb_vehicle_in_the_tlog_has_the_icao_and_the_true_positions(replanned):
    scn, _, tlog = replanned
    msgs = _messages(tlog)
    t_arm = _armed_at(msgs)
    ob = scn.moving[0]
    geo = GeoFrame(scn.world.origin)
    adsb = [m for m in msgs if m.get_type() == "ADSB_VEHICLE" and m._timestamp >= t_arm]
    assert len(adsb) > 20 and {m.ICAO_address for m in adsb} == {ob.icao}
    assert {m.get_srcSystem() for m in adsb} == {1}
    for m in adsb[::5]:
        t = m._timestamp - t_arm
        x, y, _ = geo.enu(m.lat / 1e7, m.lon / 1e7, geo.origin.alt)
        px, py, _ = ob.position(t)
        assert math.hypot(x - px, y - py) < 0.3, (t, x, y, px, py)
        moving = 0.0 < t < 180.0 / 3.6
        assert m.hor_velocity == (360 if moving else 0)
        assert m.callsign == "crosser" and m.flags & mav.ADSB_FLAGS_VALID_COORDS


def test_the_replan_is_uploaded_by_the_onboard_computer_over_the_mission_protocol(replanned):
    scn, r, tlog = replanned
    msgs = _messages(tlog)
    count = [m for m in msgs if m.get_type() == "MISSION_COUNT" and
             m.get_srcComponent() == ONBOARD]
    items = [m for m in msgs if m.get_type() == "MISSION_ITEM_INT" and
             m.get_srcComponent() == ONBOARD]
    acks = [m for m in msgs if m.get_type() == "MISSION_ACK" and m.get_srcComponent() == 1
            and m._timestamp >= count[0]._timestamp]
    uploads = [p for p in r.replans if p["action"] == "mission"]
    assert len(count) == len(uploads) and count[0].count == uploads[0]["items"]
    assert sorted({m.seq for m in items}) == list(range(count[0].count))
    assert acks and acks[0].type == mav.MAV_MISSION_ACCEPTED
    current = [m.seq for m in items if m.current == 1]
    assert current and current[0] == 3  # the item after the present position


def test_the_mission_replaced_in_flight_is_continued_not_restarted(replanned):
    scn, r, tlog = replanned
    msgs = _messages(tlog)
    t_up = next(m._timestamp for m in msgs if m.get_type() == "MISSION_COUNT" and
                m.get_srcComponent() == ONBOARD)
    reached = [(m._timestamp, m.seq) for m in msgs if m.get_type() == "MISSION_ITEM_REACHED"]
    after = [s for t, s in reached if t > t_up]
    assert [s for t, s in reached if t < t_up] == [0, 1]
    assert after and after[0] == 3 and after == sorted(after)  # goes on at its current item
    t_arm = _armed_at(msgs)
    pos = np.array([(m._timestamp - t_arm, m.relative_alt / 1000.0) for m in msgs
                    if m.get_type() == "GLOBAL_POSITION_INT" and m._timestamp > t_up])
    last_wp = next(t for t, s in reached if s == after[-2]) - t_arm  # before the landing
    assert pos[pos[:, 0] < last_wp, 1].min() > 18.0  # no second takeoff: it stays up
    assert r.items_reached == 2 + len(set(after))


def test_replay_of_the_endpoints_tlog_agrees_on_the_moving_clearance(replanned, unplanned):
    for scn, r, tlog in (replanned, unplanned):
        rp = replay(tlog, scn).report
        assert rp.min_moving_clearance_m == pytest.approx(r.min_moving_clearance_m, abs=0.1)
        assert [(p["t"], p["items"], p["action"]) for p in rp.replans] == \
            [(pytest.approx(p["t"], abs=1e-3), p["items"], p["action"]) for p in r.replans]
        assert [v["kind"] for v in rp.violations] == [v["kind"] for v in r.violations]
