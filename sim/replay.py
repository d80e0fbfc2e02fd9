"""A recorded flight (``.tlog``) checked again, offline, against a scenario (``uavtp replay``).

:func:`replay` takes what :func:`sim.tlog_reader.read_tlog` found in the log (ours or any
PX4 / ArduPilot tlog with GLOBAL_POSITION_INT), rebuilds the flight from the first arming to
the next disarm in the scenario's ENU frame and runs :class:`sim.monitor.Monitor`'s checks
again (clearance, altitude band, ground speed, geofence, collision, world bounds, track error
against the planned legs), checks that the items were reached in order, and adds a row per
leg. The result is the ``uavtp fly --json`` report (docs/formats.md §3, ``link`` =
``"replay"``) plus ``legs``.

Clearance between fixes: the vehicle is taken to fly straight from one fix to the next.
Clearance is 1-Lipschitz, so a segment of length L whose ends have clearances c_a and c_b
comes no closer than (c_a + c_b - L) / 2 to an occupied node. Every segment for which that
bound is below d_min, the node spacing or the smallest clearance sampled gets the exact search
(``World.segment_clearance``), and where the segment comes closer than both its ends, its
closest point becomes an extra (interpolated) sample. The monitor therefore sees the exact
minimum of the piecewise-linear path: a breach between two fixes cannot be missed, whatever
their spacing (exact, unlike sampling at a finer spacing, which only bounds the miss).

Band (where clearance and altitude limits apply): as in the flight, the mission proper
(:func:`sim.guidance.mission_proper` of the current item, which the reached items give), and
not the descent of a multirotor's return to launch (from its first fix over home on).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from flight import mission as fm
from planner.errors import UserError
from planner.scenario import Scenario, VehicleKind
from sim.flight import FlightReport, standing_height
from sim.guidance import ACCEPT, ALT_ACCEPT, Step, mission_proper, planned_track, resolve
from sim.monitor import (
    BAND,
    NCOL,
    PITCH,
    ROLL,
    VE,
    VN,
    VU,
    YAW,
    Monitor,
    T,
    X,
    Y,
    Z,
    fences_from_items,
    track_errors,
)
from sim.tlog_reader import Tlog, read_tlog
from sim.vehicle import GeoFrame

COMMAND_NAMES = {fm.NAV_TAKEOFF: "takeoff", fm.NAV_WAYPOINT: "waypoint",
                 fm.NAV_LOITER_UNLIM: "loiter", fm.NAV_LAND: "land",
                 fm.NAV_RETURN_TO_LAUNCH: "rtl", fm.DO_CHANGE_SPEED: "change-speed"}
# the simulator's own words for a crash in its STATUSTEXTs (sim.telemetry, sim.px4.autopilot)
CRASH_TEXTS = ("crash", "collision", "world:")


@dataclass
class Replay:
    """The replay's verdict: the report of docs/formats.md §3 plus a row per leg and reading
    notes."""

    report: FlightReport
    legs: list[dict] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    mission_source: str = "log"

    def to_json(self) -> dict:
        return {**self.report.to_json(), "legs": self.legs}

    @property
    def ok(self) -> bool:
        return self.report.ok


# -- replaying --------------------------------------------------------------------------------
def replay(log: Tlog | str | Path, scenario: Scenario, mission: fm.Mission | None = None, *,
           vehicle: str | None = None) -> Replay:
    """Check the flight recorded in ``log`` against ``scenario`` and ``mission`` (default:
    the mission found in the log). ``vehicle`` defaults to the log's airframe, else the
    scenario's. See the module docstring."""
    wall0 = time.perf_counter()
    if not isinstance(log, Tlog):
        log = read_tlog(log)
    world, notes = scenario.world, []
    o = world.origin
    kind = vehicle or log.vehicle or scenario.mission.vehicle
    if log.vehicle and kind != log.vehicle:
        notes.append(f"the log's vehicle is a {log.vehicle}; replayed as a {kind}")
    mission, source = _mission(log, mission, (o.lat, o.lon, o.alt), notes)
    geo = GeoFrame(o)
    steps = _steps(log, mission, geo, kind, notes)
    fences = fences_from_items(mission.fence, geo)

    t_arm, t_stop = _window(log, notes)
    events = _events(log, t_arm, t_stop, notes)
    rows, t_crash, why = _flight(log, scenario, t_arm, t_stop)
    reached_at, seq_violations = _reached(steps, events, t_arm)
    cur = _current(steps, events, rows[:, T], t_arm)
    launch = (float(rows[0, X]), float(rows[0, Y]), float(rows[0, Z]))
    rows[:, BAND] = _band(steps, cur, rows, launch, kind)
    n = len(steps)
    ground = standing_height(world, kind)
    planned = np.array(planned_track(steps, launch, launch, kind, ground), dtype=float)
    rows, leg = continuous(world, rows, np.where(cur < n, cur, -1), scenario.constraints.d_min)

    mon = Monitor(world, scenario.constraints, planned, fences, alt_tol=ALT_ACCEPT[kind])
    mon.extend(rows)
    mon.flush()
    if mon.crash is None and t_crash is not None:
        mon.crash_now(t_crash, why)
    report, reached_at, t_end = _report(mon, kind, n, reached_at, seq_violations, planned,
                                        wall0)
    legs = leg_rows(world, steps, report.samples, leg[:len(report.samples)], planned, launch,
                    kind, ground, reached_at, t_end)
    return Replay(report, legs, notes, source)


