"""The endpoint's commands, modes and manual flight, heartbeats and lockstep time, signing, and
garbage, with a real pymavlink ground station on a free loopback port."""

from __future__ import annotations

import math
import random
import socket
import time

import pytest

from flight import mission as fm
from flight.mission_protocol import MissionClient, StatusTexts, connect, mav
from sim.px4.autopilot import custom_mode
from sim.px4.endpoint import MAX_CLIENTS, Endpoint
from sim.vehicle import GeoFrame
from tests.sim.helpers import mission, scenario

KEY = bytes(range(32))
OPEN = [(20.0, 20.0, 20.0), (200.0, 20.0, 20.0), (200.0, 200.0, 25.0)]


class Gcs:
    """A pymavlink ground station: commands with their COMMAND_ACK, waits with timeouts."""

    def __init__(self, url: str, *, key: bytes | None = None, sysid: int = 255) -> None:
        self.conn, self.target = connect(url, timeout_s=5, source_system=sysid)
        if key is not None:
            self.conn.setup_signing(key, sign_outgoing=True)
        self.texts = StatusTexts()

    def command(self, command: int, *params: float, frame: int | None = None,
                x: int = 0, y: int = 0, z: float = math.nan, target=(1, 1),
                timeout: float = 2.0):
        p = list(params) + [0.0] * (7 - len(params))
        if frame is None:
            self.conn.mav.command_long_send(*target, command, 0, *p)
        else:
            self.conn.mav.command_int_send(*target, frame, command, 0, 0, *p[:4], x, y, z)
        return self.wait("COMMAND_ACK", lambda m: m.command == command, timeout)

    def wait(self, name: str, pred=lambda m: True, timeout: float = 5.0):
        deadline = time.monotonic() + timeout
        while (left := deadline - time.monotonic()) > 0:
            m = self.conn.recv_match(type=[name, "STATUSTEXT"], blocking=True, timeout=left)
            if m is None:
                return None
            if m.get_type() == "STATUSTEXT":
                self.texts.add(m)
                if name != "STATUSTEXT":
                    continue
            if pred(m):
                return m
        return None

    def upload(self, m: fm.Mission) -> None:
        client = MissionClient(self.conn, self.target)
        for mt in (fm.MISSION, fm.FENCE):
            if m.of_type(mt):
                client.upload(m.of_type(mt), mt)

    def close(self) -> None:
        self.conn.close()


@pytest.fixture(scope="module")
def scn():
    return scenario(obstacles=[{"kind": "box", "min": [100, 60, 0], "max": [140, 90, 30]}])


@pytest.fixture
def ep(scn):
    with Endpoint(scn) as e:
        yield e


@pytest.fixture
def gcs(ep):
    g = Gcs(ep.url)
    yield g
    g.close()


def armed(hb) -> bool:
    return bool(hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)


def test_heartbeat_identity_and_rate(scn):
    with Endpoint(scn, speedup=1.0) as ep:
        g = Gcs(ep.url)
        try:
            t0 = time.monotonic()
            beats = []
            while time.monotonic() - t0 < 1.6:
                m = g.wait("HEARTBEAT", timeout=1.0)
                assert m is not None
                beats.append(m)
        finally:
            g.close()
    assert len(beats) >= 5  # 4 Hz in wall time (>= 2 Hz required)
    hb = beats[-1]
    assert (hb.get_srcSystem(), hb.get_srcComponent()) == (1, 1)
    assert hb.type == mav.MAV_TYPE_QUADROTOR and hb.autopilot == mav.MAV_AUTOPILOT_PX4
    assert hb.base_mode & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED and not armed(hb)
    assert hb.custom_mode == 0x03040000 == custom_mode("AUTO.LOITER")
    assert custom_mode("AUTO.MISSION") == 0x04040000


def test_unknown_and_refused_commands(ep, gcs):
    ack = gcs.command(31999)
    assert ack.result == mav.MAV_RESULT_UNSUPPORTED
    ack = gcs.command(mav.MAV_CMD_DO_SET_MODE, 1.0, 4.0, 4.0)
    assert ack.result == mav.MAV_RESULT_DENIED  # mission mode without a mission
    ack = gcs.command(mav.MAV_CMD_DO_SET_MODE, 1.0, 3.0, 0.0)  # POSCTL: not simulated
    assert ack.result == mav.MAV_RESULT_DENIED and "3.0 is not simulated" in gcs.texts.texts[-1]
    ack = gcs.command(mav.MAV_CMD_NAV_TAKEOFF)
    assert ack.result == mav.MAV_RESULT_DENIED  # disarmed
    assert ep.autopilot.armed is False


