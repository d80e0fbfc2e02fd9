"""`uavtp demo`: the bundled scenario planned, written, checked, uploaded with MAVSDK, flown
through the endpoint, recorded and replayed, from any folder, into ./uavtp-demo."""

from __future__ import annotations

import contextlib
import io
import json
import re
from pathlib import Path

import pytest

from flight.mission_protocol import mavutil
from flight.plan_file import read_plan
from flight.wpl import read_wpl
from uavtp.cli import main

FILES = ["plan.json", "plan.png", "mission.plan", "mission.waypoints", "feasibility.json",
         "flight.tlog", "flight.json", "replay.json", "flight.png"]


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    """One real demo run (20 ACO iterations instead of the file's 400: the path of the
    paper_3d map is found at iteration 1 either way), in a folder that is not the repo's."""
    cwd = tmp_path_factory.mktemp("elsewhere")
    mp = pytest.MonkeyPatch()
    mp.chdir(cwd)
    buf = io.StringIO()
    try:
        with contextlib.redirect_stdout(buf):
            rc = main(["demo", "--iterations", "20", "--quiet"])
    finally:
        mp.undo()
    return rc, buf.getvalue().splitlines(), cwd / "uavtp-demo"


def test_demo_passes_and_writes_everything_in_the_default_folder(demo):
    rc, out, d = demo
    assert rc == 0
    assert out[-1].startswith("PASS (") and out[0].startswith("uavtp demo: paper_3d.toml")
    assert sorted(p.name for p in d.iterdir()) == sorted(FILES)
    for png in ("plan.png", "flight.png"):
        assert (d / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert str(Path("uavtp-demo") / png) in out[-2]  # the pictures line names them


def test_demo_report_numbers_are_the_files_numbers(demo):
    _, out, d = demo
    text = "\n".join(out)
    plan = json.loads((d / "plan.json").read_text())
    flight = json.loads((d / "flight.json").read_text())
    rep = json.loads((d / "replay.json").read_text())
    assert plan["found"] and plan["algorithm"] == "aco-apf" and len(plan["history"]) == 20
    assert f"{plan['waypoint_length_m']:.1f} m to fly" in text
    assert f"{plan['length_m']:.1f} m grid path" in text
    n = len(plan["waypoints"]) + 3  # takeoff, speed, the waypoints, land
    assert f"items {n}/{n}, {flight['sim_time_s']:.1f} s flown" in text
    assert re.search(rf"\({flight['speedup']:.0f}x real time\)", text)
    assert f"min clearance {rep['min_clearance_m']:.2f} m (d_min 10 m)" in text
    assert json.loads((d / "feasibility.json").read_text())["feasible"] is True
    # the flight (MAVSDK through the endpoint) and its replay from the tlog agree
    assert flight["link"] == "mavsdk" and flight["ground_station"]["client"] == "mavsdk"
    assert flight["ground_station"]["landed"] is True
    for k in ("completed", "crashed", "items_reached", "items_total", "violations"):
        assert rep[k] == flight[k], k
    assert rep["items_reached"] == n and rep["completed"] and rep["violations"] == []
    assert rep["min_clearance_m"] == pytest.approx(flight["min_clearance_m"], abs=0.05)
    assert rep["min_clearance_m"] > 10.0  # d_min
    assert len(rep["legs"]) == n - 1


def test_demo_mission_files_hold_the_planned_mission(demo):
    _, _, d = demo
    plan = read_plan(d / "mission.plan")
    wpl = read_wpl(d / "mission.waypoints")
    n = len(json.loads((d / "plan.json").read_text())["waypoints"]) + 3  # takeoff, speed, land
    assert [it.command for it in plan.items] == (
        [mavutil.mavlink.MAV_CMD_NAV_TAKEOFF, mavutil.mavlink.MAV_CMD_DO_CHANGE_SPEED]
        + [mavutil.mavlink.MAV_CMD_NAV_WAYPOINT] * (n - 3) + [mavutil.mavlink.MAV_CMD_NAV_LAND])
    assert len(plan.fence) == 14 and plan.vehicle == "multirotor"
    assert [it.command for it in wpl.items] == [it.command for it in plan.items]
    assert [(it.x, it.y) for it in wpl.items] == [(it.x, it.y) for it in plan.items]
    log = mavutil.mavlogfile(str(d / "flight.tlog"))
    reached, uploaded = [], 0
    while (m := log.recv_msg()) is not None:
        if m.get_type() == "MISSION_ITEM_REACHED":
            reached.append(m.seq)
        elif m.get_type() == "MISSION_ITEM_INT" and m.get_srcSystem() != 1:
            uploaded += 1
    log.close()
    assert reached == list(range(n)) and uploaded == n + 14  # mission and fence, by MAVSDK


def test_demo_out_must_be_a_folder(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["demo", "--out", str(f), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "is not a folder" in err[0]
    assert main(["demo", "--iterations", "0", "--out", str(tmp_path / "d")]) == 2
    assert "--iterations must be at least 1" in capsys.readouterr().err
    assert not (tmp_path / "d").exists()