def _steps(log: Tlog, mission: fm.Mission, geo: GeoFrame, kind: str, notes: list[str]
           ) -> list[Step]:
    """The mission's items to fly, resolved (ArduPilot's item 0, home, is not one)."""
    items = tuple(sorted(mission.items, key=lambda i: i.seq))
    if log.autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA and items and items[0].seq == 0:
        items = items[1:]  # ArduPilot's item 0 is home: never flown, never reported reached
        notes.append("ArduPilot: mission item 0 is home, not an item to fly")
    return resolve(items, geo, kind, mission.home[2])


def _report(mon: Monitor, kind: str, n: int, reached_at: dict[int, float],
            seq_violations: list[dict], planned: np.ndarray, wall0: float
            ) -> tuple[FlightReport, dict[int, float], float]:
    """The flight report of the monitored samples, the items reached (none after a crash)
    and when the flight ended."""
    summ = mon.summary()
    samples = mon.samples.copy()
    crashed = mon.crash is not None
    if crashed:  # nothing after the impact counts
        t_end = float(mon.crash[0])
        reached_at = {s: t for s, t in reached_at.items() if t <= t_end + 1e-9}
        seq_violations = [v for v in seq_violations if v["t"] <= t_end + 1e-6]
    else:  # the last fix, or the last item reached (a landing) when that came later
        t_end = max([float(samples[-1, T]), *reached_at.values()])
    violations = sorted(mon.violations + seq_violations, key=lambda v: v["t"])
    wall = time.perf_counter() - wall0
    report = FlightReport(
        vehicle=kind, link="replay", completed=n > 0 and len(reached_at) == n and not crashed,
        crashed=crashed, items_reached=len(reached_at), items_total=n,
        sim_time_s=round(t_end, 6), wall_time_s=round(wall, 6),
        speedup=round(t_end / wall, 3) if wall > 0 else 0.0, violations=violations,
        crash_reason=mon.crash[1] if crashed else None,
        reached=sorted(((s, round(t, 6)) for s, t in reached_at.items()), key=lambda r: r[1]),
        samples=samples, planned=planned,
        final=tuple(float(v) for v in samples[-1, X:Z + 1]), **summ)
    return report, reached_at, t_end


def _mission(log: Tlog, given: fm.Mission | None, origin: tuple[float, float, float],
             notes: list[str]) -> tuple[fm.Mission, str]:
    logged = log.mission
    if given is None:
        if logged is None:
            raise UserError(f"{log.path}: no mission in the log (no complete mission "
                            "transfer was recorded); give it with --mission")
        if log.home is None:
            logged = fm.Mission(origin, logged.items, logged.fence, logged.rally,
                                vehicle=logged.vehicle)
        return logged, "log"
    if logged is not None:
        diff = fm.mission_differences(given, logged, home=False, compare_current=False)
        if diff:
            notes.append(f"the mission in the log differs from the one given ({diff[0]}"
                         f"{f' and {len(diff) - 1} more' if len(diff) > 1 else ''}); "
                         "replayed against the one given")
    return given, "given"


