"""PX4's steered multicopter modes through MAVSDK 4's own plugins (offboard, manual_control,
follow_me, telemetry) and pymavlink: OFFBOARD position setpoints reached and held with their
heading, a velocity setpoint landing the vehicle; POSCTL flying forward at the stick's speed
and holding its altitude and position with the sticks centred; ALTCTL holding the altitude
while tilted forward; AUTO.FOLLOW_TARGET at the configured distance, side and height of a
moving target; the offboard-loss failsafe (COM_OBL_RC_ACT); the refusals (no stream, a
fixed-wing). The steered modes run at real time (in step with the client), so each flight is
short; every wait is on a condition with a generous deadline."""

from __future__ import annotations

import asyncio
import contextlib
import math
import struct
import time

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink

from sim.px4.endpoint import Endpoint
from tests.sim.helpers import scenario
from tests.sim.helpers import with_mavsdk as _with_mavsdk

START = (20.0, 20.0)  # the helpers' scenario: the vehicle stands here, 300 m x 300 m world


@pytest.fixture(scope="module")
def scn():
    return scenario(h_min=1.0)



async def _until(cond, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not cond():
        assert time.monotonic() < deadline, f"not within {timeout_s} s: {what}"
        await asyncio.sleep(0.05)


async def _sim_sleep(ap, seconds: float) -> None:
    """Wait ``seconds`` of the vehicle's clock: a loaded machine slows the simulated clock
    (it never bursts to catch up), so a wall-clock wait would see less of the flight."""
    t0 = ap.state.t
    await _until(lambda: ap.state.t - t0 >= seconds, 60 + 10 * seconds,
                 f"{seconds} s of simulated time")


def test_offboard_position_setpoints_are_reached_and_a_velocity_setpoint_lands(scn):
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.offboard import OffboardAsync, PositionNedYaw, VelocityNedYaw
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

    with Endpoint(scn) as ep:
        ap = ep.autopilot

        async def body(system):
            off, tel = OffboardAsync(system), TelemetryAsync(system)
            seen = []
            # local NED counts from where the vehicle started (START, on flat ground at 0),
            # as PX4's estimator does: north = y - START[1], east = x - START[0], down = -z
            for n, e, d, yaw in ((0.0, 0.0, -3.0, 0.0), (4.0, 6.0, -5.0, 90.0)):
                await off.set_position_ned(PositionNedYaw(n, e, d, yaw))
                if not seen:
                    await off.start()
                    await ActionAsync(system).arm()

                def there(n=n, e=e, d=d):  # and settled
                    s = ap.state
                    off_start = (s.y - START[1], s.x - START[0], -s.z)
                    return math.dist(off_start, (n, e, d)) < 0.3 and \
                        math.hypot(s.ground_speed, s.vu) < 0.2

                await _until(there, 40, f"offboard setpoint {(n, e, d)}")
                await asyncio.sleep(2.0)  # held, not passed through
                p = (await tel.position_velocity_ned()).position
                seen.append((math.dist((p.north_m, p.east_m, p.down_m), (n, e, d)),
                             math.degrees(ap.state.yaw) % 360.0, yaw, ap.mode))
            await off.set_velocity_ned(VelocityNedYaw(0.0, 0.0, 1.0, 90.0))
            await _until(lambda: not ap.armed, 40, "landed and disarmed")
            return seen

        seen = asyncio.run(_with_mavsdk(ep.url, body))
        s = ap.state
    for err, heading, want, mode in seen:
        assert mode == "OFFBOARD" and err < 0.3
        assert abs(math.remainder(heading - want, 360.0)) < 3.0
    # landed below the last setpoint (a velocity setpoint holds no position: a little drift)
    assert math.hypot(s.x - START[0] - 6.0, s.y - START[1] - 4.0) < 1.5 and s.h_agl < 0.3


class _Sticks:
    """MAVSDK's manual_control at 25 Hz from a task (what a ground station's joystick does)."""

    def __init__(self, mc) -> None:
        self.mc, self.value = mc, (0.0, 0.0, 0.5, 0.0)
        self._task = None

    async def _run(self) -> None:
        while True:
            await self.mc.set_manual_control_input(*self.value)
            await asyncio.sleep(0.04)

    async def __aenter__(self):
        await self.mc.set_manual_control_input(*self.value)
        self._task = asyncio.ensure_future(self._run())
        return self

    async def __aexit__(self, *exc) -> None:
        self._task.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await self._task


def _manual_flight(ep, start_mode: str, forward: float):
    """Climb, hold with the sticks centred, fly forward, land; the samples of each phase."""
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.manual_control import ManualControlAsync

    ap = ep.autopilot

    async def sample(seconds: float) -> list:  # over ``seconds`` of simulated time
        out, t0, deadline = [], ap.state.t, time.monotonic() + 60
        while (s := ap.state).t - t0 < seconds:
            assert time.monotonic() < deadline, "the simulated clock stalled"
            out.append((s.x, s.y, s.z, s.ve, s.vn))
            await asyncio.sleep(0.05)
        return out

    async def body(system):
        mc = ManualControlAsync(system)
        async with _Sticks(mc) as sticks:
            await asyncio.sleep(0.3)
            await getattr(mc, start_mode)()
            await ActionAsync(system).arm()
            sticks.value = (0.0, 0.0, 1.0, 0.0)  # full up
            await _until(lambda: ap.state.z > 8.0, 20, "climbed to 8 m")
            sticks.value = (0.0, 0.0, 0.5, 0.0)
            await _sim_sleep(ap, 1.5)  # stops climbing
            hold = await sample(2.0)
            sticks.value = (forward, 0.0, 0.5, 0.0)
            await _sim_sleep(ap, 2.5)
            fly = await sample(2.0)
            sticks.value = (0.0, 0.0, 0.0, 0.0)  # full down
            await _until(lambda: not ap.armed, 40, "landed and disarmed")
            return hold, fly, ap.mode

    return asyncio.run(_with_mavsdk(ep.url, body))


def test_posctl_flies_forward_at_the_stick_speed_and_holds_with_sticks_centred(scn):
    with Endpoint(scn) as ep:
        hold, fly, mode = _manual_flight(ep, "start_position_control", 1.0)
    assert mode == "POSCTL"
    zs = [p[2] for p in hold]
    assert max(zs) - min(zs) < 0.3  # the altitude held (stick centred)
    assert math.dist(hold[0][:2], hold[-1][:2]) < 0.3  # and the position
    # full forward stick: MPC_VEL_MANUAL (10 m/s) along the heading (north, as parked)
    assert all(9.0 < p[4] < 10.3 and abs(p[3]) < 0.3 for p in fly)
    assert max(p[2] for p in fly) - min(p[2] for p in fly) < 0.5


def test_altctl_holds_the_altitude_while_tilted_forward(scn):
    with Endpoint(scn) as ep:
        hold, fly, mode = _manual_flight(ep, "start_altitude_control", 0.5)
        ap = ep.autopilot
        s = ap.state
    assert mode == "ALTCTL"
    z0 = hold[-1][2]
    assert all(abs(p[2] - z0) < 0.5 for p in fly)  # climb-rate hold while accelerating
    assert fly[-1][4] > fly[0][4] > 1.0  # nothing holds the position: it gains speed north
    assert s.y > START[1] + 10.0


def test_follow_target_keeps_the_configured_distance_side_and_height(scn):
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.follow_me import Config, FollowMeAsync, TargetLocation

    with Endpoint(scn) as ep:
        ap = ep.autopilot
        geo, alt = ap.geo, ap.home[2]

        async def body(system):
            fm, act = FollowMeAsync(system), ActionAsync(system)
            await act.set_takeoff_altitude(10.0)
            await act.arm()
            await act.takeoff()
            await _until(lambda: ap.activity == "hold", 30, "took off")
            await fm.set_config(Config(follow_height_m=12.0, follow_distance_m=8.0,
                                       responsiveness=0.1,
                                       altitude_mode=Config.FollowAltitudeMode.CONSTANT,
                                       max_tangential_vel_m_s=8.0, follow_angle_deg=90.0))
            await fm.start()
            deadline = time.monotonic() + 5  # MAVSDK takes targets once its heartbeat says so
            while not await fm.is_active():
                assert time.monotonic() < deadline, "follow-me not active"
                await asyncio.sleep(0.05)
            # The target walks north at 2 m/s of the vehicle's clock, not the wall's: a loaded
            # machine slows the simulated clock (it never bursts to catch up), and a target
            # paced by the wall would then outrun its own reported velocity.
            s = ap.state
            x0, y0, t0 = s.x, s.y, s.t
            offsets = []
            wall_deadline = time.monotonic() + 120
            while (s := ap.state).t - t0 < 14.0:
                assert time.monotonic() < wall_deadline, "the simulated clock stalled"
                lat, lon, _ = geo.geodetic(x0, y0 + 2.0 * (s.t - t0), 0.0)
                await fm.set_target_location(TargetLocation(lat, lon, alt, 2.0, 0.0, 0.0))
                t, x, y, z = s.t, s.x, s.y, s.z
                if t - t0 > 9.0:  # against the target where it is at the vehicle's time
                    offsets.append((x - x0, y - (y0 + 2.0 * (t - t0)), z))
                await asyncio.sleep(0.1)
            await fm.stop()
            return offsets, ap.params["FLW_TGT_FA"], ap.params["FLW_TGT_HT"]

        offsets, fa, ht = asyncio.run(_with_mavsdk(ep.url, body))
    assert (fa, ht) == (90.0, 12.0)  # set over the parameter protocol
    # 90 deg: on the target's right (east of a target walking north), 8 m away, 12 m up
    for de, dn, z in offsets:
        assert abs(de - 8.0) < 1.5 and abs(dn) < 1.5 and abs(z - 12.0) < 0.5


def test_offboard_loss_fails_over_per_com_obl_rc_act(scn):
    with Endpoint(scn) as ep:
        ap = ep.autopilot
        gcs = mavutil.mavlink_connection(ep.url, source_system=255, source_component=190)
        try:
            gcs.wait_heartbeat(timeout=10)
            four = struct.unpack("<f", struct.pack("<i", 4))[0]  # PX4: INT32 sent bytewise
            gcs.mav.param_set_send(1, 1, b"COM_OBL_RC_ACT", four, mavlink.MAV_PARAM_TYPE_INT32)

            def setpoint():  # hold 6 m up where it stands (position only, yaw ignored)
                mask = (mavlink.POSITION_TARGET_TYPEMASK_VX_IGNORE
                        | mavlink.POSITION_TARGET_TYPEMASK_VY_IGNORE
                        | mavlink.POSITION_TARGET_TYPEMASK_VZ_IGNORE
                        | mavlink.POSITION_TARGET_TYPEMASK_AX_IGNORE
                        | mavlink.POSITION_TARGET_TYPEMASK_AY_IGNORE
                        | mavlink.POSITION_TARGET_TYPEMASK_AZ_IGNORE
                        | mavlink.POSITION_TARGET_TYPEMASK_YAW_IGNORE
                        | mavlink.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE)
                gcs.mav.set_position_target_local_ned_send(
                    0, 1, 1, mavlink.MAV_FRAME_LOCAL_NED, mask, 0.0, 0.0, -6.0,
                    0, 0, 0, 0, 0, 0, 0, 0)

            deadline = time.monotonic() + 10
            denied = ap.set_mode("OFFBOARD")  # no setpoint yet: PX4 refuses
            while ap.params["COM_OBL_RC_ACT"] != 4:
                assert time.monotonic() < deadline, "COM_OBL_RC_ACT not set"
                time.sleep(0.05)
            setpoint()
            time.sleep(0.2)
            custom = 6 << 16  # PX4_CUSTOM_MAIN_MODE_OFFBOARD
            gcs.mav.command_long_send(1, 1, mavlink.MAV_CMD_DO_SET_MODE, 0,
                                      mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                                      custom >> 16, 0, 0, 0, 0, 0)
            gcs.mav.command_long_send(1, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0,
                                      1, 0, 0, 0, 0, 0, 0)
            deadline = time.monotonic() + 30
            while (abs(ap.state.z - 6.0) > 0.1 or abs(ap.state.vu) > 0.1) and \
                    time.monotonic() < deadline:
                setpoint()  # 20 Hz, like a companion computer
                time.sleep(0.05)
            hovering = (ap.mode, abs(ap.state.z - 6.0) <= 0.1)
            time.sleep(0.1)
            lost_at = ap.inputs.offboard.t  # the last setpoint arrived then
            texts, failed_over_at = [], None
            deadline = time.monotonic() + 60
            while ap.armed and time.monotonic() < deadline:
                m = gcs.recv_match(type="STATUSTEXT", blocking=True, timeout=0.05)
                if m is not None:
                    texts.append(m.text)
                if failed_over_at is None and ap.mode != "OFFBOARD":
                    failed_over_at = ap.t
            mode_after, armed_after = ap.mode, ap.armed
        finally:
            gcs.close()
    assert denied[0] == mavlink.MAV_RESULT_DENIED and "no offboard setpoints" in denied[1]
    assert hovering == ("OFFBOARD", True)
    assert (mode_after, armed_after) == ("AUTO.LAND", False)
    # after COM_OF_LOSS_T (1 s) of silence, in simulated time, told in a STATUSTEXT
    assert 1.0 <= failed_over_at - lost_at < 1.2
    assert any(t.startswith("Failsafe: offboard setpoints lost, AUTO.LAND") for t in texts)


def test_a_fixed_wing_is_denied_the_steered_modes(scn):
    from mavsdk.asyncio.plugins.manual_control import ManualControlAsync
    from mavsdk.asyncio.plugins.offboard import Attitude, OffboardAsync, OffboardError

    with Endpoint(scn, vehicle="fixed-wing") as ep:
        async def body(system):
            off = OffboardAsync(system)
            await off.set_attitude(Attitude(0.0, 0.0, 0.0, 0.5))
            with pytest.raises(OffboardError) as e:
                await off.start()
            mc = ManualControlAsync(system)
            await mc.set_manual_control_input(0.0, 0.0, 0.5, 0.0)
            await asyncio.sleep(0.2)
            return e.value.result.name

        result = asyncio.run(_with_mavsdk(ep.url, body))
        why = ep.autopilot.set_mode("POSCTL")
        assert ep.autopilot.mode != "POSCTL"
    assert result == "COMMAND_DENIED"
    assert why[0] == mavlink.MAV_RESULT_DENIED and "multirotor only" in why[1]


def test_setpoint_messages_are_read_as_px4_reads_them(scn):
    """What each steering message means (sim.px4.setpoints): frames, type_mask, MAVSDK's
    FOLLOW_TARGET without a position, sticks; read from pymavlink's own encodings."""
    from sim.px4.setpoints import Inputs
    from sim.vehicle import GeoFrame, State

    o = scn.world.origin
    geo = GeoFrame(o)
    inp = Inputs(geo, lambda: o.alt + 5.0)  # home 5 m above the world's origin
    here = State(x=10.0, y=20.0, z=3.0, yaw=math.pi / 2)  # heading east
    mav = mavlink.MAVLink(None, 255, 190)

    def take(msg):
        inp.take(mav.decode(bytearray(msg.pack(mav))), 7.0, here)

    m = mavlink
    accel = (m.POSITION_TARGET_TYPEMASK_AX_IGNORE | m.POSITION_TARGET_TYPEMASK_AY_IGNORE
             | m.POSITION_TARGET_TYPEMASK_AZ_IGNORE | m.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE)
    pos_only = accel | (m.POSITION_TARGET_TYPEMASK_VX_IGNORE | m.POSITION_TARGET_TYPEMASK_VY_IGNORE
                        | m.POSITION_TARGET_TYPEMASK_VZ_IGNORE)  # yaw kept
    take(mavlink.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, mavlink.MAV_FRAME_LOCAL_NED, pos_only, 4.0, 6.0, -2.0, 0, 0, 0, 0, 0, 0,
        math.pi, 0))
    sp = inp.offboard
    assert sp.position == pytest.approx((6.0, 4.0, 2.0)) and sp.yaw == pytest.approx(math.pi)
    assert all(math.isnan(v) for v in sp.velocity) and math.isnan(sp.yaw_rate)
    vel_only = accel | (m.POSITION_TARGET_TYPEMASK_X_IGNORE | m.POSITION_TARGET_TYPEMASK_Y_IGNORE
                        | m.POSITION_TARGET_TYPEMASK_Z_IGNORE
                        | m.POSITION_TARGET_TYPEMASK_YAW_IGNORE)
    take(mavlink.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, mavlink.MAV_FRAME_BODY_NED, vel_only, 0, 0, 0, 2.0, 1.0, -0.5, 0, 0, 0, 0, 0))
    sp = inp.offboard  # body forward 2, right 1 while heading east: east 2, south 1, up 0.5
    assert sp.velocity == pytest.approx((2.0, -1.0, 0.5), abs=1e-9)
    assert all(math.isnan(v) for v in sp.position)
    lat, lon, _ = geo.geodetic(30.0, 40.0, 0.0)
    take(mavlink.MAVLink_set_position_target_global_int_message(
        0, 1, 1, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, pos_only, round(lat * 1e7),
        round(lon * 1e7), 10.0, 0, 0, 0, 0, 0, 0, 0.0, 0))
    assert inp.offboard.position == pytest.approx((30.0, 40.0, 15.0), abs=0.02)  # from home
    take(mavlink.MAVLink_set_attitude_target_message(
        0, 1, 1, m.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE
        | m.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
        | m.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE,
        [math.cos(0.1), 0.0, math.sin(0.1), 0.0], 0, 0, 0, 0.7))
    att = inp.offboard
    assert (att.roll, att.pitch, att.thrust) == pytest.approx((0.0, 0.2, 0.7))
    int32_nan = -2**31  # MAVSDK's follow_me: a NaN latitude as an int32, POS bit set
    take(mavlink.MAVLink_follow_target_message(0, 1, int32_nan, int32_nan, math.nan,
                                               [2.0, 1.0, 0.5], [0.0] * 3, [1.0, 0, 0, 0],
                                               [0.0] * 3, [0.0] * 3, 0))
    assert inp.target.position is None and inp.target.velocity == (1.0, 2.0, -0.5)
    take(mavlink.MAVLink_manual_control_message(1, 500, -250, 1000, 0, 0))
    k = inp.sticks
    assert (k.pitch, k.roll, k.throttle, k.yaw, k.t) == (0.5, -0.25, 1.0, 0.0, 7.0)
    take(mavlink.MAVLink_manual_control_message(2, 500, 0, 500, 0, 0))  # another vehicle's
    assert inp.sticks is k and inp.ignored == 1
    assert inp.age("sticks", 7.5) == 0.5 and inp.age("target", 7.0) == 0.0
