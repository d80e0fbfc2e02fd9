"""fly(): the report (docs/formats.md §3), determinism, crashes, wind, and a silent, file-free
JSBSim."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from flight import mission as fm
from planner.errors import UserError
from sim.flight import FlightReport, Wind, fly
from sim.vehicle import GeoFrame
from tests.sim.helpers import item, mission, scenario

SHORT = [(20.0, 20.0, 15.0), (90.0, 20.0, 15.0), (90.0, 80.0, 20.0)]
REPORT_KEYS = ["vehicle", "link", "completed", "crashed", "items_reached", "items_total",
             "sim_time_s", "wall_time_s", "speedup", "min_clearance_m", "max_altitude_m",
             "min_altitude_m", "max_ground_speed_mps", "track_rms_m", "track_max_m",
             "violations", "min_moving_clearance_m", "replans"]  # issue 18 added the last two


def _timeless(r: FlightReport) -> dict:
    d = r.to_json()
    del d["wall_time_s"], d["speedup"]
    return d


def test_report_has_exactly_the_spec_fields():
    scn = scenario()
    r = fly(mission(scn, SHORT), scn)
    d = r.to_json()
    assert list(d) == REPORT_KEYS
    json.dumps(d, allow_nan=False)
    assert d["vehicle"] == "multirotor" and d["link"] == "none"
    assert d["completed"] and not d["crashed"] and d["violations"] == []
    assert d["speedup"] == pytest.approx(d["sim_time_s"] / d["wall_time_s"], rel=1e-3)
    assert d["max_altitude_m"] == pytest.approx(20.0, abs=0.3)
    assert d["min_altitude_m"] == pytest.approx(15.0, abs=0.9)  # NAV_MC_ALT_RAD 0.8 m
    assert d["min_clearance_m"] is None  # no obstacles at all


def test_same_mission_twice_is_bit_identical():
    scn = scenario(obstacles=[{"kind": "cylinder", "center": [60, 60], "radius": 12,
                               "z": [0, 50]}])
    m = mission(scn, SHORT)
    a, b = fly(m, scn), fly(m, scn)
    assert _timeless(a) == _timeless(b)
    assert np.array_equal(a.samples, b.samples)
    assert a.reached == b.reached


def test_seeded_turbulence_is_repeatable_and_the_seed_matters():
    scn = scenario()
    m = mission(scn, SHORT)
    w1 = Wind(6.0, 270.0, "moderate", seed=3)
    a, b = fly(m, scn, wind=w1), fly(m, scn, wind=w1)
    c = fly(m, scn, wind=Wind(6.0, 270.0, "moderate", seed=4))
    calm = fly(m, scn)
    assert np.array_equal(a.samples, b.samples)
    assert not np.array_equal(a.samples, c.samples)
    assert not np.array_equal(a.samples, calm.samples)
    assert a.completed and c.completed


def test_wind_parsing():
    w = Wind.parse("6@270:moderate", seed=5)
    assert (w.speed, w.from_deg, w.turbulence, w.seed) == (6.0, 270.0, "moderate", 5)
    # from the west: the air moves east
    assert w.east == pytest.approx(6.0) and w.north == pytest.approx(0.0, abs=1e-12)
    assert Wind.parse("4").north == pytest.approx(-4.0)  # from the north
    for bad in ("fast", "6@west", "6@90:gusty", "45"):
        with pytest.raises(UserError):
            Wind.parse(bad)


def test_a_mission_into_the_ground_is_a_crash():
    scn = scenario()
    geo = GeoFrame(scn.world.origin)
    m = mission(scn, SHORT)
    # the second waypoint 30 m below home, in the AMSL frame
    low = item(geo, 3, fm.NAV_WAYPOINT, (90.0, 20.0, scn.world.origin.alt - 30.0),
               frame=fm.FRAME_GLOBAL_INT, param2=2.0)
    items = list(m.items)
    items[3] = low
    r = fly(fm.Mission(m.home, tuple(items)), scn)
    assert r.crashed and not r.completed
    assert "ground" in r.crash_reason
    assert r.items_reached == 3  # takeoff, speed, first waypoint
    assert r.violations[-1]["kind"] == "crash"
    assert r.sim_time_s < 60.0  # ended at the impact, not at a timeout
    assert r.samples[-1, 3] < 1.0


def test_flying_into_an_obstacle_is_a_collision():
    scn = scenario(obstacles=[{"kind": "box", "name": "tower", "min": [50, 0, 0],
                               "max": [60, 40, 40]}], d_min=0.0)
    r = fly(mission(scn, SHORT), scn)
    assert r.crashed and not r.completed
    assert r.crash_reason.startswith("collided with obstacle #1 (box, tower)")
    kinds = [v["kind"] for v in r.violations]
    assert kinds[-1] == "collision"
    # the crash is dated at the first sample inside the box, on the leg x = 20 -> 90
    x_crash = r.samples[-1, 1]
    assert 50.0 - 1.0 <= x_crash <= 50.0 + 1.0


def test_flying_into_a_hill_is_a_collision_with_it_not_a_ground_contact_beside_a_clearance():
    """JSBSim's terrain is the hills' surface, so the vehicle's model feels the slope first
    ("hit the ground"); the report names the hill, and its clearance is 0, not the grid's
    distance (metres) to the hill's nearest node, nor an altitude above home that contradicts
    a contact with the ground (issue 15, point 12)."""
    scn = scenario(obstacles=[{"kind": "hill", "name": "knoll", "center": [70, 20],
                               "height": 50, "sigma": 15}], d_min=0.0)
    # down onto the hill's gentle flank (3.3 m high at x = 35), to a waypoint 1 m above home
    r = fly(mission(scn, [(20.0, 20.0, 15.0), (35.0, 20.0, 1.0), (90.0, 80.0, 20.0)]), scn)
    assert r.crashed and not r.completed
    assert r.crash_reason.startswith("collided with obstacle #1 (hill, knoll) at ")
    assert "ground" in r.crash_reason  # what the vehicle's model felt, kept
    assert r.violations[-1]["kind"] == "collision" and r.min_clearance_m == 0.0
    x, y, z = r.samples[-1, 1:4]
    ground = 50.0 * np.exp(-((x - 70.0) ** 2 + (y - 20.0) ** 2) / (2 * 15.0 ** 2))
    assert 1.0 < ground and abs(z - ground) < 1.0  # on the slope, above the plain


def test_a_plan_whose_home_is_at_sea_level_flies_from_the_vehicle_s_home():
    """A .plan's plannedHomePosition at altitude 0 (as PX4's test missions have it): the
    vehicle takes its items' relative altitudes against its own home, as PX4 does (before,
    the takeoff aimed 468 m below the ground and the vehicle hit the hill it stood on)."""
    from dataclasses import replace

    from flight.plan_file import read_plan
    from planner.scenario import load_scenario

    root = Path(__file__).resolve().parents[2]
    scn = load_scenario(root / "missions" / "paper_3d.toml")
    m = read_plan(root / "tests" / "data" / "tlog" / "paper_3d.plan")
    r = fly(replace(m, home=(m.home[0], m.home[1], 0.0)), scn)
    assert r.completed and not r.crashed and r.violations == []
    assert r.items_reached == r.items_total == 8 and r.min_altitude_m > 19.0


def test_leaving_the_world_is_a_crash():
    scn = scenario()
    r = fly(mission(scn, [(20.0, 20.0, 15.0), (20.0, 200.0, 15.0), (20.0, 420.0, 15.0)],
                    speed=12.0), scn)
    assert r.crashed and r.crash_reason.startswith("left the world at (")
    assert r.violations[-1]["kind"] == "world"
    # world is 0..300 m; the margin is one node (10 m)
    assert 310.0 <= r.samples[-1, 2] <= 311.0


def test_speed_above_v_max_is_a_violation_but_not_a_crash():
    scn = scenario(v_max=6.0, cruise_speed=5.0)
    m = mission(scn, SHORT, speed=9.0)
    # hand the vehicle a higher limit than the scenario allows (its guidance caps the
    # DO_CHANGE_SPEED at the vehicle's 9 m/s): the monitor must notice
    from sim.flight import Flight
    from sim.multirotor import Multirotor
    from sim.vehicle import Limits

    v = Multirotor(scn.world.origin, Limits(v_max=9.0, cruise=9.0))
    f = Flight(m, scn, vehicle=v)
    while not f.done and f.state.t < 200:
        f.tick()
    r = f.report()
    speed = [x for x in r.violations if x["kind"] == "speed"]
    assert r.completed and not r.crashed
    assert len(speed) == 2  # one per leg flown too fast
    assert "above v_max 6 m/s" in speed[0]["detail"]
    assert r.max_ground_speed_mps == pytest.approx(9.0, abs=0.3)


SILENT = """
import os, sys
sys.path.insert(0, {root!r})
from tests.sim.helpers import mission, scenario
from sim.flight import fly
scn = scenario()
r = fly(mission(scn, [(20.0, 20.0, 10.0), (40.0, 20.0, 10.0)]), scn)
f = scenario({{"size": [41, 41, 6], "resolution": 100.0}}, h_min=50, h_max=500, v_max=55,
             d_min=0, cruise_speed=40, vehicle="fixed-wing", start=[500, 500, 200],
             goal=[500, 1500, 200])
