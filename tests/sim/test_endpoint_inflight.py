"""What the mock PX4 does with a change in flight (issue 14, Build 4): a mission uploaded while
flying, MISSION_SET_CURRENT, DO_REPOSITION and RTL are checked from where the vehicle is; a
change whose flight from there would break a constraint is refused with a STATUSTEXT naming
why, and the vehicle flies on as before; an accepted upload goes on at its current item
(PX4), from where the vehicle is."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from flight import mission as fm
from flight.mission_protocol import MissionClient, mav
from sim.px4.endpoint import Endpoint
from sim.vehicle import GeoFrame
from tests.sim.helpers import mission, scenario
from tests.sim.test_endpoint_commands import Gcs, armed

# a box between the route's start and its last leg; the route goes round it, 40-60 m away
BOX = {"kind": "box", "min": [100, 60, 0], "max": [140, 90, 30]}
ROUTE = [(60.0, 75.0, 20.0), (60.0, 150.0, 20.0), (200.0, 150.0, 20.0), (200.0, 90.0, 20.0),
         (280.0, 75.0, 20.0)]


@pytest.fixture(scope="module")
def scn():
    return scenario(obstacles=[BOX])


@pytest.fixture
def flying(scn):
    """A vehicle flying ROUTE, past item 4 (200, 90) on its way to item 5 (280, 75): from
    anywhere on that leg, straight back to item 0 (60, 75) at 20 m goes through the box.
    (At 5 x real time the leg takes 2 s: time enough for what the tests send.)"""
    with Endpoint(scn, speedup=5.0) as ep:
        gcs = Gcs(ep.url)
        try:
            gcs.upload(mission(scn, ROUTE))
            assert gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1.0).result == 0
            assert gcs.command(mav.MAV_CMD_DO_SET_MODE, 1.0, 4.0, 4.0).result == 0
            assert gcs.wait("MISSION_ITEM_REACHED", lambda m: m.seq == 4, timeout=60)
            yield ep, gcs
        finally:
            gcs.close()


def _texts(gcs, timeout: float = 2.0) -> list[str]:
    gcs.wait("STATUSTEXT", lambda m: False, timeout)  # collect what arrives meanwhile
    return list(gcs.texts.texts)


def _finishes(ep, gcs) -> list[int]:
    assert gcs.wait("HEARTBEAT", lambda m: not armed(m), timeout=60) is not None
    r = ep.autopilot.report("pymavlink")
    assert r is not None and not r.crashed and r.violations == []
    return [s for s, _ in r.reached]


def test_an_upload_that_restarts_at_item_0_from_here_is_refused_and_the_flight_goes_on(
        flying, scn):
    ep, gcs = flying
    m = mission(scn, ROUTE)
    restart = replace(m, items=(replace(m.items[0], current=1), *m.items[1:]))
    client = MissionClient(gcs.conn, gcs.target)
    with pytest.raises(Exception) as e:
        client.upload(restart.items, fm.MISSION)
    assert "DENIED" in str(e.value) or "denied" in str(e.value).lower()
    assert any("in flight, from here: item 0: " in t and "obstacle #1 (box)" in t
               for t in _texts(gcs, 0.3) + [str(e.value)])
    assert _finishes(ep, gcs) == [0, 1, 2, 3, 4, 5, 6]  # the old mission, to its landing


def test_an_upload_in_flight_goes_on_at_the_current_item_from_here(flying, scn):
    ep, gcs = flying
    moved = mission(scn, [*ROUTE[:4], (270.0, 40.0, 20.0)])  # a new item 5, no current flag
    assert all(it.current == 0 for it in moved.items)
    MissionClient(gcs.conn, gcs.target).upload(moved.items, fm.MISSION)
    assert any("going on at item 5" in t for t in _texts(gcs, 0.3))
    # one flight: the old list's items 0-4, then the new list from its item 5, from here
    # (issue 18: a list replaced in flight is flown on in the same flight and its report)
    assert _finishes(ep, gcs) == [0, 1, 2, 3, 4, 5, 6]
    s = ep.autopilot.state
    assert math.hypot(s.x - 270.0, s.y - 40.0) < 2.0  # landed at the new item 5


def test_set_current_and_reposition_through_the_box_are_denied_rtl_climbs_over_it(
        flying, scn):
    ep, gcs = flying
    ack = gcs.command(mav.MAV_CMD_DO_SET_MISSION_CURRENT, 0.0)
    assert ack.result == mav.MAV_RESULT_DENIED
    assert any(t.startswith("set current 0 denied: ") and "obstacle #1 (box)" in t
               for t in _texts(gcs, 0.3))
    lat, lon, _ = GeoFrame(scn.world.origin).geodetic(60.0, 75.0, 0.0)
    ack = gcs.command(mav.MAV_CMD_DO_REPOSITION, -1.0, 1.0, 0.0, math.nan,
                      frame=mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, x=round(lat * 1e7),
                      y=round(lon * 1e7), z=20.0)
    assert ack.result == mav.MAV_RESULT_DENIED
    assert any(t.startswith("Reposition denied: ") and "obstacle #1 (box)" in t
               for t in _texts(gcs, 0.3))
    assert ep.autopilot.activity == "mission"  # nothing changed
    # RTL climbs to RTL_RETURN_ALT (60 m, above the 30 m box) first: accepted
    assert gcs.command(mav.MAV_CMD_NAV_RETURN_TO_LAUNCH).result == mav.MAV_RESULT_ACCEPTED
    assert gcs.wait("HEARTBEAT", lambda m: not armed(m), timeout=60) is not None
    a = ep.autopilot
    assert math.hypot(a.state.x - a.launch[0], a.state.y - a.launch[1]) < 1.0
    r = a.report("pymavlink")
    assert r is not None and not r.crashed
