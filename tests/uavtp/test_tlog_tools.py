"""pymavlink's own log tools (mavloss.py, mavflighttime.py, mavsummarize.py, mavflightmodes.py,
run as the console scripts pymavlink installs) on the tlog of `uavtp fly --link mavsdk
--start-time`: no loss, the time in air and the distance flown, a GPS summary from the start
time, the flight modes. The same for the log `--link none` writes."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pymavlink import mavutil

from flight.plan_file import read_mission
from planner.scenario import load_scenario
from sim.flight import fly
from sim.monitor import VE, VN, T, X, Y
from uavtp.cli import main

ROOT = Path(__file__).resolve().parents[2]
PLAN = ROOT / "tests" / "data" / "tlog" / "paper_3d.plan"
SCENARIO = ROOT / "missions" / "paper_3d.toml"
START = "2026-12-17T08:00:00Z"
BIN = Path(sys.executable).parent
GROUNDSPEED = 3.0  # m/s: mavflighttime.py's default threshold of "in the air"


def tool(name: str, log: Path, *options: str) -> str:
    out = subprocess.run([str(BIN / name), *options, str(log)], capture_output=True, text=True,
                         timeout=120, env={**os.environ, "TZ": "UTC"})
    assert out.returncode == 0, out.stderr
    return out.stdout


@pytest.fixture(scope="module")
def flown():
    """The mission's flight (the same flight whichever the link): time above the tools'
    ground-speed threshold and horizontal distance, from the simulator's samples."""
    scn, m = load_scenario(SCENARIO), read_mission(PLAN)
    s = np.asarray(fly(m, scn).samples)
    fast = np.hypot(s[:-1, VE], s[:-1, VN]) > GROUNDSPEED
    return (float(np.diff(s[:, T])[fast].sum()),
            float(np.hypot(np.diff(s[:, X]), np.diff(s[:, Y])).sum()))


@pytest.mark.parametrize("link", ["mavsdk", "none"])
def test_pymavlink_tools_read_the_tlog_as_a_px4_log(tmp_path, flown, link):
    log = tmp_path / "f.tlog"
    assert main(["fly", str(PLAN), "--scenario", str(SCENARIO), "--link", link, "--tlog",
                 str(log), "--start-time", START, "--quiet"]) == 0
    in_air, distance = flown
    # every frame the vehicle sent is in the log with its sequence number: no loss. (The
    # ground station's frames are logged as received, but MAVSDK started in a process that ran
    # MAVSDK before skips sequence numbers at its start, which mavloss counts as lost.)
    loss = tool("mavloss.py", log, "--sysid", "1")
    total = re.search(r"Total \[sysid=1\]: (\d+) packets, (\d+) lost ([\d.]+)%", loss)
    assert total and int(total[1]) > 5000 and int(total[2]) == 0 and total[3] == "0.0", loss
    # the time in the air (GPS fixes above 3 m/s) and the distance flown
    ft = tool("mavflighttime.py", log)
    m, s = map(int, re.search(r"Total time in air: (\d+):(\d+)", ft).groups())
    assert 60 * m + s == pytest.approx(in_air, abs=2.0), ft
    dist = float(re.search(r"Total distance travelled: ([\d.]+) meters", ft)[1])
    assert dist == pytest.approx(distance, rel=0.02), ft
    # a GPS summary, the log dated from the start time
    summary = tool("mavsummarize.py", log)
    assert "Log started at about 2026-12-17 08:00:0" in summary, summary
    assert "Travelled from (" in summary and "No GPS data" not in summary, summary
    assert float(re.search(r"Total distance : ([\d.]+)m", summary)[1]) == pytest.approx(
        distance, rel=0.02)
    # the flight modes: PX4's mission mode (from hold before the start, for the endpoint)
    modes = re.findall(r"MAV\.flightmode=(\S+)", tool("mavflightmodes.py", log))
    assert "MISSION" in modes
    if link == "mavsdk":
        assert modes[0] == "LOITER"
    # the vehicle's last MISSION_CURRENT says the mission is complete
    conn = mavutil.mavlink_connection(str(log))
    states = []
    while (msg := conn.recv_match(type="MISSION_CURRENT")) is not None:
        states.append((msg.mission_state, msg.total))
    conn.close()
    assert mavutil.mavlink.MISSION_STATE_ACTIVE in [s for s, _ in states]
    assert states[-1] == (mavutil.mavlink.MISSION_STATE_COMPLETE, 8)
