"""`uavtp fly MISSION.plan --scenario S [--link mavsdk|pymavlink|none]`: report, plot, tlog,
exit statuses; the three links fly the same flight."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from pymavlink import mavutil

from flight import mission as fm
from flight.plan_file import write_plan
from planner.scenario import load_scenario
from sim.vehicle import GeoFrame
from tests.sim.helpers import item, mission
from uavtp.cli import main

ROOT = Path(__file__).resolve().parents[2]
REPORT_KEYS = ["vehicle", "link", "completed", "crashed", "items_reached", "items_total",
             "sim_time_s", "wall_time_s", "speedup", "min_clearance_m", "max_altitude_m",
             "min_altitude_m", "max_ground_speed_mps", "track_rms_m", "track_max_m",
             "violations", "min_moving_clearance_m", "replans"]  # issue 18 added the last two

SCENARIO = """
[world]
size = [31, 31, 8]
resolution = 10.0
[[obstacle]]
kind = "box"
name = "hangar"
min = [100, 60, 0]
max = [140, 90, 30]
[mission]
start = [20, 20, 20]
goal = [200, 200, 20]
h_min = 5.0
h_max = 60.0
v_max = 12.0
d_min = 8.0
cruise_speed = 8.0
"""
CLEAR = [(20.0, 20.0, 20.0), (200.0, 20.0, 20.0), (200.0, 200.0, 25.0)]
# along y = 55, 5 m south of the hangar's nodes at y = 60
CLOSE = [(20.0, 20.0, 20.0), (60.0, 55.0, 20.0), (200.0, 55.0, 20.0), (200.0, 200.0, 25.0)]


def _files(tmp_path: Path, waypoints) -> tuple[str, str]:
    s = tmp_path / "s.toml"
    s.write_text(SCENARIO)
    scn = load_scenario(s)
    p = tmp_path / "m.plan"
    write_plan(mission(scn, waypoints), p)
    return str(p), str(s)


@pytest.mark.parametrize("link", ["none", "mavsdk", "pymavlink"])
def test_fly_writes_report_plot_and_tlog(tmp_path, capsys, link):
    plan, scn = _files(tmp_path, CLEAR)
    out, png, tlog = tmp_path / "r.json", tmp_path / "f.png", tmp_path / "f.tlog"
    rc = main(["fly", plan, "--scenario", scn, "--json", str(out), "--plot", str(png),
               "--tlog", str(tlog), "--quiet", "--link", link])
    assert rc == 0
    assert capsys.readouterr().out == ""
    r = json.loads(out.read_text())
    assert list(r) == REPORT_KEYS
    assert r["completed"] and not r["crashed"] and r["link"] == link
    assert r["items_reached"] == r["items_total"] == 5
    assert r["track_rms_m"] <= 1.0 and r["violations"] == []
    # the hangar's nearest node is (140, 60, 20): 40 m from the first leg at y = 20
    assert r["min_clearance_m"] == pytest.approx(40.0, abs=0.5)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the tlog reads back in pymavlink with the flight in it
    log = mavutil.mavlink_connection(str(tlog))
    reached, stamps, last = [], [], None
    while (m := log.recv_match()) is not None:
        if m.get_type() == "MISSION_ITEM_REACHED":
            reached.append((m.seq, m._timestamp))
        elif m.get_type() == "GLOBAL_POSITION_INT":
            stamps.append(m._timestamp)
            last = m
    assert [s for s, _ in reached] == [0, 1, 2, 3, 4]
    # 10 Hz of simulated time while the mission is flown (the link's set-up before it runs
    # at the pace of the machine)
    t0, t1 = reached[0][1], reached[-1][1]
    flown = sum(1 for t in stamps if t0 <= t <= t1)
    assert flown == pytest.approx((t1 - t0) * 10, abs=2)
    assert last.relative_alt < 500  # mm: landed


def test_fly_json_to_stdout_only_and_the_links_fly_the_same_flight(tmp_path, capsys):
    plan, scn = _files(tmp_path, CLEAR)
    reports = {}
    for link in ("mavsdk", "none"):
        args = ["fly", plan, "--scenario", scn, "--json", "-"]
        assert main(args + (["--link", link] if link != "mavsdk" else [])) == 0
        reports[link] = json.loads(capsys.readouterr().out)  # nothing else on stdout
        assert reports[link]["completed"] is True and reports[link]["link"] == link
        for k in ("link", "wall_time_s", "speedup"):
            del reports[link][k]
    assert reports["mavsdk"] == reports["none"]


def test_violation_exits_1_with_the_reason(tmp_path, capsys):
    plan, scn = _files(tmp_path, CLOSE)
    assert main(["fly", plan, "--scenario", scn, "--link", "none"]) == 1
    out = capsys.readouterr().out
    assert "completed" in out.splitlines()[0]
    assert "clearance" in out and "obstacle #1 (box, hangar)" in out and "d_min is 8 m" in out


@pytest.mark.parametrize("link", ["mavsdk", "pymavlink"])
def test_the_endpoint_refuses_an_infeasible_plan_at_upload(tmp_path, capsys, link):
    plan, scn = _files(tmp_path, CLOSE)
    assert main(["fly", plan, "--scenario", scn, "--link", link]) == 1
    cap = capsys.readouterr()
    err = cap.err.strip().splitlines()
    assert cap.out == "" and len(err) == 1 and err[0].startswith("uavtp fly: mission upload")
    assert "item 3: " in err[0] and "obstacle #1 (box, hangar)" in err[0] and \
        "d_min 8 m" in err[0]


def test_seeded_wind_on_the_command_line_is_deterministic(tmp_path):
    plan, scn = _files(tmp_path, CLEAR)
    runs = []
    for n in (1, 2):
        out = tmp_path / f"w{n}.json"
        assert main(["fly", plan, "--scenario", scn, "--wind", "5@200:light", "--seed", "9",
                     "--json", str(out), "--quiet", "--link", "none"]) == 0
        r = json.loads(out.read_text())
        del r["wall_time_s"], r["speedup"]
        runs.append(r)
    assert runs[0] == runs[1]


def test_fixed_wing_in_the_shipped_valley(tmp_path):
    scn_path = ROOT / "missions" / "fixed_wing_valley.toml"
    scn = load_scenario(scn_path)
    p = tmp_path / "fw.plan"
    write_plan(mission(scn, [(600.0, 600.0, 200.0), (3500.0, 1000.0, 200.0)], speed=40.0,
                       accept=10.0, vehicle="fixed-wing", land_at=(7500.0, 1000.0)), p)
    out = tmp_path / "fw.json"
    assert main(["fly", str(p), "--scenario", str(scn_path), "--json", str(out),
                 "--quiet"]) == 0
    r = json.loads(out.read_text())
    assert r["vehicle"] == "fixed-wing" and r["completed"] and r["items_reached"] == 4
    assert r["max_ground_speed_mps"] < 45.0 and r["violations"] == []


def test_the_planned_valley_mission_passes_the_check_and_flies_clean(tmp_path, capsys):
    # was: refused for every planner, its final loiter's entry swing taken downward too
    scn_path = str(ROOT / "missions" / "fixed_wing_valley.toml")
    p, out = tmp_path / "fw.plan", tmp_path / "fw.json"
    assert main(["plan", scn_path, "--algorithm", "astar", "--plan", str(p), "-q"]) == 0
    assert main(["check", str(p), "--scenario", scn_path]) == 0
    assert "feasible (0 errors" in capsys.readouterr().out
    # through MAVSDK: the endpoint checks the mission again before it takes it
    assert main(["fly", str(p), "--scenario", scn_path, "--json", str(out), "--quiet"]) == 0
    r = json.loads(out.read_text())
    assert r["completed"] and r["violations"] == [], r["violations"]
    assert r["items_reached"] == r["items_total"]
    assert r["min_clearance_m"] >= 150.0
    # the vehicle checks the mission for the wind it flies in, turbulence included: the
    # fixed-wing's envelope holds in none, so it refuses the upload and does not fly
    capsys.readouterr()
    assert main(["fly", str(p), "--scenario", scn_path, "--wind", "8@270:moderate",
                 "--quiet"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "mission upload failed" in err[0] and \
        "no tracking envelope of the fixed-wing holds in moderate turbulence" in err[0], err


def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys):
    plan, scn = _files(tmp_path, CLEAR)
    assert main(["fly", str(tmp_path / "none.plan"), "--scenario", scn]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("uavtp fly: ") and "no such file" in err[0]
    assert main(["fly", plan, "--scenario", scn, "--wind", "gale"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--wind 'gale'" in err[0]
    assert main(["fly", plan, "--scenario", scn, "--start-time", "noon"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--start-time 'noon': expected an ISO 8601" in err[0]
    assert main(["fly", plan, "--scenario", scn, "--json", str(tmp_path / "no" / "x.json")]) \
        == 2
    assert "does not exist" in capsys.readouterr().err


def test_fly_without_a_scenario_flies_in_an_open_world_around_the_plan_s_home(tmp_path,
                                                                           capsys):
    """Before, --scenario was required (exit 2). Now the open world around the plan's home
    (flight/open_world.py) covers items 150 m west and south of home."""
    s = tmp_path / "s.toml"
    s.write_text(SCENARIO)
    scn = load_scenario(s)
    geo = GeoFrame(scn.world.origin)
    home = (geo.origin.lat, geo.origin.lon, geo.origin.alt)
    items = [item(geo, 0, fm.NAV_TAKEOFF, (0.0, 0.0, 15.0), current=1),
             item(geo, 1, fm.NAV_WAYPOINT, (-150.0, 0.0, 15.0), param2=2.0),
             item(geo, 2, fm.NAV_WAYPOINT, (-150.0, -150.0, 20.0), param2=2.0),
             fm.MissionItem(3, fm.FRAME_MISSION, fm.NAV_RETURN_TO_LAUNCH)]
    plan = tmp_path / "sw.plan"
    write_plan(fm.Mission(home, tuple(items)), plan)
    js = tmp_path / "r.json"
    assert main(["fly", str(plan), "--link", "none", "--json", str(js), "--quiet"]) == 0
    r = json.loads(js.read_text())
    assert r["completed"] and r["violations"] == [] and r["items_reached"] == 4
    # RTL climbs to RTL_RETURN_ALT (60 m) above home: the flight reached it
    assert r["max_altitude_m"] == pytest.approx(60.0, abs=1.0)
