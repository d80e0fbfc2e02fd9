"""Security: with a signing key the endpoint obeys only signed MAVLink 2 (unsigned, badly
signed and replayed messages are refused and counted); it listens on loopback unless told
otherwise; and the commands write no file but the ones the user names."""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from flight import link as fl
from flight import mission as fm
from flight.errors import LinkError
from flight.mission_protocol import MissionClient, connect, mav
from reliability.endpoint_target import base_mission, endpoint_scenario
from sim.px4.endpoint import DEFAULT_LISTEN, Endpoint
from tests.reliability.helpers import command_ack

ROOT = Path(__file__).resolve().parents[2]
KEY = bytes(range(100, 132))


@pytest.fixture(scope="module", autouse=True)
def quiet():
    fl.quiet_mavsdk_logs()


def test_unsigned_clients_are_refused_and_counted():
    scn = endpoint_scenario()
    m = base_mission(scn)
    with Endpoint(scn, signing_key=KEY) as ep:
        # MAVSDK without the key sees the vehicle (heartbeats pass) but cannot upload
        sdk = fl.MavsdkLink(ep.url, timeout_s=10, op_timeout_s=30)
        try:
            with pytest.raises(LinkError):
                sdk.upload(fm.MISSION, m.items)
        finally:
            sdk.close()
        refused_sdk = ep.refused["MISSION_COUNT"]
        # nor can our client
        conn, target = connect(ep.url, timeout_s=5, source_system=250)
        try:
            client = MissionClient(conn, target, handshake_timeout_s=0.3, retries=2)
            with pytest.raises(LinkError, match="timed out waiting for the first item"):
                client.upload(m.items)
            conn.mav.command_long_send(*target, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1.0,
                                       0, 0, 0, 0, 0, 0)
            assert command_ack(conn, mav.MAV_CMD_COMPONENT_ARM_DISARM, 1.0) is None
        finally:
            conn.close()
        assert ep.autopilot.server.items(fm.MISSION) == () and not ep.autopilot.armed
        assert refused_sdk >= 1
        assert ep.refused["MISSION_COUNT"] == refused_sdk + 3  # the count and 2 retries
        assert ep.refused["COMMAND_LONG"] >= 1
        assert ep.stats["commands"] == 0  # nothing unsigned was obeyed


def test_a_replayed_signed_command_is_refused():
    scn = endpoint_scenario()
    m = base_mission(scn)
    with Endpoint(scn, signing_key=KEY) as ep:
        conn, target = connect(ep.url, timeout_s=5)
        conn.setup_signing(KEY, sign_outgoing=True)
        raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            MissionClient(conn, target).upload(m.items)  # signed: accepted
            arm = mav.MAVLink_command_long_message(*target, mav.MAV_CMD_COMPONENT_ARM_DISARM,
                                                   0, 1.0, 0, 0, 0, 0, 0, 0).pack(conn.mav)
            raw.sendto(arm, ("127.0.0.1", ep.port))  # the captured frame, as an attacker has it
            deadline = time.monotonic() + 2
            while not ep.autopilot.armed and time.monotonic() < deadline:
                time.sleep(0.01)
            assert ep.autopilot.armed
            conn.mav.command_long_send(*target, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0.0,
                                       0, 0, 0, 0, 0, 0)  # signed disarm
            deadline = time.monotonic() + 2
            while ep.autopilot.armed and time.monotonic() < deadline:
                time.sleep(0.01)
            assert not ep.autopilot.armed
            before = ep.refused["COMMAND_LONG"]
            raw.sendto(arm, ("127.0.0.1", ep.port))  # replayed: its timestamp is old
            time.sleep(0.3)
            assert not ep.autopilot.armed and ep.refused["COMMAND_LONG"] == before + 1
        finally:
            raw.close()
            conn.close()


def test_the_endpoint_listens_on_loopback_by_default():
    from reliability.relay import Relay
    from uavtp.cli import build_parser

    assert DEFAULT_LISTEN.startswith("udpin:127.0.0.1:")
    args = build_parser().parse_args(["serve", "x.toml"])
    assert args.listen == DEFAULT_LISTEN
    with Endpoint(endpoint_scenario()) as ep:
        assert ep.sock.getsockname()[0] == "127.0.0.1"
        # 127.0.0.2 is another address of this host: what is bound to 127.0.0.1 alone
        # does not hear it, as it does not hear the network (every host has it, unlike a
        # network interface)
        assert _heard(ep, "127.0.0.2") == 0
        with Relay(("127.0.0.1", ep.port)) as relay:
            assert relay.front.getsockname()[0] == "127.0.0.1"
    # told to listen on every address, it hears that one: the probe above can fail
    with Endpoint(endpoint_scenario(), listen="udpin:0.0.0.0:0") as ep:
        assert ep.sock.getsockname()[0] == "0.0.0.0"
        assert _heard(ep, "127.0.0.2") == 1


