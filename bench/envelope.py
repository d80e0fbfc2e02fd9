"""The tracking envelope of each simulated vehicle: how far it strays from its nominal flown
path, by speed, turn angle and steady wind, measured in JSBSim and kept as data for the
planner and the feasibility check (``planner/tracking.py`` reads the JSON this writes).

    python -m bench.envelope [--quick] [--out planner/tracking_envelope.json] [--jobs N]

Each configuration is a zig-zag mission in an empty world: NAV_TAKEOFF, DO_CHANGE_SPEED to
the speed (as ``flight.mission.from_plan`` writes it), waypoints with the default acceptance
radius (``flight.px4_params.acceptance_radius``) joined by legs whose heading changes by the
same angle at every corner, alternately right and left, then NAV_LAND (multirotor) or
nothing (fixed-wing: it loiters where the mission ends). The multirotor flies five 150 m legs
at 30 m; the fixed-wing three legs at 300 m, each long enough for the fillet at both ends
plus six turn radii of straight flight to settle, so every configuration of the grid flies,
after a straight lead-in that is not measured. Each is flown in steady wind (no turbulence:
every run repeats bit for bit) of each speed of the grid from ``DIRECTIONS`` directions
relative to the first leg (the first a headwind).

The error of a flight sample is its 3-D distance to the nominal path
(:func:`flight.flown.predict` of the same mission: through the waypoints for the multirotor,
on the fillet arcs for the fixed-wing), attributed to the predicted piece it is nearest to.
Only the mission proper counts: samples from when the takeoff item is reached to when the
last waypoint is, flown in the band, nearest a piece in the band (not the takeoff climb or
the landing). ``error_m[speed][turn][wind]`` is the largest such error over the pieces of
that speed and corner angle, over the legs and the wind directions. ``planner.tracking``
multiplies it by ``SAFETY_FACTOR``.
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import re
import sys
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flight import flown, px4_params
from flight import mission as fm
from flight.sequence import flight_order
from planner.scenario import Scenario, parse_scenario
from planner.shaping import turn_radius
from sim.fixed_wing import BANK_DEG
from sim.flight import Flight, Wind, start_pose, vehicle_limits
from sim.guidance import item_position
from sim.monitor import BAND, T, X, Z
from sim.multirotor import CG_ON_GROUND
from sim.vehicle import GeoFrame

SAFETY_FACTOR = 1.25
DIRECTIONS = 8  # wind directions per wind speed, evenly spaced from a headwind on leg 1
FIRST_HEADING = 90.0  # deg true: the first leg flies east
V_MAX = 100.0  # m/s: the scenarios' speed limit
DEFAULT_OUT = Path(__file__).resolve().parent.parent / "planner" / "tracking_envelope.json"


@dataclass(frozen=True)
class Grid:
    speeds: tuple[float, ...]
    turns: tuple[float, ...]
    winds: tuple[float, ...]


GRIDS = {
    "multirotor": Grid((2, 4, 6, 8, 10, 12), (0, 30, 60, 90, 120, 150, 180), (0, 3, 6, 10)),
    "fixed-wing": Grid((28, 34, 40, 48, 55), (0, 30, 60, 90, 120, 150), (0, 3, 6, 10)),
}
QUICK = {
    "multirotor": Grid((6,), (0, 90), (0, 6)),
    "fixed-wing": Grid((34,), (0, 90), (0,)),
}
QUICK_DIRECTIONS = 2


@dataclass(frozen=True)
class Layout:
    """A vehicle's zig-zag: legs, their altitude, the world's node spacing, and the lead-in."""

    legs: int  # of the zig-zag
    altitude: float
    resolution: float
    margin: float  # metres of empty world around the zig-zag
    ramp_s: float = 0.0  # seconds over which the wind builds up (0: there from the start)
    lead_in_s: float = 0.0  # seconds of straight flight (at airspeed + wind) before leg 1


# The fixed-wing starts in the air, trimmed in still air: the simulator sets the wind after
# the trim, so a tailwind at once takes the airspeed below the stall (28 m/s less 10 m/s).
# It flies a straight lead-in, not measured, while the wind builds up and its loops settle.
LAYOUTS = {"multirotor": Layout(5, 30.0, 10.0, 100.0),
           "fixed-wing": Layout(3, 300.0, 200.0, 3000.0, ramp_s=20.0, lead_in_s=50.0)}


@dataclass(frozen=True)
class Case:
    """One flight: a vehicle's zig-zag at one speed and corner angle, in one steady wind."""

    vehicle: str
    speed: float
    turn: float
    wind: float
    from_deg: float
    legs: int