def test_requested_messages_and_intervals(ep, gcs):
    ack = gcs.command(mav.MAV_CMD_REQUEST_MESSAGE, float(mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION))
    assert ack.result == mav.MAV_RESULT_ACCEPTED
    v = gcs.wait("AUTOPILOT_VERSION")
    assert v.capabilities & mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    assert v.capabilities & mav.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
    ack = gcs.command(mav.MAV_CMD_REQUEST_MESSAGE, float(mav.MAVLINK_MSG_ID_HOME_POSITION))
    assert ack.result == mav.MAV_RESULT_ACCEPTED
    home = gcs.wait("HOME_POSITION")
    o = ep.autopilot.scenario.world.origin
    assert (home.latitude, home.longitude, home.altitude) == \
        (round(o.lat * 1e7), round(o.lon * 1e7), round(o.alt * 1000))
    assert gcs.command(mav.MAV_CMD_REQUEST_MESSAGE, 12345.0).result == mav.MAV_RESULT_DENIED
    # GLOBAL_POSITION_INT off, then at 2 Hz of simulated time (idle: real time)
    gid = float(mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT)
    assert gcs.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, gid, -1.0).result == 0
    time.sleep(0.3)
    while gcs.conn.recv_match(type="GLOBAL_POSITION_INT", blocking=False):
        pass
    assert gcs.wait("GLOBAL_POSITION_INT", timeout=0.6) is None
    assert gcs.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, gid, 500_000.0).result == 0
    t = [gcs.wait("GLOBAL_POSITION_INT", timeout=2).time_boot_ms for _ in range(4)]
    assert [b - a for a, b in zip(t[1:-1], t[2:], strict=True)] == pytest.approx([500, 500], abs=25)


def test_manual_flight_takeoff_speed_reposition_land(ep, gcs, scn):
    ap = ep.autopilot
    gcs.upload(mission(scn, OPEN))
    assert gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1.0).result == 0
    assert gcs.wait("HEARTBEAT", armed) is not None
    home_alt = scn.world.origin.alt
    ack = gcs.command(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan,
                      home_alt + 15.0)
    assert ack.result == 0
    # climbs where it stands to 15 m, then holds (AUTO.LOITER)
    hb = gcs.wait("HEARTBEAT", lambda m: m.custom_mode == custom_mode("AUTO.LOITER")
                  and ap.activity == "hold", timeout=10)
    assert hb is not None
    pos = gcs.wait("GLOBAL_POSITION_INT")
    assert pos.relative_alt == pytest.approx(15000, abs=900)
    # disarming in the air is refused
    ack = gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0.0)
    assert ack.result == mav.MAV_RESULT_DENIED and "not landed" in gcs.texts.texts[-1]
    # speed above v_max is capped (12 m/s), with a word about it
    ack = gcs.command(mav.MAV_CMD_DO_CHANGE_SPEED, 1.0, 50.0, -1.0)
    assert ack.result == 0 and "capped at v_max 12 m/s" in gcs.texts.texts[-1]
    # reposition (COMMAND_INT, relative altitude) 60 m east at 20 m
    geo = GeoFrame(scn.world.origin)
    x0, y0 = ap.state.x, ap.state.y
    lat, lon, _ = geo.geodetic(x0 + 60.0, y0, 0.0)
    ack = gcs.command(mav.MAV_CMD_DO_REPOSITION, -1.0, 1.0, 0, math.nan,
                      frame=fm.FRAME_GLOBAL_RELATIVE_ALT_INT, x=round(lat * 1e7),
                      y=round(lon * 1e7), z=20.0)
    assert ack.result == 0
    target = (x0 + 60.0, y0)
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and not (ap.activity == "hold" and math.hypot(
            ap.state.x - target[0], ap.state.y - target[1]) < 2.5):
        time.sleep(0.01)
    assert math.hypot(ap.state.x - target[0], ap.state.y - target[1]) < 2.5
    assert ap.state.z == pytest.approx(20.0, abs=1.0)
    # a reposition into the hangar's d_min is refused with the reason
    lat, lon, _ = geo.geodetic(120.0, 75.0, 0.0)
    ack = gcs.command(mav.MAV_CMD_DO_REPOSITION, -1.0, 1.0, 0, math.nan, lat, lon,
                      home_alt + 20.0)
    assert ack.result == mav.MAV_RESULT_DENIED
    assert "obstacle #1 (box)" in gcs.texts.texts[-1]
    # land where it is: lands, disarms by itself
    assert gcs.command(mav.MAV_CMD_NAV_LAND).result == 0
    hb = gcs.wait("HEARTBEAT", lambda m: not armed(m), timeout=15)
    assert hb is not None and hb.custom_mode == custom_mode("AUTO.LAND")
    ext = gcs.wait("EXTENDED_SYS_STATE", lambda m: m.landed_state == 1)
    assert ext is not None and ap.state.h_agl < 0.5


