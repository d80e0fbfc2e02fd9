"""``uavtp plan``: the JSON of docs/formats.md §3, defaults from the file, failures as one line
with the right exit status, the picture, and the mission files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from planner import load_scenario
from planner.lattice import Lattice
from uavtp.cli import main
from uavtp.commands.plan import parse_option

ROOT = Path(__file__).resolve().parents[2]
MAZE = str(ROOT / "missions/maze_30.toml")
KEYS = {"algorithm", "seed", "found", "grid_path", "waypoints", "length_m",
        "waypoint_length_m", "cells", "turns", "unsafe_points", "converged_iteration",
        "history", "time_s", "peak_rss_mb"}

WALLED = """
[world]
size = [10, 10]
resolution = 10.0
[[obstacle]]
kind = "box"
min = [40, -10]
max = [50, 100]
[mission]
start = [0.0, 0.0]
goal = [90.0, 90.0]
altitude = 30.0
h_min = 10.0
h_max = 120.0
[planner]
algorithm = "aco-apf"
iterations = 5
"""


def test_plan_json_to_stdout_is_only_the_spec_object(capsys):
    assert main(["plan", MAZE, "--json", "-", "--iterations", "20", "--seed", "4"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert KEYS <= set(out)
    assert out["algorithm"] == "aco-apf" and out["seed"] == 4 and out["found"] is True
    assert len(out["history"]) == 20 and out["unsafe_points"] == 0
    scn = load_scenario(MAZE)
    lat = Lattice(scn.world, scn.constraints)
    path = np.array(out["grid_path"])
    assert lat.check_path(path) is None
    assert out["cells"] == len(path)
    assert out["waypoints"][0] == [0.0, 0.0, 30.0] and out["waypoints"][-1] == [290.0, 290.0,
                                                                                 30.0]
    assert out["length_m"] == pytest.approx(out["history"][-1])
    assert 1 <= out["converged_iteration"] <= 20


def test_the_flight_cost_from_the_file_is_in_the_json_and_the_summary(tmp_path, capsys):
    scn = tmp_path / "flight.toml"
    scn.write_text(WALLED.replace("min = [40, -10]", "min = [40, 20]").replace(
        "iterations = 5", "iterations = 5\ncost = 'flight'"))
    js = tmp_path / "out.json"
    assert main(["plan", str(scn), "--json", str(js), "--quiet"]) == 0
    c = json.loads(js.read_text())["cost"]
    assert c["kind"] == "flight" and c["length_m"] > 0
    assert c["total_m"] == pytest.approx(c["length_m"] + c["turn_m"] + c["climb_m"]
                                         + c["clearance_m"])
    assert f"flight cost {c['total_m']:.1f} m" in capsys.readouterr().out


def test_file_defaults_and_overrides(tmp_path, capsys):
    out = tmp_path / "r.json"
    assert main(["plan", MAZE, "-a", "mmas", "--ants", "7", "--iterations", "3",
                 "--option", "tau_ratio=0.02", "--json", str(out), "--quiet"]) == 0
    r = json.loads(out.read_text())
    assert r["algorithm"] == "mmas" and r["seed"] == 1 and len(r["history"]) == 3
    text = capsys.readouterr().out
    assert "mmas (seed 1): path of" in text and "3 iterations" in text
    # dijkstra takes none of the file's colony settings, and that is fine
    assert main(["plan", MAZE, "-a", "dijkstra", "--json", str(out)]) == 0
    assert json.loads(out.read_text())["history"] == []


def test_no_path_is_exit_1_with_one_line(tmp_path, capsys):
    scn = tmp_path / "walled.toml"
    scn.write_text(WALLED)
    out = tmp_path / "r.json"
    assert main(["plan", str(scn), "--json", str(out)]) == 1
    err = capsys.readouterr().err.strip()
    assert err == "uavtp plan: no path: the goal is not reachable from the start"
    r = json.loads(out.read_text())
    assert r["found"] is False and r["grid_path"] == []


def test_bad_options_are_exit_2(capsys):
    assert main(["plan", MAZE, "--option", "beta"]) == 2
    assert "expected KEY=VALUE" in capsys.readouterr().err
    assert main(["plan", MAZE, "-a", "dijkstra", "--ants", "4"]) == 2
    assert "uavtp plan: --ants 4: dijkstra: takes no options" in capsys.readouterr().err
    assert main(["plan", MAZE, "-o", "rho=2"]) == 2
    assert "uavtp plan: --option rho=2: aco-apf: rho must be in (0, 1]" in \
        capsys.readouterr().err
    assert main(["plan", MAZE, "-a", "nope"]) == 2
    assert capsys.readouterr().err.startswith(
        "uavtp plan: --algorithm 'nope': unknown algorithm (expected one of: aco-apf, ")
    assert main(["plan", MAZE, "--seed", "-1"]) == 2
    assert capsys.readouterr().err == "uavtp plan: --seed must be in [0, 4294967295], got -1\n"


def test_a_bad_planner_option_in_the_file_is_one_line_exit_2(tmp_path, capsys):
    scn = tmp_path / "x.toml"
    for line, reason in (("alpha = 30", "planner.alpha: must be in [0, 20] (got 30)"),
                         ("ants = 1.5", "planner.ants: must be an integer (got 1.5)"),
                         ("elite = 2.0", "planner.elite: unknown option of 'aco-apf' "
                                         "(expected one of: M, Q, a, alpha,")):
        scn.write_text(WALLED.replace("iterations = 5", line))
        assert main(["plan", str(scn)]) == 2
        err = capsys.readouterr().err
        assert err.startswith(f"uavtp plan: {scn}: {reason}") and err.count("\n") == 1, err


def test_another_algorithm_keeps_only_the_file_options_it_has(tmp_path):
    from planner import plan_scenario
    from planner.api import get_algorithm, make_params, option_names

    scn = tmp_path / "open.toml"
    scn.write_text(WALLED.replace("min = [40, -10]", "min = [40, 20]").replace(
        "iterations = 5", "iterations = 3\nants = 6\neps = 0.3"))
    s = load_scenario(scn)
    assert "eps" not in option_names("aco")
    r = plan_scenario(s, "aco", seed=2)  # aco has no eps: the file's is left out
    assert r.found and len(r.history) == 3 and "heuristic" not in r.stats
    assert r.stats["reached"] + r.stats["capped"] + r.stats["exhausted"] <= 6 * 3
    _, cls = get_algorithm(s.planner.algorithm)  # the file's own algorithm has it
    assert make_params(cls, s.planner.as_options(), s.planner.algorithm).eps == 0.3
    assert plan_scenario(s).found
    assert plan_scenario(s, "astar").found  # and no option at all


def test_parse_option_types():
    assert parse_option("ants=12") == ("ants", 12)
    assert parse_option("rho=0.25") == ("rho", 0.25)
    assert parse_option("shortcut=False") == ("shortcut", False)
    assert parse_option("M=none") == ("M", None)
    assert parse_option(" heuristic = paper ") == ("heuristic", "paper")


def test_plot_plan_and_wpl(tmp_path, capsys):
    from flight.mission import NAV_WAYPOINT
    from flight.plan_file import read_plan
    from flight.wpl import read_wpl

    png, plan, wpl, js = (tmp_path / n for n in ("p.png", "m.plan", "m.wpl", "r.json"))
    assert main(["plan", MAZE, "--iterations", "10", "--plot", str(png), "--plan", str(plan),
                 "--wpl", str(wpl), "--json", str(js)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    r = json.loads(js.read_text())
    for mission in (read_plan(plan), read_wpl(wpl)):
        wps = [it for it in mission.items if it.command == NAV_WAYPOINT]
        assert len(wps) == len(r["waypoints"])
        assert all(it.z == pytest.approx(30.0) for it in wps)


def test_a_fixed_wing_plan_reports_its_turn_radius(tmp_path, capsys):
    out = tmp_path / "p.json"
    assert main(["plan", str(ROOT / "missions/fixed_wing_valley.toml"), "-q", "--json",
                 str(out)]) == 0
    shaping = json.loads(out.read_text())["shaping"]
    # R = v^2 / (g tan 30 deg) at the scenario's 40 m/s cruise
    assert shaping["radius_m"] == pytest.approx(40.0**2 / (9.80665 * np.tan(np.radians(30))),
                                                abs=1e-3)
    assert shaping["feasible"] and shaping["findings"] == []
    assert "fixed-wing: turn radius 282.6 m" in capsys.readouterr().out


CLIMB = """
[world]
size = [8, 3, 12]
resolution = 100.0
[mission]
start = [0.0, 100.0, 100.0]
goal = [300.0, 100.0, 1000.0]
h_min = 50.0
h_max = 1100.0
v_max = 45.0
d_min = 0.0
vehicle = "fixed-wing"
cruise_speed = 40.0
[planner]
algorithm = "dijkstra"
"""


def test_a_climb_the_aircraft_cannot_make_is_not_flyable_and_writes_no_mission(tmp_path,
                                                                               capsys):
    scn, js, plan = tmp_path / "climb.toml", tmp_path / "p.json", tmp_path / "m.plan"
    scn.write_text(CLIMB)
    assert main(["plan", str(scn), "--json", str(js), "--plan", str(plan)]) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"uavtp plan: {scn}: fixed-wing: leg 0: climb angle ")
    assert err.endswith("; no mission written\n") and err.count("\n") == 1
    assert not plan.exists()
    shaping = json.loads(js.read_text())["shaping"]
    assert not shaping["feasible"] and shaping["findings"][0]["code"] == "climb-angle"
