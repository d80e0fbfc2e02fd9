"""`uavtp check`: the feasibility report on the command line (SPEC §3)."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace

import pytest

from flight.mission import from_plan
from flight.plan_file import write_plan
from planner import plan_scenario
from tests.flight.helpers import PAPER_3D, QGC, ROOT, paper_3d
from uavtp.cli import main


@pytest.fixture(scope="module")
def plans(tmp_path_factory):
    d = tmp_path_factory.mktemp("plans")
    scn = paper_3d()
    good = from_plan(plan_scenario(scn, "astar"), scn)  # planned with the margin
    write_plan(good, d / "good.plan")
    items = list(good.items)
    items[4] = replace(items[4], z=230.0)  # above h_max = 200
    items[1] = replace(items[1], param2=14.0)  # faster than v_max = 12
    write_plan(replace(good, items=tuple(items)), d / "bad.plan")
    return d


def test_feasible_mission_exits_0(plans, capsys):
    assert main(["check", str(plans / "good.plan"), "--scenario", str(PAPER_3D)]) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[-1] == "feasible (0 errors, 0 warnings)"
    assert "9 mission items, 14 fence items, 0 rally points (multirotor)" in out


def test_infeasible_mission_exits_1_with_spec_json(plans, tmp_path, capsys):
    js = tmp_path / "report.json"
    rc = main(["check", str(plans / "bad.plan"), "--scenario", str(PAPER_3D), "--json", str(js)])
    assert rc == 1
    report = json.loads(js.read_text())
    assert set(report) == {"feasible", "findings", "flight_time_s"}
    assert report["feasible"] is False
    keys = {"item", "severity", "code", "constraint", "message"}
    assert all(keys <= set(f) <= keys | {"by"} for f in report["findings"])
    got = [(f["item"], f["severity"], f["code"]) for f in report["findings"]]
    assert (1, "error", "speed") in got and (4, "error", "altitude-high") in got
    assert "item 4: the leg to item 4 reaches 230 m, above h_max 200 m" in \
        [f["message"] for f in report["findings"]]
    out = capsys.readouterr().out
    assert "NOT feasible: " in out and "item 1: speed 14 m/s exceeds v_max 12 m/s" in out


def test_json_to_stdout_is_the_only_output(plans, capsys):
    assert main(["check", str(plans / "good.plan"), "--json", "-"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["feasible"] is True and report["findings"] == []
    assert report["flight_time_s"] > 100  # the predicted flight, climb to landing


def test_vehicle_option_and_wpl_input(plans, capsys):
    rc = main(["check", str(plans / "good.plan"), "--scenario", str(PAPER_3D),
               "--vehicle", "fixed-wing", "--json", "-"])
    codes = {f["code"] for f in json.loads(capsys.readouterr().out)["findings"]}
    # flown by the c172x: below its 28 m/s minimum airspeed, and its climbs, turns and
    # landing are the aircraft's
    assert rc == 1 and {"speed-stall", "climb-angle", "landing-slope"} <= codes
    # Mission Planner's file starts with a waypoint, not a takeoff: PX4 (MIS_TKO_LAND_REQ 0)
    # takes off first and flies it
    assert main(["check", str(QGC / "MissionPlanner.waypoints"), "--json", "-"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert [(f["item"], f["code"]) for f in report["findings"]] == [(4, "no-landing")]


@pytest.mark.parametrize("text,expect", [
    ("{", "not valid JSON"),
    ('{"fileType": "Plan", "version": 2}', "version: unsupported version 2"),
    ('{"fileType": "Plan", "version": 1}', "mission: missing key"),
])
def test_bad_files_exit_2_with_one_line(tmp_path, capsys, text, expect):
    p = tmp_path / "bad.plan"
    p.write_text(text)
    assert main(["check", str(p)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"uavtp check: {p}: ") and expect in err


def test_bad_options_exit_2(plans, tmp_path, capsys):
    assert main(["check", str(plans / "good.plan"), "--scenario", str(tmp_path / "no.toml")]) == 2
    assert "no such file" in capsys.readouterr().err
    assert main(["check", str(plans / "good.plan"), "--bank", "95"]) == 2
    assert main(["check", str(tmp_path / "none.plan")]) == 2
    assert main(["check", str(plans / "good.plan"), "--json",
                 str(tmp_path / "nodir" / "r.json")]) == 2


def test_real_process_prints_no_traceback(tmp_path):
    p = tmp_path / "nan.plan"
    p.write_text((QGC / "simple_square.plan").read_text().replace("47.398742", "NaN", 1))
    r = subprocess.run([sys.executable, "-m", "uavtp", "check", str(p)], cwd=ROOT,
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.splitlines() == [f"uavtp check: {p}: not valid JSON: NaN is not a JSON "
                                     "value (QGroundControl writes null)"]