@pytest.mark.parametrize("speedup", [40.0])  # slow enough to send RTL mid-mission
def test_rtl_and_mission_start_with_mission_current(scn, speedup):
    with Endpoint(scn, speedup=speedup) as ep:
        gcs = Gcs(ep.url)
        try:
            _rtl_and_mission_start(ep, gcs, scn)
        finally:
            gcs.close()


def _rtl_and_mission_start(ep, gcs, scn):
    ap = ep.autopilot
    gcs.upload(mission(scn, OPEN))
    assert gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1.0).result == 0
    # MISSION_START from item 2 (the first waypoint after takeoff and speed)
    assert gcs.command(mav.MAV_CMD_MISSION_START, 2.0, 0.0).result == 0
    assert gcs.wait("MISSION_ITEM_REACHED", lambda m: m.seq == 2, timeout=10) is not None
    cur = gcs.wait("MISSION_CURRENT", lambda m: m.seq == 3 and m.mission_state == 3)
    assert cur is not None and cur.total == 5
    # RTL (a mode change, as MAVSDK sends it): back to the launch point and land
    assert gcs.command(mav.MAV_CMD_DO_SET_MODE, 1.0, 4.0, 5.0).result == 0
    hb = gcs.wait("HEARTBEAT", lambda m: not armed(m), timeout=20)
    assert hb is not None and hb.custom_mode == custom_mode("AUTO.RTL")
    assert math.hypot(ap.state.x - ap.launch[0], ap.state.y - ap.launch[1]) < 1.0
    # the paused mission's report says where it was left
    r = ap.report("pymavlink")
    assert r is not None and not r.completed and [s for s, _ in r.reached] == [2]


def test_pause_resume_and_jump_to_an_item(scn):
    with Endpoint(scn, speedup=40.0) as ep:
        gcs = Gcs(ep.url)
        try:
            ap = ep.autopilot
            gcs.upload(mission(scn, OPEN))
            assert gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1.0).result == 0
            assert gcs.command(mav.MAV_CMD_DO_SET_MODE, 1.0, 4.0, 4.0).result == 0
            assert gcs.wait("MISSION_ITEM_REACHED", lambda m: m.seq == 1) is not None
            # HOLD (AUTO.LOITER) pauses where the vehicle is
            assert gcs.command(mav.MAV_CMD_DO_SET_MODE, 1.0, 4.0, 3.0).result == 0
            cur = gcs.wait("MISSION_CURRENT", lambda m: m.mission_state == 4, timeout=3)
            assert cur is not None and cur.seq == 2  # paused before item 2
            time.sleep(0.1)
            a = ap.state.enu
            time.sleep(0.3)  # 12 s simulated
            assert math.dist(a, ap.state.enu) < 1.0 and ap.activity == "hold"
            # AUTO.MISSION resumes at item 2; then jump to the landing (224)
            assert gcs.command(mav.MAV_CMD_DO_SET_MODE, 1.0, 4.0, 4.0).result == 0
            assert gcs.wait("MISSION_ITEM_REACHED", lambda m: m.seq == 2) is not None
            ack = gcs.command(mav.MAV_CMD_DO_SET_MISSION_CURRENT, 4.0)
            assert ack.result == 0
            assert gcs.wait("HEARTBEAT", lambda m: not armed(m), timeout=15) is not None
            r = ap.report("pymavlink")
            assert [s for s, _ in r.reached] == [0, 1, 2, 4] and r.completed
            assert gcs.command(mav.MAV_CMD_DO_SET_MISSION_CURRENT, 9.0).result == \
                mav.MAV_RESULT_DENIED
        finally:
            gcs.close()


