"""Moving obstacles flown straight (``fly``, ``--link none``): the clearance to their true
positions, the collision without re-planning, the companion's replan that avoids it, and the
replaced mission continued from where the vehicle is."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.errors import UserError
from sim.flight import fly
from sim.monitor import T, X, Z
from tests.sim.moving_helpers import CROSSER, crossing, straight


@pytest.fixture(scope="module")
def unplanned():
    scn = crossing()
    return scn, fly(straight(scn), scn, replan="none")


@pytest.fixture(scope="module")
def replanned():
    scn = crossing()
    return scn, fly(straight(scn), scn, latency=0.5)


def test_without_replanning_the_crosser_hits_the_vehicle(unplanned):
    scn, r = unplanned
    assert r.crashed and not r.ok and r.replans == []
    kinds = [v["kind"] for v in r.violations]
    assert kinds == ["moving_clearance", "collision"]
    assert "collided with moving obstacle crosser" in r.crash_reason
    assert r.min_moving_clearance_m == 0.0
    # the hit is where the crosser truly is then: on the route, near x = 150 m
    t_hit = r.violations[1]["t"]
    at = scn.moving[0].position(t_hit)
    assert at[1] == pytest.approx(60.0 + 3.6 * t_hit, abs=1e-6)
    assert abs(r.final[0] - 150.0) < 10.0 and abs(r.final[1] - 150.0) < 1.0


def test_the_moving_clearance_is_the_distance_to_the_true_position(unplanned):
    scn, r = unplanned
    s = r.samples
    ob = scn.moving[0]
    t = s[:, T]
    c = ob.position(t)[:, :2]  # the cylinder's axis at each sample's time
    d = np.hypot(s[:, X] - c[:, 0], s[:, X + 1] - c[:, 1]) - 6.0
    first = float(r.violations[0]["t"])
    k = int(np.searchsorted(t, first))
    assert d[k - 1] >= 5.0 - 0.5 and d[k + 1] < 5.0  # the breach starts where d < d_min


def test_the_companion_replans_and_the_flight_is_clean(replanned):
    scn, r = replanned
    assert r.ok and r.completed and not r.crashed and r.violations == []
    assert len(r.replans) >= 1
    first = r.replans[0]
    assert first["action"] == "mission" and first["items"] >= 5
    assert "crosser" in first["reason"] and first["planner_time_s"] > 0
    assert r.min_moving_clearance_m >= scn.mission.d_min
    # it turned away before the crossing: the crosser passes y = 150 at t = 25 s
    assert first["t"] < 25.0


def test_the_replaced_mission_goes_on_and_does_not_take_off_again(replanned):
    scn, r = replanned
    t_apply = r.replans[0]["t"] + 0.5
    before = [s for s, t in r.reached if t < t_apply]
    after = [s for s, t in r.reached if t >= t_apply]
    assert before[:2] == [0, 1] and after  # takeoff and speed, then the new list
    assert after[0] >= 3 and after == sorted(after)  # from its current item on, in order
    assert 0 not in after  # the new takeoff item (the present position) is never flown
    s = r.samples
    air = s[(s[:, T] > t_apply) & (s[:, T] < r.reached[-2][1])]
    assert air[:, Z].min() > 20.0 - 1.5  # no climb from the ground again
    assert r.items_reached == len(set(before)) + len(set(after))
    assert math.hypot(r.final[0] - 280.0, r.final[1] - 150.0) < 2.0  # landed at the goal


def test_a_fixed_latency_charges_simulated_time(monkeypatch):
    # flying on while planning (braking first waits for the stop, which outlasts both)
    from sim.companion import Companion

    monkeypatch.setattr(Companion, "safe_to_hold", lambda self, t, state, seen: False)
    scn = crossing()
    late = fly(straight(scn), scn, latency=2.0)
    # the decision takes effect 2 s later: the new mission's first item comes later than
    # with 0.5 s, or the vehicle was already further along the old route
    assert late.replans and late.ok
    early = fly(straight(scn), scn, latency=0.5)
    assert late.replans[0]["t"] == early.replans[0]["t"]
    assert [s for s, _ in late.reached][:2] == [0, 1]
    assert not np.array_equal(late.samples[-1], early.samples[-1])


def test_an_unknown_replanner_is_a_one_line_error():
    scn = crossing()
    with pytest.raises(UserError, match=r"^--replan 'nope': expected none or one of "):
        fly(straight(scn), scn, replan="nope")


def test_no_moving_obstacles_no_companion_and_no_moving_clearance():
    from tests.sim.helpers import mission, scenario

    scn = scenario()
    r = fly(mission(scn, [(20, 20, 20), (40, 40, 20)]), scn, replan="astar")
    assert r.min_moving_clearance_m is None and r.replans == [] and r.ok


def test_with_no_route_the_vehicle_holds_where_it_is_and_tries_again():
    # the crosser comes to rest on the goal: no route reaches it, the vehicle holds short of it
    parked = {**CROSSER, "center": [280.0, 60.0], "path": [[280.0, 60.0], [280.0, 150.0]],
              "speed": 3.0}
    scn = crossing(moving=parked)
    r = fly(straight(scn), scn, latency=0.5, max_time=60.0)
    assert not r.crashed and not r.completed and [v["kind"] for v in r.violations] == \
        ["timeout"]
    holds = [p for p in r.replans if p["action"] == "hold"]
    assert len(holds) >= 3 and all(p["items"] == 0 for p in holds)
    assert "no route" in holds[0]["reason"] and "goal" in holds[0]["reason"]
    assert np.diff([p["t"] for p in holds]).min() >= 2.0 - 1e-6  # RETRY_S apart
    s = r.samples
    held = s[s[:, T] > holds[0]["t"] + 12.0]  # braked from 8 m/s and settled
    assert np.ptp(held[:, X]) < 1.0 and np.ptp(held[:, X + 1]) < 1.0  # it stays put
    assert held[:, Z].min() > 18.0 and held[:, X].max() < 280.0 - 6.0 - 5.0
    assert r.min_moving_clearance_m >= scn.mission.d_min


def test_an_in_flight_check_sees_known_moving_obstacles_from_the_time_since_arming():
    from sim.flight import Flight
    from sim.px4 import inflight

    scn = crossing(replan="none", moving={**CROSSER, "known": True})
    m = straight(scn)
    f = Flight(m, scn)
    while f.state.t < 15.0:  # climbed, on the leg towards the crossing (at t = 25 s)
        f.tick()
    start = f.start_state(2)
    assert start.time_s == pytest.approx(f.state.t)  # a flight straight arms at its start
    why = inflight.problem(f.mission, scn, f.kind, 0.0, start, f.params)
    assert "moving" in why and "crosser" in why
    # the same flight from the same place, timed a minute later, meets nothing
    from dataclasses import replace

    assert inflight.problem(f.mission, scn, f.kind, 0.0, replace(start, time_s=75.0),
                            f.params) == ""


@pytest.mark.parametrize("brake", [True, False])
def test_a_slow_replan_is_safe_when_the_vehicle_brakes_while_planning(brake, monkeypatch):
    # a planner that takes 15 s: flying on meanwhile meets the crosser, stopping first does not
    from sim.companion import Companion

    if not brake:
        monkeypatch.setattr(Companion, "safe_to_hold", lambda self, t, state, seen: False)
    scn = crossing()
    r = fly(straight(scn), scn, latency=15.0)
    first = r.replans[0]
    assert first["action"] == "mission" and first["braked"] is brake
    s = r.samples
    planning = s[(s[:, T] >= first["t"]) & (s[:, T] < first["t"] + 15.0)]
    went = np.hypot(*(planning[:, X:X + 2] - planning[0, X:X + 2]).T)
    if brake:
        assert r.ok and r.completed and r.violations == []
        # stopped (8 m/s would have gone 120 m) and back at the hold point as planning ends
        assert went.max() < 15.0 and went[-1] < 1.0
        assert "braked to plan" in first["reason"]
    else:
        assert r.crashed and "moving obstacle crosser" in r.crash_reason
