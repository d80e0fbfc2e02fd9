"""``--params FILE`` of ``uavtp serve`` and ``uavtp check``: a QGroundControl ``.params`` file
sets the vehicle's PX4 parameters; a malformed one is one line and exit 2."""

from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
import time

import pytest

from flight.mission import from_plan
from flight.mission_protocol import connect
from flight.params_file import parse_params
from flight.plan_file import write_plan
from planner import plan_scenario
from planner.errors import UserError
from tests.flight.helpers import PAPER_3D, ROOT, paper_3d
from uavtp.cli import main

# as QGroundControl saves them (tabs; a camera's row and a parameter we do not simulate)
QGC_PARAMS = """# Onboard parameters for Vehicle 1
#
# Stack: PX4 Pro
# Vehicle: Multi-Rotor
#
# Vehicle-Id\tComponent-Id\tName\tValue\tType
1\t1\tNAV_ACC_RAD\t100.000000000000000000\t9
1\t1\tMIS_TKO_LAND_REQ\t2\t6
1\t1\tBAT1_N_CELLS\t4\t6
1\t100\tCAM_MODE\t1\t6
"""


@pytest.fixture(scope="module")
def good_plan(tmp_path_factory):
    path = tmp_path_factory.mktemp("params") / "good.plan"
    scn = paper_3d()
    write_plan(from_plan(plan_scenario(scn, "astar"), scn), path)
    return path


def test_the_file_is_read_as_qgc_writes_it():
    p = parse_params(QGC_PARAMS)
    assert p.values == {"NAV_ACC_RAD": 100.0, "MIS_TKO_LAND_REQ": 2}
    assert p.ignored == ["BAT1_N_CELLS"]


@pytest.mark.parametrize("row, expect", [
    ("1\t1\tNAV_ACC_RAD\t2.0", "line 1: expected 5 fields"),
    ("1\t1\tNAV_ACC_RAD\tfar\t9", "line 1: NAV_ACC_RAD: 'far' is not a number"),
    ("1\t1\tNAV_ACC_RAD\t-3\t9", "line 1: NAV_ACC_RAD -3 is outside 0.05..200"),
    ("1\t1\tNAV_ACC_RAD\tnan\t9", "line 1: NAV_ACC_RAD: nan is not a number"),
    ("1\t1\tMIS_TKO_LAND_REQ\t1\t9", "MIS_TKO_LAND_REQ has type 9; PX4's MIS_TKO_LAND_REQ "
                                     "is INT32 (6)"),
    ("1\t1\tMIS_TKO_LAND_REQ\t1.5\t6", "is an integer parameter"),
    ("x\t1\tNAV_ACC_RAD\t2\t9", "SYSID, COMPID and TYPE must be whole numbers"),
    ("1\t1\tNAV_ACC_RAD\t2\t9\n1\t1\tNAV_ACC_RAD\t3\t9", "line 2: NAV_ACC_RAD is set twice"),
])
def test_malformed_rows_are_named(row, expect):
    with pytest.raises(UserError, match="^f.params: ") as e:
        parse_params(row, "f.params")
    assert expect in str(e.value) and "\n" not in str(e.value)


@pytest.mark.parametrize("command", ["serve", "check"])
def test_a_malformed_file_is_one_line_and_exit_2(tmp_path, capsys, good_plan, command):
    bad = tmp_path / "bad.params"
    bad.write_text("1\t1\tNAV_ACC_RAD\tfar\t9\n")
    args = [str(PAPER_3D)] if command == "serve" else [str(good_plan)]
    assert main([command, *args, "--params", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"uavtp {command}: {bad}: line 1: NAV_ACC_RAD: 'far' is not a number"]
    assert main([command, *args, "--params", str(tmp_path)]) == 2  # a folder
    assert capsys.readouterr().err == \
        f"uavtp {command}: {tmp_path}: is a directory, not a parameter file\n"


def test_check_uses_the_files_values(tmp_path, capsys, good_plan):
    assert main(["check", str(good_plan), "--scenario", str(PAPER_3D)]) == 0
    capsys.readouterr()
    f = tmp_path / "vehicle.params"
    f.write_text(QGC_PARAMS)
    # NAV_ACC_RAD 100: PX4 wants the takeoff 101 m up; MIS_TKO_LAND_REQ 2: a landing (it has one)
    assert main(["check", str(good_plan), "--scenario", str(PAPER_3D), "--params", str(f)]) == 1
    out = capsys.readouterr().out
    assert "takeoff-altitude" in out and "below PX4's minimum 101 m (NAV_ACC_RAD + 1 m)" in out
    assert f"{f}: 2 parameters set, 1 the simulated vehicle does not have ignored" in out


def test_serve_starts_with_the_files_values(tmp_path):
    f = tmp_path / "vehicle.params"
    f.write_text(QGC_PARAMS)
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-m", "uavtp", "serve", str(PAPER_3D), "--listen",
                             "udpin:127.0.0.1:0", "--params", str(f)],
                            stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                            cwd=tmp_path, env=env)
    try:
        ready, _, _ = select.select([proc.stderr], [], [], 30)
        assert ready
        url = proc.stderr.readline().split("connect with ")[1].split(" (MAVSDK: ")[0]
        assert "2 parameters set, 1 the simulated vehicle does not have ignored" in \
            proc.stderr.readline()
        conn, _ = connect(url, timeout_s=10)
        try:
            conn.mav.param_request_read_send(1, 1, b"NAV_ACC_RAD", -1)
            deadline = time.monotonic() + 5
            m = None
            while m is None and time.monotonic() < deadline:
                m = conn.recv_match(type="PARAM_VALUE", blocking=True, timeout=1)
            assert m is not None and m.param_id == "NAV_ACC_RAD" and m.param_value == 100.0
        finally:
            conn.close()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0 and "Traceback" not in err
