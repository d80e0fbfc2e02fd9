"""The CI slice of the fuzzing campaign (reliability/fuzz.py): a few hundred generated inputs per
run, with a fixed seed, must give no crash, no hang and no invalid mission accepted; and the
campaign's own checks must catch what they claim to catch."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest

from flight import mission as fm
from reliability import fuzz
from reliability.endpoint_target import base_mission, endpoint_scenario
from reliability.invariants import mission_violations, stored_violations
from reliability.outcomes import Tally, judge
from reliability.pipeline import exit_status, plan_status

SLICE = {"scenario": 100, "map": 40, "plan": 120, "wpl": 90, "mavlink": 80,
         "mavlink-signed": 30}


@pytest.fixture(scope="module")
def tallies():
    from flight.link import quiet_mavsdk_logs

    quiet_mavsdk_logs()
    return fuzz.campaign(SLICE, seed=11)


@pytest.mark.parametrize("target", list(SLICE))
def test_no_crash_no_hang_no_invalid_mission(tallies, target):
    t = tallies[target]
    assert t.tried == SLICE[target]
    assert (t.counts["crash"], t.counts["hang"], t.counts["invalid"]) == (0, 0, 0), t.examples
    # the generator reaches both sides of the loaders: some inputs pass, some are refused
    # (with signing on, only unsigned heartbeats can pass)
    assert t.counts["clean"] > 0 and (t.counts["accepted"] > 0 or target == "mavlink-signed")


def test_signing_refuses_and_counts_the_unsigned_streams(tallies):
    notes = tallies["mavlink-signed"].notes
    assert notes["refused unsigned"] > 0.5 * notes["datagrams"] > 0
    assert notes["refused unsigned"] + notes["frames handled"] <= notes["datagrams"]


def test_the_table_counts_every_input(tallies):
    rows = fuzz.table(tallies)
    total = rows[-1].split()
    assert total[0] == "total" and int(total[1]) == sum(SLICE.values())
    assert total[4:7] == ["0", "0", "0"]  # crashes, hangs, invalid accepted


def test_the_mission_checks_catch_what_mavlink_cannot_carry():
    scn = endpoint_scenario()
    m = base_mission(scn)
    assert mission_violations(m) == []
    wp = m.items[2]
    for bad, why in ((replace(wp, x=2**31), "out of range"),
                     (replace(wp, param1=float("inf")), "has no float32"),
                     (replace(wp, command=70000), "cannot be sent"),
                     (replace(wp, current=3), "current 3"),
                     (replace(wp, seq=7), "seq 7")):
        items = m.items[:2] + (bad,) + m.items[3:]
        found = mission_violations(fm.Mission(m.home, items))
        assert any(why in f for f in found), (why, found)


def test_the_stored_mission_checks_catch_a_waypoint_in_the_building():
    from sim.vehicle import GeoFrame

    scn = endpoint_scenario()
    m = base_mission(scn)
    assert stored_violations(scn, m.home, fm.MISSION, m.items) == []
    lat, lon, _ = GeoFrame(scn.world.origin).geodetic(120.0, 70.0, 0.0)  # inside the box
    inside = replace(m.items[2], x=round(lat * 1e7), y=round(lon * 1e7))
    high = replace(m.items[3], z=80.0)
    items = m.items[:2] + (inside, high) + m.items[4:]
    found = stored_violations(scn, m.home, fm.MISSION, items)
    assert "item 2: closer than d_min to an obstacle" in found
    assert "item 3: altitude 80 outside the band" in found
    assert any(f.startswith("stored despite: ") for f in found)


def test_a_crashing_loader_is_counted_not_raised():
    t = Tally("x")
    judge(lambda: [][1], t, b"")
    judge(lambda: ["bad"], t, b"")
    judge(lambda: [], t, b"")

    def two_lines():
        raise fm.MissionBuildError("one\ntwo")

    judge(two_lines, t, b"")
    assert t.counts == {"crash": 2, "invalid": 1, "accepted": 1}
    assert t.examples[0]["detail"].startswith("IndexError")


def test_a_hang_is_cut_off_at_the_limit():
    import time

    t = Tally("x")
    judge(lambda: time.sleep(5), t, b"", limit=0.2)
    assert t.counts["hang"] == 1 and t.max_s < 1.0


WALLED = """[world]
size = [20, 20]
resolution = RESOLUTION

[[obstacle]]
kind = "polygon"
vertices = [[40, -5], [50, -5], [50, 105], [40, 105]]

[mission]
start = [0, 50]
goal = [GOAL_X, 50]
altitude = 20.0
"""


def test_the_command_line_exits_as_the_campaign_expects(tmp_path):
    """The campaign plans through the library (reliability.pipeline), not the command line:
    ``python -m uavtp plan`` must give the same exit status on the same files (a path, no
    path, a bad file), and for the bad file one line, no traceback, nothing written."""
    root = Path(__file__).resolve().parents[2]
    files = {"path": ("5.0", "30"), "no path": ("5.0", "95"), "bad file": ("nan", "30")}
    for name, (resolution, goal_x) in files.items():
        scenario = tmp_path / f"{name}.toml"
        scenario.write_text(WALLED.replace("RESOLUTION", resolution).replace("GOAL_X", goal_x))
        cli_json, lib_json = tmp_path / f"{name}.cli.json", tmp_path / f"{name}.lib.json"
        p = subprocess.run([sys.executable, "-m", "uavtp", "plan", str(scenario), "-a", "astar",
                            "-q", "--json", str(cli_json)], cwd=root, capture_output=True,
                           text=True, timeout=120)
        expected = plan_status(scenario, "astar", json_path=lib_json)
        assert (p.returncode, expected) == ({"path": 0, "no path": 1, "bad file": 2}[name],) * 2
        if name == "bad file":
            assert p.stderr.startswith("uavtp plan: ") and p.stderr.count("\n") == 1, p.stderr
            assert "Traceback" not in p.stderr and not cli_json.exists()
        else:
            cli, lib = json.loads(cli_json.read_text()), json.loads(lib_json.read_text())
            assert cli["found"] == lib["found"] == (name == "path")
            assert cli["grid_path"] == lib["grid_path"]


def test_a_command_error_of_more_than_one_line_is_a_crash():
    t = Tally("x")
    for message in ("one", "one\ntwo"):
        judge(lambda m=message: [f"exit {exit_status(fm.MissionBuildError(m))}"], t, b"")
    assert t.counts == {"invalid": 1, "crash": 1}  # one line: its status came back
