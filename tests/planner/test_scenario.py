"""Scenario files: every bad input is one line naming the key, exit status 2 (issue 2)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from planner import load_scenario
from planner.errors import ScenarioError
from uavtp.cli import main

ROOT = Path(__file__).resolve().parents[2]

GOOD = """
[world]
origin = { lat = 47.397742, lon = 8.545594, alt = 488.0 }
size = [25, 25, 15]
resolution = 10.0
[[obstacle]]
kind = "box"
min = [50, 60, 0]
max = [90, 110, 120]
[[obstacle]]
kind = "cylinder"
center = [150, 150]
radius = 25
z = [0, 100]
[[obstacle]]
kind = "hill"
center = [120, 40]
height = 80
sigma = 30
[mission]
start = [0, 150, 10]
goal = [240, 70, 10]
h_min = 5.0
h_max = 140.0
v_max = 12.0
d_min = 5.0
vehicle = "multirotor"
cruise_speed = 10.0
[planner]
algorithm = "aco-apf"
seed = 1
ants = 80
"""


def write(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def test_good_scenario_loads(tmp_path):
    s = load_scenario(write(tmp_path, GOOD))
    assert s.world.shape == (25, 25, 15)
    assert s.start_node == (0, 15, 1) and s.goal_node == (24, 7, 1)
    assert s.mission.d_min == 5.0 and s.planner.options == {"ants": 80}
    assert (s.planner.algorithm, s.planner.seed) == ("aco-apf", 1)
    assert len(s.world.obstacles) == 3


BAD = [
    # (edit of GOOD, key expected in the message, words expected in the reason)
    (lambda t: t.replace("resolution = 10.0\n", ""), "world.resolution", "missing key"),
    (lambda t: t.replace("resolution = 10.0", 'resolution = "ten"'), "world.resolution",
     "must be a number"),
    (lambda t: t.replace("resolution = 10.0", "resolution = -1.0"), "world.resolution", "> 0"),
    (lambda t: t.replace("v_max = 12.0", "v_max = nan"), "mission.v_max", "finite"),
    (lambda t: t.replace("h_min = 5.0", "h_min = 150.0"), "mission.h_min", "below h_max"),
    (lambda t: t.replace("start = [0, 150, 10]", "start = [70, 80, 10]"), "mission.start",
     "inside obstacle #1 (box)"),
    (lambda t: t.replace("goal = [240, 70, 10]", "goal = [260, 70, 10]"), "mission.goal",
     "outside the world"),
    (lambda t: t.replace('kind = "box"', 'kind = "pyramid"'), "obstacle #1.kind",
     "unknown obstacle kind"),
    (lambda t: t.replace("resolution = 10.0", 'resolution = 10.0\nmap = "nope.3dmap"'),
     "world.map", "does not exist"),
    (lambda t: t.replace("size = [25, 25, 15]", "size = [100000, 100000, 1]"), "world.size",
     "exceed the limit"),
    (lambda t: t.replace("cruise_speed = 10.0", "cruise_speed = 15.0"), "mission.cruise_speed",
     "exceeds v_max"),
    (lambda t: t.replace("start = [0, 150, 10]", "start = [0, 150]"), "mission.start",
     "must have 3 values"),
    (lambda t: t.replace("start = [0, 150, 10]", "start = [3, 150, 10]"), "mission.start",
     "not on a lattice node"),
    (lambda t: t.replace("start = [0, 150, 10]", "start = [0, 150, 0]"), "mission.start",
     "inside obstacle #3 (hill)"),
    (lambda t: t.replace("goal = [240, 70, 10]", "goal = [240, 70, 140]").replace(
        "h_max = 140.0", "h_max = 130.0"), "mission.goal", "above h_max"),
    (lambda t: t.replace("start = [0, 150, 10]", "start = [40, 80, 20]").replace(
        "d_min = 5.0", "d_min = 15.0"), "mission.start",
     "only 10 m from obstacle #1 (box), d_min is 15 m"),
    (lambda t: t.replace("max = [90, 110, 120]", "max = [40, 110, 120]"),
     "obstacle #1 (box).max[0]", "must be >= min[0]"),
    (lambda t: t.replace("radius = 25", "radius = -25"), "obstacle #2 (cylinder).radius", "> 0"),
    (lambda t: t.replace("sigma = 30", "sigma = 30\ncolour = 'red'"), "obstacle #3 (hill).colour",
     "unknown key"),
    (lambda t: t.replace("[mission]", "[misison]"), "misison", "unknown key"),
    (lambda t: t.replace('vehicle = "multirotor"', 'vehicle = "blimp"'), "mission.vehicle",
     "must be one of"),
    (lambda t: t.replace("size = [25, 25, 15]", "size = [25, 25.5, 15]"), "world.size[1]",
     "must be an integer"),
    (lambda t: t.replace("ants = 80", "ants = 0"), "planner.ants", "must be >= 1 (got 0)"),
    (lambda t: t.replace("ants = 80", "alpha = 30"), "planner.alpha",
     "must be in [0, 20] (got 30)"),
    (lambda t: t.replace("ants = 80", "ants = 'many'"), "planner.ants",
     "must be an integer (got 'many')"),
    (lambda t: t.replace("ants = 80", "heuristic = 'straight'"), "planner.heuristic",
     "must be one of detour, paper (got 'straight')"),
    (lambda t: t.replace("ants = 80", "a = 0.5"), "planner.a", "a + b = 1"),
    (lambda t: t.replace("ants = 80", "Q = inf"), "planner.Q", "must be finite"),
    (lambda t: t.replace("ants = 80", "k_add = 1.0").replace('"aco-apf"', '"aco"'),
     "planner.k_add", "unknown option of 'aco' (expected one of: Q, alpha, ants, beta,"),
    (lambda t: t.replace('"aco-apf"', '"astar"'), "planner.ants",
     "unknown option of 'astar' (it takes none)"),
    (lambda t: t.replace('"aco-apf"', '"aco-afp"'), "planner.algorithm",
     "unknown algorithm 'aco-afp' (expected one of: aco-apf, aco,"),
    (lambda t: t.replace("[mission]", "[mission]\naltitude = 30.0"), "mission.altitude",
     "only for 2-D"),
    (lambda t: t.replace("lat = 47.397742", "lat = 97.0"), "world.origin.lat", "<= 90"),
    (lambda t: t + "seed = 2\n", "", "invalid TOML: Cannot overwrite a value"),
]


@pytest.mark.parametrize("edit, key, reason", BAD, ids=[b[1] + ":" + b[2] for b in BAD])
def test_bad_scenario_gives_one_line_naming_the_key(tmp_path, capsys, edit, key, reason):
    text = edit(GOOD)
    assert text != GOOD
    path = write(tmp_path, text)
    assert main(["world", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert f"{path}: {key}" in err
    assert reason in err, err


def test_planner_options_are_those_of_the_named_algorithm(tmp_path):
    text = GOOD.replace("ants = 80", "ants = 12\nalpha = 2\nheuristic = 'paper'\n"
                                     "merge = 'exact'\ncost = 'flight'")
    s = load_scenario(write(tmp_path, text))
    assert s.planner.options == {"ants": 12, "alpha": 2.0, "heuristic": "paper",
                                 "merge": "exact", "cost": "flight"}
    # a whole number for a real option reads as a float, as alpha and beta always did
    assert type(s.planner.options["alpha"]) is float and type(s.planner.options["ants"]) is int
    assert s.planner.as_options() == s.planner.options
    no_table = load_scenario(write(tmp_path, GOOD.split("[planner]")[0], "bare.toml"))
    assert (no_table.planner.algorithm, no_table.planner.seed) == ("aco-apf", 1)
    assert no_table.planner.options == {}


def test_invalid_toml_and_missing_file_and_not_a_text(tmp_path, capsys):
    assert main(["world", str(tmp_path / "none.toml")]) == 2
    assert "no such file" in capsys.readouterr().err
    p = write(tmp_path, "[world\nsize=")
    assert main(["world", str(p)]) == 2
    assert "invalid TOML" in capsys.readouterr().err
    b = tmp_path / "bin.toml"
    b.write_bytes(b"\xff\xfe\x00garbage")
    assert main(["world", str(b)]) == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_no_traceback_from_the_real_command(tmp_path):
    p = write(tmp_path, GOOD.replace("h_min = 5.0", "h_min = 500.0"))
    r = subprocess.run([sys.executable, "-m", "uavtp", "world", str(p)], capture_output=True,
                       text=True, cwd=ROOT, timeout=60)
    assert r.returncode == 2
    assert r.stderr.strip() == f"uavtp world: {p}: mission.h_min: must be below h_max " \
                               f"(500 >= 140)"
    assert "Traceback" not in r.stderr and r.stdout == ""


def test_two_d_scenario_with_map_file_and_default_altitude(tmp_path):
    (tmp_path / "m.map").write_text("type octile\nheight 3\nwidth 4\nmap\n....\n.@@.\n....\n")
    p = write(tmp_path, """