def test_signing_refuses_unsigned_commands_and_uploads(scn):
    with Endpoint(scn, signing_key=KEY) as ep:
        plain, signed = Gcs(ep.url, sysid=250), Gcs(ep.url, key=KEY, sysid=251)
        try:
            hb = signed.wait("HEARTBEAT")
            assert hb._signed  # the vehicle signs what it sends
            # unsigned: no answer, counted
            assert plain.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1.0, timeout=0.5) is None
            plain.conn.mav.mission_count_send(1, 1, 5, 0)
            time.sleep(0.2)
            assert ep.refused["COMMAND_LONG"] == 1 and ep.refused["MISSION_COUNT"] == 1
            # signed: the upload and the arm go through
            signed.upload(mission(scn, OPEN))
            ack = signed.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)
            assert ack is not None and ack.result == mav.MAV_RESULT_ACCEPTED and ack._signed
            assert ep.autopilot.armed
            # a message signed with another key is refused too
            other = Gcs(ep.url, key=bytes(32), sysid=252)
            try:
                assert other.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0.0, timeout=0.5) \
                    is None
            finally:
                other.close()
            assert ep.refused["COMMAND_LONG"] == 2 and ep.autopilot.armed
        finally:
            plain.close()
            signed.close()


def test_garbage_wrong_targets_unknown_messages_and_floods(ep, gcs):
    rng = random.Random(4)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    p = mav.MAVLink(None, 255, 190)
    good = mav.MAVLink_command_long_message(1, 1, mav.MAV_CMD_REQUEST_MESSAGE, 0, 148.0,
                                            0, 0, 0, 0, 0, 0).pack(p)
    try:
        addr = ("127.0.0.1", ep.port)
        for k in range(3000):
            n = rng.randrange(1, 300)
            junk = bytes(rng.randrange(256) for _ in range(n))
            if k % 3 == 0:
                junk = b"\xfd" + junk  # looks like a MAVLink 2 frame start
            if k % 7 == 0:
                junk = good[:rng.randrange(1, len(good))]  # a truncated frame
            sock.sendto(junk, addr)
        # a valid frame of a message id nobody knows, and commands for other vehicles
        unknown = bytearray(good)
        unknown[7:10] = (60000).to_bytes(3, "little")
        sock.sendto(bytes(unknown), addr)
        _drained(ep)  # a flood may overflow the socket buffer: let it drain first
        for target in ((2, 1), (1, 50)):
            assert gcs.command(mav.MAV_CMD_REQUEST_MESSAGE, 148.0, target=target,
                               timeout=0.3) is None
        # heartbeats from many addresses: the client list stays bounded
        socks = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(3 * MAX_CLIENTS)]
        hb = mav.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3).pack(p)
        for s in socks:
            s.sendto(hb, addr)
        time.sleep(0.3)
        for s in socks:
            s.close()
        # still alive and answering
        ack = gcs.command(mav.MAV_CMD_REQUEST_MESSAGE, 148.0)
        assert ack is not None and ack.result == mav.MAV_RESULT_ACCEPTED
    finally:
        sock.close()
    st = ep.stats
    assert st["bad_data"] > 1000 and st["wrong_target"] == 2
    assert len(ep.clients) <= MAX_CLIENTS and len(ep.conn.clients) <= MAX_CLIENTS
    assert ep.alive and ep.error is None


def _drained(ep, timeout: float = 5.0) -> None:
    deadline, last = time.monotonic() + timeout, -1
    while time.monotonic() < deadline and ep.stats["datagrams"] != last:
        last = ep.stats["datagrams"]
        time.sleep(0.1)


def test_lockstep_speedup_runs_the_clock_at_x_times_real_time(scn):
    with Endpoint(scn, speedup=5.0) as ep:
        g = Gcs(ep.url)
        try:
            g.upload(mission(scn, OPEN))
            assert g.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1.0).result == 0
            assert g.command(mav.MAV_CMD_DO_SET_MODE, 1.0, 4.0, 4.0).result == 0
            first = g.wait("GLOBAL_POSITION_INT")
            t0 = time.monotonic()
            n = 0
            while time.monotonic() - t0 < 1.0:
                last = g.wait("GLOBAL_POSITION_INT")
                n += 1
            wall = time.monotonic() - t0
        finally:
            g.close()
    sim = (last.time_boot_ms - first.time_boot_ms) / 1000.0
    assert sim / wall == pytest.approx(5.0, rel=0.15)
    assert 7 <= n <= 13  # the stream keeps its 10 Hz in wall time
