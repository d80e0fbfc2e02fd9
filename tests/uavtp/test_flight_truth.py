"""The flight-true property (issue 14) on seeded random worlds the planner was never tuned
for: every mission the planner writes passes the check (or `uavtp plan` refuses to write
it, naming why), and every mission that passes flies with 0 violations through the mock
PX4 endpoint, and the replay of its tlog agrees. Both vehicles, 2-D and 3-D, calm and windy.
``python -m bench.flight_truth`` runs the same over many more worlds and doctored copies."""

from __future__ import annotations

import pytest

from bench.random_missions import random_scenario
from flight.aircraft import shape
from flight.feasibility import check
from flight.mission import from_plan
from planner import plan_scenario
from planner.scenario import VehicleKind
from sim.px4.ground_station import fly_through_endpoint
from sim.replay import replay
from uavtp.commands.plan import NotFlyable, _flies_clean

MC, FW = VehicleKind.MULTIROTOR, VehicleKind.FIXED_WING
WORLDS = [(s, v, nd, wind) for s in (101, 102) for v, nd in ((MC, 3), (MC, 2), (FW, 3))
          for wind in (False, True)]


def test_planned_missions_pass_the_check_and_what_passes_flies_clean(tmp_path):
    flown, refused, bad = 0, 0, []
    for seed, vehicle, ndim, wind in WORLDS:
        scn = random_scenario(seed, vehicle, ndim, wind)
        name = f"seed {seed} {vehicle} {ndim}-D {'wind' if wind else 'calm'}"
        result = plan_scenario(scn, "astar")
        assert result.found, name  # the generator only makes worlds the margin leaves open
        shaped = shape(result, scn)
        if shaped is not None and not shaped.feasible:  # `uavtp plan` refuses it too
            refused += 1
            continue
        m = from_plan(result, scn)
        report = check(m, scn)
        if not report.feasible:  # `uavtp plan` does not write it, and says why
            with pytest.raises(NotFlyable, match="would not fly clean: item "):
                _flies_clean(m, scn, name)
            refused += 1
            continue
        tlog = tmp_path / f"{seed}-{vehicle}-{ndim}-{wind}.tlog"
        rep, run = fly_through_endpoint(m, scn, "pymavlink", wind=scn.mission.wind,
                                        tlog=str(tlog))
        again = replay(tlog, scn, m)
        flown += 1
        if rep.crashed or rep.violations or not rep.completed:
            bad.append(f"{name}: flight {rep.violations[:2]} {rep.crash_reason or ''}")
        if not again.ok or again.report.violations:
            bad.append(f"{name}: replay {again.report.violations[:2]}")
    print(f"{len(WORLDS)} random worlds: {flown} flown through the endpoint and replayed, "
          f"{refused} refused at plan")
    assert bad == []
    # most refusals here are worlds whose grid is coarser than d_min, where a path between
    # nodes may pass an obstacle's shape (the check finds it; the planner does not yet)
    assert flown >= 8  # 10 of 12 when this was written; 8 at stop 27, before and after the
    # climb table (the 4 fixed-wing worlds refused at shaping: 8.9 deg descents, a turn)
