"""A replayed flight's items: which visit of the flight order each reported item was, which
visit each fix was flown for, where the mission proper is flown, and the table of legs.

The flight order is the mission's items as PX4 flies them (:mod:`flight.sequence`: DO_JUMP
loops unrolled), cut after the item that ends the mission (:func:`sim.nominal.flown_part`);
:func:`match` walks it with the items the vehicle reported reached, so that an item in a loop
is reached once per pass, in order. Speed and marker items (DO_*) are passed, not flown to:
a later item reached passes them too.
"""

from __future__ import annotations

import math

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from flight import flown
from flight import mission as fm
from planner.scenario import VehicleKind
from sim.guidance import ACCEPT
from sim.monitor import VE, VN, X, Y, Z
from sim.nominal import Nominal
from sim.track import track_errors

PASSED = ("speed", "marker")  # manoeuvres the vehicle passes, not flies to
COMMAND_NAMES = {fm.NAV_TAKEOFF: "takeoff", fm.NAV_WAYPOINT: "waypoint",
                 fm.NAV_LOITER_UNLIM: "loiter", fm.NAV_LOITER_TIME: "loiter-time",
                 fm.NAV_LOITER_TO_ALT: "loiter-to-alt", fm.NAV_LAND: "land",
                 fm.NAV_RETURN_TO_LAUNCH: "rtl", fm.DO_CHANGE_SPEED: "change-speed",
                 mavlink.MAV_CMD_NAV_DELAY: "delay"}


def name(item: fm.MissionItem) -> str:
    return COMMAND_NAMES.get(item.command, f"command {item.command}")


def match(visits: list[flown.Manoeuvre], items: dict[int, fm.MissionItem],
          events: list[tuple[float, int]]) -> tuple[dict[int, float], list[dict]]:
    """When each visit was reached ({visit index: t}) from the reported (t, seq) events, and
    the ``sequence`` violations: an item reached while an earlier visit the vehicle had to fly
    to was not, an item reached out of the flight order, or one the mission lacks."""
    at: dict[int, float] = {}
    out: list[dict] = []
    told: set[tuple[str, int]] = set()
    k = 0  # the next visit expected
    for t, s in sorted(events, key=lambda e: e[0]):
        if s not in items:
            if ("unknown", s) not in told:
                told.add(("unknown", s))
                out.append({"t": round(t, 6), "kind": "sequence",
                            "detail": f"the vehicle reports item {s} reached; the mission has "
                                      f"{len(items)} items"})
            continue
        j = next((j for j in range(k, len(visits)) if visits[j].seq == s), None)
        if j is None:
            if k and visits[k - 1].seq == s or ("again", s) in told:
                continue  # the same report again
            told.add(("again", s))
            out.append({"t": round(t, 6), "kind": "sequence",
                        "detail": f"item {s} ({name(items[s])}) reached again, out of the "
                                  "flight order"})
            continue
        missed = [v.seq for v in visits[k:j] if v.kind not in PASSED
                  and ("missed", v.seq) not in told]
        if missed:
            told.update(("missed", x) for x in missed)
            out.append({"t": round(t, 6), "kind": "sequence",
                        "detail": f"item {s} ({name(items[s])}) reached before item"
                                  f"{'s' * (len(missed) > 1)} {ranges(missed)}"})
        for i in range(k, j):  # DO items in between are passed with it
            if visits[i].kind in PASSED:
                at[i] = t
        at[j] = t
        k = j + 1
    return at, out


def flown_for(visits: list[flown.Manoeuvre], at: dict[int, float],
              t: np.ndarray) -> np.ndarray:
    """Per fix (times ``t``), the index of the visit being flown to (len(visits): the mission
    is over): the visit after the last one reached by then, past the DO items."""
    n = len(visits)
    nxt = np.full(n + 1, n)
    for i in range(n - 1, -1, -1):
        nxt[i] = i if visits[i].kind not in PASSED else nxt[i + 1]
    done = sorted(at.items(), key=lambda e: (e[1], e[0]))
    if not done:
        return np.full(len(t), nxt[0])
    et = np.array([e[1] for e in done])
    last = np.maximum.accumulate(np.array([e[0] for e in done]))
    k = np.searchsorted(et, t, side="right")  # an item reached at a fix counts at that fix
    return nxt[np.where(k > 0, last[np.maximum(k - 1, 0)] + 1, 0)]


def band_and_track(visits: list[flown.Manoeuvre], cur: np.ndarray, rows: np.ndarray,
                   home: tuple, kind: str) -> tuple[np.ndarray, np.ndarray]:
    """Where the mission proper is flown (the altitude band and d_min apply) and where the
    track is measured, as in the flight (:attr:`sim.guidance.MissionGuidance.band`): not a
    multirotor's takeoff climb, a landing's descent (once over the point; a fixed-wing's
    whole approach), a multirotor return's landing (once over home); after the end, the
    band only when the mission did not end on the ground, and no track."""
    n = len(visits)
    kinds = [v.kind for v in visits]
    lands = bool(kinds) and (kinds[-1] == "land" or (kinds[-1] == "rtl" and
                                                      kind == VehicleKind.MULTIROTOR))
    mc = kind == VehicleKind.MULTIROTOR
    per_visit = [not ((k == "takeoff" and mc) or (k == "land" and not mc)) for k in kinds]
    band = np.array(per_visit + [not lands], dtype=bool)[cur]
    acc = ACCEPT[VehicleKind.MULTIROTOR]
    if mc:  # a landing or a return descends once over its point
        for v in range(n):
            if kinds[v] not in ("land", "rtl"):
                continue
            px, py = (visits[v].target[0], visits[v].target[1]) if kinds[v] == "land" \
                else home[:2]
            idx = np.flatnonzero(cur == v)
            over = np.flatnonzero(np.hypot(rows[idx, X] - px, rows[idx, Y] - py) <= acc)
            if len(over):
                band[idx[over[0]]:idx[-1] + 1] = False
    return band, band & (cur < n)


def ranges(seqs: list[int]) -> str:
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


def legs(world, nom: Nominal, items: dict[int, fm.MissionItem], samples: np.ndarray,
         leg: np.ndarray, at: dict[int, float], t_end: float) -> list[dict]:
    """One row per visit the vehicle flies to: its nominal path (the pieces of that visit,
    from where the one before ended) and how the fixes flown towards it kept to it."""
    out = []
    visits, pieces = nom.plan, nom.prediction.pieces
    t_from, last = 0.0, np.asarray(nom.start, dtype=float)
    for k, m in enumerate(visits):
        if m.kind in PASSED or k >= len(visits):
            continue
        own = [p.points for p in pieces if p.seq == k]
        poly = np.vstack([last[None], *own]) if own else last[None]
        if own:
            last = poly[-1]
        target = _target(m, nom, poly)
        s = samples[leg == k]
        t_at = at.get(k)
        row = {"item": m.seq, "command": name(items[m.seq]),
               "target": [round(float(v), 3) for v in target],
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


def _target(m: flown.Manoeuvre, nom: Nominal, poly: np.ndarray) -> tuple:
    """Where a visit goes: its item's position (a landing: on the ground there; a return:
    home), else where its nominal path ends."""
    if m.kind == "land":
        x, y, _ = m.target
        return (x, y, nom.ground(x, y))
    if m.kind == "rtl":
        return nom.home
    return m.target if m.target is not None else tuple(poly[-1])
