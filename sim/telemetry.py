"""A flown flight as a MAVLink telemetry log (``.tlog``), as a PX4 vehicle would have sent it.

pymavlink's tlog format: each MAVLink 2 frame is preceded by its time as an 8-byte big-endian
count of microseconds since the Unix epoch: ``start_time`` (``uavtp fly --start-time``,
default now; the flight's t = 0) plus the simulated time, so the same flight at the same
start time always gives the same file. The frames carry consecutive sequence numbers in time
order, as a vehicle that sent them would have. Written after the flight from the monitor's
samples, so recording costs the flight loop nothing. Messages: HEARTBEAT (1 Hz),
GLOBAL_POSITION_INT, ATTITUDE and VFR_HUD (``rate_hz``), GPS_RAW_INT (half that), SYS_STATUS
(1 Hz) and BATTERY_STATUS (0.5 Hz) of the battery drawn along the flight
(:mod:`sim.px4.battery`), MISSION_CURRENT (with its total and mission state, COMPLETE at the
end of a completed mission) and MISSION_ITEM_REACHED as items are reached (one
MISSION_ITEM_REACHED per visit: an item in a DO_JUMP loop once per pass), STATUSTEXT for each
violation (its kind as the check names the constraint).
"""

from __future__ import annotations

import math
import struct
from pathlib import Path

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from flight import mission as fm
from flight.mission_wire import statustext_msgs
from planner.files import write_bytes
from planner.world import World
from sim.companion import replan_text
from sim.monitor import CRASH_KINDS, PITCH, ROLL, VE, VN, VU, YAW, T, X, Z
from sim.px4 import messages as msgs
from sim.px4.autopilot import IN_MISSION_MODE, custom_mode
from sim.px4.battery import Battery
from sim.px4.clock import unix_us
from sim.px4.health import sensor_words
from sim.px4.streams import ADSB_HZ, attitude, global_position_int, heading_cdeg
from sim.traffic import Traffic
from sim.vehicle import GeoFrame, State

ONBOARD = mavlink.MAV_COMP_ID_ONBOARD_COMPUTER  # the companion's component (sim.px4.onboard)


