"""Issue 15, points 10-12: what a hostile user gives the command line. Devices and FIFOs as
inputs are refused before they are read (never read without limit, never blocked on); every
numeric extreme, deep nesting, a bad URL, a full stdout and a folder the user may not use is
one line on stderr (no traceback, no warning); a first waypoint beyond MIS_DIST_1WP from
home and an origin where the world's frame does not hold are errors.

The commands run as subprocesses: stderr is then exactly what a user sees. Time limits are
hang guards, not measurements."""

from __future__ import annotations

import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from flight.feasibility import check
from flight.plan_file import read_plan
from tests.flight.helpers import QGC

ROOT = Path(__file__).resolve().parents[2]
GRID = ROOT / "missions" / "paper_grid_30.toml"
PLAN = QGC / "simple_square.plan"
HANG_S = 60.0
NOBODY = 65534


def _limit_memory() -> None:  # an unbounded read fails at 2 GB instead of taking the machine
    resource.setrlimit(resource.RLIMIT_DATA, (2 << 30, 2 << 30))


def uavtp(*args: str, stdout=subprocess.PIPE, user: int | None = None,
          cwd: Path = ROOT) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "uavtp", *args]
    if user is not None:
        cmd = ["setpriv", f"--reuid={user}", f"--regid={user}", "--clear-groups", *cmd]
    env = dict(os.environ, MPLBACKEND="Agg")
    return subprocess.run(cmd, stdout=stdout, stderr=subprocess.PIPE, text=True, cwd=cwd,
                          timeout=HANG_S, preexec_fn=_limit_memory, env=env)


def one_line(p: subprocess.CompletedProcess, rc: int = 2) -> str:
    """The one line on stderr of a command that exited ``rc``."""
    assert p.returncode == rc, p.stderr
    lines = p.stderr.splitlines()
    assert len(lines) == 1 and "Traceback" not in p.stderr, p.stderr
    return lines[0]


# -- point 10: devices and FIFOs ----------------------------------------------------------
@pytest.mark.parametrize("cmd, device", [("check", "/dev/zero"), ("world", "/dev/urandom"),
                                         ("check", "/dev/urandom"), ("world", "/dev/zero")])
def test_a_device_is_refused_before_it_is_read(cmd, device):
    # was: read without limit (6.4 GB after 21 s; a MemoryError traceback under a limit)
    assert "is a character device, not a" in one_line(uavtp(cmd, device))


@pytest.mark.parametrize("cmd", ["check", "world", "fly"])
def test_a_fifo_nobody_writes_to_does_not_block(tmp_path, cmd):
    # was: open() of the FIFO blocked for ever
    fifo = tmp_path / "in.fifo"
    os.mkfifo(fifo)
    args = ["fly", str(PLAN), "--scenario", str(fifo), "--link", "none"] if cmd == "fly" \
        else [cmd, str(fifo)]
    assert "is a FIFO (named pipe), not a" in one_line(uavtp(*args))


def test_a_file_over_its_kind_s_limit_names_the_limit(tmp_path):
    big = tmp_path / "big.plan"
    with open(big, "wb") as f:  # sparse: no disk space taken
        f.truncate((64 << 20) + 1)
    line = one_line(uavtp("check", str(big)))
    assert "64.0 MiB is more than a .plan file may have (64.0 MiB)" in line


# -- point 11: one line instead of a traceback ----------------------------------------------
def _plan_with(tmp_path: Path, name: str, text: str) -> str:
    p = tmp_path / name
    p.write_text(text)
    return str(p)


def test_numbers_and_nesting_no_parser_holds_are_one_line(tmp_path):
    doc = json.loads(PLAN.read_text())
    doc["mission"]["items"][1]["params"][0] = 10**400  # was: OverflowError
    huge = _plan_with(tmp_path, "huge.plan", json.dumps(doc))
    assert "mission.items[1].params[0]: must be a number or null" in \
        one_line(uavtp("check", huge))
    deep = _plan_with(tmp_path, "deep.plan", "[" * 100_000)  # was: RecursionError
    assert "nested 100000 deep" in one_line(uavtp("check", deep))


