"""sim.replay on logs the project recorded (tests/data/tlog) and on logs built message by
message: the numbers, the continuous clearance, the items in order, the vehicle and the
mission found in the log."""

from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np
import pytest

from flight import mission as fm
from flight.mission_protocol import mav
from flight.plan_file import read_plan
from planner.errors import UserError
from planner.scenario import load_scenario
from sim.monitor import X, Y, Z
from sim.replay import replay
from sim.tlog_reader import read_tlog
from tests.sim.helpers import mission, scenario

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "tests" / "data" / "tlog"
MC_LOG = DATA / "paper_3d_mavsdk.tlog"
FW_LOG = DATA / "fw_strip_none.tlog"


@pytest.fixture(scope="module")
def paper_3d():
    return load_scenario(ROOT / "missions" / "paper_3d.toml")


@pytest.fixture(scope="module")
def mc(paper_3d):
    return replay(MC_LOG, paper_3d)


@pytest.fixture(scope="module")
def fw():
    scn = load_scenario(DATA / "fw_strip.toml")
    return scn, replay(FW_LOG, scn, read_plan(DATA / "fw_strip.plan"))


def _fly_report(name: str) -> dict:
    return json.loads((DATA / f"{name}.fly.json").read_text())


def test_multirotor_through_the_endpoint_replays_as_it_flew(mc):
    r = mc.report
    assert mc.mission_source == "log" and mc.notes == []
    assert r.vehicle == "multirotor" and r.link == "replay"
    assert r.completed and not r.crashed and r.violations == [] and mc.ok
    assert r.items_reached == r.items_total == 8
    assert [s for s, _ in r.reached] == list(range(8))
    fly = _fly_report("paper_3d_mavsdk")
    # the numbers of the flight, from 10 Hz fixes instead of the monitor's 20 Hz samples
    assert r.sim_time_s == pytest.approx(fly["sim_time_s"], abs=0.1)
    assert r.min_clearance_m == pytest.approx(11.3274, abs=1e-3)
    assert r.min_clearance_m == pytest.approx(fly["min_clearance_m"], abs=0.05)
    assert r.max_ground_speed_mps == pytest.approx(fly["max_ground_speed_mps"], abs=0.01)
    assert r.max_ground_speed_mps < 12.0
    assert r.track_rms_m == pytest.approx(fly["track_rms_m"], abs=0.01)
    assert r.track_max_m == pytest.approx(fly["track_max_m"], abs=0.05)
    assert r.max_altitude_m == pytest.approx(fly["max_altitude_m"], abs=0.05)
    assert r.min_altitude_m == pytest.approx(fly["min_altitude_m"], abs=0.2)  # climbing 2 m/s


def test_multirotor_legs(mc):
    legs = mc.legs
    assert [leg["item"] for leg in legs] == [0, 2, 3, 4, 5, 6, 7]  # item 1 is DO_CHANGE_SPEED
    assert [leg["command"] for leg in legs] == ["takeoff"] + ["waypoint"] * 5 + ["land"]
    assert all(leg["reached"] for leg in legs)
    # the ENU waypoints `uavtp plan` gave (degE7 positions: within a centimetre)
    targets = [leg["target"] for leg in legs[1:6]]
    assert np.array(targets) == pytest.approx(np.array(
        [[0, 300, 20], [80, 200, 100], [240, 140, 100], [380, 160, 100], [480, 140, 20]]),
        abs=0.01)
    assert sum(leg["samples"] for leg in legs) >= 1370  # 137 s at 10 Hz
    for leg in legs[2:6]:
        assert leg["track_rms_m"] < 0.3 and leg["flown_m"] == pytest.approx(
            leg["planned_m"], rel=0.02)
    # the smallest clearance is on the leg to item 5; the legs' minimum is the flight's
    assert min(leg["min_clearance_m"] for leg in legs[1:6] if leg["samples"]) == \
        pytest.approx(mc.report.min_clearance_m, abs=1e-3)
    assert legs[4]["min_clearance_m"] == pytest.approx(mc.report.min_clearance_m, abs=1e-3)
    t = [leg["t_reached"] for leg in legs]
    assert t == sorted(t) and t[-1] == pytest.approx(mc.report.sim_time_s, abs=0.01)


