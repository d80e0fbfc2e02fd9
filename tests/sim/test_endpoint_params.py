"""The vehicle's parameter protocol and MAVLink FTP, with real clients: pymavlink for the
wire (lists, reads, sets, errors, FTP NAKs) and MAVSDK 4's ``param`` and ``action`` plugins."""

from __future__ import annotations

import asyncio
import math
import struct
import time

import numpy as np
import pytest

from flight import mission as fm
from flight import px4_params
from flight.mission_protocol import MissionClient, connect, mav
from sim.monitor import T, X, Y, Z
from sim.px4 import ftp
from sim.px4.endpoint import HEARTBEAT_HZ, Endpoint
from tests.sim.helpers import mission, scenario
from tests.sim.helpers import with_mavsdk as _with_mavsdk

NAMES = px4_params.names()


@pytest.fixture(scope="module")
def scn():
    return scenario()


@pytest.fixture
def ep(scn):
    with Endpoint(scn) as e:
        yield e


@pytest.fixture
def conn(ep):
    c, _ = connect(ep.url, timeout_s=5, source_system=255)
    yield c
    c.close()


def _wait(conn, types, pred=lambda m: True, timeout: float = 3.0):
    deadline = time.monotonic() + timeout
    while (left := deadline - time.monotonic()) > 0:
        m = conn.recv_match(type=types, blocking=True, timeout=left)
        if m is not None and pred(m):
            return m
    return None


def _as_int(wire: float) -> int:
    return struct.unpack("<i", struct.pack("<f", wire))[0]


def _as_wire(value: int) -> float:
    return struct.unpack("<f", struct.pack("<i", value))[0]


def test_request_list_sends_every_parameter_once_with_heartbeats_going_on(ep, conn):
    _wait(conn, "HEARTBEAT")
    conn.mav.param_request_list_send(1, 1)
    seen: dict[str, list] = {}
    beats = 0
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and (len(seen) < len(NAMES) or beats < 2):
        m = conn.recv_match(type=["PARAM_VALUE", "HEARTBEAT"], blocking=True, timeout=1)
        if m is None:
            continue
        if m.get_type() == "HEARTBEAT":
            beats += 1
        else:
            seen.setdefault(m.param_id, []).append(m)
    assert beats >= 2  # the loop went on beating while (and after) the list streamed
    assert sorted(seen) == sorted(NAMES)
    assert all(len(v) == 1 for v in seen.values())  # each exactly once
    assert {seen[n][0].param_index for n in NAMES} == set(range(len(NAMES)))
    assert all(seen[n][0].param_index == NAMES.index(n) for n in NAMES)
    assert {m[0].param_count for m in seen.values()} == {len(NAMES)}
    assert ep.longest_round_s < 1.0 / HEARTBEAT_HZ
    # types and values as PX4 sends them: REAL32 as the float, INT32 bytewise
    acc = seen["NAV_ACC_RAD"][0]
    assert acc.param_type == mav.MAV_PARAM_TYPE_REAL32 and acc.param_value == 2.0
    gf = seen["GF_ACTION"][0]
    assert gf.param_type == mav.MAV_PARAM_TYPE_INT32 and _as_int(gf.param_value) == 2
    assert seen["MIS_TAKEOFF_ALT"][0].param_value == pytest.approx(2.5)
    assert seen["MIS_TKO_LAND_REQ"][0].param_type == mav.MAV_PARAM_TYPE_INT32


