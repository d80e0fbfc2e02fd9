"""`uavtp replay` of flights among moving obstacles: the clearance to them recomputed at
every fix from the scenario agrees with the flight's, the replans are read back from the
companion's words in the tlog; and `uavtp fly --replan` on the command line."""

from __future__ import annotations

import json

import pytest

from flight.plan_file import write_plan
from planner.files import write_text
from sim.flight import fly
from sim.replay import replay
from sim.telemetry import write_tlog
from tests.sim.moving_helpers import CROSSER, crossing, straight
from uavtp.cli import main


def _tlog(tmp_path, scn, report, mission):
    p = tmp_path / "flight.tlog"
    write_tlog(p, report, scn.world, mission, moving=scn.moving)
    return p


def test_replay_agrees_with_fly_on_a_near_miss(tmp_path):
    scn = crossing(replan="none", speed=4.0)  # passes 3 m from the vehicle: inside d_min
    m = straight(scn)
    r = fly(m, scn)
    assert not r.crashed and 0.5 < r.min_moving_clearance_m < scn.mission.d_min
    assert [v["kind"] for v in r.violations] == ["moving_clearance"] and not r.ok
    rp = replay(_tlog(tmp_path, scn, r, m), scn, m).report
    assert rp.min_moving_clearance_m == pytest.approx(r.min_moving_clearance_m, abs=0.1)
    assert [v["kind"] for v in rp.violations] == ["moving_clearance"]
    assert rp.violations[0]["t"] == pytest.approx(r.violations[0]["t"], abs=0.15)


def test_replay_of_a_replanned_flight_reports_its_replans(tmp_path):
    scn = crossing()
    m = straight(scn)
    r = fly(m, scn, latency=0.5)
    assert r.ok and r.replans
    rp = replay(_tlog(tmp_path, scn, r, m), scn, m)
    assert rp.report.min_moving_clearance_m == pytest.approx(r.min_moving_clearance_m,
                                                             abs=0.1)
    assert rp.report.replans == [{**p, "t": pytest.approx(p["t"], abs=1e-3),
                                  "planner_time_s": pytest.approx(p["planner_time_s"],
                                                                  abs=1e-6)}
                                 for p in r.replans]
    assert rp.report.violations == [] and rp.report.completed
    assert any("re-planned in flight" in n for n in rp.notes)


def _files(tmp_path, scn_text: str):
    scn_path = tmp_path / "crossing.toml"
    write_text(scn_path, scn_text)
    from planner.scenario import load_scenario

    scn = load_scenario(scn_path)
    plan = tmp_path / "straight.plan"
    write_plan(straight(scn), plan)
    return str(scn_path), str(plan)


SCENARIO = """
[world]
size = [31, 31, 8]
resolution = 10.0
[[moving]]
kind = "cylinder"
name = "crosser"
center = [150.0, 60.0]
radius = 6.0
z = [0.0, 70.0]
path = [[150.0, 60.0], [150.0, 240.0]]
speed = 3.6
repeat = "stop"
[mission]
start = [20.0, 150.0, 20.0]
goal = [280.0, 150.0, 20.0]
h_min = 5.0
h_max = 60.0
v_max = 12.0
d_min = 5.0
cruise_speed = 8.0
sensor_range = 60.0
replan = "astar"
"""


def test_fly_replan_none_on_the_command_line_collides_and_astar_does_not(tmp_path, capsys):
    assert CROSSER["speed"] == 3.6  # the file above is the helpers' crossing
    scn, plan = _files(tmp_path, SCENARIO)
    out = tmp_path / "none.json"
    rc = main(["fly", plan, "--scenario", scn, "--link", "none", "--replan", "none",
               "--json", str(out), "--quiet"])
    d = json.loads(out.read_text())
    assert rc == 1 and d["crashed"] and d["replans"] == [] and d["min_moving_clearance_m"] == 0
    assert [v["kind"] for v in d["violations"]] == ["moving_clearance", "collision"]
    out = tmp_path / "astar.json"
    rc = main(["fly", plan, "--scenario", scn, "--link", "none", "--json", str(out)])
    d = json.loads(out.read_text())
    assert rc == 0 and d["violations"] == [] and len(d["replans"]) >= 1
    assert d["min_moving_clearance_m"] >= 5.0
    text = capsys.readouterr().out
    assert "min clearance to moving obstacles" in text and "replan     mission:" in text


def test_fly_replan_with_an_unknown_planner_is_one_line(tmp_path, capsys):
    scn, plan = _files(tmp_path, SCENARIO)
    rc = main(["fly", plan, "--scenario", scn, "--link", "none", "--replan", "bogus"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc != 0 and len(err) == 1 and "--replan 'bogus'" in err[0]


def test_the_plot_draws_each_moving_obstacles_track_over_the_flight(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from sim.plot import _tracks, flight_figure

    scn = crossing(replan="none", speed=4.0)
    r = fly(straight(scn), scn)
    fig, ax = plt.subplots()
    _tracks(ax, scn.moving, 0.0, r.sim_time_s, 2)
    line = next(ln for ln in ax.get_lines() if ln.get_label() == "crosser (track)")
    x, y = line.get_data()
    assert np.allclose(x, 150.0) and y[0] == pytest.approx(60.0)
    assert y[-1] == pytest.approx(min(60.0 + 4.0 * r.sim_time_s, 240.0), abs=1e-6)
    plt.close(fig)
    out = flight_figure(scn.world, r.samples, r.planned, tmp_path / "f.png",
                        moving=scn.moving)
    assert out.stat().st_size > 10_000


def test_replay_on_the_command_line_prints_the_moving_clearance_and_the_replans(tmp_path,
                                                                                capsys):
    scn_path, plan = _files(tmp_path, SCENARIO)
    tlog = tmp_path / "f.tlog"
    assert main(["fly", plan, "--scenario", scn_path, "--link", "none", "--tlog", str(tlog),
                 "--quiet"]) == 0
    out = tmp_path / "r.json"
    rc = main(["replay", str(tlog), "--scenario", scn_path, "--mission", plan,
               "--json", str(out)])
    d = json.loads(out.read_text())
    text = capsys.readouterr().out
    assert rc == 0 and d["min_moving_clearance_m"] >= 5.0 and len(d["replans"]) >= 1
    assert "min clearance to moving obstacles" in text and "replan     mission:" in text
