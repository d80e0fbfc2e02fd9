"""The mock vehicle's telemetry through MAVSDK 4's own plugins, as a ground station reads a
PX4: gps_info, health (armable on the ground), home, battery (falling in flight), unix time,
the GPS global origin, the firmware version; PROTOCOL_VERSION and TIMESYNC through pymavlink;
MISSION_CURRENT reaching MISSION_STATE_COMPLETE. Every wait has a timeout."""

from __future__ import annotations

import asyncio
import math
import struct
import time

import pytest
from pymavlink import mavutil
from pymavlink.generator.mavcrc import x25crc

from flight import link as fl
from flight import mission as fm
from sim.px4.endpoint import Endpoint
from sim.px4.messages import ProtocolVersion
from tests.sim.helpers import mission, scenario

START = 1_797_500_000.0  # 2026-12-17T08:13:20Z
WAIT_S = 20.0
mavlink = mavutil.mavlink


@pytest.fixture(scope="module", autouse=True)
def quiet():
    fl.quiet_mavsdk_logs()


async def first(gen, ok=lambda v: True, timeout: float = WAIT_S):
    """The first value of an async subscription that satisfies ``ok``."""
    async def go():
        async for v in gen:
            if ok(v):
                return v
    return await asyncio.wait_for(go(), timeout)


def test_mavsdk_reads_a_healthy_armable_px4_on_the_ground():
    from mavsdk.asyncio.plugins.info import InfoAsync
    from mavsdk.asyncio.plugins.telemetry import FixType, TelemetryAsync

    scn = scenario()
    with Endpoint(scn, start_time=START) as ep:
        link = fl.open_link(ep.url, "mavsdk", timeout_s=10)
        try:
            tel, info = TelemetryAsync(link.system), InfoAsync(link.system)

            async def read():
                gps = await first(tel.subscribe_gps_info(),
                                  lambda g: g.fix_type == FixType.FIX_3D)
                health = await first(tel.subscribe_health(), lambda h: h.is_armable and
                                     h.is_home_position_ok)
                home = await first(tel.subscribe_home())
                battery = await first(tel.subscribe_battery())
                await tel.set_rate_unix_epoch_time(1.0)
                unix_us = await first(tel.subscribe_unix_epoch_time(), lambda u: u > 0)
                t_sim = ep.autopilot.t
                origin = await asyncio.wait_for(tel.get_gps_global_origin(), WAIT_S)
                version = await asyncio.wait_for(info.get_version(), WAIT_S)
                alt = await first(tel.subscribe_altitude())
                await tel.set_rate_odometry(10.0)  # PX4 streams it only when asked
                odo = await first(tel.subscribe_odometry())
                await tel.set_rate_ground_truth(15.0)  # as PX4's integration tests ask
                truth = await first(tel.subscribe_ground_truth())
                return (gps, health, home, battery, unix_us, t_sim, origin, version, alt, odo,
                        truth)

            gps, health, home, battery, unix_us, t_sim, origin, version, alt, odo, truth = \
                link._run(read())
        finally:
            link.close()
        ap = ep.autopilot
        o = scn.world.origin
    assert gps.fix_type == FixType.FIX_3D and gps.num_satellites >= 10
    # every flag PX4 reports on the ground before arming, is_armable included
    assert all((health.is_gyrometer_calibration_ok, health.is_accelerometer_calibration_ok,
                health.is_magnetometer_calibration_ok, health.is_local_position_ok,
                health.is_global_position_ok, health.is_home_position_ok, health.is_armable))
    # home is the vehicle's
    assert home.latitude_deg == pytest.approx(ap.home[0], abs=1e-7)
    assert home.longitude_deg == pytest.approx(ap.home[1], abs=1e-7)
    assert home.absolute_altitude_m == pytest.approx(ap.home[2], abs=1e-3)
    # a full 4S pack on the ground: 16.8 V resting, 100 %
    assert 16.0 <= battery.voltage_v <= 16.8 and battery.remaining_percent == pytest.approx(
        100.0, abs=1.0)
    # the vehicle's clock: the start time plus the simulated time
    assert unix_us / 1e6 == pytest.approx(START + t_sim, abs=1.0)
    assert origin.latitude_deg == pytest.approx(o.lat, abs=1e-7)
    assert origin.longitude_deg == pytest.approx(o.lon, abs=1e-7)
    assert origin.altitude_m == pytest.approx(o.alt, abs=1e-3)
    assert (version.flight_sw_major, version.flight_sw_minor) == (1, 15)
    # the parked vehicle: ALTITUDE and ODOMETRY (local NED) agree with its state
    st = ap.state
    assert alt.altitude_amsl_m == pytest.approx(st.alt, abs=0.01)
    assert alt.altitude_relative_m == pytest.approx(st.alt - ap.home[2], abs=0.01)
    assert odo.position_body.x_m == pytest.approx(st.y, abs=0.01)  # north
    assert odo.position_body.y_m == pytest.approx(st.x, abs=0.01)  # east
    assert odo.position_body.z_m == pytest.approx(-st.z, abs=0.01)  # down
    assert truth.latitude_deg == pytest.approx(st.lat, abs=1e-7)
    assert truth.longitude_deg == pytest.approx(st.lon, abs=1e-7)
    assert truth.absolute_altitude_m == pytest.approx(st.alt, abs=0.01)


