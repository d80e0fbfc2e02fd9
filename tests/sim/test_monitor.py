"""The in-flight monitor on hand-made samples: each check against numbers worked out by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flight import mission as fm
from flight.geofence import Zone
from sim.monitor import Fence, Monitor, fences_from_items, point_in_polygon, track_errors
from sim.vehicle import GeoFrame
from tests.sim.helpers import scenario


def _monitor(**kw):
    scn = scenario(obstacles=[{"kind": "box", "name": "block", "min": [100, 100, 0],
                               "max": [120, 120, 30]}], d_min=10.0, h_min=10.0, h_max=50.0,
                   v_max=12.0)
    planned = np.array([[0.0, 0.0, 20.0], [200.0, 0.0, 20.0]])
    return scn, Monitor(scn.world, scn.constraints, planned, **kw)


def _fly(mon: Monitor, pts, v=(0.0, 0.0, 0.0), dt=0.1, band=True):
    for k, p in enumerate(pts):
        mon.sample(k * dt, *p, *v, band=band)


def test_track_errors_by_hand():
    poly = np.array([[0.0, 0.0, 0.0], [100.0, 0.0, 0.0], [100.0, 100.0, 0.0]])
    pts = np.array([[50.0, 3.0, 4.0],  # 5 m from the first leg
                    [-30.0, 40.0, 0.0],  # 50 m from the start point
                    [104.0, 60.0, 0.0],  # 4 m from the second leg, 60 % along it
                    [130.0, -40.0, 0.0]])  # 50 m from the corner
    d, seg, frac = track_errors(pts, poly)
    assert d == pytest.approx([5.0, 50.0, 4.0, 50.0])
    assert list(seg[[0, 2]]) == [0, 1]
    assert frac[0] == pytest.approx(0.5) and frac[2] == pytest.approx(0.6)


def test_clearance_breach_is_one_violation_with_its_worst_value():
    _, mon = _monitor()
    # pass the block's south-west corner node (100, 100, 20): closer than 10 m from x = 93 on
    pts = [(x, 94.0, 20.0) for x in np.arange(60.0, 96.0, 1.0)]
    pts += [(96.0, 96.0, 20.0)]  # 4 * sqrt(2) = 5.657 m from (100, 100, 20)
    pts += [(60.0, 60.0, 20.0)]
    _fly(mon, pts)
    new = mon.flush()
    assert [v["kind"] for v in new] == ["clearance"]
    assert new[0]["t"] == pytest.approx(0.1 * list(np.arange(60.0, 96.0)).index(93.0))
    assert new[0]["detail"].startswith("5.66 m from obstacle #1 (box, block) at (96.0, 96.0, 20.0)")
    assert new[0]["detail"].endswith("d_min is 10 m")
    assert mon.summary()["min_clearance_m"] == pytest.approx(4 * math.sqrt(2), abs=1e-6)


def test_breaches_carry_over_flushes_and_reopen():
    _, mon = _monitor()
    _fly(mon, [(20.0, 0.0, 20.0), (20.0, 0.0, 8.0), (20.0, 0.0, 8.5)])  # 8 < 10 - 0.8
    assert [v["kind"] for v in mon.flush()] == ["altitude"]
    mon.sample(0.3, 20.0, 0.0, 7.0, 0, 0, 0)  # still low, worse: same violation
    assert mon.flush() == []
    assert mon.violations[0]["detail"] == "altitude 7.00 m is below h_min 10 m"
    mon.sample(0.4, 20.0, 0.0, 20.0, 0, 0, 0)
    mon.sample(0.5, 20.0, 0.0, 51.0, 0, 0, 0)  # 51 > 50 + 0.8: a new breach, high
    new = mon.flush()
    assert [(v["kind"], v["t"]) for v in new] == [("altitude", 0.5)]
    assert "above h_max 50 m" in new[0]["detail"]


def test_altitude_tolerance_and_band_exemption():
    _, mon = _monitor(alt_tol=0.8)
    _fly(mon, [(20.0, 0.0, 9.3), (20.0, 0.0, 50.7)])  # within the acceptance
    _fly(mon, [(20.0, 0.0, 0.2)], band=False)  # taking off: not checked
    assert mon.flush() == []


def test_speed_violation():
    _, mon = _monitor(speed_tol=0.5)
    _fly(mon, [(20.0, 0.0, 20.0)] * 3, v=(9.0, 8.0, 0.0))  # 12.04 m/s: within 0.5
    assert mon.flush() == []
    _fly(mon, [(20.0, 0.0, 20.0)], v=(10.0, 8.0, 0.0))  # 12.81 m/s
    new = mon.flush()
    assert new[0]["kind"] == "speed"
    assert new[0]["detail"] == "ground speed 12.81 m/s is above v_max 12 m/s"


def test_collision_is_a_crash_and_truncates():
    _, mon = _monitor()
    _fly(mon, [(90.0, 110.0, 20.0), (99.0, 110.0, 20.0), (101.0, 110.0, 20.0),
               (110.0, 110.0, 20.0)])
    mon.flush()
    assert mon.crash == (pytest.approx(0.2), "collided with obstacle #1 (box, block) at "
                                            "(101.0, 110.0, 20.0)")
    assert mon.n == 3  # samples after the impact are dropped
    assert [v["kind"] for v in mon.violations] == ["clearance", "collision"]
    mon.sample(1.0, 0, 0, 20, 0, 0, 0)
    assert mon.n == 3


def test_leaving_the_world():
    scn, mon = _monitor()
    ext = scn.world.extent  # 300 x 300 x 70, margin one node (10 m)
    _fly(mon, [(295.0, 10.0, 20.0), (309.0, 10.0, 20.0), (311.0, 10.0, 20.0)])
    mon.flush()
    assert ext[0] == 300.0
    assert mon.crash[1] == "left the world at (311.0, 10.0, 20.0)"
    assert mon.violations[-1]["kind"] == "world"


def test_geofence_inclusion_and_exclusion():
    scn, mon0 = _monitor()
    geo = GeoFrame(scn.world.origin)
    square = Zone(True, ((0.0, 0.0), (200.0, 0.0), (200.0, 200.0), (0.0, 200.0)))
    disc = Zone(False, center=(50.0, 50.0), radius=20.0)
    items = fm.zone_items([square, disc], scn.world.to_geodetic)
    fences = fences_from_items(items, geo)
    assert [f.inclusion for f in fences] == [True, False]
    mon = Monitor(scn.world, scn.constraints, mon0.planned, fences)
    _fly(mon, [(10.0, 10.0, 20.0), (40.0, 40.0, 20.0), (10.0, 10.0, 20.0), (205.0, 10.0, 20.0)])
    new = mon.flush()
    assert [(v["kind"], v["t"]) for v in new] == [("geofence", 0.1), ("geofence", 0.3)]
    assert new[0]["detail"] == "inside the exclusion circle fence at (40.0, 40.0)"
    assert new[1]["detail"] == "outside the inclusion geofence at (205.0, 10.0)"


def test_point_in_polygon_matches_a_hand_square():
    v = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]])
    x = np.array([5.0, -1.0, 9.99, 10.01, 5.0])
    y = np.array([5.0, 5.0, 0.01, 5.0, 11.0])
    assert list(point_in_polygon(x, y, v)) == [True, False, True, False, False]
    f = Fence(Zone(False, center=(0.0, 0.0), radius=5.0))
    assert list(f.contains(np.array([3.0, 4.0, 4.0]), np.array([4.0, 3.0, 3.1]))) == \
        [True, True, False]


def test_map_cells_are_hit_within_half_a_node():
    from planner.lattice import Constraints
    from planner.world import World

    occ = np.zeros((10, 10), dtype=bool)
    occ[5, 5] = True  # node (50, 50) at 10 m
    w = World(occ, 10.0, altitude=20.0, map_name="t.map", map_occupied=occ.copy())
    mon = Monitor(w, Constraints(5.0, 60.0, 6.0, 12.0), np.array([[0.0, 50.0, 20.0]]))
    _fly(mon, [(40.0, 50.0, 20.0), (44.9, 50.0, 20.0), (44.0, 50.0, 20.0)])
    mon.flush()
    assert mon.crash is None  # 5.1 m from the blocked node: close (d_min 6) but not a hit
    assert [v["kind"] for v in mon.violations] == ["clearance"]
    assert mon.violations[0]["detail"].startswith("5.10 m from the map (t.map)")
    mon.sample(0.3, 45.2, 50.0, 20.0, 0, 0, 0)
    mon.flush()
    assert mon.crash == (pytest.approx(0.3), "collided with the map (t.map) at (45.2, 50.0, 20.0)")


# -- a bounded buffer (a served vehicle's flight of any length) -----------------------------
def _zigzag(n: int) -> list[tuple[float, float, float]]:
    """A path that breaches, leaves and breaches again every check: clearance past the block's
    corner, altitude below h_min, and back out, n samples long."""
    pts = []
    for k in range(n):
        phase = k % 50
        if phase < 20:
            pts.append((60.0 + 1.7 * phase, 94.0, 20.0))  # to 5.7 m of the block's corner
        elif phase < 30:
            pts.append((20.0, 0.0, 8.0 + 0.1 * (phase - 20)))  # below h_min - 0.8
        else:
            pts.append((20.0 + (phase - 30), 3.0 * math.sin(k), 20.0))
    return pts


@pytest.mark.parametrize("bound", [7, 64, 100])
def test_a_bounded_buffer_keeps_the_figures_and_violations_of_the_whole_flight(bound):
    pts = _zigzag(1234)
    _, full = _monitor()
    _, kept = _monitor(capacity=4)
    kept.bound(bound)
    for mon in (full, kept):
        for k, p in enumerate(pts):
            mon.sample(k * 0.1, *p, 1.0 + (k % 13), 0.5, 0.0, band=k % 97 != 0)
            if k % 64 == 63:
                mon.flush()
    assert len(kept._buf) <= bound and kept.n <= bound and full.n == len(pts)
    assert kept.dropped + kept.n == len(pts) and kept.dropped >= len(pts) - bound
    a, b = full.summary(), kept.summary()
    assert b == pytest.approx(a, rel=1e-12, abs=1e-9)
    assert a["min_clearance_m"] < 10.0 and a["min_altitude_m"] == pytest.approx(8.0)
    # the same breaches with the same worst values (checked in other batches, so listed in
    # another order within a batch)
    def order(v):
        return sorted(v, key=lambda e: (e["t"], e["kind"]))
    assert order(kept.violations) == order(full.violations) and len(full.violations) >= 40
    # the samples kept are the latest ones
    assert np.array_equal(kept.samples, full.samples[-kept.n:])


def test_bounding_a_long_buffer_folds_it_at_once():
    _, mon = _monitor()
    _fly(mon, [(20.0 + 0.01 * k, 0.0, 20.0) for k in range(5000)])
    before = mon.summary()
    mon.bound(300)
    assert mon.n <= 300 and mon.summary() == before