def test_read_by_name_and_index_and_unknown_ones(conn):
    conn.mav.param_request_read_send(1, 1, b"RTL_RETURN_ALT", -1)
    m = _wait(conn, "PARAM_VALUE", lambda m: m.param_id == "RTL_RETURN_ALT")
    assert m.param_value == 60.0 and m.param_index == NAMES.index("RTL_RETURN_ALT")
    i = NAMES.index("COM_ARM_WO_GPS")
    conn.mav.param_request_read_send(1, 1, b"", i)
    m = _wait(conn, "PARAM_VALUE")
    assert m.param_id == "COM_ARM_WO_GPS" and m.param_index == i and _as_int(m.param_value) == 1
    conn.mav.param_request_read_send(1, 1, b"NO_SUCH_PARAM", -1)
    e = _wait(conn, ["PARAM_VALUE", "PARAM_ERROR"])
    assert e.get_type() == "PARAM_ERROR" and e.param_id == "NO_SUCH_PARAM"
    assert e.error == mav.MAV_PARAM_ERROR_DOES_NOT_EXIST and e.target_system == 255
    conn.mav.param_request_read_send(1, 1, b"", len(NAMES))
    e = _wait(conn, ["PARAM_VALUE", "PARAM_ERROR"])
    assert e.get_type() == "PARAM_ERROR" and e.param_index == len(NAMES)


def test_set_echoes_what_is_stored(ep, conn):
    ap = ep.autopilot
    conn.mav.param_set_send(1, 1, b"NAV_ACC_RAD", 3.0, mav.MAV_PARAM_TYPE_REAL32)
    m = _wait(conn, "PARAM_VALUE", lambda m: m.param_id == "NAV_ACC_RAD")
    assert m.param_value == 3.0 and ap.params["NAV_ACC_RAD"] == 3.0
    conn.mav.param_set_send(1, 1, b"GF_ACTION", _as_wire(3), mav.MAV_PARAM_TYPE_INT32)
    m = _wait(conn, "PARAM_VALUE", lambda m: m.param_id == "GF_ACTION")
    assert _as_int(m.param_value) == 3 and ap.params["GF_ACTION"] == 3
    # a value the vehicle cannot fly: refused, the echo carries the value kept, a text says why
    conn.mav.param_set_send(1, 1, b"NAV_ACC_RAD", -4.0, mav.MAV_PARAM_TYPE_REAL32)
    t = _wait(conn, "STATUSTEXT")
    assert t.text.startswith("Param not set: NAV_ACC_RAD -4 is outside")
    m = _wait(conn, "PARAM_VALUE", lambda m: m.param_id == "NAV_ACC_RAD")
    assert m.param_value == 3.0 and ap.params["NAV_ACC_RAD"] == 3.0
    conn.mav.param_set_send(1, 1, b"MIS_TAKEOFF_ALT", math.nan, mav.MAV_PARAM_TYPE_REAL32)
    m = _wait(conn, "PARAM_VALUE", lambda m: m.param_id == "MIS_TAKEOFF_ALT")
    assert m.param_value == 2.5
    # the wrong type: PX4 ignores the set (no answer), nothing changes
    conn.mav.param_set_send(1, 1, b"GF_ACTION", 1.0, mav.MAV_PARAM_TYPE_REAL32)
    assert _wait(conn, "PARAM_VALUE", timeout=1.0) is None and ap.params["GF_ACTION"] == 3
    conn.mav.param_set_send(1, 1, b"NOT_A_PARAM", 1.0, mav.MAV_PARAM_TYPE_REAL32)
    e = _wait(conn, "PARAM_ERROR")
    assert e.param_id == "NOT_A_PARAM" and e.error == mav.MAV_PARAM_ERROR_DOES_NOT_EXIST


def _ftp(conn, opcode: int, seq: int, data: bytes = b"") -> list[int]:
    payload = ftp.HEADER.pack(seq, 0, opcode, len(data), 0, 0, 0, 0) + data
    t0 = time.monotonic()
    conn.mav.file_transfer_protocol_send(0, 1, 1, list(payload.ljust(ftp.PAYLOAD, b"\0")))
    m = _wait(conn, "FILE_TRANSFER_PROTOCOL", timeout=1.0)
    assert m is not None and time.monotonic() - t0 < 1.0
    assert (m.target_system, m.target_component) == (255, conn.mav.srcComponent)
    return m.payload