def tlog_frames(report, world: World, mission: fm.Mission, rate_hz: float = 10.0,
                start_time: float = 0.0, moving: tuple = ()) -> list[tuple[int, bytes]]:
    """(time in microseconds since the epoch, MAVLink 2 frame) pairs of the flight, in time
    order, numbered as sent; with ``moving`` obstacles an ADSB_VEHICLE of each at
    :data:`sim.px4.streams.ADSB_HZ` (t = 0 is the arming, the first sample)."""
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    geo = GeoFrame(world.origin)
    s = np.asarray(report.samples)
    out: list[tuple[float, object]] = []
    if not len(s):
        return []
    home_alt = mission.home[2]
    t_end = float(s[-1, T])
    finished_at = report.reached[-1][1] if report.completed and report.reached else math.inf
    # the vehicle disarms only when the mission put it on the ground (a fixed-wing's return
    # to launch circles home)
    command = {it.seq: it.command for it in mission.items}
    last = command.get(report.reached[-1][0]) if report.reached else None
    lands = last == fm.NAV_LAND or (last == fm.NAV_RETURN_TO_LAUNCH and
                                    report.vehicle != "fixed-wing")
    step = max(1, int(round(1.0 / (rate_hz * max(np.median(np.diff(s[:, T])), 1e-3))))) \
        if len(s) > 1 else 1

    def put(t: float, msg) -> None:
        out.append((t, msg))

    mtype = fm.MAV_TYPE.get(report.vehicle, mavlink.MAV_TYPE_GENERIC)
    in_mission, holding = custom_mode("AUTO.MISSION"), custom_mode("AUTO.LOITER")
    t = 0.0
    while t <= t_end + 1e-9:
        armed = t < finished_at or not (report.completed and lands)
        base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (
            mavlink.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)
        mode = in_mission if t < finished_at else holding
        state = mavlink.MAV_STATE_ACTIVE if armed else mavlink.MAV_STATE_STANDBY
        put(t, mav.heartbeat_encode(mtype, mavlink.MAV_AUTOPILOT_PX4, base, mode, state))
        t += 1.0
    rows = s[::step]
    if len(s) and (len(s) - 1) % step:  # the last fix too: where a crash or the flight ended
        rows = np.concatenate([rows, s[-1:]])
    battery = Battery(report.vehicle)
    t_bat, next_status = 0.0, 0.0
    for k, row in enumerate(rows):
        tt = float(row[T])
        lat, lon, alt = geo.geodetic(row[X], row[X + 1], row[Z])
        ms = int(round(tt * 1000))
        put(tt, global_position_int(ms, lat, lon, alt, home_alt, row[VN], row[VE], row[VU],
                                    row[YAW]))
        put(tt, attitude(ms, float(row[ROLL]), float(row[PITCH]), float(row[YAW])))
        gs = float(math.hypot(row[VE], row[VN]))
        put(tt, mav.vfr_hud_encode(gs, gs, heading_cdeg(row[YAW]) // 100, 0, float(alt),
                                   float(row[VU])))
        st = _state(row, lat, lon, alt, s[0, Z])
        if k % 2 == 0:
            put(tt, msgs.gps_raw_int(int(round(tt * 1e6)), st))
        battery.draw(tt - t_bat, st, armed=tt < finished_at or not (report.completed and lands))
        t_bat = tt
        if tt >= next_status - 1e-9:  # SYS_STATUS at 1 Hz, BATTERY_STATUS every other one
            volt, amps, left = battery.sys_status_fields()
            present, enabled, health = sensor_words(report.vehicle, battery.critical)
            put(tt, mavlink.MAVLink_sys_status_message(
                present, enabled, health | mavlink.MAV_SYS_STATUS_GEOFENCE, 0, volt, amps, left,
                0, 0, 0, 0, 0, 0))
            if int(round(next_status)) % 2 == 0:
                put(tt, battery.battery_status())
            next_status += 1.0
    if moving:
        traffic = Traffic(moving, geo, math.inf)
        for tt in np.arange(0.0, t_end + 1e-9, 1.0 / ADSB_HZ):
            for m in traffic.adsb(float(tt)):
                put(float(tt), m)
    total = len(mission.items)
    active, complete = mavlink.MISSION_STATE_ACTIVE, mavlink.MISSION_STATE_COMPLETE
    first = min((it.seq for it in mission.items), default=0)
    put(0.0, mav.mission_current_encode(first, total, active, IN_MISSION_MODE))
    for k, (seq, tt) in enumerate(report.reached):  # every visit (DO_JUMP loops), in order
        put(tt, mav.mission_item_reached_encode(seq))
        last = k + 1 == len(report.reached)
        nxt = seq if last else report.reached[k + 1][0]
        state = complete if last and report.completed else active
        put(tt, mav.mission_current_encode(nxt, total, state, IN_MISSION_MODE))
    for v in report.violations:
        sev = mavlink.MAV_SEVERITY_CRITICAL if v["kind"] in CRASH_KINDS \
            else mavlink.MAV_SEVERITY_WARNING
        text = f"{v['kind']}: {v['detail']}"[:50].encode()
        put(float(v["t"]), mav.statustext_encode(sev, text))
    onboard = mavlink.MAVLink(None, srcSystem=1, srcComponent=ONBOARD)
    for k, r in enumerate(getattr(report, "replans", ()), start=1):  # the companion's words
        for m in statustext_msgs(replan_text(r), mavlink.MAV_SEVERITY_INFO, k):
            put(float(r["t"]), (m, onboard))
    out.sort(key=lambda p: p[0])  # stable: at one instant, in the order put
    frames = []
    for t, msg in out:
        packer = mav
        if isinstance(msg, tuple):
            msg, packer = msg
        frames.append((unix_us(start_time, t), msg.pack(packer)))
        packer.seq = (packer.seq + 1) % 256  # pack() numbers a frame; sending would count it
    return frames


def _state(row: np.ndarray, lat: float, lon: float, alt: float, z0: float) -> State:
    """A monitor sample as the vehicle state the battery and the GPS read (the airspeed taken
    as the speed over the ground: the samples hold no wind)."""
    speed = float(np.linalg.norm(row[VE:VU + 1]))
    ground = speed < 0.2 and float(row[Z]) <= z0 + 0.2
    return State(t=float(row[T]), x=float(row[X]), y=float(row[X + 1]), z=float(row[Z]),
                 lat=lat, lon=lon, alt=alt, ve=float(row[VE]), vn=float(row[VN]),
                 vu=float(row[VU]), roll=float(row[ROLL]), pitch=float(row[PITCH]),
                 yaw=float(row[YAW]), airspeed=speed, on_ground=ground)


def write_tlog(path: str | Path, report, world: World, mission: fm.Mission,
               rate_hz: float = 10.0, start_time: float = 0.0, moving: tuple = ()) -> Path:
    """Write the flight's telemetry to ``path`` in pymavlink's tlog format."""
    frames = tlog_frames(report, world, mission, rate_hz, start_time, moving)
    data = b"".join(struct.pack(">Q", t) + f for t, f in frames)
    p = Path(path)
    write_bytes(p, data)  # atomically; a failure is a one-line UserError naming the file
    return p
