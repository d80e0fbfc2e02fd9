"""Fixed-wing shaping: R = v^2 / (g tan bank), fillets of radius >= R, Dubins legs where the
legs are too short, and infeasibility reports that name the leg and the reason."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.errors import PlanningError
from planner.lattice import Constraints, Lattice
from planner.shaping import Airframe, dubins, dubins_words, shape_fixed_wing, turn_radius
from planner.world import World


def curvature_radii(xy: np.ndarray) -> np.ndarray:
    """Circumradius of every three consecutive points (inf on straight runs)."""
    a, b, c = xy[:-2], xy[1:-1], xy[2:]
    ab, bc, ca = (np.linalg.norm(b - a, axis=1), np.linalg.norm(c - b, axis=1),
                  np.linalg.norm(a - c, axis=1))
    cross = np.abs((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])
    with np.errstate(divide="ignore"):
        return np.where(cross > 1e-9 * ab * bc, ab * bc * ca / (2 * cross), np.inf)


def headings(xy: np.ndarray) -> np.ndarray:
    d = np.diff(xy, axis=0)
    return np.arctan2(d[:, 1], d[:, 0])


def test_turn_radius_by_hand():
    # 25 m/s at 30 deg: 625 / (9.80665 * tan 30) = 110.3875 m
    assert turn_radius(25.0, 30.0) == pytest.approx(625.0 / (9.80665 * math.tan(math.pi / 6)))
    assert turn_radius(25.0, 30.0) == pytest.approx(110.3875, abs=1e-4)
    assert turn_radius(25.0, 45.0) == pytest.approx(625.0 / 9.80665)
    assert turn_radius(10.0, 45.0, g=10.0) == pytest.approx(10.0)
    with pytest.raises(PlanningError, match="bank"):
        turn_radius(25.0, 90.0)


def test_right_angle_corner_at_25_mps_gets_a_fillet_of_radius_at_least_r():
    ac = Airframe(speed_mps=25.0, bank_deg=30.0, max_climb_deg=10.0)
    R = turn_radius(25.0, 30.0)
    wp = np.array([[0.0, 0.0, 60.0], [800.0, 0.0, 60.0], [800.0, 800.0, 60.0]])
    s = shape_fixed_wing(wp, ac)
    assert s.feasible and s.reason == ""
    (t,) = s.turns
    assert t.kind == "fillet" and t.corner == 1 and t.radius >= R
    assert t.angle_rad == pytest.approx(math.pi / 2)
    assert t.center == pytest.approx([800.0 - R, R])
    xy = s.points[:, :2]
    on_arc = np.abs(np.hypot(*(xy - t.center).T) - R) < 1e-6
    assert on_arc.sum() >= 19  # 5 degree chords: 18 of them, 19 points
    assert (curvature_radii(xy) >= R * (1 - 1e-9)).all()
    # tangent points R tan 45 = R before and after the corner, path continuous in heading
    assert xy[on_arc][0] == pytest.approx([800.0 - R, 0.0])
    assert xy[on_arc][-1] == pytest.approx([800.0, R])
    assert np.abs(np.diff(headings(xy))).max() <= math.radians(5.0) + 1e-9
    assert np.allclose(s.points[:, 2], 60.0)
    assert s.points[0] == pytest.approx(wp[0]) and s.points[-1] == pytest.approx(wp[-1])


def test_steep_and_vertical_legs_are_infeasible_with_the_reason():
    ac = Airframe(25.0)
    steep = np.array([[0.0, 0.0, 50.0], [1000.0, 0.0, 50.0],
                      [2000.0, 0.0, 50.0 + 1000.0 * math.tan(math.radians(15.0))]])
    s = shape_fixed_wing(steep, ac)
    assert not s.feasible
    assert s.reason == "leg 1: climb angle 15.0 deg exceeds 10 deg (+267.9 m over 1000.0 m)"
    up = np.array([[0.0, 0.0, 50.0], [0.0, 0.0, 80.0], [500.0, 0.0, 80.0]])
    s = shape_fixed_wing(up, ac)
    assert not s.feasible and s.findings[0].code == "vertical-leg" and s.findings[0].leg == 0
    gentle = steep.copy()
    gentle[2, 2] = 50.0 + 1000.0 * math.tan(math.radians(9.0))
    assert shape_fixed_wing(gentle, ac).feasible
    # a descent limit of its own: 15 deg down passes at 16, 15 deg up does not at 10
    down = steep.copy()
    down[2, 2] = 300.0
    down[:2, 2] = 300.0 + 1000.0 * math.tan(math.radians(15.0))
    both = Airframe(25.0, max_descent_deg=16.0)
    assert shape_fixed_wing(down, both).feasible and not shape_fixed_wing(down, ac).feasible
    assert shape_fixed_wing(steep, both).reason == \
        "leg 1: climb angle 15.0 deg exceeds 10 deg (+267.9 m over 1000.0 m)"


def test_short_leg_is_flown_as_a_dubins_path_through_both_waypoints():
    ac = Airframe(25.0)
    R = ac.radius
    wp = np.array([[0.0, 0.0, 50.0], [1000.0, 0.0, 50.0], [1050.0, 50.0, 50.0],
                   [1050.0, 1000.0, 50.0]])
    s = shape_fixed_wing(wp, ac)
    assert s.feasible
    (w,) = s.findings
    assert w.code == "short-leg" and w.leg == 1 and w.severity == "warning"
    assert f"R = {R:.1f} m" in w.message
    xy = s.points[:, :2]
    for q in wp[1:3, :2]:  # flown through, not cut
        assert np.min(np.hypot(*(xy - q).T)) < 1e-9
    assert all(t.radius >= R for t in s.turns) and {t.kind for t in s.turns} == {"dubins"}
    assert (curvature_radii(xy) >= R * (1 - 1e-6)).all()
    # a leg long enough for both of its turns keeps its fillets
    wp[2:, 1] += 1000.0
    s = shape_fixed_wing(wp, ac)
    assert s.feasible and not s.findings and {t.kind for t in s.turns} == {"fillet"}


def test_fillet_clipping_an_obstacle_is_flown_through_the_waypoint_instead():
    # corner (500, 100): the R = 110 m fillet bulges to (468, 132), inside a block at
    # x 450-470, y 130-150 that both legs pass 30 m from (d_min 20 m)
    occ = np.zeros((80, 80), dtype=bool)
    occ[45:48, 13:16] = True
    w = World(occ, 10.0, altitude=60.0)
    lat = Lattice(w, Constraints(h_min=0.0, h_max=200.0, d_min=20.0))
    wp = np.array([[100.0, 100.0, 60.0], [500.0, 100.0, 60.0], [500.0, 600.0, 60.0]])
    assert all(lat.segment_ok(a[:2], b[:2]) for a, b in zip(wp[:-1], wp[1:], strict=True))
    ac = Airframe(25.0)
    s = shape_fixed_wing(wp, ac, lattice=lat)
    assert s.feasible, s.reason
    assert {t.kind for t in s.turns} == {"dubins"} and all(t.radius >= ac.radius
                                                           for t in s.turns)
    assert [f.code for f in s.findings] == ["dubins", "dubins"]
    assert np.min(np.hypot(*(s.points[:, :2] - wp[1, :2]).T)) < 1e-9  # through the corner
    for a, b in zip(s.points[:-1, :2], s.points[1:, :2], strict=True):
        assert lat.segment_ok(a, b) and w.segment_clearance(a, b)[0] >= 20.0
    assert (curvature_radii(s.points[:, :2]) >= ac.radius * (1 - 1e-6)).all()
    # without the block the corner is simply filleted
    free = Lattice(World(np.zeros_like(occ), 10.0, altitude=60.0), lat.constraints)
    s = shape_fixed_wing(wp, ac, lattice=free)
    assert s.feasible and [t.kind for t in s.turns] == ["fillet"]
    # and where no turn of radius R fits, the report names the leg and the reason
    tight = np.array([[100.0, 100.0, 60.0], [500.0, 100.0, 60.0], [500.0, 120.0, 60.0],
                      [100.0, 120.0, 60.0]])
    s = shape_fixed_wing(tight, ac, lattice=free)
    assert not s.feasible and s.findings[-1].code == "clearance"
    assert s.reason == "leg 1: the turn-limited path (R = 110.4 m) from waypoint 1 to 2 " \
        "leaves the world"


def _fly(q0, word, segs, r):
    """End pose of a Dubins word flown exactly (arcs integrated in closed form)."""
    x, y, h = q0
    for kind, seg in zip(word, segs, strict=True):
        if kind == "S":
            x, y = x + seg * r * math.cos(h), y + seg * r * math.sin(h)
        else:
            side = 1.0 if kind == "L" else -1.0
            cx, cy = x - side * r * math.sin(h), y + side * r * math.cos(h)
            h += side * seg
            x, y = cx + side * r * math.sin(h), cy - side * r * math.cos(h)
    return x, y, h


def test_every_dubins_word_reaches_the_goal_pose():
    rng = np.random.default_rng(11)
    counts = {}
    for _ in range(400):
        q0 = (0.0, 0.0, 0.0)
        d = float(rng.uniform(0.0, 6.0))
        beta = float(rng.uniform(0, 2 * math.pi))
        alpha = float(rng.uniform(0, 2 * math.pi))
        q0 = (0.0, 0.0, alpha)
        for word, segs in dubins_words(alpha, beta, d).items():
            counts[word] = counts.get(word, 0) + 1
            x, y, h = _fly(q0, word, segs, 1.0)
            assert (x, y) == pytest.approx((d, 0.0), abs=1e-9), word
            assert math.cos(h - beta) == pytest.approx(1.0, abs=1e-9), word
    assert set(counts) == {"LSL", "RSR", "LSR", "RSL", "RLR", "LRL"}


def test_dubins_by_hand_and_on_random_poses():
    # a U-turn onto the parallel track 2R away: a half circle
    xy, arcs, length = dubins((0.0, 0.0, 0.0), (0.0, 20.0, math.pi), 10.0)
    assert length == pytest.approx(math.pi * 10.0) and xy[-1] == pytest.approx([0.0, 20.0])
    assert dubins((0.0, 0.0, 0.0), (100.0, 0.0, 0.0), 10.0)[2] == pytest.approx(100.0)
    assert len(dubins_words(0.0, 0.0, 10.0)) >= 4
    rng = np.random.default_rng(3)
    for _ in range(300):
        q0 = (*rng.uniform(-200, 200, 2), rng.uniform(-math.pi, math.pi))
        q1 = (*rng.uniform(-200, 200, 2), rng.uniform(-math.pi, math.pi))
        xy, arcs, length = dubins(q0, q1, 30.0, math.radians(2.0))
        assert xy[0] == pytest.approx(q0[:2]) and xy[-1] == pytest.approx(q1[:2], abs=1e-6)
        chords = np.linalg.norm(np.diff(xy, axis=0), axis=1)
        assert chords.sum() <= length + 1e-6 and chords.sum() >= 0.999 * length - 1e-6
        assert length >= math.hypot(q1[0] - q0[0], q1[1] - q0[1]) - 1e-9
        h = headings(xy[np.concatenate([[True], chords > 1e-6])])
        end = (h[-1] - q1[2] + math.pi) % (2 * math.pi) - math.pi
        assert abs(end) <= math.radians(1.0) + 1e-6  # last chord: half a 2-degree step off
        assert (curvature_radii(xy) >= 30.0 * (1 - 1e-6)).all()
        assert all(a.radius == 30.0 for a in arcs)
