"""Replay's part for moving obstacles and in-flight re-planning (``uavtp replay``).

* Clearance: every fix of the log (times from arming) against the scenario's moving
  obstacles at that time, with the same check as the flight (:class:`sim.moving_watch.MovingWatch`:
  straight lines between fixes, checked at sub-steps), so replay and the flight agree on
  ``min_moving_clearance_m`` whatever the log's rate.
* Replans: the companion computer's STATUSTEXTs (MAV_COMP_ID_ONBOARD_COMPUTER,
  :func:`sim.companion.replan_text`), one record each (t since arming, reason, planner time,
  item count, action).
* A flight re-planned in the air flew more than one mission: the items and the track are
  checked against the mission the ground station uploaded up to the first replan only; after
  it, the items the vehicle reported reached count as reached (one list per mission flown),
  the altitude band applies until the last mission's landing begins, and the flight completed
  when the vehicle said its mission was complete.
* A collision the vehicle reported with a moving obstacle makes the clearance 0, as in the
  flight (the log's last fix is up to a fix period before the impact).
"""

from __future__ import annotations

import math

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from planner.scenario import Scenario
from sim.companion import parse_replan_text
from sim.monitor import BAND, TRACK, T, X, Z
from sim.moving_watch import MovingWatch
from sim.tlog_reader import Tlog
from sim.traffic import Traffic
from sim.vehicle import GeoFrame


def replans_of(log: Tlog) -> list[dict]:
    """The replans the companion logged, in time order."""
    out = [r for r in (parse_replan_text(text) for _, text in log.companion) if r is not None]
    return sorted(out, key=lambda r: r["t"])


def watch_rows(scenario: Scenario, rows: np.ndarray) -> MovingWatch | None:
    """The moving-obstacle check of the monitor rows (times from arming), or None when the
    scenario has no moving obstacles."""
    moving = getattr(scenario, "moving", ())
    if not moving:
        return None
    w = MovingWatch(Traffic(moving, GeoFrame(scenario.world.origin),
                            scenario.mission.sensor_range), scenario.constraints.d_min)
    for r in rows:
        w.sample(float(r[T]), float(r[X]), float(r[X + 1]), float(r[Z]))
    w.flush()
    return w


def first_replan(replans: list[dict]) -> float:
    return replans[0]["t"] if replans else math.inf


def after_replan(rows: np.ndarray, log: Tlog, t_arm: float, replans: list[dict]) -> None:
    """From the first replan on: no track measured (the mission flown is not the uploaded
    one), and the altitude band applies until the last mission's landing begins (its item
    before the last reached; a mission from the companion ends with a NAV_LAND,
    :func:`flight.mission.from_plan`)."""
    if not replans:
        return
    t0 = replans[0]["t"]
    after = rows[:, T] >= t0 - 1e-9
    rows[after, TRACK] = 0.0
    last = [r for r in replans if r["action"] == "mission"]
    end = math.inf
    if last:
        seq = last[-1]["items"] - 2
        later = [t - t_arm for t, s in log.reached if s == seq and t - t_arm >= last[-1]["t"]]
        end = min(later) if later else math.inf
    rows[after, BAND] = (rows[after, T] < end).astype(float)


def reached_by_mission(log: Tlog, t_arm: float, t_stop: float, replans: list[dict]
                       ) -> tuple[list[tuple[int, float]], int]:
    """(seq, t from arming) of every item the vehicle reported reached, and how many
    distinct items that is counted per mission flown (a replan starts a new one)."""
    cuts = [r["t"] for r in replans if r["action"] == "mission"]
    ev = [(s, t - t_arm) for t, s in log.reached if t_arm <= t <= t_stop]
    seen = {(int(np.searchsorted(cuts, t)), s) for s, t in ev}
    return ev, len(seen)


def completed_in_log(log: Tlog, t_arm: float, t_stop: float) -> bool:
    """The vehicle said its mission was complete (MISSION_CURRENT) before disarming."""
    return any(st == mavlink.MISSION_STATE_COMPLETE for t, _, st in log.current
               if t_arm <= t <= t_stop + 1.0)
