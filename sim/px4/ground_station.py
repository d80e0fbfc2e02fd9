"""A mission flown through the endpoint the way a ground station flies it, with a real
client (MAVSDK 4 or our pymavlink client): connect, upload the mission, fence and rally
points, download them and compare, arm, start the mission, follow its progress to the last
item and, for a mission that lands, to landed and disarmed.

:func:`fly_through_endpoint` is ``uavtp fly --link mavsdk|pymavlink``: it starts an
:class:`sim.px4.endpoint.Endpoint` in a thread of this process (it shares the loaded scenario
and JSBSim, and costs no second interpreter; the client sleeps in its own I/O while the
simulation runs), flies, and returns the endpoint's report (docs/formats.md §3) with what the
client saw. Every wait has a timeout.
"""

from __future__ import annotations

import asyncio
import contextlib
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from flight import mission as fm
from flight.errors import LinkError
from flight.link import Transfer, open_link, require_verified, transfer
from flight.mission_protocol import mavutil
from planner.scenario import Scenario, VehicleKind
from sim.flight import FlightReport, Wind

HANDSHAKE_S = 10.0  # connect, arm, start
POLL_S = 0.02
GRACE_S = 1.0  # after stop(): time for the last messages (the disarm) to arrive


@dataclass
class GcsRun(Transfer):
    """What the ground station did and saw: the upload and its verification, then the
    flight."""

    reached: int = 0  # items completed as the client saw them
    total: int = 0
    finished: bool = False  # the client saw the last item completed
    landed: bool = False  # ... and then the vehicle landed and disarmed
    texts: list[str] = field(default_factory=list)  # STATUSTEXTs received
    wall_s: float = 0.0  # from the start command to the end of the flight

    def to_json(self) -> dict:
        return {"client": self.client, "url": self.url, **self.timings_json(),
                "reached": self.reached, "total": self.total, "finished": self.finished,
                "landed": self.landed, "wall_s": round(self.wall_s, 6)}


def ends_on_ground(mission: fm.Mission) -> bool:
    """The mission's last item lands (NAV_LAND, or RTL for a multirotor)."""
    if not mission.items:
        return False
    last = max(mission.items, key=lambda i: i.seq).command
    return last == fm.NAV_LAND or (last == fm.NAV_RETURN_TO_LAUNCH
                                   and mission.vehicle == VehicleKind.MULTIROTOR)


def fly_mission(url: str, mission: fm.Mission, client: str = "mavsdk", *,
                flight_timeout_s: float = 600.0, progress: Callable[[int, int], None] | None = None,
                stop: Callable[[], bool] | None = None) -> GcsRun:
    """Upload, verify, arm, start and follow ``mission`` on the vehicle at ``url``.

    Returns when the client has seen the last item completed (and, for a landing mission,
    the vehicle disarmed), when the vehicle disarms early (a crash), when ``stop()`` says so,
    or after ``flight_timeout_s`` wall seconds (a LinkError)."""
    if mission.items and not any(it.current for it in mission.items):
        # as QGroundControl does (MAVSDK refuses a mission without a current item)
        mission = replace(mission, items=fm.resequence(mission.items, fm.MISSION))
    run = GcsRun(client, url, total=len(mission.items))
    link = open_link(url, client, timeout_s=HANDSHAKE_S)
    try:
        require_verified(transfer(link, mission, run))
        follow = _follow_mavsdk if client == "mavsdk" else _follow_pymavlink
        follow(link, mission, run, flight_timeout_s, progress, stop or (lambda: False))
    finally:
        link.close()
    return run


# -- MAVSDK -------------------------------------------------------------------------------
def _follow_mavsdk(link, mission, run, timeout_s, progress, stop) -> None:
    coro = _mavsdk_flight(link, mission, run, timeout_s, progress, stop)
    task = link.loop.create_task(asyncio.wait_for(coro, timeout_s + 2 * HANDSHAKE_S))
    try:
        link.loop.run_until_complete(task)
    except TimeoutError:
        raise LinkError(f"MAVSDK: the flight did not end within {timeout_s:.0f} s") from None
    except BaseException:  # Ctrl-C: let the subscriptions end before the loop closes
        task.cancel()
        with contextlib.suppress(BaseException):
            link.loop.run_until_complete(task)
        raise


