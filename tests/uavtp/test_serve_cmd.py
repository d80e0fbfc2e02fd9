"""`uavtp serve SCENARIO`: a server a ground station flies a mission on, stopped by Ctrl-C
with its tlog intact; bad options are one line and exit 2."""

from __future__ import annotations

import os
import select
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from pymavlink import mavutil

from flight.mission_protocol import MissionClient, connect
from planner.scenario import load_scenario
from tests.sim.helpers import mission
from uavtp.cli import main

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "missions" / "paper_3d.toml"


def _first_line(proc: subprocess.Popen, timeout: float = 30.0) -> str:
    ready, _, _ = select.select([proc.stderr], [], [], timeout)
    assert ready, "uavtp serve printed nothing"
    return proc.stderr.readline()


def test_serve_flies_a_mission_and_stops_cleanly_on_ctrl_c(tmp_path):
    tlog = tmp_path / "serve.tlog"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-m", "uavtp", "serve", str(SCENARIO), "--listen",
                             "udpin:127.0.0.1:0", "--speedup", "max", "--tlog", str(tlog),
                             "--start-time", "2026-12-17T08:00:00+01:00"],
                            stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                            cwd=tmp_path, env=env)
    try:
        banner = _first_line(proc)
        assert "PX4 multirotor (sysid 1) on udpin:127.0.0.1:" in banner
        url = banner.split("connect with ")[1].split(" (MAVSDK: ")[0]
        assert f"(MAVSDK: udpout://{url.split(':', 1)[1]})" in banner
        conn, target = connect(url, timeout_s=10)
        try:
            scn = load_scenario(SCENARIO)
            m = mission(scn, [(0.0, 300.0, 20.0), (0.0, 240.0, 30.0)])
            MissionClient(conn, target).upload(m.items)
            for cmd, params in ((400, (1.0,)), (176, (1.0, 4.0, 4.0))):
                conn.mav.command_long_send(1, 1, cmd, 0, *params, *[0.0] * (7 - len(params)))
                ack = conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=5)
                assert ack is not None and ack.command == cmd and ack.result == 0
            deadline = time.monotonic() + 30
            reached = []
            while time.monotonic() < deadline and len(reached) < len(m.items):
                r = conn.recv_match(type="MISSION_ITEM_REACHED", blocking=True, timeout=1)
                if r is not None:
                    reached.append(r.seq)
            assert reached == list(range(len(m.items)))
        finally:
            conn.close()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, err
    assert "uavtp serve: stopped after" in err and "1 mission flown" in err
    assert "Traceback" not in err and out == ""
    log = mavutil.mavlink_connection(str(tlog))
    seen, stamps = [], []
    while (msg := log.recv_match(type=["MISSION_ITEM_REACHED", "COMMAND_LONG"])) is not None:
        seen.append(msg.get_type())
        stamps.append(msg._timestamp)
    assert seen.count("COMMAND_LONG") == 2 and seen.count("MISSION_ITEM_REACHED") == 4
    # stamped from the start time (07:00 UTC) plus the simulated time of the short flight
    assert 1_797_490_800 <= stamps[0] <= stamps[-1] < 1_797_490_800 + 600


@pytest.mark.parametrize("option, value, message", [
    ("--listen", "tcp:127.0.0.1:5760", "expected udpin:HOST:PORT"),
    ("--listen", "udpin:127.0.0.1:http", "expected udpin:HOST:PORT"),
    ("--speedup", "0", "--speedup '0': expected a number > 0 or 'max'"),
    ("--speedup", "fast", "expected a number > 0 or 'max'"),
    ("--signing-key", "abcd", "expected 64 hex digits"),
    ("--start-time", "yesterday", "--start-time 'yesterday': expected an ISO 8601 date"),
])
def test_bad_options_are_one_line_and_exit_2(capsys, option, value, message):
    assert main(["serve", str(SCENARIO), option, value]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("uavtp serve: ") and message in err[0]


def test_a_port_in_use_is_one_line_and_exit_2(capsys):
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    try:
        port = s.getsockname()[1]
        assert main(["serve", str(SCENARIO), "--listen", f"udpin:127.0.0.1:{port}"]) == 2
    finally:
        s.close()
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"cannot listen on udpin:127.0.0.1:{port}" in err[0]


def test_missing_scenario_is_exit_2(capsys, tmp_path):
    assert main(["serve", str(tmp_path / "none.toml")]) == 2
    assert "none.toml" in capsys.readouterr().err