@pytest.mark.parametrize("resolution, says", [
    ("5e-324", "world.resolution: 4.94066e-324 m is finer than the 0.001 m"),  # OverflowError
    ("1e308", "world.resolution: must be within +-1e+07, got 1e+308"),  # 8 RuntimeWarnings
])
def test_an_extreme_resolution_is_one_line(tmp_path, resolution, says):
    scn = tmp_path / "r.toml"
    scn.write_text(GRID.read_text().replace("resolution = 10.0", f"resolution = {resolution}"))
    for cmd in ("world", "plan"):
        assert says in one_line(uavtp(cmd, str(scn), *(["-q"] if cmd == "plan" else [])))


def test_pheromone_bounds_no_float_holds_are_one_line():
    # found by the campaign's numeric extremes: OverflowError in planner/pheromone.py (MMAS's
    # tau_max = Q / (rho L) with the smallest normal rho)
    line = one_line(uavtp("plan", str(GRID), "-a", "mmas", "-o", "rho=2.2250738585072014e-308",
                          "--ants", "2", "--iterations", "2", "-q"))
    assert "to the power alpha = 1.5 is beyond a float" in line


@pytest.mark.parametrize("algorithm, option", [
    ("aco", "tau0=1e300"), ("aco-apf", "k_att=0"), ("apf", "k_att=1.7976931348623157e308"),
    ("apf-aco", "c=5e-324"), ("rrt", "step_m=5e-324"), ("aco-apf", "tau_max=1e300"),
    ("mmas", "Q=1.7976931348623157e308")])
def test_options_whose_derived_numbers_overflow_are_one_line_without_warnings(algorithm,
                                                                              option):
    # found by the campaign's numeric extremes: accepted, with RuntimeWarnings on stderr
    line = one_line(uavtp("plan", str(GRID), "-a", algorithm, "-o", option, "-q"))
    key = option.split("=")[0]
    assert f"--option {key}=" in line and f": {algorithm}: {key} must be " in line


def test_a_port_beyond_65535_is_one_line():
    # was: OverflowError from the socket
    line = one_line(uavtp("upload", str(PLAN), "--url", "udpout:127.0.0.1:99999"))
    assert "port 99999 is not in 1..65535" in line


def test_a_full_stdout_is_one_line():
    # was: OSError ENOSPC traceback, exit 1
    with open("/dev/full", "w") as full:
        p = uavtp("check", str(PLAN), "--json", "-", stdout=full)
    assert one_line(p) == "uavtp check: stdout: cannot write: No space left on device"


def test_an_unknown_algorithm_names_where_it_was_given(tmp_path):
    # was: "unknown algorithm 'rm -rf'" for -a, naming neither the option nor the file
    line = one_line(uavtp("plan", str(GRID), "-a", "rm -rf", "-q"))
    assert line.startswith("uavtp plan: --algorithm 'rm -rf': unknown algorithm (expected")
    scn = tmp_path / "a.toml"
    scn.write_text(GRID.read_text().replace('algorithm = "aco-apf"', 'algorithm = "rm -rf"'))
    line = one_line(uavtp("plan", str(scn), "-q"))
    assert line.startswith(f"uavtp plan: {scn}: planner.algorithm: unknown algorithm 'rm -rf'")


def test_a_wpl_file_with_a_byte_order_mark_reads(tmp_path):
    # was: "not valid JSON" (the BOM hid the WPL header)
    wpl = tmp_path / "bom.waypoints"
    wpl.write_bytes(b"\xef\xbb\xbf" + (QGC / "MissionPlanner.waypoints").read_bytes())
    p = uavtp("check", str(wpl))  # feasible: PX4 flies it (MIS_TKO_LAND_REQ 0), a warning
    assert p.returncode == 0 and p.stdout.startswith(f"{wpl}: 5 mission items"), p.stderr
    assert p.stderr == ""


# -- point 11: a user without permission ----------------------------------------------------
needs_nobody = pytest.mark.skipif(os.geteuid() != 0 or shutil.which("setpriv") is None,
                                  reason="needs root and setpriv to run as nobody")