def test_mission_found_in_the_log_is_the_one_uploaded(paper_3d):
    log = read_tlog(MC_LOG)
    plan = read_plan(DATA / "paper_3d.plan")
    assert log.system == (1, 1) and log.vehicle == "multirotor"
    got = log.mission
    assert fm.mission_differences(plan, got, home=False, compare_current=False) == []
    assert len(got.fence) == 14
    # given explicitly, the same plan: no note, the same verdict
    r = replay(log, paper_3d, plan)
    assert r.notes == [] and r.mission_source == "given" and r.ok


def test_clearance_between_fixes_is_the_exact_minimum(mc, paper_3d):
    """Brute force: the flown polyline sampled every 2 cm comes no closer than the replay's
    minimum, and that minimum is reached within the sampling error (1 cm)."""
    w = paper_3d.world
    s = mc.report.samples
    band = s[:, 10] > 0.5
    # band segments only (as the minimum), between consecutive samples
    a, b = s[:-1, X:Z + 1], s[1:, X:Z + 1]
    keep = band[:-1] & band[1:]
    a, b = a[keep], b[keep]
    n = np.maximum(2, np.ceil(np.linalg.norm(b - a, axis=1) / 0.02).astype(int) + 1)
    dense = np.concatenate([a[i] + np.linspace(0, 1, n[i])[:, None] * (b[i] - a[i])
                            for i in range(len(a))])
    brute = float(w.clearance_at(dense).min())
    assert brute >= mc.report.min_clearance_m - 1e-6
    assert brute == pytest.approx(mc.report.min_clearance_m, abs=0.01)


def test_fixed_wing_without_the_endpoint(fw):
    scn, rep = fw
    r = rep.report
    fly = _fly_report("fw_strip_none")
    assert r.vehicle == "fixed-wing" and r.completed and r.ok
    assert r.items_reached == r.items_total == 6
    assert r.sim_time_s == pytest.approx(fly["sim_time_s"], abs=0.1)
    assert r.min_clearance_m == pytest.approx(fly["min_clearance_m"], abs=0.05)
    assert r.max_ground_speed_mps == pytest.approx(fly["max_ground_speed_mps"], abs=0.01)
    assert r.track_rms_m == pytest.approx(fly["track_rms_m"], abs=0.05)
    assert r.track_max_m == pytest.approx(fly["track_max_m"], abs=0.1)
    # the nearest occupied nodes are the hangar's ground row (y = 900, z = 0, x = 1000,
    # 1100, 1200): flying east along y ~ 600 about 120 m up, the clearance is smallest
    # abeam a node, hypot(900 - y, z) with y and z of the flown path at that x
    s = r.samples
    leg1 = s[(s[:, X] > 900) & (s[:, X] < 1300)]
    xn = np.array([1000.0, 1100.0, 1200.0])
    y, z = np.interp(xn, leg1[:, X], leg1[:, Y]), np.interp(xn, leg1[:, X], leg1[:, Z])
    hand = float(np.min(np.hypot(900.0 - y, z)))
    assert r.min_clearance_m == pytest.approx(hand, abs=0.05)
    assert 322.0 < r.min_clearance_m < 324.0
    assert [leg["command"] for leg in rep.legs] == ["takeoff", "waypoint", "waypoint",
                                                    "waypoint", "land"]
    land = rep.legs[-1]
    assert land["reached"] and land["target"][2] == pytest.approx(0.0, abs=0.5)


def test_a_log_without_its_mission_needs_one(fw):
    scn, _ = fw
    with pytest.raises(UserError, match="no mission in the log.*--mission"):
        replay(FW_LOG, scn)


# -- logs built message by message ---------------------------------------------------------
WORLD = {"size": [31, 31, 8], "resolution": 10.0}
POST = [{"kind": "box", "name": "post", "min": [100, 100, 0], "max": [100, 100, 40]}]