async def _mavsdk_flight(link, mission, run, timeout_s, progress, stop) -> None:
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

    action, raw, tel = ActionAsync(link.system), link.raw, TelemetryAsync(link.system)
    seen = {"armed": False, "disarmed": False, "current": 0, "total": 0}

    async def watch_progress() -> None:
        async for p in raw.subscribe_mission_progress():
            seen["current"], seen["total"] = int(p.current), int(p.total)
            if progress is not None and p.total > 0:
                progress(min(int(p.current), int(p.total)), int(p.total))

    async def watch_armed() -> None:
        async for a in tel.subscribe_armed():
            if a:
                seen["armed"] = True
            elif seen["armed"]:
                seen["disarmed"] = True

    tasks = [asyncio.ensure_future(watch_progress()), asyncio.ensure_future(watch_armed())]
    await asyncio.sleep(0)
    try:
        t0 = await _mavsdk_start(link, action, raw)
        end = _Ending("MAVSDK", mission, t0, timeout_s, stop)
        while True:
            total = seen["total"] or len(mission.items)
            run.reached = min(seen["current"], total)
            run.finished = run.finished or seen["current"] >= total > 0
            if end.over(run, seen["disarmed"], seen["current"], total):
                break
            await asyncio.sleep(POLL_S)
        run.wall_s = time.perf_counter() - t0
    finally:
        for t in tasks:
            t.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)
        run.texts = list(link.texts)


async def _mavsdk_start(link, action, raw) -> float:
    """Arm and start the mission; returns when it started (perf_counter seconds)."""
    from mavsdk.asyncio.plugins.mission_raw import MissionRawError
    from mavsdk.plugins.action import ActionError

    try:
        await asyncio.wait_for(action.arm(), HANDSHAKE_S)
        t0 = time.perf_counter()
        await asyncio.wait_for(raw.start_mission(), HANDSHAKE_S)
    except (ActionError, MissionRawError) as e:
        await asyncio.sleep(0.05)  # the STATUSTEXT that says why
        why = link.texts[-1] if link.texts else ""
        raise LinkError(f"MAVSDK: {e.origin if hasattr(e, 'origin') else 'command'} "
                        f"failed: {e.result.name}" + (f": {why}" if why else "")) from None
    except TimeoutError:
        raise LinkError("MAVSDK: no answer to arm / start mission") from None
    return t0


class _Ending:
    """When a client stops following the flight it started at ``t0``: once it saw the last
    item completed (and, for a mission that lands, the vehicle disarmed), when the vehicle
    disarms early (a crash), or GRACE_S after ``stop()`` says so; a LinkError after
    ``timeout_s``."""

    def __init__(self, client: str, mission: fm.Mission, t0: float, timeout_s: float,
                 stop: Callable[[], bool]) -> None:
        self.client, self.timeout_s, self.stop = client, timeout_s, stop
        self.landing = ends_on_ground(mission)
        self.deadline, self.grace = t0 + timeout_s, math.inf

    def over(self, run: GcsRun, disarmed: bool, at: int, total: int) -> bool:
        """Stop following now? (``run.finished`` is up to date; ``at`` is the client's item.)"""
        run.landed = disarmed
        if run.finished and (disarmed or not self.landing):
            return True
        now = time.perf_counter()
        if disarmed or now > self.grace:
            return True
        if self.stop() and self.grace == math.inf:
            self.grace = now + GRACE_S
        if now > self.deadline:
            raise LinkError(f"{self.client}: the flight did not end within "
                            f"{self.timeout_s:.0f} s (at item {at} of {total})")
        return False


# -- pymavlink ----------------------------------------------------------------------------
def _command(conn, target, texts, command: int, *params: float, retries: int = 3) -> None:
    """COMMAND_LONG with retries; a LinkError unless the vehicle ACCEPTED it."""
    p = list(params) + [0.0] * (7 - len(params))
    for attempt in range(retries + 1):
        conn.mav.command_long_send(target[0], target[1], command, attempt, *p)
        deadline = time.monotonic() + 1.0
        while (left := deadline - time.monotonic()) > 0:
            m = conn.recv_match(type=["COMMAND_ACK", "STATUSTEXT"], blocking=True,
                                timeout=left)
            if m is None:
                break
            if m.get_type() == "STATUSTEXT":
                texts.add(m)
            elif m.command == command:
                if m.result != mavlink.MAV_RESULT_ACCEPTED:
                    why = texts.texts[-1] if texts.texts else ""
                    name = mavlink.enums["MAV_RESULT"][m.result].name
                    raise LinkError(f"command {command} refused: {name}"
                                    + (f": {why}" if why else ""))
                return
    raise LinkError(f"command {command}: no COMMAND_ACK after {retries} retries")