def _window(log: Tlog, notes: list[str]) -> tuple[float, float]:
    """(first arming, the disarm after it) in log time; the whole log when never armed."""
    hb = log.heartbeats
    armed = np.flatnonzero(hb[:, 1] > 0.5) if len(hb) else np.zeros(0, int)
    if not len(armed):
        notes.append("no armed HEARTBEAT from the vehicle: every position fix is replayed")
        return float(log.pos[0, 0]), math.inf
    i = int(armed[0])
    off = np.flatnonzero(hb[i:, 1] < 0.5)
    if not len(off):
        return float(hb[i, 0]), math.inf
    j = i + int(off[0])
    again = np.flatnonzero(hb[j:, 1] > 0.5)
    if len(again):
        notes.append(f"the vehicle armed again {hb[j + int(again[0]), 0] - hb[i, 0]:.1f} s "
                     "after the first arming: only the first flight is replayed")
    return float(hb[i, 0]), float(hb[j, 0])


def _in_world(path: str, scenario: Scenario, enu: np.ndarray) -> None:
    w = scenario.world
    q = enu[:, :w.ndim]
    m = w.resolution
    if not np.any(np.all((q >= -m) & (q <= w.extent + m), axis=1)):
        x, y, z = enu[0]
        raise UserError(f"{path}: the flight is not in the world of {scenario.source}: its "
                        f"first fix is {math.hypot(x, y) / 1000:.1f} km from the origin "
                        f"(ENU {x:.0f}, {y:.0f}, {z:.0f} m)")


def _flight(log: Tlog, scenario: Scenario, t_arm: float, t_stop: float
            ) -> tuple[np.ndarray, float | None, str]:
    """Monitor rows of the fixes between arming and disarming (times from arming), cut at a
    crash the vehicle reported, with that crash's time (from arming) and reason."""
    pos = log.pos[(log.pos[:, 0] >= t_arm) & (log.pos[:, 0] <= t_stop)]
    if not len(pos):
        raise UserError(f"{log.path}: no position fix between arming and disarming")
    enu = scenario.world.from_geodetic(pos[:, 1:4])
    _in_world(log.path, scenario, enu)
    rows = _rows(pos, enu, log.att, t_arm)
    t_crash, why = _logged_crash(log, t_arm, t_stop)
    if t_crash is None:
        return rows, None, why
    t_crash -= t_arm
    return rows[:max(1, int(np.sum(rows[:, T] <= t_crash + 1e-9)))], t_crash, why


def _logged_crash(log: Tlog, t0: float, t1: float) -> tuple[float | None, str]:
    """The first crash the vehicle itself reported within [t0, t1]: the simulator's crash
    STATUSTEXT, or a HEARTBEAT in MAV_STATE_EMERGENCY. (time, reason) or (None, "")."""
    found = []
    for t, sev, text in log.texts:
        if t0 <= t <= t1 and sev <= mavlink.MAV_SEVERITY_CRITICAL and \
                text.lower().startswith(CRASH_TEXTS):
            reason = text.split(": ", 1)[-1] if text.lower().startswith("crash") else text
            found.append((t, 0, reason))
            break
    for t, _, emergency in log.heartbeats:
        if emergency > 0.5 and t0 <= t <= t1:
            found.append((float(t), 1, "the vehicle reported an emergency (HEARTBEAT "
                                       "MAV_STATE_EMERGENCY)"))
            break
    if not found:
        return None, ""
    t, _, reason = min(found)  # the earlier; at the same time, the text that says why
    return t, reason


def _rows(pos: np.ndarray, enu: np.ndarray, att: np.ndarray, t0: float) -> np.ndarray:
    """Monitor sample rows (sim.monitor's columns) of the fixes, times from ``t0``."""
    rows = np.zeros((len(pos), NCOL))
    rows[:, T] = pos[:, 0] - t0
    rows[:, X:Z + 1] = enu
    rows[:, VE], rows[:, VN], rows[:, VU] = pos[:, 5], pos[:, 4], -pos[:, 6]
    if len(att):  # the attitude message nearest in time
        k = np.searchsorted(att[:, 0], pos[:, 0])
        lo, hi = np.clip(k - 1, 0, len(att) - 1), np.clip(k, 0, len(att) - 1)
        k = np.where(np.abs(att[hi, 0] - pos[:, 0]) < np.abs(att[lo, 0] - pos[:, 0]), hi, lo)
        rows[:, ROLL], rows[:, PITCH], rows[:, YAW] = att[k, 1], att[k, 2], att[k, 3]
    else:
        rows[:, YAW] = np.radians(np.nan_to_num(pos[:, 7]))
    return rows


def _nav(st: Step) -> bool:
    """An item the vehicle flies to (a DO item is passed, not reached, by PX4)."""
    return st.position is not None or st.command == fm.NAV_RETURN_TO_LAUNCH