[world]
resolution = 5.0
map = "m.map"
[mission]
start = [0, 0]
goal = [15, 10]
""")
    s = load_scenario(p)
    assert s.world.shape == (4, 3) and s.world.altitude == 20.0
    assert s.world.occupied[1, 1] and s.world.occupied[2, 1] and s.world.occupied.sum() == 2
    with pytest.raises(ScenarioError, match="does not match the map"):
        load_scenario(write(tmp_path, p.read_text().replace("map =", "size = [3, 3]\nmap =")))


def test_shipped_missions_load_and_connect():
    from planner.api import reachable
    from planner.lattice import Lattice

    for f in sorted((ROOT / "missions").glob("*.toml")):
        s = load_scenario(f)
        lat = Lattice(s.world, s.constraints)
        assert reachable(lat, s.start_node, s.goal_node), f.name


def test_paper_3d_matches_the_paper_layout():
    s = load_scenario(ROOT / "missions/paper_3d.toml")
    assert s.world.shape == (25, 25, 15)
    assert s.start_node == (0, 15, 1) and s.goal_node == (24, 7, 1)
    # the straight line from start to goal is blocked
    a, b = np.array(s.mission.start), np.array(s.mission.goal)
    assert not s.world.segment_is_clear(a, b, s.mission.d_min)
