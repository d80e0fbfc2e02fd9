"""Doctored logs and worlds that sim.replay must fail, each with the right violation: the
recorded multirotor flight through a building, too fast, with an item report missing, in a
world with a new obstacle on the route; and a mission with a waypoint moved into a building,
flown and recorded."""

from __future__ import annotations

import struct
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from flight import mission as fm
from flight.mission_protocol import mav, mavutil
from flight.plan_file import read_plan
from planner.scenario import load_scenario
from sim.flight import fly
from sim.replay import replay
from sim.telemetry import write_tlog
from sim.tlog_reader import read_tlog

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "tests" / "data" / "tlog"
MC_LOG = DATA / "paper_3d_mavsdk.tlog"
PAPER_3D = ROOT / "missions" / "paper_3d.toml"


@pytest.fixture(scope="module")
def paper_3d():
    return load_scenario(PAPER_3D)


def doctor(src: Path, dst: Path, change) -> Path:
    """Copy a tlog, passing each message through ``change(t, msg)``: False keeps it as it
    was, True re-packs it (its fields were changed in place), None drops it."""
    log = mavutil.mavlogfile(str(src))
    packers: dict[tuple[int, int], object] = {}
    out = bytearray()
    while (m := log.recv_msg()) is not None:
        what = change(m._timestamp, m)
        if what is None:
            continue
        buf = m.get_msgbuf()
        if what:
            key = (m.get_srcSystem(), m.get_srcComponent())
            packer = packers.setdefault(key, mav.MAVLink(None, *key))
            buf = m.pack(packer)
        out += struct.pack(">Q", int(round(m._timestamp * 1e6))) + bytes(buf)
    log.close()
    dst.write_bytes(bytes(out))
    return dst


def _kinds(rep) -> list[str]:
    return [v["kind"] for v in rep.report.violations]


def test_the_untouched_copy_passes(tmp_path, paper_3d):
    copy = doctor(MC_LOG, tmp_path / "same.tlog", lambda t, m: False)
    assert copy.read_bytes() == MC_LOG.read_bytes()
    assert replay(copy, paper_3d).ok


def test_positions_moved_into_a_building_are_a_collision(tmp_path, paper_3d):
    inside = paper_3d.world.to_geodetic(np.array([[240.0, 250.0, 100.0]]))[0]

    def into_the_slab(t, m):
        if m.get_type() == "GLOBAL_POSITION_INT" and 45.0 <= t < 45.5:
            m.lat, m.lon = round(inside[0] * 1e7), round(inside[1] * 1e7)
            return True
        return False

    rep = replay(doctor(MC_LOG, tmp_path / "slab.tlog", into_the_slab), paper_3d)
    r = rep.report
    assert r.crashed and not r.completed and not rep.ok
    assert _kinds(rep)[-1] == "collision"
    assert "collided with obstacle #3 (box, office slab)" in r.crash_reason
    assert r.sim_time_s == pytest.approx(45.0, abs=0.6)  # the flight ends at the impact
    assert r.items_reached == 4  # items 0-3: the leg to item 4 was being flown


def test_a_speed_above_v_max(tmp_path, paper_3d):
    def faster(t, m):
        if m.get_type() == "GLOBAL_POSITION_INT" and 40.0 <= t < 45.0:
            m.vx, m.vy = round(m.vx * 1.5), round(m.vy * 1.5)
            return True
        return False

    rep = replay(doctor(MC_LOG, tmp_path / "fast.tlog", faster), paper_3d)
    r = rep.report
    assert _kinds(rep) == ["speed"] and r.completed and not rep.ok
    # the fastest fix of those 5 s, made half as fast again
    log = read_tlog(MC_LOG)
    window = log.pos[(log.pos[:, 0] >= 40.0) & (log.pos[:, 0] < 45.0)]
    fastest = float(np.hypot(window[:, 4], window[:, 5]).max())
    assert 9.5 < fastest < 11.0  # the mission's 10 m/s leg
    assert r.max_ground_speed_mps == pytest.approx(1.5 * fastest, abs=0.05)
    v = r.violations[0]  # dated from the arming
    t_arm = float(log.heartbeats[log.heartbeats[:, 1] > 0.5, 0][0])
    assert v["t"] == pytest.approx(40.0 - t_arm, abs=0.15)
    assert "above v_max 12 m/s" in v["detail"]