q = fly(mission(f, [(500.0, 500.0, 200.0), (2500.0, 500.0, 200.0)], speed=40,
                vehicle="fixed-wing", end=None), f, "fixed-wing")
assert r.completed and q.completed, (r.violations, q.violations)
# a vehicle built in one thread and flown in another, as the endpoint flies it (was: the
# flying thread had no null logger and run_ic's error went to stderr)
import threading
from sim.flight import Flight, make_vehicle
v = make_vehicle("fixed-wing", f)
done = []
def go():
    g = Flight(mission(f, [(500.0, 500.0, 200.0), (1500.0, 500.0, 200.0)], speed=40,
                       vehicle="fixed-wing", end=None), f, vehicle=v)
    while not g.done:
        g.tick()
    done.append(g.report().completed)
t = threading.Thread(target=go)
t.start()
t.join()
assert done == [True], done
"""


def test_jsbsim_prints_nothing_and_leaves_no_files(tmp_path):
    import time

    import jsbsim

    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    package = jsbsim.get_default_root_dir()
    t0 = time.time() - 1.0
    p = subprocess.run([sys.executable, "-c", SILENT.format(root=root)], cwd=tmp_path,
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert p.stdout == "" and p.stderr == ""
    assert list(tmp_path.iterdir()) == []
    # nor in JSBSim's own folder (was: the c172x's JSBout172B.csv, written by run_ic)
    assert [e.name for e in os.scandir(package) if e.is_file() and e.stat().st_mtime >= t0] == []


def test_a_reused_vehicle_repeats_its_flight_exactly():
    # the endpoint keeps one vehicle and resets it for every flight
    from sim.flight import Flight, make_vehicle

    scn = scenario()
    m = mission(scn, SHORT)
    v = make_vehicle("multirotor", scn)
    runs = []
    for _ in range(2):
        f = Flight(m, scn, vehicle=v)
        while not f.done:
            f.tick()
        runs.append(f.report().samples.copy())
    assert np.array_equal(runs[0], runs[1])


def test_a_zero_length_leg_holds_position():
    from sim.multirotor import Multirotor
    from sim.vehicle import GOTO, TAKEOFF, Setpoint

    v = Multirotor()
    v.reset((0.0, 0.0, 0.0))
    v.command(Setpoint(TAKEOFF, (0.0, 0.0, 10.0)))
    v.step(120 * 12)
    v.command(Setpoint(GOTO, (3.0, 4.0, 10.0), (3.0, 4.0, 10.0)))
    v.step(120 * 15)
    s = v.read()
    assert abs(s.x - 3.0) < 0.1 and abs(s.y - 4.0) < 0.1 and abs(s.z - 10.0) < 0.1


def test_a_mission_started_in_the_air_flies_on_from_there():
    from sim.flight import Flight, make_vehicle
    from sim.vehicle import TAKEOFF, Setpoint

    scn = scenario()
    v = make_vehicle("multirotor", scn)
    v.reset((50.0, 50.0, 0.0))
    v.command(Setpoint(TAKEOFF, (50.0, 50.0, 15.0)))  # a commanded takeoff, then the mission
    v.step(120 * 15)
    m = mission(scn, [(50.0, 50.0, 15.0), (120.0, 50.0, 15.0)], end="rtl")
    f = Flight(m, scn, vehicle=v, reset=False, home=(50.0, 50.0, 0.0))
    assert f.state.z == pytest.approx(15.0, abs=0.3)
    while not f.done:
        f.tick()
    r = f.report()
    assert r.completed and r.items_reached == 4
    assert abs(r.final[0] - 50.0) < 0.5 and abs(r.final[1] - 50.0) < 0.5  # back home, landed
    assert r.samples[0, 3] == pytest.approx(15.0, abs=0.3)  # no reset to the ground


def test_a_thread_s_jsbsim_logger_outlives_the_thread():
    """JSBSim drops a thread's logger references when the OS thread ends, without the GIL
    (at process exit, during the shutdown): sim.fdm pins them so that the drop frees
    nothing. Counted against a control object in the same frame, after JSBSim has let go."""
    import sys
    import threading

    import jsbsim

    from sim import fdm

    seen = []

    def fly():
        fdm.quiet()
        logger = fdm._local.logger
        other = fdm._NullLogger()
        fdm._pin(other)
        jsbsim.set_logger(other)  # JSBSim lets its wrapper of ``logger`` go, here
        control = fdm._NullLogger()
        seen.append(sys.getrefcount(logger) - sys.getrefcount(control))

    t = threading.Thread(target=fly)
    t.start()
    t.join()
    assert seen == [2]  # thread-local storage and the pin; 1 without the pin