def test_ftp_requests_are_answered_at_once(conn):
    p = _ftp(conn, mav.MAV_FTP_OPCODE_OPENFILERO, 7, b"/fs/microsd/log\0")
    seq, _, opcode, size, req, *_ = ftp.HEADER.unpack(bytes(p[:ftp.HEADER.size]))
    assert (seq, opcode, size, req) == (8, mav.MAV_FTP_OPCODE_NAK, 1,
                                        mav.MAV_FTP_OPCODE_OPENFILERO)
    assert p[ftp.HEADER.size] == mav.MAV_FTP_ERR_FILENOTFOUND
    p = _ftp(conn, mav.MAV_FTP_OPCODE_LISTDIRECTORY, 9, b"/\0")
    assert p[3] == mav.MAV_FTP_OPCODE_NAK and p[ftp.HEADER.size] == mav.MAV_FTP_ERR_FILENOTFOUND
    p = _ftp(conn, mav.MAV_FTP_OPCODE_READFILE, 10)
    assert p[ftp.HEADER.size] == mav.MAV_FTP_ERR_INVALIDSESSION
    p = _ftp(conn, mav.MAV_FTP_OPCODE_RESETSESSION, 11)
    assert p[3] == mav.MAV_FTP_OPCODE_ACK
    p = _ftp(conn, 200, 12)
    assert p[3] == mav.MAV_FTP_OPCODE_NAK and p[ftp.HEADER.size] == mav.MAV_FTP_ERR_UNKNOWNCOMMAND



def test_mavsdk_param_plugin_gets_sets_and_lists(ep):
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.param import ParamAsync

    async def body(system):
        p, a = ParamAsync(system), ActionAsync(system)
        got = {"acc": await p.get_param_float("NAV_ACC_RAD"),
               "tko": await p.get_param_float("MIS_TAKEOFF_ALT"),
               "req": await p.get_param_int("MIS_TKO_LAND_REQ")}
        await p.set_param_float("NAV_ACC_RAD", 3.5)
        await p.set_param_int("MIS_TKO_LAND_REQ", 1)
        got["acc2"] = await p.get_param_float("NAV_ACC_RAD")
        got["tko_action"] = await a.get_takeoff_altitude()
        await a.set_takeoff_altitude(12.0)
        got["tko2"] = await a.get_takeoff_altitude()
        got["all"] = await p.get_all_params()
        return got

    got = asyncio.run(_with_mavsdk(ep.url, body))
    assert (got["acc"], got["tko"], got["req"]) == (2.0, 2.5, 0)
    assert got["acc2"] == 3.5 and ep.autopilot.params["NAV_ACC_RAD"] == 3.5
    assert ep.autopilot.params["MIS_TKO_LAND_REQ"] == 1
    assert got["tko_action"] == 2.5 and got["tko2"] == 12.0
    assert ep.autopilot.params["MIS_TAKEOFF_ALT"] == 12.0
    everything = got["all"]
    ints = {q.name: q.value for q in everything.int_params}
    floats = {q.name: q.value for q in everything.float_params}
    assert len(ints) + len(floats) == len(NAMES)
    assert set(ints) == {n for n in NAMES if px4_params.spec(n).type == px4_params.INT32}
    assert ints["GF_ACTION"] == 2 and floats["RTL_RETURN_ALT"] == 60.0


def _arm_and_fly(conn, ep, timeout: float = 60.0) -> None:
    ack = _command(conn, mav.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)
    assert ack.result == mav.MAV_RESULT_ACCEPTED
    ack = _command(conn, mav.MAV_CMD_DO_SET_MODE, 1.0, 4.0, 4.0)  # AUTO.MISSION
    assert ack.result == mav.MAV_RESULT_ACCEPTED
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not ep.autopilot.mission_done:
        time.sleep(0.02)
    assert ep.autopilot.mission_done


def _command(conn, command: int, *params: float):
    p = list(params) + [0.0] * (7 - len(params))
    conn.mav.command_long_send(1, 1, command, 0, *p)
    return _wait(conn, "COMMAND_ACK", lambda m: m.command == command)


