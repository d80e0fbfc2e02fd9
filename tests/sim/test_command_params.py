"""PX4's refusal of a value in a parameter a command does not read (flight.command_params),
through pymavlink: mission uploads answered MAV_MISSION_INVALID_PARAMn before any other check,
commands answered MAV_RESULT_DENIED; the same items with those parameters NaN or 0 pass."""

from __future__ import annotations

import math
import time

import pytest

from flight import mission as fm
from flight.command_params import INT32_MAX, first_unsupported
from flight.errors import MissionRejected
from flight.mission_protocol import MissionClient, connect, mav
from sim.px4.endpoint import Endpoint
from sim.vehicle import GeoFrame
from tests.sim.helpers import item, scenario

NAN = math.nan


@pytest.fixture(scope="module")
def ep():
    with Endpoint(scenario()) as e:
        yield e


@pytest.fixture(scope="module")
def conn(ep):
    c, _ = connect(ep.url, timeout_s=5, source_system=255)
    yield c
    c.close()


def _result(conn, items) -> int:
    try:
        MissionClient(conn, (1, 1)).upload(items, fm.MISSION)
    except MissionRejected as e:
        return e.result
    return mav.MAV_MISSION_ACCEPTED


def _command(conn, command: int, *params: float) -> int:
    p = list(params) + [0.0] * (7 - len(params))
    conn.mav.command_long_send(1, 1, command, 0, *p)
    deadline = time.monotonic() + 3.0
    while time.monotonic() < deadline:
        m = conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.5)
        if m is not None and m.command == command:
            return m.result
    raise AssertionError(f"no COMMAND_ACK for {command}")


def test_the_masks():
    wp = mav.MAV_CMD_NAV_WAYPOINT  # hold, acceptance radius, -, yaw, position
    assert first_unsupported(wp, (0, 2, NAN, NAN, 1, 2, 3), mission=True) == 0
    assert first_unsupported(wp, (0, 2, 0.5, NAN), mission=True) == 3
    rtl = mav.MAV_CMD_NAV_RETURN_TO_LAUNCH  # nothing
    assert first_unsupported(rtl, (0.0, -0.0, NAN, 0.0, 0, 0, 0), mission=False) == 0
    assert first_unsupported(rtl, (NAN, NAN, NAN, NAN, 0, 0, 7.0), mission=False) == 7
    delay = mav.MAV_CMD_NAV_DELAY  # params 1-4; x = 42 is a value, INT32_MAX is unset
    assert first_unsupported(delay, (1, 0, 0, 0, 42, 0, 0), mission=True, int_xy=True) == 5
    assert first_unsupported(delay, (1, 0, 0, 0, INT32_MAX, 0, 0), mission=True,
                             int_xy=True) == 0
    # DO_SET_MISSION_CURRENT reads param1/param2 as a command, nothing as a mission item
    cur = mav.MAV_CMD_DO_SET_MISSION_CURRENT
    assert first_unsupported(cur, (3, 1), mission=False) == 0
    assert first_unsupported(cur, (3, 0), mission=True) == 1
    assert first_unsupported(mav.MAV_CMD_DO_SET_ACTUATOR, (1,) * 7, mission=True) == 0


def test_mission_items_with_unused_params_are_refused_first(conn, ep):
    geo = GeoFrame(ep.autopilot.scenario.world.origin)
    tko = item(geo, 0, fm.NAV_TAKEOFF, (20, 20, 20), param1=NAN, param4=NAN)
    wp = item(geo, 1, fm.NAV_WAYPOINT, (40, 40, 20), param2=2.0, param4=NAN)
    land = item(geo, 2, fm.NAV_LAND, (40, 40, 0), param4=NAN)
    assert _result(conn, [tko, wp, land]) == mav.MAV_MISSION_ACCEPTED
    stored = ep.autopilot.items
    # param3 of a waypoint: INVALID_PARAM3, though its altitude would also be refused
    bad = fm.MissionItem(1, wp.frame, wp.command, param3=1.0, x=wp.x, y=wp.y, z=5000.0)
    assert _result(conn, [tko, bad, land]) == mav.MAV_MISSION_INVALID_PARAM3
    assert _result(conn, [fm.MissionItem(0, tko.frame, tko.command, param2=5.0, x=tko.x,
                                         y=tko.y, z=20.0), wp, land]) \
        == mav.MAV_MISSION_INVALID_PARAM2
    delay = fm.MissionItem(1, fm.FRAME_MISSION, mav.MAV_CMD_NAV_DELAY, param1=3.0, x=42)
    assert _result(conn, [tko, delay, land]) == mav.MAV_MISSION_INVALID_PARAM5_X
    assert ep.autopilot.items == stored  # every refusal kept the stored mission
    ok_delay = fm.MissionItem(1, fm.FRAME_MISSION, mav.MAV_CMD_NAV_DELAY, param1=3.0)
    assert _result(conn, [tko, ok_delay, land]) == mav.MAV_MISSION_ACCEPTED


def test_a_mission_without_positions_is_stored_not_flown(conn, ep):
    rtl = fm.MissionItem(0, fm.FRAME_MISSION, fm.NAV_RETURN_TO_LAUNCH, param1=NAN, param2=NAN,
                         param3=NAN, param4=NAN)
    assert _result(conn, [rtl]) == mav.MAV_MISSION_ACCEPTED
    assert len(ep.autopilot.items) == 1
    assert _command(conn, mav.MAV_CMD_MISSION_START) == mav.MAV_RESULT_DENIED


def test_commands_with_unused_params_are_denied(conn, ep):
    arm = mav.MAV_CMD_COMPONENT_ARM_DISARM
    assert _command(conn, arm, 0.0, 0.0, 1.0) == mav.MAV_RESULT_DENIED
    assert _command(conn, arm, 0.0, 0.0) == mav.MAV_RESULT_ACCEPTED  # disarmed already
    rtl = mav.MAV_CMD_NAV_RETURN_TO_LAUNCH
    assert _command(conn, rtl, 1.0) == mav.MAV_RESULT_DENIED
    # all zero: not refused for its params; on the ground PX4 cannot engage it now
    assert _command(conn, rtl) == mav.MAV_RESULT_TEMPORARILY_REJECTED
    assert _command(conn, mav.MAV_CMD_NAV_WAYPOINT, 0.0, 2.0, 1.0) == mav.MAV_RESULT_DENIED
    assert _command(conn, mav.MAV_CMD_NAV_WAYPOINT, 0.0, 2.0) == mav.MAV_RESULT_UNSUPPORTED
    assert not ep.autopilot.armed