def test_battery_falls_in_flight_and_the_mission_completes():
    """A mission flown with MAVSDK: its battery plugin sees the charge fall and the voltage
    sag under load; the vehicle's MISSION_CURRENT ends in MISSION_STATE_COMPLETE."""
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.info import InfoAsync
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

    scn = scenario()
    m = mission(scn, [(20.0, 20.0, 30.0), (250.0, 20.0, 30.0), (250.0, 250.0, 40.0),
                      (20.0, 250.0, 30.0)])
    m = fm.Mission(m.home, fm.resequence(m.items, fm.MISSION), vehicle=m.vehicle)
    with Endpoint(scn, start_time=START, speedup=10.0) as ep:  # ~10 s of wall time
        link = fl.open_link(ep.url, "mavsdk", timeout_s=10)
        states = []
        try:
            link.upload(fm.MISSION, m.items)
            tel, action = TelemetryAsync(link.system), ActionAsync(link.system)
            info = InfoAsync(link.system)

            async def fly():
                await tel.set_rate_battery(10.0)  # SET_MESSAGE_INTERVAL on BATTERY_STATUS
                before = await first(tel.subscribe_battery())
                seen = []

                async def watch():
                    async for b in tel.subscribe_battery():
                        seen.append(b)
                task = asyncio.ensure_future(watch())
                await action.arm()
                await link.raw.start_mission()
                await first(tel.subscribe_armed(), lambda a: a)
                flight = await first(info.subscribe_flight_information(),  # asks for 1 Hz
                                     lambda f: f.duration_since_takeoff_ms > 0)
                await first(tel.subscribe_armed(), lambda a: not a, timeout=120.0)
                await asyncio.sleep(0.5)
                task.cancel()
                return before, seen, flight

            before, seen, flight = link._run(fly(), timeout=180.0)
        finally:
            link.close()
        states = [ep.autopilot.mission_state]
    assert ep.autopilot.report().completed
    # FLIGHT_INFORMATION: the first flight since boot, armed and in the air for a while
    assert flight.flight_uid == 1
    assert flight.duration_since_arming_ms >= flight.duration_since_takeoff_ms > 0
    in_flight = [b for b in seen if b.current_battery_a > 5.0]  # hovering draws ~13 A
    assert len(in_flight) >= 2
    assert min(b.voltage_v for b in in_flight) < before.voltage_v - 0.2  # sag and discharge
    assert 13.0 < min(b.voltage_v for b in seen) < 16.8
    assert seen[-1].remaining_percent < before.remaining_percent
    assert all(b2.remaining_percent <= b1.remaining_percent
               for b1, b2 in zip(seen[:-1], seen[1:], strict=True))
    assert states == [mavlink.MISSION_STATE_COMPLETE]