def leg_length(vehicle: str, speed: float, turn: float) -> float:
    """Multirotor: 150 m. Fixed-wing: its fillet's tangent length R tan(turn / 2) at both ends
    plus six turn radii (at least 1.5 km) of straight flight to settle on the leg."""
    if vehicle == "multirotor":
        return 150.0
    r = turn_radius(speed, BANK_DEG)
    return 2.0 * r * math.tan(math.radians(min(turn, 179.0)) / 2.0) + max(1500.0, 6.0 * r)


def zigzag(legs: int, length: float, turn: float, z: float,
           heading: float = FIRST_HEADING) -> np.ndarray:
    """Waypoints (legs + 1, 3) of ``legs`` legs of ``length`` m at height ``z``, the heading
    changing by ``turn`` degrees at every corner, right then left (from (0, 0))."""
    pts = [np.array([0.0, 0.0, z])]
    hdg = heading
    for k in range(legs):
        if k:
            hdg += turn if k % 2 else -turn
        h = math.radians(hdg)
        pts.append(pts[-1] + length * np.array([math.sin(h), math.cos(h), 0.0]))
    return np.array(pts)


def build(case: Case) -> tuple[Scenario, fm.Mission]:
    """The empty world around the case's zig-zag and its mission."""
    lay = LAYOUTS[case.vehicle]
    wp = zigzag(case.legs, leg_length(case.vehicle, case.speed, case.turn), case.turn,
                lay.altitude)
    if lay.lead_in_s > 0:  # a straight leg in line with leg 1 ends where the zig-zag starts
        h = math.radians(FIRST_HEADING)
        back = lay.lead_in_s * (case.speed + case.wind) * np.array([math.sin(h), math.cos(h),
                                                                     0.0])
        wp = np.vstack([wp[0] - back, wp])
    wp[:, :2] += lay.margin - wp[:, :2].min(axis=0)
    res = lay.resolution
    nx, ny = (int(math.ceil((wp[:, i].max() + lay.margin) / res)) + 1 for i in (0, 1))
    nz = int(math.ceil(2.0 * lay.altitude / res)) + 1
    fw = case.vehicle == "fixed-wing"
    node = (np.rint(wp[[0, -1]] / res) * res).tolist()  # a scenario's ends are lattice nodes
    scn = parse_scenario({
        "world": {"size": [nx, ny, nz], "resolution": res},
        "mission": {"start": node[0], "goal": node[1], "h_min": 0.0,
                    # v_max far above any speed flown: the legs' speed is the DO_CHANGE_SPEED
                    # and the monitor's speed check stays out of the measurement
                    "h_max": 2.0 * lay.altitude, "v_max": V_MAX,
                    "d_min": 0.0, "vehicle": case.vehicle,
                    # the fixed-wing's guidance turns on the radius at the cruise speed
                    "cruise_speed": case.speed}},
        f"<envelope {case.vehicle}>")
    geo = GeoFrame(scn.world.origin)
    rel = fm.FRAME_GLOBAL_RELATIVE_ALT_INT

    def at(cmd: int, p: np.ndarray, **kw: float) -> fm.MissionItem:
        lat, lon, _ = geo.geodetic(float(p[0]), float(p[1]), 0.0)
        return fm.MissionItem(0, rel, cmd, x=round(lat * 1e7), y=round(lon * 1e7),
                              z=float(p[2]), **kw)

    items = [at(fm.NAV_TAKEOFF, wp[0], param1=fm.TAKEOFF_PITCH_DEG[case.vehicle]),
             fm.MissionItem(0, fm.FRAME_MISSION, fm.DO_CHANGE_SPEED,
                            param1=float(fm.SPEED_TYPE_GROUND), param2=float(case.speed),
                            param3=-1.0)]
    acc = px4_params.acceptance_radius(case.vehicle)
    items += [at(fm.NAV_WAYPOINT, p, param2=acc) for p in wp[1:]]
    if not fw:
        items.append(at(fm.NAV_LAND, np.array([wp[-1, 0], wp[-1, 1], 0.0])))
    o = scn.world.origin
    return scn, fm.Mission(home=(o.lat, o.lon, o.alt), items=fm.resequence(items, fm.MISSION),
                           vehicle=case.vehicle)


