"""No route around a moving obstacle: the companion holds the vehicle where it is
(DO_REPOSITION from the onboard computer), tries again, and when a route opens uploads it and
starts the mission again from its current item (through the endpoint, a pymavlink ground
station following the flight)."""

from __future__ import annotations

import pytest
from pymavlink import mavutil

from sim.px4.ground_station import fly_through_endpoint
from tests.sim.moving_helpers import CROSSER, crossing, straight

mav = mavutil.mavlink
ONBOARD = mav.MAV_COMP_ID_ONBOARD_COMPUTER
# the crosser passes over the goal just as the vehicle comes to it, then goes on north
OVER_GOAL = {**CROSSER, "center": [280.0, 60.0], "path": [[280.0, 60.0], [280.0, 320.0]],
             "speed": 2.2}


@pytest.fixture(scope="module")
def held(tmp_path_factory):
    scn = crossing(moving=OVER_GOAL)
    tlog = tmp_path_factory.mktemp("hold") / "flight.tlog"
    report, _ = fly_through_endpoint(straight(scn), scn, "pymavlink", tlog=str(tlog))
    log = mavutil.mavlink_connection(str(tlog))
    msgs = []
    while (m := log.recv_match()) is not None:
        if m.get_type() != "BAD_DATA":
            msgs.append(m)
    return scn, report, msgs


def test_it_holds_then_goes_on_when_the_goal_is_clear(held):
    scn, r, _ = held
    assert r.ok and r.completed and r.violations == []
    actions = [p["action"] for p in r.replans]
    assert actions[0] == "hold" and actions[-1] == "mission" and set(actions[1:-1]) <= {"hold"}
    assert "no route" in r.replans[0]["reason"]
    assert [s for s, _ in r.reached][:2] == [0, 1] and r.reached[2][0] == 3
    assert r.min_moving_clearance_m >= scn.mission.d_min


def test_the_hold_and_the_restart_are_the_onboard_computers_commands(held):
    _, r, msgs = held
    cmds = [m for m in msgs if m.get_srcComponent() == ONBOARD and
            m.get_type() in ("COMMAND_INT", "COMMAND_LONG")]
    assert [m.command for m in cmds] == [mav.MAV_CMD_DO_REPOSITION, mav.MAV_CMD_MISSION_START]
    acks = [m for m in msgs if m.get_type() == "COMMAND_ACK" and m.get_srcComponent() == 1 and
            m.command in (mav.MAV_CMD_DO_REPOSITION, mav.MAV_CMD_MISSION_START)]
    assert [a.result for a in acks] == [mav.MAV_RESULT_ACCEPTED] * 2
    start = cmds[1]
    assert start.param1 == 3.0  # the upload's current item
    texts = [m.text for m in msgs if m.get_type() == "STATUSTEXT" and
             m.get_srcComponent() == ONBOARD]
    assert any(t.startswith("replan at ") for t in texts)