def _write(path: Path, scn, fixes, *, reached=(), current=(), vtype=mav.MAV_TYPE_QUADROTOR,
           autopilot=mav.MAV_AUTOPILOT_PX4, attitude=True, gcs=True, texts=(),
           emergency_from=None) -> Path:
    """A tlog of a vehicle (sysid 1) with fixes (t, x, y, z, ve, vn, vu) in the scenario's
    frame, armed from t = 0 to the end, and a ground station (sysid 255) beside it."""
    w = scn.world
    veh = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    gcs_mav = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    out: list[tuple[float, bytes]] = []
    t_end = max(f[0] for f in fixes)
    for k in range(int(t_end) + 1):
        state = mav.MAV_STATE_EMERGENCY if emergency_from is not None and \
            k >= emergency_from else mav.MAV_STATE_ACTIVE
        out.append((float(k), mav.MAVLink_heartbeat_message(
            vtype, autopilot, mav.MAV_MODE_FLAG_SAFETY_ARMED, 0, state, 3).pack(veh)))
        if gcs:
            out.append((float(k), mav.MAVLink_heartbeat_message(
                mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3).pack(gcs_mav)))
    lla = w.to_geodetic(np.array([f[1:4] for f in fixes]))
    for (t, *_, ve, vn, vu), (lat, lon, alt) in zip(fixes, lla, strict=True):
        ms = int(t * 1000)
        out.append((t, mav.MAVLink_global_position_int_message(
            ms, round(lat * 1e7), round(lon * 1e7), round(alt * 1000),
            round((alt - w.origin.alt) * 1000), round(vn * 100), round(ve * 100),
            round(-vu * 100), 65535).pack(veh)))
        if attitude:
            out.append((t, mav.MAVLink_attitude_message(ms, 0.0, 0.0, 0.0, 0, 0, 0).pack(veh)))
    for t, seq in reached:
        out.append((t, mav.MAVLink_mission_item_reached_message(seq).pack(veh)))
    for t, seq, state in current:
        out.append((t, mav.MAVLink_mission_current_message(seq, 3, state, 1).pack(veh)))
    for t, sev, text in texts:
        out.append((t, mav.MAVLink_statustext_message(sev, text.encode()).pack(veh)))
    out.sort(key=lambda r: r[0])
    path.write_bytes(b"".join(struct.pack(">Q", int(round(t * 1e6))) + f for t, f in out))
    return path


def _pass_by_the_post(tmp_path: Path, **kw):
    """A pass along y = 95 at 20 m, 10 m/s, a fix every 2 s (every 20 m): the fixes at
    x = 90 and 110 are 11.18 m from the post's node (100, 100, 20), the line between them
    5 m from it."""
    scn = scenario(WORLD, POST, d_min=8.0)
    m = mission(scn, [(0.0, 95.0, 20.0), (200.0, 95.0, 20.0)], end=None)
    fixes = [(2.0 * k, 10.0 + 20.0 * k, 95.0, 20.0, 10.0, 0.0, 0.0) for k in range(10)]
    reached = kw.pop("reached", [(0.0, 0), (0.0, 1), (18.0, 2)])
    return scn, m, _write(tmp_path / "pass.tlog", scn, fixes, reached=reached, **kw)


def test_a_breach_between_two_fixes_is_found(tmp_path):
    scn, m, path = _pass_by_the_post(tmp_path)
    r = replay(path, scn, m)
    rep = r.report
    assert rep.min_clearance_m == pytest.approx(5.0, abs=0.02)
    assert [v["kind"] for v in rep.violations] == ["clearance"]
    v = rep.violations[0]
    assert "5.00 m from obstacle #1 (box, post)" in v["detail"] and "d_min is 8 m" in v["detail"]
    assert v["t"] == pytest.approx(9.0, abs=0.01)  # half-way between the fixes at 8 s and 10 s
    # every fix on its own is 11.18 m or more from the post: a sampled check sees nothing
    fixes = rep.samples[np.isin(rep.samples[:, 0], np.arange(10) * 2.0)]
    assert scn.world.clearance_at(fixes[:, X:Z + 1]).min() == pytest.approx(
        np.hypot(10.0, 5.0), abs=0.02)
    assert rep.completed and not r.ok