def _heard(ep: Endpoint, address: str) -> int:
    """Datagrams the endpoint read of one HEARTBEAT sent to ``address``: 0 or 1. A second
    one sent to 127.0.0.1 after it marks when the first would have been read."""
    hb = mav.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3).pack(mav.MAVLink(None))
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        before = ep.stats["datagrams"]
        s.sendto(hb, (address, ep.port))
        s.sendto(hb, ("127.0.0.1", ep.port))
        deadline = time.monotonic() + 5
        while ep.stats["datagrams"] == before and time.monotonic() < deadline:
            time.sleep(0.01)
        time.sleep(0.2)  # (the first, if it is heard, is read no later than the second)
        return ep.stats["datagrams"] - before - 1
    finally:
        s.close()


def _files(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*") if p.is_file()}


LIBRARY_CACHES = ("home/.cache/matplotlib/",)  # matplotlib's font list, built on first use


def test_the_commands_write_only_the_files_they_are_told_to(tmp_path):
    """world, plan, check, fly, serve and upload, run from an empty folder with their own
    HOME and TMPDIR and a read-only input folder: the new files are exactly the named ones."""
    for d in ("in", "out", "cwd", "home", "tmp"):
        (tmp_path / d).mkdir()
    for name in ("maze_30.toml", "maze_30.map"):
        shutil.copy(ROOT / "missions" / name, tmp_path / "in" / name)
    (tmp_path / "in").chmod(0o555)
    env = {**os.environ, "HOME": str(tmp_path / "home"), "TMPDIR": str(tmp_path / "tmp"),
           "PYTHONDONTWRITEBYTECODE": "1"}
    env.pop("MPLCONFIGDIR", None)
    scn, o = "../in/maze_30.toml", tmp_path / "out"
    uavtp = [sys.executable, "-m", "uavtp"]

    def run(*args: str) -> None:
        p = subprocess.run([*uavtp, *args], cwd=tmp_path / "cwd", env=env, timeout=120,
                           capture_output=True, text=True)
        assert p.returncode == 0, p.stderr

    try:
        run("world", scn, "--json", f"{o}/w.json", "--npy", f"{o}/w.npy", "--plot",
            f"{o}/w.png")
        run("plan", scn, "-a", "astar", "-q", "--json", f"{o}/p.json", "--plan",
            f"{o}/p.plan", "--wpl", f"{o}/p.wpl", "--plot", f"{o}/p.png")
        run("check", f"{o}/p.plan", "--scenario", scn, "--json", f"{o}/c.json")
        run("fly", f"{o}/p.plan", "--scenario", scn, "--link", "none", "--json",
            f"{o}/f.json", "--tlog", f"{o}/f.tlog")
        port = _free_port()
        serve = subprocess.Popen([*uavtp, "serve", scn, "--listen", f"udpin:127.0.0.1:{port}",
                                  "--tlog", f"{o}/s.tlog"], cwd=tmp_path / "cwd", env=env,
                                 stderr=subprocess.PIPE, text=True)
        try:
            assert "Ctrl-C stops" in serve.stderr.readline()
            run("upload", f"{o}/p.plan", "--url", f"udpout:127.0.0.1:{port}", "--json",
                f"{o}/u.json")
        finally:
            serve.send_signal(signal.SIGINT)
            serve.communicate(timeout=20)
        assert serve.returncode == 0
    finally:
        (tmp_path / "in").chmod(0o755)
    new = {f for f in _files(tmp_path) if not f.startswith(LIBRARY_CACHES)}
    named = {f"out/{n}" for n in ("w.json", "w.npy", "w.png", "p.json", "p.plan", "p.wpl",
                                  "p.png", "c.json", "f.json", "f.tlog", "s.tlog", "u.json")}
    assert new == named | {"in/maze_30.toml", "in/maze_30.map"}


def _free_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port