def nominal(mission: fm.Mission, scn: Scenario, vehicle: str) -> flown.Prediction:
    """The predicted flight of ``mission`` from where the simulator starts it."""
    geo = GeoFrame(scn.world.origin)
    params = px4_params.defaults(vehicle)
    ms = [flown.manoeuvre(it, lambda i: item_position(i, geo, mission.home[2]), vehicle, params)
          for it in flight_order(mission.items)]
    lim = vehicle_limits(vehicle, scn)
    af = flown.Airframe(vehicle, lim.cruise, lim.v_max, lim.climb, lim.sink,
                        (lambda v: turn_radius(v, BANK_DEG)) if vehicle == "fixed-wing"
                        else (lambda v: 0.0), px4_params.altitude_acceptance(vehicle))
    start, _ = start_pose(mission, geo, vehicle)
    cg = CG_ON_GROUND if vehicle == "multirotor" else 0.0  # the simulator's standing height
    start = (start[0], start[1], start[2] + cg)
    return flown.predict(ms, af, params, start, start, lambda x, y: cg)


def segments(pieces: list[flown.Piece]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every segment of the pieces that have length: start points (S, 3), end points, and
    the index of the piece each belongs to."""
    a, b, owner = [], [], []
    for k, p in enumerate(pieces):
        pts = p.points
        if len(pts) < 2 or not np.any(np.abs(np.diff(pts, axis=0)) > 1e-9):
            continue  # a point or a zero-length leg adds no path
        a.append(pts[:-1])
        b.append(pts[1:])
        owner.append(np.full(len(pts) - 1, k))
    return np.concatenate(a), np.concatenate(b), np.concatenate(owner)


def nearest(points: np.ndarray, a: np.ndarray, b: np.ndarray,
            chunk: int = 2048) -> tuple[np.ndarray, np.ndarray]:
    """Distance from each point (N, 3) to the nearest of the segments a-b (S, 3), and that
    segment's index."""
    ab = b - a
    ll = np.einsum("ij,ij->i", ab, ab)
    ll = np.where(ll > 0, ll, 1.0)
    dist = np.empty(len(points))
    idx = np.empty(len(points), dtype=int)
    for s in range(0, len(points), chunk):
        q = points[s:s + chunk, None, :] - a[None]  # (n, S, 3)
        t = np.clip(np.einsum("nij,ij->ni", q, ab) / ll, 0.0, 1.0)
        d = np.linalg.norm(q - t[..., None] * ab[None], axis=2)
        k = np.argmin(d, axis=1)
        dist[s:s + chunk], idx[s:s + chunk] = d[np.arange(len(k)), k], k
    return dist, idx


def piece_errors(samples: np.ndarray, pred: flown.Prediction, t0: float,
                 t1: float) -> dict[int, float]:
    """The largest error of the mission-proper samples (t0 <= T <= t1, in the band) per
    index of the piece they are nearest to (pieces in the band only)."""
    s = samples[(samples[:, T] >= t0) & (samples[:, T] <= t1) & (samples[:, BAND] > 0.5)]
    a, b, owner = segments(pred.pieces)
    d, seg = nearest(s[:, X:Z + 1], a, b)
    piece = owner[seg]
    band = np.array([p.band for p in pred.pieces])
    keep = band[piece]
    d, piece = d[keep], piece[keep]
    out = np.full(len(pred.pieces), -np.inf)
    np.maximum.at(out, piece, d)
    return {int(k): float(out[k]) for k in np.flatnonzero(np.isfinite(out))}


def round_up(values: tuple[float, ...], x: float, tol: float) -> int | None:
    """Index of the first grid value at or above ``x`` (within ``tol``), None past the end."""
    i = int(np.searchsorted(np.asarray(values, dtype=float), x - tol, side="left"))
    return i if i < len(values) else None


@dataclass(frozen=True)
class Outcome:
    case: Case
    cells: tuple[tuple[int, int, float], ...]  # (speed index, turn index, error m)
    failure: str = ""  # why the flight did not count ("" when it did)
    sim_s: float = 0.0


def fly_case(case: Case, grid: Grid) -> Outcome:
    """Fly one case and attribute its errors to the grid cells of its pieces."""
    scn, m = build(case)
    lay = LAYOUTS[case.vehicle]
    wind = Wind(case.wind, case.from_deg % 360.0) if case.wind > 0 else None
    ramp = lay.ramp_s if wind is not None else 0.0
    f = Flight(m, scn, case.vehicle, None if ramp else wind)
    t_max = f.estimate_duration()
    while not f.done and f.state.t < t_max:
        if ramp and f.state.t <= ramp + 1.0:
            k = min(1.0, f.state.t / ramp)
            f.vehicle.set_wind(k * wind.east, k * wind.north, "none", wind.seed)
        f.tick()
    r = f.report(timed_out=not f.done)
    if not r.completed or r.crashed:
        why = r.crash_reason or "; ".join(v["detail"] for v in r.violations
                                          if v["kind"] == "timeout") or "not completed"
        return Outcome(case, (), why, r.sim_time_s)
    reached = dict(r.reached)
    seqs = sorted(it.seq for it in m.items if it.command == fm.NAV_WAYPOINT)
    # from the takeoff (or the end of the lead-in) to the last waypoint
    t0, t1 = reached[seqs[0] if lay.lead_in_s > 0 else 0], reached[seqs[-1]]
    pred = nominal(m, scn, case.vehicle)
    cells = []
    for k, err in piece_errors(r.samples, pred, t0, t1).items():
        p = pred.pieces[k]
        if math.isnan(p.turn_deg):  # out of or into a stop: budgeted at the worst turn
            continue
        i = round_up(grid.speeds, p.speed, 1e-6)
        j = round_up(grid.turns, p.turn_deg, 0.5)  # coordinates rounded to 1e-7 deg
        if i is None or j is None:
            return Outcome(case, (), f"piece {k} (speed {p.speed:g}, turn {p.turn_deg:.2f}) "
                           "is outside the grid", r.sim_time_s)
        cells.append((i, j, err))
    return Outcome(case, tuple(cells), "", r.sim_time_s)


def cases(vehicle: str, grid: Grid, directions: int, legs: int | None = None) -> list[Case]:
    n = legs or LAYOUTS[vehicle].legs
    out = []
    for v in grid.speeds:
        for th in grid.turns:
            for w in grid.winds:
                dirs = 1 if w == 0 else directions
                out += [Case(vehicle, float(v), float(th), float(w),
                             FIRST_HEADING + 360.0 * k / dirs, n) for k in range(dirs)]
    return out


def _run(args: tuple[Case, Grid]) -> Outcome:
    try:
        return fly_case(*args)
    except Exception as e:  # the sweep reports a simulator error as that case's failure
        return Outcome(args[0], (), f"{type(e).__name__}: {e}")


def measure(grids: dict[str, Grid], directions: int, jobs: int,
            legs: int | None = None, log: Callable[..., None] = print
            ) -> tuple[dict[str, list], list[Outcome]]:
    """Fly every case of every vehicle's grid (``jobs`` processes); per vehicle
    ``error_m[speed][turn][wind]``, None where a flight of that cell failed or none was
    attributed to it."""
    work = [(c, grids[v]) for v in grids for c in cases(v, grids[v], directions, legs)]
    outcomes: list[Outcome] = []
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        for o in pool.map(_run, work, chunksize=1):
            outcomes.append(o)
            if len(outcomes) % 50 == 0:
                log(f"{len(outcomes)}/{len(work)} flights, {time.perf_counter() - t0:.0f} s",
                    file=sys.stderr)
    tables: dict[str, list] = {}
    for v, g in grids.items():
        err = np.full((len(g.speeds), len(g.turns), len(g.winds)), -np.inf)
        bad = np.zeros(err.shape, dtype=bool)
        for o in (o for o in outcomes if o.case.vehicle == v):
            k = g.winds.index(o.case.wind)
            if o.failure:
                i, j = g.speeds.index(o.case.speed), g.turns.index(o.case.turn)
                bad[i, j, k] = True
                log(f"{v} {o.case.speed:g} m/s, {o.case.turn:g} deg, wind {o.case.wind:g} "
                    f"from {o.case.from_deg % 360:g} deg: {o.failure}", file=sys.stderr)
            for i, j, e in o.cells:
                err[i, j, k] = max(err[i, j, k], e)
        tables[v] = [[[None if bad[i, j, k] or not np.isfinite(err[i, j, k])
                       else round(float(err[i, j, k]), 3) for k in range(len(g.winds))]
                      for j in range(len(g.turns))] for i in range(len(g.speeds))]
    return tables, outcomes


def document(grids: dict[str, Grid], tables: dict[str, list], command: str) -> dict:
    return {"command": command, "date": datetime.date.today().isoformat(),
            "safety_factor": SAFETY_FACTOR,
            "vehicles": {v: {"speeds": list(g.speeds), "turns": list(g.turns),
                             "winds": list(g.winds), "error_m": tables[v],
                             "floor_m": px4_params.altitude_acceptance(v)}
                         for v, g in grids.items()}}


def dumps(doc: dict) -> str:
    """The JSON, one line per innermost list (a table a reader can scan)."""
    text = json.dumps(doc, indent=1)
    return re.sub(r"\[[^\[\]{}]*\]", lambda m: json.dumps(json.loads(m.group(0))),
                  text) + "\n"


def markdown(doc: dict) -> str:
    """Per vehicle and wind speed, a table of the measured error (m) by speed and turn."""
    lines = []
    for v, t in doc["vehicles"].items():
        for k, w in enumerate(t["winds"]):
            lines += ["", f"**{v}, wind {w:g} m/s** (max 3-D error, m, before the safety "
                      f"factor {doc['safety_factor']:g})", "",
                      "| speed m/s | " + " | ".join(f"{th:g} deg" for th in t["turns"]) + " |",
                      "|---:|" + "---:|" * len(t["turns"])]
            for i, s in enumerate(t["speeds"]):
                cells = ("n/a" if row[k] is None else f"{row[k]:.2f}"
                         for row in t["error_m"][i])
                lines.append(f"| {s:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines).lstrip("\n")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.envelope", description=__doc__.split(
        "\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="a tiny grid (for the test suite)")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT, help="the JSON to write")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                    help="processes flying in parallel (default: one per CPU)")
    ap.add_argument("--vehicle", choices=sorted(GRIDS), help="measure one vehicle only")
    a = ap.parse_args(argv)
    grids = QUICK if a.quick else GRIDS
    if a.vehicle:
        grids = {a.vehicle: grids[a.vehicle]}
    directions = QUICK_DIRECTIONS if a.quick else DIRECTIONS
    legs = 3 if a.quick else None
    wall = time.perf_counter()
    tables, outcomes = measure(grids, directions, max(1, a.jobs), legs)
    wall = time.perf_counter() - wall
    argv_text = " ".join(sys.argv[1:] if argv is None else argv)
    doc = document(grids, tables, f"python -m bench.envelope {argv_text}".strip())
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(dumps(doc))
    print(markdown(doc))
    sim = sum(o.sim_s for o in outcomes)
    print(f"\n{len(outcomes)} flights, {sim:.0f} s simulated in {wall:.0f} s wall "
          f"({a.jobs} jobs); wrote {a.out}")
    failed = [o for o in outcomes if o.failure]
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
