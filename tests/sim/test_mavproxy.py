"""MAVProxy (pip's MAVProxy 1.8, the ground station many PX4 and ArduPilot users script),
driven headless through its command prompt against the mock vehicle: it connects, fetches
every parameter, sets NAV_ACC_RAD (the vehicle's value changes; test_endpoint_params.py flies
by it), loads our own ``.waypoints`` file (refused as PX4 refuses it: MAVProxy uploads QGC's
home row as item 0), lists the mission back, arms, switches to mission mode, flies it to the
end and lists the fence."""

from __future__ import annotations

import os
import queue
import re
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from flight import mission as fm
from flight import px4_params
from flight.mission_protocol import MissionClient, connect
from flight.wpl import write_wpl
from sim.px4.endpoint import Endpoint
from tests.sim.helpers import mission, scenario

DEADLINE_S = 120.0  # generous: a loaded machine only makes each wait longer


class Prompt:
    """MAVProxy's prompt on a pipe: send a command, wait for a line matching a pattern."""

    def __init__(self, url: str, state: Path) -> None:
        exe = shutil.which("mavproxy.py") or str(Path(sys.executable).parent / "mavproxy.py")
        self.proc = subprocess.Popen(
            [sys.executable, exe, f"--master={url}", f"--state-basedir={state}",
             "--default-modules=link,signing,log,wp,rally,fence,param,arm,mode,cmdlong,misc"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
            bufsize=1, env={**os.environ, "HOME": str(state)})
        self.lines: queue.Queue[str] = queue.Queue()
        self.seen: list[str] = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.put(line.rstrip())

    def send(self, cmd: str) -> None:
        self.proc.stdin.write(cmd + "\n")
        self.proc.stdin.flush()

    def wait(self, pattern: str, timeout: float = DEADLINE_S) -> re.Match:
        rx = re.compile(pattern)
        for line in self.seen:
            if m := rx.search(line):
                self.seen.remove(line)
                return m
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            try:
                line = self.lines.get(timeout=0.2)
            except queue.Empty:
                continue
            if m := rx.search(line):
                return m
            self.seen.append(line)
        raise AssertionError(f"MAVProxy never printed /{pattern}/; last lines: "
                             f"{self.seen[-15:]}")

    def close(self) -> None:
        self.proc.terminate()
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()


ROUTE = [(20.0, 20.0, 20.0), (200.0, 20.0, 20.0), (200.0, 200.0, 25.0)]


@pytest.fixture
def served(tmp_path):
    scn = scenario()
    with Endpoint(scn, speedup=20.0) as ep:
        yield scn, ep, tmp_path


def test_mavproxy_fetches_sets_lists_arms_flies_and_reads_the_fence(served):
    scn, ep, tmp = served
    m = mission(scn, ROUTE)
    wpl = tmp / "route.waypoints"
    write_wpl(m, wpl)
    mp = Prompt(ep.url, tmp / "mavproxy")
    try:
        mp.wait(r"Detected vehicle 1:1")
        mp.send("param fetch")
        n = int(mp.wait(r"Received (\d+) parameters").group(1))
        assert n == len(px4_params.names())
        mp.send("param set NAV_ACC_RAD 3")
        end = time.monotonic() + DEADLINE_S
        while ep.params.values["NAV_ACC_RAD"] != 3.0 and time.monotonic() < end:
            time.sleep(0.05)
        assert ep.params.values["NAV_ACC_RAD"] == 3.0  # the vehicle's own, the check's too
        mp.send("param show NAV_ACC_RAD")
        mp.wait(r"NAV_ACC_RAD\s+3\.0")  # MAVProxy holds the value the vehicle echoed
        # our .waypoints through MAVProxy: it uploads QGC's home row as item 0, so the
        # takeoff is no longer the first position item, which PX4 refuses (FeasibilityChecker:
        # "takeoff not first waypoint item"); the vehicle keeps what it had (nothing)
        mp.send(f"wp load {wpl}")
        mp.wait(r"Sent all 6 waypoints")  # home + our 5 items
        mp.wait(r"AP: item 1: a takeoff after the mission has started")
        mp.wait(r"Got MISSION_ACK: TYPE_MISSION: INVALID")
        assert ep.autopilot.items == ()
        conn, target = connect(ep.url, source_system=250)
        try:
            MissionClient(conn, target).upload(m.items, fm.MISSION)
        finally:
            conn.close()
        mp.send("wp list")
        mp.wait(r"Requesting 5 waypoints")
        mp.wait(r"Saved 5 waypoints")
        mp.send("arm throttle")
        mp.wait(r"COMPONENT_ARM_DISARM: ACCEPTED")
        # MAVProxy 1.8.75's `mode MISSION` hands PX4's (main, sub) pair to a float field and
        # fails in MAVProxy itself; its `long` command sends what QGC sends for AUTO.MISSION
        mp.send("long DO_SET_MODE 1 4 4")
        mp.wait(r"Mode MISSION")  # from the vehicle's heartbeat
        end = time.monotonic() + 300.0
        while ep.autopilot.armed and time.monotonic() < end:  # flown, landed, disarmed
            time.sleep(0.2)
        r = ep.autopilot.report("mavproxy")
        assert r is not None and r.completed and not r.crashed and r.violations == []
        assert r.items_reached == r.items_total == 5
        mp.send("fence list")
        mp.wait(r"Requesting 0 fence items")  # the mission came without one
    finally:
        mp.close()
