"""A recorded flight (``.tlog``) checked again, offline, against a scenario (``uavtp replay``).

:func:`replay` takes what :func:`sim.tlog_reader.read_tlog` found in the log (ours or any
PX4 / ArduPilot tlog with GLOBAL_POSITION_INT), rebuilds the flight from the first arming to
the next disarm in the scenario's ENU frame and runs :class:`sim.monitor.Monitor`'s checks
again (clearance, altitude band, ground speed, geofence, collision, world bounds, and the
track against the nominal path the feasibility check tests, :mod:`sim.nominal`), checks that
the items were reached in the order PX4 flies them (a DO_JUMP loop's items once per pass,
:mod:`sim.replay_items`), and adds a row per leg. The result is the ``uavtp fly --json``
report (docs/formats.md §3, ``link`` = ``"replay"``) plus ``legs``.

Clearance between fixes: the vehicle is taken to fly straight from one fix to the next.
Clearance is 1-Lipschitz, so a segment of length L whose ends have clearances c_a and c_b
comes no closer than (c_a + c_b - L) / 2 to an occupied node. Every segment for which that
bound is below d_min, the node spacing or the smallest clearance sampled gets the exact search
(``World.segment_clearance``), and where the segment comes closer than both its ends, its
closest point becomes an extra (interpolated) sample. The monitor therefore sees the exact
minimum of the piecewise-linear path: a breach between two fixes cannot be missed, whatever
their spacing (exact, unlike sampling at a finer spacing, which only bounds the miss).

Band (where clearance and altitude limits apply) and track: as in the flight, from the visit
being flown, which the reached items give (:func:`sim.replay_items.band_and_track`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from flight import mission as fm
from flight.home import vehicle_home
from planner.errors import UserError
from planner.scenario import Scenario, VehicleKind
from sim import replay_items as ri
from sim import replay_moving as rm
from sim.flight import FlightReport
from sim.guidance import ALT_ACCEPT
from sim.monitor import (
    BAND,
    NCOL,
    PITCH,
    ROLL,
    TRACK,
    VE,
    VN,
    VU,
    YAW,
    Monitor,
    T,
    X,
    Z,
    fences_from_items,
)
from sim.nominal import Nominal, flown_part, nominal
from sim.tlog_reader import Tlog, read_tlog
from sim.vehicle import GeoFrame

# the simulator's own words for a crash in its STATUSTEXTs (sim.telemetry, sim.px4.autopilot)
CRASH_TEXTS = ("crash", "collision", "world:")
HEARTBEAT_PERIOD_S = 1.0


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
    mission, offset = _flown_items(log, mission, notes)
    # the vehicle's home: the one it reported, else where it armed for this mission
    home = log.home if log.home is not None else vehicle_home(mission.items, scenario)
    mission, _ = fm.at_vehicle_home(mission, home)
    nom = nominal(mission, scenario, kind, by_visit=True)
    visits = flown_part(nom.plan)
    items = {it.seq: it for it in mission.items}

    t_arm, t_stop = _window(log, notes)
    if kind == VehicleKind.FIXED_WING:  # it starts in the air when the mission does
        t_arm = _mission_active(log, t_arm, t_stop)
    # the armed HEARTBEAT comes at 1 Hz: an item reached as the vehicle armed (a fixed-wing
    # starting in the air at its first item) may be logged up to a period before it
    events = [(max(t - t_arm, 0.0), s - offset)
              for t, s in _events(log, t_arm - HEARTBEAT_PERIOD_S, t_stop, notes)]
    replans = rm.replans_of(log)
    t_replan = rm.first_replan(replans)
    if replans:  # items and track: the uploaded mission's, up to the first replan
        notes.append(f"re-planned in flight {len(replans)} time(s) from t = {t_replan:.1f} s: "
                     "items and track checked against the uploaded mission up to then")
        events = [e for e in events if e[0] < t_replan]
    rows, t_crash, why = _flight(log, scenario, t_arm, t_stop)
    at, seq_violations = ri.match(visits, items, events)
    cur = ri.flown_for(visits, at, rows[:, T])
    rows[:, BAND], rows[:, TRACK] = ri.band_and_track(visits, cur, rows, nom.home, kind)
    n = len(visits)
    rows, leg = continuous(world, rows, np.where(cur < n, cur, -1), scenario.constraints.d_min)
    rm.after_replan(rows, log, t_arm, replans)

    pieces = [replace(p, seq=visits[p.seq].seq if p.seq < n else nom.seqs[p.seq])
              for p in nom.prediction.pieces]
    mon = Monitor(world, scenario.constraints, nom.polyline,
                  fences_from_items(mission.fence, GeoFrame(o)), alt_tol=ALT_ACCEPT[kind],
                  pieces=pieces, vehicle=kind, wind=scenario.mission.wind.speed)
    mon.extend(rows)
    mon.flush()
    watch = rm.watch_rows(scenario, rows)
    if watch is not None and watch.crash is not None and mon.crash is None:
        mon.crash_now(watch.crash[0], watch.crash[1], "collision")
    if mon.crash is None and t_crash is not None:
        mon.crash_now(t_crash, why, _crash_kind(why))
    report, at, t_end = _report(mon, kind, visits, at, seq_violations, nom, offset, wall0)
    if watch is not None:
        report.violations = sorted(report.violations + [
            v for v in watch.violations if mon.crash is None or v["t"] <= mon.crash[0]],
            key=lambda v: v["t"])
        report.min_moving_clearance_m = watch.min_clearance_m
        if report.crash_reason and "moving obstacle" in report.crash_reason:
            report.min_moving_clearance_m = 0.0
    report.replans = replans
    if replans:
        reached, count = rm.reached_by_mission(log, t_arm, t_stop, replans)
        report.reached = [(s + offset, round(t, 6)) for s, t in reached]
        report.items_reached = count
        report.completed = not report.crashed and rm.completed_in_log(log, t_arm, t_stop)
        report.items_total = count if report.completed else max(count, report.items_total)
    table = ri.legs(world, nom, items, report.samples, leg[:len(report.samples)], at, t_end)
    for row in table:
        row["item"] += offset
    return Replay(report, table, notes, source)


def _flown_items(log: Tlog, mission: fm.Mission, notes: list[str]) -> tuple[fm.Mission, int]:
    """The mission's items to fly, numbered from 0, and what to add to get the log's seqs
    (ArduPilot's item 0 is home: never flown, never reported reached)."""
    items = tuple(sorted(mission.items, key=lambda i: i.seq))
    if log.autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA and items and items[0].seq == 0:
        notes.append("ArduPilot: mission item 0 is home, not an item to fly")
        return replace(mission, items=fm.resequence(items[1:], fm.MISSION)), 1
    return mission, 0


def _report(mon: Monitor, kind: str, visits: list, at: dict[int, float],
            seq_violations: list[dict], nom: Nominal, offset: int, wall0: float
            ) -> tuple[FlightReport, dict[int, float], float]:
    """The flight report of the monitored samples, the visits reached (none after a crash)
    and when the flight ended."""
    summ = mon.summary()
    samples = mon.samples.copy()
    crashed = mon.crash is not None
    if crashed:  # nothing after the impact counts
        t_end = float(mon.crash[0])
        at = {k: t for k, t in at.items() if t <= t_end + 1e-9}
        seq_violations = [v for v in seq_violations if v["t"] <= t_end + 1e-6]
    else:  # the last fix, or the last item reached (a landing) when that came later
        t_end = max([float(samples[-1, T]), *at.values()])
    violations = sorted(mon.violations + seq_violations, key=lambda v: v["t"])
    wall = time.perf_counter() - wall0
    reached = sorted(((visits[k].seq + offset, round(t, 6)) for k, t in at.items()),
                     key=lambda r: r[1])
    total = len({v.seq for v in visits})
    report = FlightReport(
        vehicle=kind, link="replay",
        completed=bool(visits) and len(at) == len(visits) and not crashed,
        crashed=crashed, items_reached=len({s for s, _ in reached}), items_total=total,
        sim_time_s=round(t_end, 6), wall_time_s=round(wall, 6),
        speedup=round(t_end / wall, 3) if wall > 0 else 0.0, violations=violations,
        crash_reason=mon.crash[1] if crashed else None, reached=reached,
        samples=samples, planned=nom.polyline,
        final=tuple(float(v) for v in samples[-1, X:Z + 1]), **summ)
    return report, at, t_end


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


def _mission_active(log: Tlog, t0: float, t1: float) -> float:
    """When the mission became active (MISSION_CURRENT mission_state ACTIVE) in [t0, t1];
    ``t0`` when the log does not say."""
    for t, _, state in log.current:
        if t0 <= t <= t1 and state == mavlink.MISSION_STATE_ACTIVE:
            return float(t)
    return t0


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


def _crash_kind(reason: str) -> str:
    """The violation kind of a crash the vehicle reported, from the simulator's words."""
    low = reason.lower()
    if low.startswith(("collision", "collided")):
        return "collision"
    if low.startswith(("world", "left the world")):
        return "world"
    return "crash"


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


def _events(log: Tlog, t0: float, t1: float, notes: list[str]) -> list[tuple[float, int]]:
    """(t, seq) of the items reached: MISSION_ITEM_REACHED, or when the log has none, the
    changes of MISSION_CURRENT (the item left counts reached, with the items skipped on the
    way forward; a jump back, DO_JUMP, reaches only the one left; mission_state COMPLETE
    reaches the last)."""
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
        elif s < prev:
            ev.append((t, prev))
        prev = s
        if state == mavlink.MISSION_STATE_COMPLETE and not done:
            ev.append((t, s))
            done = True
    return ev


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
