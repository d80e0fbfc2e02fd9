"""bench.envelope: the geometry and the error measure on their own, then a --quick run flown
in JSBSim that writes a well-formed table whose numbers make sense."""

from __future__ import annotations

import datetime
import json
import math

import numpy as np
import pytest

from bench import envelope as env


def test_zigzag_turns_by_the_angle_right_then_left():
    wp = env.zigzag(5, 150.0, 60.0, 30.0)
    d = np.diff(wp, axis=0)
    assert np.allclose(np.linalg.norm(d, axis=1), 150.0) and np.allclose(wp[:, 2], 30.0)
    hdg = np.degrees(np.arctan2(d[:, 0], d[:, 1]))
    assert hdg[0] == pytest.approx(env.FIRST_HEADING)
    assert np.allclose(np.diff(hdg), [60.0, -60.0, 60.0, -60.0])


def test_fixed_wing_legs_leave_room_for_both_fillets():
    r = env.turn_radius(55.0, env.BANK_DEG)
    for turn in (0.0, 90.0, 150.0):
        t = r * math.tan(math.radians(turn) / 2)
        assert env.leg_length("fixed-wing", 55.0, turn) >= 2 * t + 6 * r - 1e-6
    assert env.leg_length("multirotor", 8.0, 120.0) == 150.0


def _point_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    ab = b - a
    t = min(max(float((p - a) @ ab) / float(ab @ ab), 0.0), 1.0)
    return float(np.linalg.norm(a + t * ab - p))


def test_nearest_segment_matches_one_at_a_time():
    rng = np.random.default_rng(3)
    a, b = rng.normal(size=(7, 3)) * 10, rng.normal(size=(7, 3)) * 10
    p = rng.normal(size=(300, 3)) * 12
    d, k = env.nearest(p, a, b, chunk=64)  # several chunks
    one = np.array([[_point_segment(q, a[j], b[j]) for j in range(len(a))] for q in p])
    assert np.allclose(d, one.min(axis=1), atol=1e-9)
    assert np.array_equal(k, one.argmin(axis=1))


def test_piece_errors_keep_the_mission_proper_of_pieces_in_the_band():
    from flight.flown import Piece, Prediction

    pred = Prediction([Piece(0, "climb", np.array([[0, 0, 0], [0, 0, 30.0]]), 0.0, band=False),
                       Piece(2, "leg", np.array([[0, 0, 30], [100, 0, 30.0]]), 6.0, 90.0),
                       Piece(3, "leg", np.array([[100, 0, 30], [100, 100, 30.0]]), 6.0, 90.0)])
    s = np.zeros((6, 11))
    s[:, env.T] = [0, 10, 20, 30, 40, 12]
    s[:, env.X:env.Z + 1] = [[0.5, 0, 10], [50, 2, 30], [99, 1, 30], [103, 60, 31], [150, 0, 30],
                             [9, 0, 15]]
    s[:, env.BAND] = [1, 1, 1, 1, 1, 1]
    # before t0, after t1 and nearest the climb: not counted
    got = env.piece_errors(s, pred, t0=5.0, t1=35.0)
    assert set(got) == {1, 2}
    assert got[1] == pytest.approx(2.0)
    assert got[2] == pytest.approx(math.hypot(3.0, 1.0))


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("envelope") / "envelope.json"
    assert env.main(["--quick", "--out", str(out)]) == 0
    return json.loads(out.read_text())


def test_quick_run_writes_a_well_formed_table(quick):
    assert list(quick) == ["command", "date", "safety_factor", "vehicles"]
    assert quick["command"].startswith("python -m bench.envelope --quick --out ")
    datetime.date.fromisoformat(quick["date"])
    assert quick["safety_factor"] == 1.25
    assert set(quick["vehicles"]) == {"multirotor", "fixed-wing"}
    for v, t in quick["vehicles"].items():
        g = env.QUICK[v]
        assert list(t) == ["speeds", "turns", "winds", "error_m", "floor_m"]
        assert (t["speeds"], t["turns"], t["winds"]) == (list(g.speeds), list(g.turns),
                                                         list(g.winds))
        e = np.array(t["error_m"], dtype=float)  # no None: every cell was flown
        assert e.shape == (len(g.speeds), len(g.turns), len(g.winds))
        assert np.all(np.isfinite(e)) and np.all(e >= 0) and e.max() > 0


def test_a_straight_leg_strays_less_than_a_right_angle_corner(quick):
    mr, fw = quick["vehicles"]["multirotor"], quick["vehicles"]["fixed-wing"]
    i90 = mr["turns"].index(90)
    straight, corner = mr["error_m"][0][0][0], mr["error_m"][0][i90][0]
    # the F450 holds a straight line to centimetres and cuts a 6 m/s right angle by ~1 m
    assert straight < 0.5 < corner < 2.0
    # the c172x follows the 90 deg fillet it is given to a few metres (it overshot by tens
    # of metres when its guidance aimed at the vertex), a straight leg closer
    fw90 = fw["error_m"][0][fw["turns"].index(90)][0]
    assert fw["error_m"][0][0][0] < fw90 < 10.0
    # a 6 m/s wind changes a corner by centimetres, not by its size
    assert abs(mr["error_m"][0][i90][1] - corner) < 0.3 * corner