@pytest.fixture
def forbidden():
    """A folder nobody may use: ``locked`` (cannot enter) and ``ro`` (read-only) inside a
    folder it may, and a matplotlib cache it may write."""
    base = Path(tempfile.mkdtemp(prefix="uavtp-perm-"))
    try:
        os.chmod(base, 0o777)
        (base / "locked").mkdir(mode=0o700)
        (base / "ro").mkdir()
        os.chmod(base / "ro", 0o555)
        (base / "mpl").mkdir(mode=0o777)
        os.chmod(base / "mpl", 0o777)
        yield base
    finally:
        shutil.rmtree(base, ignore_errors=True)


FLY = ["fly", str(PLAN), "--scenario", str(GRID), "--link", "none", "--quiet"]
UNENTERABLE = [
    ["plan", str(GRID), "-a", "astar", "-q", "--json"],
    ["check", str(PLAN), "--json"],
    ["upload", str(PLAN), "--json"],
    [*FLY, "--json"],
    [*FLY, "--tlog"],
]
READ_ONLY = [
    ["plan", str(GRID), "-a", "astar", "-q", "--plot"],
    ["world", str(GRID), "--plot"],
    [*FLY, "--plot"],
]


@needs_nobody
@pytest.mark.parametrize("args", UNENTERABLE, ids=lambda a: f"{a[0]} {a[-1]}")
def test_an_output_in_a_folder_the_user_cannot_enter_is_one_line(forbidden, args):
    # was: a 17-line PermissionError traceback, exit 1
    target = forbidden / "locked" / "out.json"
    os.environ["MPLCONFIGDIR"] = str(forbidden / "mpl")
    try:
        line = one_line(uavtp(*args, str(target), user=NOBODY, cwd=forbidden))
    finally:
        del os.environ["MPLCONFIGDIR"]
    assert f"{target}: cannot enter folder '{forbidden / 'locked'}': permission denied" in line
    assert os.listdir(forbidden / "locked") == []


@needs_nobody
@pytest.mark.parametrize("args", READ_ONLY, ids=lambda a: a[0])
def test_a_plot_into_a_read_only_folder_is_one_line(forbidden, args):
    # was: a 27-line traceback
    target = forbidden / "ro" / "out.png"
    os.environ["MPLCONFIGDIR"] = str(forbidden / "mpl")
    try:
        line = one_line(uavtp(*args, str(target), user=NOBODY, cwd=forbidden))
    finally:
        del os.environ["MPLCONFIGDIR"]
    assert f"{target}: cannot create files in folder '{forbidden / 'ro'}': permission " \
           "denied" in line
    assert os.listdir(forbidden / "ro") == []


# -- point 12: accepted but wrong -----------------------------------------------------------
def test_a_home_beyond_mis_dist_1wp_from_the_first_waypoint_is_an_error(tmp_path):
    # was: feasible, with a warning; PX4 refuses such a mission
    doc = json.loads(PLAN.read_text())
    lat, lon, alt = doc["mission"]["plannedHomePosition"]
    doc["mission"]["plannedHomePosition"] = [lat + 60_000 / 111_320, lon, alt]  # 60 km north
    far = _plan_with(tmp_path, "far.plan", json.dumps(doc))
    r = check(read_plan(far))
    assert not r.feasible
    [f] = [f for f in r.errors if f.code == "first-waypoint-distance"]
    assert "first waypoint is 59" in f.message and "(MIS_DIST_1WP)" in f.message
    p = uavtp("check", far)
    assert p.returncode == 1 and "error   first-waypoint-distance" in p.stdout


@pytest.mark.parametrize("lat", ["90", "-90", "89.999"])
def test_an_origin_where_the_world_does_not_fit_is_one_line(tmp_path, lat):
    # was: lat = 90 accepted; the flight left the world after 11.6 s
    scn = tmp_path / "pole.toml"
    scn.write_text(GRID.read_text().replace("lat = 47.397742", f"lat = {lat}"))
    for args in (["world", str(scn)], ["plan", str(scn), "-a", "astar", "-q"]):
        line = one_line(uavtp(*args))
        assert f"{scn}: world.origin: latitude {lat} is too close to the pole" in line