def test_vehicle_kind_and_system_come_from_the_log(tmp_path):
    scn, m, path = _pass_by_the_post(tmp_path, vtype=mav.MAV_TYPE_FIXED_WING)
    log = read_tlog(path)
    assert log.system == (1, 1) and log.vehicle == "fixed-wing"  # not the GCS (255)
    assert replay(log, scn, m).report.vehicle == "fixed-wing"


def test_items_out_of_order_are_a_sequence_violation(tmp_path):
    scn, m, path = _pass_by_the_post(tmp_path, reached=[(0.0, 0), (18.0, 2)])
    # item 1 is DO_CHANGE_SPEED: passed, not reached, as PX4 reports it -> still in order
    r = replay(path, scn, m).report
    assert r.items_reached == 3 and r.completed
    assert "sequence" not in {v["kind"] for v in r.violations}
    scn, m, path = _pass_by_the_post(tmp_path, reached=[(18.0, 2), (18.0, 4)])
    r = replay(path, scn, m).report
    seq = [v for v in r.violations if v["kind"] == "sequence"]
    assert [v["detail"] for v in seq] == [
        "item 2 (waypoint) reached before item 0",
        "the vehicle reports item 4 reached; the mission has 3 items"]
    assert r.items_reached == 2 and not r.completed  # 0 was never reached


def test_items_from_mission_current_when_nothing_says_reached(tmp_path):
    scn, m, path = _pass_by_the_post(
        tmp_path, reached=[], current=[(0.0, 0, 3), (0.5, 2, 3), (18.0, 2, 5)])
    r = replay(path, scn, m)
    assert any("MISSION_CURRENT" in n for n in r.notes)
    assert r.report.items_reached == 3 and r.report.completed
    assert [s for s, _ in r.report.reached] == [0, 1, 2]


def test_a_crash_the_vehicle_reported(tmp_path):
    scn, m, path = _pass_by_the_post(
        tmp_path, texts=[(12.0, mav.MAV_SEVERITY_CRITICAL, "crash: flipped over (roll 95 deg)"),
                         (13.0, mav.MAV_SEVERITY_WARNING, "crash: a warning is no crash")])
    r = replay(path, scn, m).report
    assert r.crashed and not r.completed and r.crash_reason == "flipped over (roll 95 deg)"
    assert r.violations[-1] == {"t": 12.0, "kind": "crash",
                                "detail": "flipped over (roll 95 deg)"}
    assert r.sim_time_s == 12.0 and r.samples[-1, 0] <= 12.0
    assert r.items_reached == 2  # item 2 was reported at 18 s, after the crash
    scn, m, path = _pass_by_the_post(tmp_path, emergency_from=6)
    r = replay(path, scn, m).report
    assert r.crashed and r.sim_time_s == 6.0 and "MAV_STATE_EMERGENCY" in r.crash_reason
    assert [v["kind"] for v in r.violations] == ["crash"]  # before the post (t = 9 s)


def test_ardupilot_item_0_is_home(tmp_path):
    # ArduPilot keeps home in item 0 and reports the others reached from item 1 on
    scn, m, path = _pass_by_the_post(tmp_path, reached=[(18.0, 2)], gcs=False,
                                     autopilot=mav.MAV_AUTOPILOT_ARDUPILOTMEGA)
    r = replay(path, scn, m)
    assert any("item 0 is home" in n for n in r.notes)
    assert r.report.items_total == 2 and r.report.items_reached == 2 and r.report.completed
    assert "sequence" not in {v["kind"] for v in r.report.violations}


def test_a_flight_elsewhere_is_bad_input(tmp_path):
    _, m, path = _pass_by_the_post(tmp_path)
    elsewhere = scenario({**WORLD, "origin": {"lat": 46.0, "lon": 7.0, "alt": 500.0}}, POST)
    with pytest.raises(UserError, match="not in the world of .* 1[0-9][0-9].[0-9] km from the "
                                        "origin"):
        replay(path, elsewhere, m)