def test_a_mission_flies_with_the_acceptance_radius_set(ep, conn, scn):
    """NAV_ACC_RAD 3 (the multicopter default is 2): a waypoint without its own radius counts
    reached 3 m short of it."""
    conn.mav.param_set_send(1, 1, b"NAV_ACC_RAD", 3.0, mav.MAV_PARAM_TYPE_REAL32)
    assert _wait(conn, "PARAM_VALUE", lambda m: m.param_id == "NAV_ACC_RAD").param_value == 3
    corner = (120.0, 20.0, 20.0)
    m = mission(scn, [(20.0, 20.0, 20.0), corner, (120.0, 120.0, 20.0)], accept=0.0)
    MissionClient(conn, (1, 1)).upload(m.items, fm.MISSION)
    _arm_and_fly(conn, ep)
    report = ep.autopilot.report()
    assert report.completed and not report.violations
    t_reached = next(t for seq, t in report.reached if seq == 2)  # the corner
    s = report.samples
    x = np.interp(t_reached, s[:, T], s[:, X])
    y = np.interp(t_reached, s[:, T], s[:, Y])
    d = math.hypot(x - corner[0], y - corner[1])
    assert 2.2 < d <= 3.05  # reached at the 3 m circle (at 2 m it would be within 2 m)


async def _until(check, timeout: float, poll):
    """Poll ``poll()`` until ``check(values so far)`` or the deadline; the values."""
    seen = [await poll()]
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not check(seen):
        await asyncio.sleep(0.02)
        seen.append(await poll())
    return seen


@pytest.mark.parametrize("end", ["land", "rtl"])
def test_mavsdk_arm_takeoff_then_land_or_return_without_a_mission(scn, end):
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

    with Endpoint(scn, speedup=10.0) as ep:  # telemetry keeps up with the flight
        _takeoff_then(ep, end, ActionAsync, TelemetryAsync)


def _takeoff_then(ep, end: str, ActionAsync, TelemetryAsync) -> None:  # noqa: N803
    ap = ep.autopilot

    async def body(system):
        a, tel = ActionAsync(system), TelemetryAsync(system)

        async def alt():  # NaN until MAVSDK has a position
            f = ap.flight  # the flight's own 20 Hz samples see the top of the RTL's climb,
            if f is not None and f.monitor.n:  # which a poll on a loaded machine may miss
                peak[0] = max(peak[0], float(f.monitor.samples[:f.monitor.n, Z].max()))
            return (await tel.position()).relative_altitude_m

        await a.set_takeoff_altitude(15.0)  # MIS_TAKEOFF_ALT
        await a.set_return_to_launch_altitude(30.0)  # RTL_RETURN_ALT
        assert not ap.items
        await a.arm()
        await a.takeoff()
        await _until(lambda v: ap.activity == "hold", 30, alt)
        held = ap.state.z  # the climb may outrun telemetry (the simulation runs flat out):
        climb = await _until(lambda v: v[-1] > held - 0.2, 10, alt)  # telemetry shows it
        await (a.land() if end == "land" else a.return_to_launch())
        down = await _until(lambda v: not ap.armed and v[-1] < 0.5, 60, alt)
        return climb, held, down

    peak = [-math.inf]  # the highest point flown, m above the world's origin
    ground = ap.home[2] - ap.geo.origin.alt
    climb, held, down = asyncio.run(_with_mavsdk(ep.url, body))
    assert ap.params["MIS_TAKEOFF_ALT"] == 15.0 and ap.params["RTL_RETURN_ALT"] == 30.0
    assert held == pytest.approx(15.0, abs=0.8)  # NAV_MC_ALT_RAD
    climb, down = [v for v in climb if math.isfinite(v)], [v for v in down if math.isfinite(v)]
    assert max(climb) == pytest.approx(15.0, abs=0.8)
    if end == "rtl":  # climbs to the return altitude first, then lands at the launch point
        assert peak[0] - ground == pytest.approx(30.0, abs=0.8)
        assert max(down) > 15.8  # and telemetry shows a climb above the hold
    else:
        assert peak[0] - ground < 15.8
    assert not ap.armed and ap.state.h_agl < 0.5 and down[-1] < 0.5