def _events(log: Tlog, t0: float, t1: float, notes: list[str]) -> list[tuple[float, int]]:
    """(t, seq) of the items reached: MISSION_ITEM_REACHED, or when the log has none, the
    advances of MISSION_CURRENT (and its mission_state COMPLETE for the last item)."""
    ev = [(t, s) for t, s in log.reached if t0 <= t <= t1]
    if ev or not log.current:
        return ev
    cur = [(t, s, st) for t, s, st in log.current if t0 <= t <= t1]
    if not cur:
        return ev
    notes.append("no MISSION_ITEM_REACHED in the log: items reached taken from MISSION_CURRENT")
    prev, done = cur[0][1], False
    for t, s, state in cur:
        if s > prev:
            ev.extend((t, k) for k in range(prev, s))
            prev = s
        if state == mavlink.MISSION_STATE_COMPLETE and not done:
            ev.append((t, s))
            done = True
    return ev


def _reached(steps: list[Step], events: list[tuple[float, int]], t0: float
             ) -> tuple[dict[int, float], list[dict]]:
    """Items reached ({seq: time from ``t0``}) and the ``sequence`` violations: an item
    reached while an earlier item the vehicle had to fly to was not, or one the mission
    lacks."""
    index = {st.seq: i for i, st in enumerate(steps)}
    at: dict[int, float] = {}
    out: list[dict] = []
    unknown: set[int] = set()
    told: set[int] = set()  # items already reported missing
    for t, s in sorted(((t - t0, s) for t, s in events), key=lambda e: e[0]):
        if s not in index:
            if s not in unknown:
                unknown.add(s)
                out.append({"t": round(t, 6), "kind": "sequence",
                            "detail": f"the vehicle reports item {s} reached; the mission has "
                                      f"{len(steps)} items"})
            continue
        if s in at:
            continue
        missed = [st.seq for st in steps[:index[s]]
                  if _nav(st) and st.seq not in at and st.seq not in told]
        if missed:
            told.update(missed)
            out.append({"t": round(t, 6), "kind": "sequence",
                        "detail": f"item {s} ({_name(steps[index[s]])}) reached before item"
                                  f"{'s' * (len(missed) > 1)} {_ranges(missed)}"})
        at[s] = t
    for i, st in enumerate(steps):  # DO items count as passed once a later item is reached
        if st.seq not in at and not _nav(st):
            later = [at[x.seq] for x in steps[i + 1:] if x.seq in at]
            if later:
                at[st.seq] = min(later)
    return at, out


def _current(steps: list[Step], events: list[tuple[float, int]], t: np.ndarray, t0: float
             ) -> np.ndarray:
    """Per sample (times ``t`` from ``t0``), the index of the item being flown to
    (len(steps): the mission is over): the item after the last one reached by then, past the
    DO items."""
    n = len(steps)
    index = {st.seq: i for i, st in enumerate(steps)}
    ev = sorted(((et - t0, index[s] + 1) for et, s in events if s in index),
                key=lambda e: e[0])
    nxt = np.full(n + 1, n)
    for i in range(n - 1, -1, -1):
        nxt[i] = i if _nav(steps[i]) else nxt[i + 1]
    if not ev:
        return np.full(len(t), nxt[0])
    et = np.array([e[0] for e in ev])
    ec = np.array([e[1] for e in ev])
    k = np.searchsorted(et, t, side="right")  # an item reached at a fix counts at that fix
    return nxt[np.where(k > 0, ec[np.maximum(k - 1, 0)], 0)]


def _band(steps: list[Step], cur: np.ndarray, rows: np.ndarray, launch: tuple, kind: str
          ) -> np.ndarray:
    """Samples of the mission proper (:func:`sim.guidance.mission_proper`) given the step
    each heads for (``cur``)."""
    band = np.array(mission_proper(steps, kind))[cur]
    if kind == VehicleKind.MULTIROTOR:  # a return to launch descends once above home
        rtl = np.array([st.command == fm.NAV_RETURN_TO_LAUNCH for st in steps] + [False])[cur]
        home = np.hypot(rows[:, X] - launch[0], rows[:, Y] - launch[1]) <= \
            ACCEPT[VehicleKind.MULTIROTOR]
        edges = np.diff(np.concatenate([[0], rtl.astype(np.int8), [0]]))
        for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True):
            hit = np.flatnonzero(home[a:b])
            if len(hit):
                band[a + hit[0]:b] = False
    return band.astype(bool)