def test_protocol_version_timesync_and_ground_truth_as_px4_answers_them():
    """MAV_CMD_REQUEST_PROTOCOL_VERSION: ACK then PROTOCOL_VERSION (MAVLink 2); a TIMESYNC
    request answered with the vehicle's boot clock; HIL_STATE_QUATERNION once asked for."""
    scn = scenario()
    with Endpoint(scn, start_time=START) as ep:
        conn = mavutil.mavlink_connection(ep.url, source_system=245, source_component=190)
        raw: list[bytes] = []
        try:
            conn.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            assert conn.recv_match(type="HEARTBEAT", blocking=True, timeout=WAIT_S)
            conn.mav.command_long_send(1, 1, mavlink.MAV_CMD_REQUEST_PROTOCOL_VERSION, 0,
                                       1, 0, 0, 0, 0, 0, 0)
            conn.mav.timesync_send(0, 123_456_789)
            conn.mav.command_long_send(1, 1, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                                       mavlink.MAVLINK_MSG_ID_HIL_STATE_QUATERNION, 100_000,
                                       0, 0, 0, 0, 0)
            acks, sync, truth = {}, None, None
            deadline = time.monotonic() + WAIT_S
            while time.monotonic() < deadline and not (len(acks) == 2 and sync and truth
                                                       and raw):
                msg = conn.recv_msg()
                if msg is None:
                    time.sleep(0.01)
                    continue
                name = msg.get_type()
                if name == "COMMAND_ACK":
                    acks[msg.command] = msg.result
                elif name == "TIMESYNC":
                    sync = msg
                elif name == "HIL_STATE_QUATERNION":
                    truth = msg
                elif name == f"UNKNOWN_{ProtocolVersion.id}":  # pymavlink lacks it
                    raw.append(bytes(msg.get_msgbuf()))
            t_sim = ep.autopilot.t
            state = ep.autopilot.state
        finally:
            conn.close()
    assert acks == {mavlink.MAV_CMD_REQUEST_PROTOCOL_VERSION: mavlink.MAV_RESULT_ACCEPTED,
                    mavlink.MAV_CMD_SET_MESSAGE_INTERVAL: mavlink.MAV_RESULT_ACCEPTED}
    # PROTOCOL_VERSION's last definition in common.xml, CRC extra as pymavlink computes it
    crc = x25crc()
    crc.accumulate_str("PROTOCOL_VERSION ")
    for typ, name, n in (("uint16_t", "version", 0), ("uint16_t", "min_version", 0),
                         ("uint16_t", "max_version", 0), ("uint8_t", "spec_version_hash", 8),
                         ("uint8_t", "library_version_hash", 8)):
        crc.accumulate_str(f"{typ} ")
        crc.accumulate_str(f"{name} ")
        if n:
            crc.accumulate([n])
    assert ProtocolVersion.crc_extra == (crc.crc & 0xFF) ^ (crc.crc >> 8)
    frame = raw[0]
    assert frame[0] == 0xFD  # a MAVLink 2 frame (10-byte header, payload, CRC)
    n = frame[1]
    check = x25crc(frame[1:10 + n])
    check.accumulate([ProtocolVersion.crc_extra])
    assert int.from_bytes(frame[10 + n:12 + n], "little") == check.crc
    payload = frame[10:10 + n] + bytes(22 - n)  # MAVLink 2 trims trailing zeros
    version, lowest, highest, _, _ = struct.unpack("<HHH8s8s", payload)
    assert (version, lowest, highest) == (200, 100, 200)
    assert sync is not None and sync.ts1 == 123_456_789
    assert sync.tc1 / 1e9 == pytest.approx(t_sim, abs=1.0)
    assert truth is not None
    assert truth.lat / 1e7 == pytest.approx(state.lat, abs=1e-7)
    assert truth.lon / 1e7 == pytest.approx(state.lon, abs=1e-7)
    assert math.isclose(sum(q * q for q in truth.attitude_quaternion), 1.0, abs_tol=1e-6)


def test_sys_status_bits_as_px4_sets_them_with_the_geofence_and_a_flat_battery():
    """PX4's rule: present sensors are enabled and healthy, absent ones (RC, parachute)
    healthy but neither present nor enabled; the pre-arm bit while the vehicle could arm;
    the geofence bit present with a fence, unhealthy outside it; a flat battery unhealthy
    and the vehicle not armable."""
    from sim.px4.autopilot import Autopilot
    from sim.px4.streams import Telemetry
    from sim.vehicle import GeoFrame

    scn = scenario()
    ap = Autopilot(scn)
    tm = Telemetry(ap)
    s = tm.message(mavlink.MAVLINK_MSG_ID_SYS_STATUS)
    gyro, rc = mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO, mavlink.MAV_SYS_STATUS_SENSOR_RC_RECEIVER
    fence, prearm = mavlink.MAV_SYS_STATUS_GEOFENCE, mavlink.MAV_SYS_STATUS_PREARM_CHECK
    for word in (s.onboard_control_sensors_present, s.onboard_control_sensors_enabled,
                 s.onboard_control_sensors_health):
        assert word & gyro and word & mavlink.MAV_SYS_STATUS_SENSOR_GPS
    assert s.onboard_control_sensors_health & rc and not s.onboard_control_sensors_present & rc
    assert s.onboard_control_sensors_health & (fence | prearm) == fence | prearm
    assert not s.onboard_control_sensors_present & fence
    # an inclusion square the parked vehicle (at 20, 20) stands outside of
    geo = GeoFrame(scn.world.origin)
    square = []
    for x, y in ((100.0, 100.0), (200.0, 100.0), (200.0, 200.0), (100.0, 200.0)):
        lat, lon, _ = geo.geodetic(x, y, 0.0)
        square.append(fm.MissionItem(0, fm.FRAME_GLOBAL, fm.NAV_FENCE_POLYGON_VERTEX_INCLUSION,
                                     autocontinue=0, param1=4.0, x=round(lat * 1e7),
                                     y=round(lon * 1e7), mission_type=fm.FENCE))
    ap.server.stored[fm.FENCE] = tuple(fm.resequence(square, fm.FENCE))  # as if uploaded
    s = tm.message(mavlink.MAVLINK_MSG_ID_SYS_STATUS)
    assert s.onboard_control_sensors_present & fence and s.onboard_control_sensors_enabled & fence
    assert not s.onboard_control_sensors_health & fence  # MAVProxy would say "fence breach"
    tm.battery.soc = 0.05
    s = tm.message(mavlink.MAVLINK_MSG_ID_SYS_STATUS)
    assert not s.onboard_control_sensors_health & (prearm | mavlink.MAV_SYS_STATUS_SENSOR_BATTERY)
    assert s.battery_remaining == 5
