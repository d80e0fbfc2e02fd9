"""Planner limits: ``uavtp plan --timeout`` stops cleanly (one line, exit 1, nothing
written); worlds too large for memory are refused before they are built, with the estimate;
an unreachable goal is answered "no path" without running the search."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from uavtp.cli import main

ROOT = Path(__file__).resolve().parents[2]
MAZE_100 = str(ROOT / "missions" / "maze_100.toml")


def test_timeout_stops_the_planner_with_one_line_and_writes_nothing(tmp_path, capsys):
    out = {k: tmp_path / f"o.{k}" for k in ("json", "plan", "wpl")}
    # 100 000 iterations would take many minutes: only the timeout can end this run
    rc = main(["plan", MAZE_100, "-q", "--iterations", "100000", "--timeout", "1",
               "--json", str(out["json"]), "--plan", str(out["plan"]), "--wpl",
               str(out["wpl"])])
    err = capsys.readouterr().err
    assert rc == 1 and err.count("\n") == 1
    assert err.startswith(f"uavtp plan: {MAZE_100}: aco-apf: no plan within --timeout 1 s")
    if "had done" in err:  # the planner was stopped at a progress report
        done, total = (int(v) for v in err.split("had done ")[1].split(" steps")[0]
                       .split(" of "))
        assert 0 < done < total == 100000
    assert not any(p.exists() for p in out.values())


def test_a_generous_timeout_changes_nothing(capsys):
    assert main(["plan", MAZE_100, "--json", "-", "--iterations", "5", "--timeout", "600"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["found"] and len(res["history"]) == 5


@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf"])
def test_a_bad_timeout_is_one_line_and_exit_2(capsys, value):
    assert main(["plan", MAZE_100, "--timeout", value]) == 2
    err = capsys.readouterr().err
    assert err == f"uavtp plan: --timeout must be a number of seconds > 0, got {value}\n"


def _child(args: list[str]) -> tuple[int, str, float]:
    """``uavtp ARGS`` in a fresh interpreter: exit status, stderr, and its peak RSS (MB)."""
    # VmHWM, not getrusage's ru_maxrss: Linux carries ru_maxrss across exec, so a child
    # spawned by a large pytest process would report the parent's peak as its own
    code = ("import re, sys\nfrom uavtp.cli import main\nrc = main(sys.argv[1:])\n"
            "hwm = re.search(r'VmHWM:\\s+(\\d+)', open('/proc/self/status').read())[1]\n"
            "print(int(hwm) / 1024, file=sys.stderr)\nsys.exit(rc)\n")
    p = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True,
                       timeout=120, cwd=ROOT)
    lines = p.stderr.strip().splitlines()
    return p.returncode, "\n".join(lines[:-1]), float(lines[-1])


@pytest.mark.parametrize("world, start, files, message", [
    ('size = [5000, 5000]\nresolution = 1.0', "[0, 0]", {},
     "world.size: 2.5e+07 nodes exceed the limit of 20,000,000 (would need about 1.0 GB)"),
    ('size = [1000, 1000, 100]\nresolution = 1.0', "[0, 0, 1]", {},
     "world.size: 1e+08 nodes exceed the limit of 20,000,000 (would need about 4.0 GB)"),
    ('map = "v.3dmap"\nresolution = 1.0', "[0, 0, 1]",
     {"v.3dmap": "rev_voxel 1000 1000 100\n0 0 0\n"},
     "world.map: 1e+08 nodes exceed the limit of 20,000,000 (would need about 4.0 GB)"),
])
def test_a_world_too_large_is_refused_up_front_with_the_estimate(tmp_path, world, start,
                                                                 files, message):
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    path = tmp_path / "big.toml"
    path.write_text(f"[world]\n{world}\n[mission]\nstart = {start}\ngoal = {start}\n")
    for cmd in ("world", "plan"):
        rc, err, rss_mb = _child([cmd, str(path)])
        assert rc == 2 and err == f"uavtp {cmd}: {path}: {message}; use a coarser resolution"
        assert rss_mb < 400  # the world itself would need gigabytes


WALL = """
[world]
size = [400, 400]
resolution = 1.0
[[obstacle]]
kind = "box"
min = [200, -1]
max = [201, 400]
[mission]
start = [10.0, 10.0]
goal = [390.0, 390.0]
altitude = 20.0
[planner]
algorithm = "aco-apf"
iterations = 100000
"""


@pytest.mark.parametrize("algorithm", ["aco-apf", "astar", "rrt"])
def test_an_unreachable_goal_is_no_path_without_searching(tmp_path, capsys, algorithm):
    path = tmp_path / "wall.toml"
    path.write_text(WALL)
    out = tmp_path / "r.json"
    rc = main(["plan", str(path), "-a", algorithm, "-q", "--json", str(out), "--timeout",
               "60"])
    err = capsys.readouterr().err
    assert rc == 1 and err == "uavtp plan: no path: the goal is not reachable from the start\n"
    res = json.loads(out.read_text())
    # the connectivity check answered: no iteration of the 100 000 ran, nothing was expanded
    assert res["found"] is False and res["history"] == [] and res["grid_path"] == []