def continuous(world, rows: np.ndarray, leg: np.ndarray, d_min: float
               ) -> tuple[np.ndarray, np.ndarray]:
    """``rows`` with the closest point of every segment between fixes that comes closer to
    an occupied node than both its ends added as an interpolated sample (module docstring);
    ``leg`` (a per-row label) is carried along."""
    if len(rows) < 2:
        return rows, leg
    q = rows[:, X:X + world.ndim]
    c = world.clearance_at(q)
    if not np.isfinite(c).any():
        return rows, leg
    band = rows[:, BAND] > 0.5
    floor = float(c[band].min()) if band.any() else 0.0
    threshold = max(d_min, world.resolution, floor)
    L = np.linalg.norm(np.diff(q, axis=0), axis=1)
    bound = (c[:-1] + c[1:] - L) / 2.0  # clearance is 1-Lipschitz
    at, extra = [], []
    for i in np.flatnonzero((bound < threshold) & (L > 0)):
        a, b = q[i], q[i + 1]
        d, node = world.segment_clearance(a, b)
        if node is None or not d < min(c[i], c[i + 1]) - 1e-9:
            continue
        ab = b - a
        f = float(np.clip(np.dot(np.asarray(node) * world.resolution - a, ab) / np.dot(ab, ab),
                          0.0, 1.0))
        if 0.0 < f < 1.0:
            r = rows[i] + f * (rows[i + 1] - rows[i])
            r[ROLL:YAW + 1] = rows[i, ROLL:YAW + 1]  # angles: no wrap-around interpolation
            r[BAND] = float(band[i] and band[i + 1])
            at.append(i + 1)
            extra.append(r)
    if not extra:
        return rows, leg
    idx = np.array(at)
    return np.insert(rows, idx, np.array(extra), axis=0), np.insert(leg, idx, leg[idx - 1])


def leg_rows(world, steps: list[Step], samples: np.ndarray, leg: np.ndarray,
             planned: np.ndarray, launch: tuple, kind: str, ground,
             reached: dict[int, float], t_end: float) -> list[dict]:
    """One row per item the vehicle flies to: its planned leg (the part of the planned track
    the item adds) and how the samples flown towards it kept to it."""
    out = []
    sizes = [len(planned_track(steps[:k], launch, launch, kind, ground))
             for k in range(len(steps) + 1)]
    t_from = 0.0
    for i, st in enumerate(steps):
        a, b = sizes[i], sizes[i + 1]
        if b == a:
            continue
        poly = planned[max(a - 1, 0):b]
        s = samples[leg == i]
        t_at = reached.get(st.seq)
        row = {"item": st.seq, "command": _name(st),
               "target": [round(float(v), 3) for v in poly[-1]],
               "planned_m": round(float(np.linalg.norm(np.diff(poly, axis=0), axis=1).sum()), 3),
               "reached": t_at is not None,
               "t_reached": None if t_at is None else round(t_at, 3),
               "duration_s": round((t_at if t_at is not None else t_end) - t_from, 3),
               "samples": int(len(s)), "flown_m": 0.0, "track_rms_m": None,
               "track_max_m": None, "min_clearance_m": None, "max_ground_speed_mps": None}
        if len(s):
            p = s[:, X:Z + 1]
            err = track_errors(p, poly)[0]
            clear = float(world.clearance_at(p[:, :world.ndim]).min())
            row.update(flown_m=round(float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()), 3),
                       track_rms_m=round(float(np.sqrt(np.mean(err * err))), 3),
                       track_max_m=round(float(err.max()), 3),
                       min_clearance_m=round(clear, 3) if math.isfinite(clear) else None,
                       max_ground_speed_mps=round(float(np.hypot(s[:, VE], s[:, VN]).max()), 3))
        if t_at is not None:
            t_from = t_at
        out.append(row)
    return out


def _name(st: Step) -> str:
    return COMMAND_NAMES.get(st.command, f"command {st.command}")


def _ranges(seqs: list[int]) -> str:
    """[3, 4, 5, 9] -> '3-5, 9'."""
    out, start, prev = [], seqs[0], seqs[0]
    for s in seqs[1:] + [None]:
        if s is not None and s == prev + 1:
            prev = s
            continue
        out.append(f"{start}-{prev}" if prev > start else f"{start}")
        if s is not None:
            start = prev = s
    return ", ".join(out)