def _follow_pymavlink(link, mission, run, timeout_s, progress, stop) -> None:
    conn, client = link.conn, link.client
    target, texts = client.target, client.texts
    texts.texts.clear()
    _command(conn, target, texts, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)
    t0 = time.perf_counter()
    _command(conn, target, texts, mavlink.MAV_CMD_DO_SET_MODE,  # AUTO.MISSION
             float(mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED),
             float(mavutil.PX4_CUSTOM_MAIN_MODE_AUTO),
             float(mavutil.PX4_CUSTOM_SUB_MODE_AUTO_MISSION))
    total = len(mission.items)
    armed, disarmed, beat = False, False, 0.0
    end = _Ending("pymavlink", mission, t0, timeout_s, stop)
    while True:
        now = time.perf_counter()
        if now > beat:  # a ground station's heartbeat, 1 Hz
            conn.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0,
                                    mavlink.MAV_STATE_ACTIVE)
            beat = now + 1.0
        m = conn.recv_match(type=["MISSION_ITEM_REACHED", "HEARTBEAT", "STATUSTEXT"],
                            blocking=True, timeout=POLL_S)
        if m is not None and (m.get_srcSystem(), m.get_srcComponent()) == target:
            name = m.get_type()
            if name == "STATUSTEXT":
                texts.add(m)
            elif name == "MISSION_ITEM_REACHED":
                run.reached = max(run.reached, int(m.seq) + 1)
                if progress is not None:
                    progress(min(run.reached, total), total)
            elif name == "HEARTBEAT":
                now_armed = bool(m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
                disarmed = disarmed or (armed and not now_armed)
                armed = armed or now_armed
        run.finished = run.reached >= total
        if end.over(run, disarmed, run.reached, total):
            break
    run.wall_s = time.perf_counter() - t0
    run.texts = list(texts.texts)


# -- in process ---------------------------------------------------------------------------
def sim_time_bound(mission: fm.Mission, scenario: Scenario) -> float:
    """A generous bound of the mission's flight time (seconds), from its legs at 1 m/s."""
    w = scenario.world
    pts = [it for it in sorted(mission.items, key=lambda i: i.seq) if it.is_position]
    if not pts:
        return 300.0
    lla = np.array([[it.lat, it.lon, w.origin.alt] for it in pts])
    p = w.from_geodetic(lla)
    p[:, 2] = [fm.height_above_origin(it, mission.home[2], w.origin.alt) for it in pts]
    p = np.nan_to_num(p)
    return 300.0 + float(np.abs(np.diff(p, axis=0)).sum())


def fly_through_endpoint(mission: fm.Mission, scenario: Scenario, client: str = "mavsdk", *,
                         vehicle: str | None = None, wind: Wind | None = None,
                         tlog: str | None = None, speedup: float = math.inf,
                         progress: Callable[[int, int], None] | None = None,
                         start_time: float | None = None, replan: str | None = None
                         ) -> tuple[FlightReport, GcsRun]:
    """Fly ``mission`` in ``scenario`` through an in-process endpoint with ``client``; the
    endpoint's report (docs/formats.md §3, ``link`` = the client) and the ground station's
    view. ``start_time`` (seconds since the epoch, default now) starts the vehicle's clock;
    ``replan`` is the companion's re-planner (default: the scenario's, :mod:`sim.px4.onboard`)."""
    from sim.px4.endpoint import Endpoint

    ep = Endpoint(scenario, vehicle=vehicle, speedup=speedup, tlog=tlog, wind=wind,
                  start_time=start_time, replan=replan)
    ap = ep.autopilot
    mission = replace(mission, vehicle=ap.kind)
    wall_s = 60.0 + sim_time_bound(mission, scenario) / min(speedup, 20.0)
    try:
        ep.start()
        run = fly_mission(ep.url, mission, client, flight_timeout_s=wall_s,
                          progress=progress, stop=lambda: ap.mission_done or not ep.alive)
        deadline = time.monotonic() + wall_s
        while not ap.mission_done and ep.alive and time.monotonic() < deadline:
            time.sleep(POLL_S)  # a mission ending in the air ends LINGER_S later
    finally:
        ep.close()
    report = ap.report(client)
    if report is None:
        raise LinkError("the endpoint did not finish the mission")
    return report, run
