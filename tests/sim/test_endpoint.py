"""The mock PX4 endpoint against real clients (MAVSDK 4 and our pymavlink client) on free
loopback ports: a planned mission uploaded, downloaded identical, armed, started and flown
to landing; rejections that keep the old mission; a lossy link; the in-flight monitor; the
tlog. Every wait has a timeout."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from pymavlink import mavutil

import planner
from flight import link as fl
from flight import mission as fm
from flight.errors import MissionRejected
from flight.feasibility import validator
from flight.mission import from_plan
from planner.scenario import load_scenario
from reliability.relay import Faults, Relay
from sim.flight import fly
from sim.px4.endpoint import Endpoint
from sim.px4.ground_station import fly_mission, fly_through_endpoint
from sim.vehicle import GeoFrame
from tests.sim.helpers import mission, scenario

ROOT = Path(__file__).resolve().parents[2]
CLIENTS = ["mavsdk", "pymavlink"]


@pytest.fixture(scope="module", autouse=True)
def quiet():
    fl.quiet_mavsdk_logs()


@pytest.fixture(scope="module")
def paper():
    """paper_3d, the A* plan as a mission (with two rally points), and its --link none
    flight."""
    scn = load_scenario(ROOT / "missions" / "paper_3d.toml")
    m = from_plan(planner.plan_scenario(scn, "astar"), scn)
    geo = GeoFrame(scn.world.origin)
    rally = []
    for x, y in ((0.0, 260.0), (480.0, 100.0)):
        lat, lon, _ = geo.geodetic(x, y, 0.0)
        rally.append(fm.MissionItem(0, fm.FRAME_GLOBAL_RELATIVE_ALT, fm.NAV_RALLY_POINT,
                                    autocontinue=0, x=round(lat * 1e7), y=round(lon * 1e7),
                                    z=30.0, mission_type=fm.RALLY))
    m = replace(m, rally=fm.resequence(rally, fm.RALLY))
    return scn, m, fly(m, scn)


def stored(ep) -> fm.Mission:
    s = ep.autopilot.server
    return fm.Mission((0.0, 0.0, 0.0), s.items(fm.MISSION), s.items(fm.FENCE),
                      s.items(fm.RALLY))


@pytest.mark.parametrize("client", CLIENTS)
def test_a_planned_mission_flies_through_the_endpoint(paper, client, tmp_path):
    scn, m, ref = paper
    tlog = tmp_path / "f.tlog"
    start = 1_790_000_000.0  # 2026-09-21T13:33:20Z
    with Endpoint(scn, tlog=tlog, start_time=start) as ep:
        run = fly_mission(ep.url, m, client, flight_timeout_s=60)
        # what the vehicle stored is what was sent: mission, fence and rally
        assert fl.verify(m, stored(ep)) == []
        assert [len(stored(ep).of_type(t)) for t in fl.TYPES] == [9, len(m.fence), 2]
        report = ep.autopilot.report(client)
    assert run.download_s and set(run.upload_s) == {"mission", "fence", "rally"}
    assert run.finished and run.landed and run.reached == run.total == 9
    assert "Mission finished, landed" in run.texts
    assert report.completed and not report.crashed and report.violations == []
    assert report.items_reached == report.items_total == 9 and report.link == client
    # lockstep: the same flight, bit for bit, as --link none
    assert np.array_equal(report.samples, ref.samples)
    assert report.sim_time_s == ref.sim_time_s
    # the tlog: every message in and out as sent, readable by pymavlink, stamped with the
    # start time plus simulated time
    log = mavutil.mavlink_connection(str(tlog))
    kinds, reached, t_prev, ok, seqs = {}, [], start, True, []
    while (msg := log.recv_match()) is not None:
        key = (msg.get_srcSystem(), msg.get_type())
        kinds[key] = kinds.get(key, 0) + 1
        ok = ok and msg._timestamp >= t_prev - 1e-6
        t_prev = msg._timestamp
        if msg.get_srcSystem() == 1:
            seqs.append(msg.get_seq())
        if msg.get_type() == "MISSION_ITEM_REACHED":
            reached.append(msg.seq)
    assert ok and reached == list(range(9))
    # the vehicle's own sequence numbers, none skipped: what went out is what is logged
    assert len(seqs) > 1000 and all((b - a) % 256 == 1 for a, b in zip(seqs[:-1], seqs[1:],
                                                                        strict=True))
    gcs = {s for s, name in kinds if name == "COMMAND_LONG"}
    assert len(gcs) == 1 and gcs != {1}
    g = gcs.pop()  # MAVSDK is system 245, our client 255
    assert kinds[(g, "MISSION_COUNT")] >= 3 and kinds[(g, "MISSION_ITEM_INT")] >= 9 + 2
    assert kinds[(1, "MISSION_REQUEST_INT")] >= 9 and kinds[(1, "COMMAND_ACK")] >= 2
    # telemetry at its nominal 10 Hz of simulated time, whatever the speed-up
    assert kinds[(1, "GLOBAL_POSITION_INT")] == pytest.approx(10 * (t_prev - start), rel=0.05)
    for name in ("HEARTBEAT", "LOCAL_POSITION_NED", "ATTITUDE", "VFR_HUD", "SYS_STATUS",
                 "EXTENDED_SYS_STATE", "HOME_POSITION", "MISSION_CURRENT", "STATUSTEXT"):
        assert kinds.get((1, name), 0) > 0, name


@pytest.mark.parametrize("client", CLIENTS)
def test_an_infeasible_upload_is_refused_and_the_old_mission_stays(paper, client):
    scn, m, _ = paper
    bad = from_plan(planner.result.PlanResult(
        "straight", 0, True, np.zeros((0, 3), dtype=np.int64),
        np.array([[0.0, 300.0, 20.0], [480.0, 140.0, 20.0]])), scn)
    code, reason = validator(m.home, scn)(fm.MISSION, bad.items)
    assert code != 0 and reason.startswith("item 3: ") and "south hill" in reason
    with Endpoint(scn) as ep:
        link = fl.open_link(ep.url, client, timeout_s=5)
        try:
            link.upload(fm.MISSION, m.items)
            with pytest.raises(MissionRejected) as e:
                link.upload(fm.MISSION, bad.items)
            assert str(e.value).endswith(reason)
            if client == "pymavlink":
                assert e.value.result == code
            else:  # MAVSDK's own name of the MAV_MISSION_RESULT
                assert f"MAVSDK {MAVSDK_RESULT[code]}" in str(e.value)
            back = link.download(fm.MISSION)
        finally:
            link.close()
    assert len(back) == len(m.items)
    assert all(fm.same_on_wire(a, b, ignore_current=True)
               for a, b in zip(m.items, back, strict=True))


MAVSDK_RESULT = {5: "INVALID_ARGUMENT", 10: "INVALID_ARGUMENT", 11: "INVALID_ARGUMENT",
                 12: "INVALID_ARGUMENT", 14: "DENIED", 3: "UNSUPPORTED"}


def lawnmower(n_items: int):
    """A 500 m x 500 m open world and a feasible mission of ``n_items`` items."""
    scn = scenario(world={"size": [51, 51, 8], "resolution": 10.0}, goal=[480, 480, 20])
    wps = [(20.0, 20.0, 20.0)]
    k = 0
    while len(wps) < n_items - 2:  # + speed and land
        y = 20.0 + 10.0 * (k // 2)
        wps.append((480.0 if (k // 2) % 2 == 0 else 20.0, y, 20.0) if k % 2 == 0 else
                   (20.0 if (k // 2) % 2 == 0 else 480.0, y + 10.0, 20.0))
        k += 1
    m = mission(scn, wps)
    return scn, replace(m, items=fm.resequence(m.items, fm.MISSION))


@pytest.mark.parametrize("client", CLIENTS)
def test_uploads_survive_ten_percent_loss_each_way(client):
    scn, m = lawnmower(50)
    assert len(m.items) == 50
    with Endpoint(scn) as ep, \
            Relay(("127.0.0.1", ep.port), up=Faults(drop=0.1), seed=7) as relay:
        link = fl.open_link(relay.url, client, timeout_s=10)
        try:
            link.upload(fm.MISSION, m.items)
        finally:
            link.close()
        assert fl.verify(m, stored(ep), types=(fm.MISSION,)) == []
        st = relay.stats()
    assert st["up"]["dropped"] >= 2 and st["down"]["dropped"] >= 2


def test_a_geofence_breach_in_flight_is_a_warning_and_a_violation():
    """A fence the mission breaks, stored past the upload check (which would refuse the pair:
    here the check is bypassed, what is tested is the monitor in flight): the monitor sees
    the breach, the ground station gets a STATUSTEXT warning."""
    scn = scenario()
    m = mission(scn, [(20.0, 20.0, 20.0), (200.0, 20.0, 20.0), (200.0, 200.0, 25.0)])
    geo = GeoFrame(scn.world.origin)
    square = [(90.0, 0.0), (130.0, 0.0), (130.0, 40.0), (90.0, 40.0)]
    fence = []
    for x, y in square:
        lat, lon, _ = geo.geodetic(x, y, 0.0)
        fence.append(fm.MissionItem(0, fm.FRAME_GLOBAL, fm.NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
                                    autocontinue=0, param1=4.0, x=round(lat * 1e7),
                                    y=round(lon * 1e7), mission_type=fm.FENCE))
    m = replace(m, fence=fm.resequence(fence, fm.FENCE))
    assert validator(m.home, scn, stored=lambda: fm.Mission(m.home, m.items))(
        fm.FENCE, m.fence)[0] == mavutil.mavlink.MAV_MISSION_DENIED
    with Endpoint(scn) as ep:
        ep.autopilot._validator = lambda mission_type, items: (0, "")
        run = fly_mission(ep.url, m, "pymavlink", flight_timeout_s=60)
        report = ep.autopilot.report("pymavlink")
    kinds = [v["kind"] for v in report.violations]
    assert kinds == ["geofence"] and "inside the exclusion polygon" in \
        report.violations[0]["detail"]
    assert report.completed and run.finished
    assert any(t.startswith("geofence: inside the exclusion") for t in run.texts)


def test_mavlogdump_reads_the_tlog(tmp_path):
    scn = scenario()
    m = mission(scn, [(20.0, 20.0, 20.0), (60.0, 20.0, 20.0)])
    tlog = tmp_path / "short.tlog"
    report, _ = fly_through_endpoint(m, scn, "pymavlink", tlog=str(tlog))
    assert report.completed
    dump = Path(sys.executable).parent / "mavlogdump.py"
    out = subprocess.run([sys.executable, str(dump), "--types", "MISSION_ITEM_REACHED",
                          str(tlog)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.count("MISSION_ITEM_REACHED") == 4