def test_a_missing_item_report_is_out_of_order(tmp_path, paper_3d):
    def drop_item_4(t, m):
        if m.get_type() == "MISSION_ITEM_REACHED" and m.seq == 4:
            return None
        return False

    rep = replay(doctor(MC_LOG, tmp_path / "skip.tlog", drop_item_4), paper_3d)
    r = rep.report
    assert _kinds(rep) == ["sequence"] and not r.completed
    assert r.violations[0]["detail"] == "item 5 (waypoint) reached before item 4"
    assert r.items_reached == 7 and r.items_total == 8


def _with(tmp_path: Path, block: str) -> object:
    p = tmp_path / "doctored.toml"
    p.write_text(PAPER_3D.read_text() + block)
    return load_scenario(p)


def test_a_new_obstacle_on_the_route(tmp_path):
    # the flight passes (310, 150) at 100 m on the leg to item 5, ~57 s in
    crane = _with(tmp_path, '\n[[obstacle]]\nkind = "cylinder"\nname = "crane"\n'
                            'center = [310, 150]\nradius = 15\nz = [0, 150]\n')
    rep = replay(MC_LOG, crane)
    r = rep.report
    assert r.crashed and _kinds(rep)[-1] == "collision"
    assert "obstacle #7 (cylinder, crane)" in r.crash_reason
    assert r.sim_time_s == pytest.approx(57.0, abs=1.0)


def test_a_new_obstacle_beside_the_route(tmp_path):
    # two nodes at (300, 160, 100) and (320, 160, 100); the route passes 8.6-11.4 m south
    antenna = _with(tmp_path, '\n[[obstacle]]\nkind = "box"\nname = "antenna"\n'
                              'min = [300, 160, 100]\nmax = [320, 160, 100]\n')
    rep = replay(MC_LOG, antenna)
    r = rep.report
    assert _kinds(rep) == ["clearance"] and r.completed and not r.crashed and not rep.ok
    assert "from obstacle #7 (box, antenna)" in r.violations[0]["detail"]
    assert 8.0 < r.min_clearance_m < 9.5


def test_a_waypoint_moved_into_a_building_flies_into_it(tmp_path, paper_3d):
    # item 5, (380, 160, 100), moved into the tower ([380, 420] x [200, 260] x [0, 140])
    plan = read_plan(DATA / "paper_3d.plan")
    lat, lon, _ = paper_3d.world.to_geodetic(np.array([[400.0, 230.0, 100.0]]))[0]
    items = tuple(replace(it, x=round(lat * 1e7), y=round(lon * 1e7)) if it.seq == 5 else it
                  for it in plan.items)
    moved = replace(plan, items=items)
    assert moved.items[5].command == fm.NAV_WAYPOINT
    flown = fly(moved, paper_3d, link="none")
    log = write_tlog(tmp_path / "moved.tlog", flown, paper_3d.world, moved)
    rep = replay(log, paper_3d, moved)
    r = rep.report
    assert flown.crashed and r.crashed and not rep.ok
    assert "obstacle #4 (box, tower)" in flown.crash_reason
    assert "obstacle #4 (box, tower)" in r.crash_reason
    # the flight counts what guidance reached until the monitor's next check, up to 3.2 s
    # after the impact (sim.flight.FLUSH_EVERY samples); the replay stops at the impact
    t_hit = flown.samples[-1, 0]
    assert r.items_reached == len([s for s, t in flown.reached if t <= t_hit]) == 5
    assert r.sim_time_s == pytest.approx(flown.sim_time_s, abs=0.1)
    assert set(_kinds(rep)) == {v["kind"] for v in flown.violations}
