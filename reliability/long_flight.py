"""The campaign's ``long-flights`` class: a served vehicle (``uavtp serve --speedup max``, its
own process) flying a mission with a loiter of hours (NAV_LOITER_TIME) in simulated time,
its resident memory (``/proc/PID/status`` VmRSS) and its simulated seconds per wall second
watched as a ground station watches GLOBAL_POSITION_INT, and its simulated seconds per CPU
second of the served process (not per wall second: the figure must not move with the load
of the machine).

Before issue 15 the monitor kept every sample of a flight in a buffer that doubled, so a long
loiter grew 91 -> 184 MB in 80 s and slowed by a quarter; a served flight now keeps the latest
``sim.px4.autopilot.KEEP_ROWS`` samples (its figures still cover the whole flight). The
outcome is "invalid" when the memory grows by more than :data:`GROWTH_LIMIT_MB` between the
first and the last quarter of the watch (simulated time, so a loaded machine only makes the
watch longer, never the verdict different)."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path

from flight import mission as fm
from flight.mission_protocol import MissionClient, connect, mav
from planner.files import write_bytes
from planner.scenario import parse_scenario
from reliability.endpoint_target import ENDPOINT_SCENARIO, base_mission
from reliability.outcomes import Tally
from reliability.toml_writer import to_toml
from sim.vehicle import GeoFrame

GROWTH_LIMIT_MB = 4.0  # unbounded, 3 simulated hours grew 15 MB (7 MB an hour); bounded 0.02
STALL_S = 60.0  # wall seconds without a simulated minute: a hang


@dataclass(frozen=True)
class LongFlightCase:
    sim_hours: float

    @property
    def label(self) -> str:
        return f"a {self.sim_hours:g} h loiter served at --speedup max"


def cases() -> list[LongFlightCase]:
    return [LongFlightCase(h) for h in (1.0, 3.0, 6.0)]


def loiter_mission(scn, seconds: float) -> fm.Mission:
    """:func:`reliability.endpoint_target.base_mission` up to its second waypoint, a loiter of
    ``seconds`` there (radius 20 m), then its landing."""
    m = base_mission(scn)
    geo = GeoFrame(scn.world.origin)
    la, lo, _ = geo.geodetic(200.0, 200.0, 0.0)
    hold = fm.MissionItem(4, fm.FRAME_GLOBAL_RELATIVE_ALT_INT, fm.NAV_LOITER_TIME,
                          param1=seconds, param3=20.0, x=round(la * 1e7), y=round(lo * 1e7),
                          z=25.0)
    return fm.Mission(m.home, (*m.items[:4], hold, replace(m.items[4], seq=5)))


def long_scenario(seconds: float) -> dict:
    """The endpoint's scenario allowing a flight of ``seconds`` and a half (max_duration)."""
    return {**ENDPOINT_SCENARIO, "mission": {**ENDPOINT_SCENARIO["mission"],
                                             "max_duration": 1.5 * seconds + 600.0}}


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    raise RuntimeError(f"no VmRSS for process {pid}")


def cpu_s(pid: int) -> float:
    """User + system CPU seconds of process ``pid`` so far."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def watch(folder: Path, sim_hours: float) -> dict:
    """Serve, upload, fly, and watch until ``sim_hours`` of simulated flight; the figures:
    memory (MB) and speed (simulated s per CPU s) in the first and last quarter."""
    end_s = sim_hours * 3600.0
    table = long_scenario(end_s)
    scn = parse_scenario(table, "<long flight>")
    toml = folder / "long_flight.toml"
    write_bytes(toml, to_toml(table))
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:  # a free port to serve on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = subprocess.Popen(
        [sys.executable, "-m", "uavtp", "serve", str(toml), "--speedup", "max",
         "--listen", f"udpin:127.0.0.1:{port}"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    conn = None
    try:
        conn, target = connect(f"udpout:127.0.0.1:{port}", timeout_s=60)
        MissionClient(conn, target).upload(loiter_mission(scn, end_s).items, fm.MISSION)
        for cmd, params in ((mav.MAV_CMD_COMPONENT_ARM_DISARM, (1.0,)),
                            (mav.MAV_CMD_MISSION_START, (0.0, 0.0))):
            conn.mav.command_long_send(*target, cmd, 0, *params, *([0.0] * (7 - len(params))))
            ack = conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=10)
            if ack is None or ack.result != mav.MAV_RESULT_ACCEPTED:
                raise RuntimeError(f"command {cmd} refused: {ack}")
        marks: list[tuple[float, float, float]] = []  # (sim s, CPU s, MB)
        t0 = progress = time.monotonic()
        last_beat = 0.0
        while not marks or marks[-1][0] < end_s:
            now = time.monotonic()
            if now - progress > STALL_S or proc.poll() is not None:
                return {"problem": ("hang" if proc.poll() is None else "crash",
                                    f"{sim_hours:g} h: at {marks[-1][0] if marks else 0:.0f} s "
                                    f"simulated after {now - t0:.0f} s")}
            if now - last_beat > 1.0:
                conn.mav.heartbeat_send(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0,
                                        mav.MAV_STATE_ACTIVE)
                last_beat = now
            m = conn.recv_match(type="GLOBAL_POSITION_INT", blocking=True, timeout=0.5)
            if m is not None and (not marks or m.time_boot_ms / 1000.0 > marks[-1][0] + 60.0):
                marks.append((m.time_boot_ms / 1000.0, cpu_s(proc.pid), rss_mb(proc.pid)))
                progress = now
        return _figures(marks)
    finally:
        if conn is not None:
            conn.close()
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def _figures(marks: list[tuple[float, float, float]]) -> dict:
    q = max(1, len(marks) // 4)
    first, last = marks[:q + 1], marks[-q - 1:]

    def speed(run):
        return (run[-1][0] - run[0][0]) / max(run[-1][1] - run[0][1], 1e-9)

    return {"sim_s": marks[-1][0], "mb_first": max(r[2] for r in first),
            "mb_last": max(r[2] for r in last), "speed_first": speed(first),
            "speed_last": speed(last)}


class LongFlightRunner:
    def __init__(self, tally: Tally, folder: Path) -> None:
        self.tally, self.folder = tally, folder

    def __call__(self, case: LongFlightCase) -> None:
        t0 = time.perf_counter()
        out = watch(self.folder, case.sim_hours)
        if "problem" in out:
            outcome, detail = out["problem"]
        else:
            grew = out["mb_last"] - out["mb_first"]
            notes = self.tally.notes
            notes["simulated hours flown"] += round(out["sim_s"] / 3600.0)
            notes["largest growth MB"] = max(notes["largest growth MB"], round(grew, 1))
            notes["largest slow-down %"] = max(
                notes["largest slow-down %"],
                round(100.0 * (1.0 - out["speed_last"] / out["speed_first"])))
            outcome = "invalid" if grew > GROWTH_LIMIT_MB else "clean"
            detail = (f"{case.label}: {out['mb_first']:.0f} -> {out['mb_last']:.0f} MB, "
                      f"{out['speed_first']:.0f} -> {out['speed_last']:.0f} simulated s per "
                      "CPU s")
        self.tally.add(outcome, detail, case.label.encode(), time.perf_counter() - t0)


if __name__ == "__main__":  # a quick look: python -m reliability.long_flight HOURS
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        print(watch(Path(d), float(sys.argv[1]) if len(sys.argv) > 1 else 1.0))
    os._exit(0)
