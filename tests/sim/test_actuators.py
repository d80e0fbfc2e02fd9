"""The PWM outputs (PWM_MAIN_FUNCn routing, DO_SET_ACTUATOR as a command and as a mission
item) seen through MAVSDK 4's telemetry plugin (ACTUATOR_OUTPUT_STATUS), with the param,
action and mission_raw plugins, and pymavlink for COMMAND_INT. Microseconds hand-computed:
PWM_MAIN_MIN 1000 + (v + 1) / 2 * (2000 - 1000), disarmed 900."""

from __future__ import annotations

import asyncio
import math
import time

import pytest

from flight import mission as fm
from flight.mission_protocol import connect, mav
from sim.multirotor import HOVER_THROTTLE
from sim.px4.endpoint import Endpoint
from sim.vehicle import GeoFrame
from tests.sim.helpers import scenario
from tests.sim.helpers import with_mavsdk as _session

INT32_MAX = 2**31 - 1



async def _outputs_until(tel, cond, timeout: float = 20.0) -> list[float]:
    """The outputs of the latest ACTUATOR_OUTPUT_STATUS once ``cond`` holds for them."""
    deadline = time.monotonic() + timeout
    while True:
        s = await tel.actuator_output_status()
        out = list(s.actuator)[:s.active]
        if out and cond(out):
            return out
        assert time.monotonic() < deadline, f"outputs {out} not as expected in time"
        await asyncio.sleep(0.02)


def test_set_actuator_commands_drive_the_routed_outputs():
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.param import ParamAsync
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

    with Endpoint(scenario()) as ep:
        gcs, _ = connect(ep.url, timeout_s=5, source_system=250)

        async def body(system):
            p, a, tel = ParamAsync(system), ActionAsync(system), TelemetryAsync(system)
            await p.set_param_int("PWM_MAIN_FUNC5", 305)  # actuator set 5 on output 5
            await p.set_param_int("PWM_MAIN_FUNC6", 306)
            await tel.set_rate_actuator_output_status(20.0)
            seen = {"disarmed": await _outputs_until(tel, lambda o: len(o) == 8)}
            await a.arm()
            seen["armed"] = await _outputs_until(tel, lambda o: o[0] == 1000.0)
            # COMMAND_INT: actuator 5 in x scaled by 1e7, actuator 6 unset (INT32_MAX)
            gcs.mav.command_int_send(1, 1, mav.MAV_FRAME_MISSION, mav.MAV_CMD_DO_SET_ACTUATOR,
                                     0, 0, math.nan, math.nan, math.nan, math.nan,
                                     5_000_000, INT32_MAX, 0.0)
            seen["int"] = await _outputs_until(tel, lambda o: o[4] == 1750.0)
            await a.set_actuator(6, -0.5)  # COMMAND_LONG param6
            seen["long"] = await _outputs_until(tel, lambda o: o[5] == 1250.0)
            return seen

        seen = asyncio.run(_session(ep.url, body))
        gcs.close()
    assert seen["disarmed"] == [900.0] * 6 + [0.0, 0.0]  # outputs 7 and 8 disabled
    assert seen["armed"][:6] == [1000.0] * 4 + [900.0, 900.0]  # idle motors, sets not set
    assert seen["int"][4:6] == [1750.0, 900.0]  # actuator 6 left as it was
    assert seen["long"][4:6] == [1750.0, 1250.0]


def test_a_mission_sets_actuators_as_it_passes_them_and_keeps_arm_items():
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.mission_raw import MissionItem, MissionRawAsync
    from mavsdk.asyncio.plugins.param import ParamAsync
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

    scn = scenario()
    geo = GeoFrame(scn.world.origin)

    def at(seq: int, command: int, x: float, y: float, z: float) -> MissionItem:
        lat, lon, _ = geo.geodetic(x, y, 0.0)
        return MissionItem(seq, fm.FRAME_GLOBAL_RELATIVE_ALT, command, int(seq == 0), 1, 0.0,
                           0.0, 0.0, math.nan, round(lat * 1e7), round(lon * 1e7), z, 0)

    nan = math.nan
    items = [at(0, fm.NAV_TAKEOFF, 20, 20, 10), at(1, fm.NAV_WAYPOINT, 40, 20, 10),
             MissionItem(2, fm.FRAME_MISSION, mav.MAV_CMD_DO_SET_ACTUATOR, 0, 1, nan, nan,
                         nan, nan, -2_500_000, INT32_MAX, 0.0, 0),
             MissionItem(3, fm.FRAME_GLOBAL_RELATIVE_ALT, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0,
                         1, 1.0, 0.0, 0.0, 0.0, INT32_MAX, INT32_MAX, nan, 0),
             at(4, fm.NAV_WAYPOINT, 40, 40, 10), at(5, fm.NAV_LAND, 40, 40, 0)]

    with Endpoint(scn) as ep:
        async def body(system):
            p, a = ParamAsync(system), ActionAsync(system)
            raw, tel = MissionRawAsync(system), TelemetryAsync(system)
            await p.set_param_int("PWM_MAIN_FUNC5", 305)
            await tel.set_rate_actuator_output_status(20.0)
            await raw.upload_mission(items)
            back = await raw.download_mission()
            await a.arm()
            await raw.start_mission()
            hover = await _outputs_until(tel, lambda o: o[0] > 1200.0, 60.0)
            passed = await _outputs_until(tel, lambda o: o[4] == 1375.0, 60.0)
            return back, hover, passed

        back, hover, passed = asyncio.run(_session(ep.url, body))
        deadline = time.monotonic() + 60
        while ep.autopilot.armed and time.monotonic() < deadline:
            time.sleep(0.05)
        report = ep.autopilot.report()
    assert (back[2].x, back[2].y) == (-2_500_000, INT32_MAX)
    assert (back[3].command, back[3].param1, back[3].x, back[3].y) == \
        (mav.MAV_CMD_COMPONENT_ARM_DISARM, 1.0, INT32_MAX, INT32_MAX)
    # flying, the motors run at the collective: near the model's hover throttle
    assert hover[0] == pytest.approx(1000.0 + 1000.0 * HOVER_THROTTLE, abs=150.0)
    assert passed[4] == 1375.0  # -0.25 -> 1000 + 0.75 / 2 * 1000
    assert report is not None and report.completed and not report.violations
