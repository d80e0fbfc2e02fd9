"""PX4's mission rules, item by item: what its mission parser and FeasibilityChecker refuse,
and what the simulated vehicle cannot fly, before any geometry is looked at.

Each rule appends :class:`Finding` rows through the ``out`` callback; :func:`item_rules`
returns the items that are fit to be flown in order (or None when an error makes the
mission's flight undefined).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from flight import flown
from flight.mission import (
    FRAME_GLOBAL,
    FRAME_GLOBAL_INT,
    FRAME_GLOBAL_RELATIVE_ALT,
    FRAME_GLOBAL_RELATIVE_ALT_INT,
    MISSION,
    NAV_LAND,
    NAV_RETURN_TO_LAUNCH,
    NAV_TAKEOFF,
    NAV_WAYPOINT,
    TERRAIN_FRAMES,
    MissionItem,
    wire_problem,
)
from flight.sequence import DO_JUMP, jump_problem
from planner.scenario import VehicleKind

# no aircraft flies beyond the Karman line: an altitude past it is a broken file, and
# predicting a flight there (legs of 10^9 m, sampled by the metre) would never end
MAX_ALTITUDE_M = 100_000.0
PX4_FRAMES = {FRAME_GLOBAL, FRAME_GLOBAL_RELATIVE_ALT, FRAME_GLOBAL_INT,
              FRAME_GLOBAL_RELATIVE_ALT_INT}


@dataclass(frozen=True)
class Finding:
    """One result of the check: the item (``seq``; -1 the mission as a whole), how bad,
    which constraint (the names the flight monitor uses too), a code, the message, and by how
    much it is broken (metres, m/s, degrees or seconds; None when it is not a quantity)."""

    item: int
    severity: str  # "error" | "warning"
    code: str
    message: str
    constraint: str = "mission"
    by: float | None = None

    def to_json(self) -> dict:
        out = {"item": self.item, "severity": self.severity, "code": self.code,
               "constraint": self.constraint, "message": self.message}
        if self.by is not None:
            out["by"] = round(float(self.by), 3)
        return out


Emit = Callable[[Finding], None]


@dataclass
class Resolved:
    """A position item that passed the item rules: its ENU position (z above the origin)."""

    item: MissionItem
    p: np.ndarray


def item_rules(items: tuple[MissionItem, ...], vehicle: str, params: Mapping[str, float],
               position: Callable[[MissionItem], np.ndarray], v_max: float, emit: Emit,
               home_enu: np.ndarray, airspeed: tuple[float, float]
               ) -> dict[int, flown.Manoeuvre] | None:
    """Apply the per-item rules; the manoeuvre of every item (by seq), or None when some item
    cannot be turned into one (the flight is then undefined and not predicted; errors such as
    a speed above v_max still let it be). ``airspeed`` is the fixed-wing's (FW_AIRSPD_MIN,
    FW_AIRSPD_MAX)."""
    if not items:
        emit(Finding(-1, "error", "empty", "the mission has no items"))
        return None
    errors_before = _Counter(emit)
    out: dict[int, flown.Manoeuvre] = {}
    resolved: list[Resolved] = []
    count = len(items)
    for it in items:
        m = _one_item(it, vehicle, params, position, v_max, errors_before, count, airspeed)
        if m is None:
            continue
        out[it.seq] = m
        if m.positional:
            resolved.append(Resolved(it, np.asarray(m.target, dtype=float)))
    if not resolved and not errors_before.errors:
        errors_before(Finding(-1, "error", "no-waypoints",
                              "the mission has no position items to fly"))
    if resolved:
        _takeoff_and_landing(items, resolved, params, home_enu, errors_before)
        _spacing(resolved, params, home_enu, errors_before)
    return None if errors_before.blocking or not resolved else out


class _Counter:
    """Passes findings on and counts the errors, and those that leave the flight undefined
    (a PX4 rule or an item the vehicle cannot fly, as against a speed or an altitude out of
    bounds, which the flight can still be predicted with)."""

    def __init__(self, emit: Emit) -> None:
        self.emit, self.errors, self.blocking = emit, 0, 0

    def __call__(self, f: Finding) -> None:
        self.errors += f.severity == "error"
        self.blocking += f.severity == "error" and f.constraint in ("mission", "world") \
            or f.code == "altitude-unknown"
        self.emit(f)


def _err(n: int, code: str, msg: str, constraint: str = "mission",
         by: float | None = None) -> Finding:
    return Finding(n, "error", code, msg, constraint, by)


def _one_item(it: MissionItem, vehicle: str, params: Mapping[str, float], position, v_max,
              emit: _Counter, count: int, airspeed: tuple[float, float]
              ) -> flown.Manoeuvre | None:
    n = it.seq
    why = wire_problem(it)
    if why:  # e.g. an infinite parameter, or current = 24, straight off the wire
        emit(_err(n, "invalid-value", f"item {n}: {why}"))
        return None
    if it.mission_type != MISSION:
        emit(_err(n, "mission-type", f"item {n}: mission_type {it.mission_type} in the mission "
                  "list (fence and rally items belong in their own lists)"))
        return None
    if it.command == DO_JUMP:
        why = jump_problem(it, count)
        if why:
            emit(_err(n, "do-jump", f"item {n}: {why}"))
        return None
    if it.is_position and it.command != NAV_RETURN_TO_LAUNCH:
        if not _position_ok(it, emit):
            return None
    try:
        m = flown.manoeuvre(it, lambda i: tuple(float(c) for c in position(i)), vehicle,
                            params)
    except flown.Unflyable as e:
        emit(_err(n, e.code, str(e)))
        return None
    if m.positional and not math.isfinite(m.target[2]):
        emit(_err(n, "altitude-unknown", f"item {n}: no altitude (NaN in frame {it.frame})",
                  "altitude"))
        return None
    if m.kind == "speed":
        _speed_rule(n, m.speed, vehicle, v_max, airspeed, emit)
    return m


def _position_ok(it: MissionItem, emit: _Counter) -> bool:
    n = it.seq
    if it.frame not in PX4_FRAMES:
        why = ("terrain-relative altitudes need terrain data PX4 does not use in missions"
               if it.frame in TERRAIN_FRAMES else "not a global frame")
        emit(_err(n, "unsupported-frame", f"item {n}: frame {it.frame} is not supported for "
                  f"command {it.command} ({why})"))
        return False
    if not (-90e7 <= it.x <= 90e7 and -180e7 <= it.y <= 180e7):
        emit(_err(n, "bad-position", f"item {n}: latitude {it.lat:g} / longitude {it.lon:g} "
                  "is not a position on Earth", "world"))
        return False
    if math.isfinite(it.z) and abs(it.z) > MAX_ALTITUDE_M:  # NaN: altitude-unknown, later
        emit(_err(n, "bad-position", f"item {n}: altitude {it.z:g} m is not an altitude "
                  f"anything flies at (beyond {MAX_ALTITUDE_M / 1000:g} km)", "world"))
        return False
    return True


def _speed_rule(n: int, v: float, vehicle: str, v_max: float, airspeed: tuple[float, float],
                emit: _Counter) -> None:
    if not v > 0:
        return  # -1 / 0 / NaN: no change
    if v > v_max + 1e-9:
        emit(_err(n, "speed", f"item {n}: speed {v:g} m/s exceeds v_max {v_max:g} m/s",
                  "speed", v - v_max))
    if vehicle == VehicleKind.FIXED_WING:
        lo, hi = airspeed
        if v < lo - 1e-9:
            emit(_err(n, "speed-stall", f"item {n}: {v:g} m/s is below the aircraft's "
                      f"minimum airspeed {lo:g} m/s (FW_AIRSPD_MIN)", "speed", lo - v))
        elif v > hi + 1e-9:
            emit(_err(n, "speed", f"item {n}: {v:g} m/s is above the aircraft's maximum "
                      f"airspeed {hi:g} m/s (FW_AIRSPD_MAX)", "speed", v - hi))


def _takeoff_and_landing(items: tuple[MissionItem, ...], pts: list[Resolved],
                         params: Mapping[str, float], home: np.ndarray, emit: _Counter) -> None:
    first = pts[0].item
    if items[0].command == NAV_LAND:
        emit(_err(items[0].seq, "starts-with-landing", f"item {items[0].seq}: the mission "
                  "starts with a landing (PX4 refuses it on the ground)"))
    if first.command == NAV_TAKEOFF:  # PX4: the takeoff must clear its acceptance radius by 1 m
        z_rel = float(pts[0].p[2] - home[2])
        need = params["NAV_ACC_RAD"] + 1.0
        if z_rel < need - 1e-9:
            emit(_err(first.seq, "takeoff-altitude", f"item {first.seq}: takeoff altitude "
                      f"{z_rel:g} m above home is below PX4's minimum {need:g} m "
                      "(NAV_ACC_RAD + 1 m)", "altitude", need - z_rel))
    _takeoff_land_required(first.command == NAV_TAKEOFF,
                           any(q.item.command == NAV_LAND for q in pts),
                           int(params["MIS_TKO_LAND_REQ"]), first.seq, emit)
    for q in pts[1:]:
        if q.item.command == NAV_TAKEOFF:
            emit(_err(q.item.seq, "takeoff-first",
                      f"item {q.item.seq}: a takeoff after the mission has started"))
    for k, q in enumerate(pts[:-1]):
        if q.item.command == NAV_LAND:
            emit(_err(q.item.seq, "land-not-last", f"item {q.item.seq}: landing is not the "
                      f"last position item (item {pts[k + 1].item.seq} follows it)"))
    last = pts[-1].item
    rtl_after = any(it.command == NAV_RETURN_TO_LAUNCH and it.seq > last.seq for it in items)
    if last.command != NAV_LAND and not rtl_after:
        emit(Finding(last.seq, "warning", "no-landing", f"item {last.seq}: the mission ends "
                     "without a landing or return to launch; PX4 then holds position there"))


# MIS_TKO_LAND_REQ (PX4's FeasibilityChecker::checkTakeoffLandAvailable): what a mission must
# have; 5 is "a landing in the air, else both or neither", checked here as from the ground
_TKO_LAND = {1: ("takeoff",), 2: ("landing",), 3: ("takeoff", "landing"), 4: "both or neither",
             5: "both or neither"}


def _takeoff_land_required(takeoff: bool, landing: bool, req: int, seq: int,
                           emit: _Counter) -> None:
    need = _TKO_LAND.get(req)
    if need is None:
        return
    if need == "both or neither":
        if takeoff != landing:
            what = "a landing item or no takeoff" if takeoff else "a takeoff item or no landing"
            emit(_err(seq, "takeoff-landing-required", f"the mission needs {what} "
                      f"(MIS_TKO_LAND_REQ {req}: both or neither)"))
        return
    missing = [w for w in need if not {"takeoff": takeoff, "landing": landing}[w]]
    if missing:
        emit(_err(seq, "takeoff-landing-required", f"the mission has no "
                  f"{' and no '.join(missing)} item; MIS_TKO_LAND_REQ {req} requires "
                  f"{' and '.join('a ' + w for w in need)}"))


def _spacing(pts: list[Resolved], params: Mapping[str, float], home: np.ndarray,
             emit: _Counter) -> None:
    limit1 = params["MIS_DIST_1WP"]
    if pts:  # PX4 measures to the first item with a position, a takeoff too, and refuses
        d = float(np.linalg.norm(pts[0].p[:2] - home[:2]))
        if limit1 > 0 and d > limit1:
            emit(Finding(pts[0].item.seq, "error", "first-waypoint-distance",
                         f"item {pts[0].item.seq}: first waypoint is {d:.0f} m from home; PX4 "
                         f"refuses a mission whose first waypoint is farther than {limit1:g} m "
                         "(MIS_DIST_1WP)", "mission", d - limit1))
    limit = params["MIS_DIST_WPS"]
    for a, b in zip(pts, pts[1:], strict=False):
        d = float(np.linalg.norm(b.p[:2] - a.p[:2]))
        n = b.item.seq
        if limit > 0 and d > limit:
            emit(Finding(n, "warning", "waypoint-spacing", f"item {n}: {d:.0f} m from item "
                         f"{a.item.seq}; PX4's default limit is {limit:g} m (MIS_DIST_WPS)"))
        if b.item.command == NAV_WAYPOINT and a.item.command == NAV_WAYPOINT:
            acc = b.item.param2 if b.item.param2 > 0 else params["NAV_ACC_RAD"]
            d3 = float(np.linalg.norm(b.p - a.p))
            if d3 < acc:
                emit(Finding(n, "warning", "waypoint-spacing",
                             f"item {n}: only {d3:.1f} m from item {a.item.seq}, inside its "
                             f"{acc:g} m acceptance radius: both count as reached at once"))

