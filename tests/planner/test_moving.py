"""Moving obstacles (issue 18): kinematics against hand values, distances, swept volumes and
the ``[[moving]]`` tables of a scenario."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner import load_scenario
from planner.errors import ScenarioError
from planner.moving import (
    ICAO_BASE,
    MovingObstacle,
    moving_clearance,
    swept_occupancy,
    swept_shapes,
    with_occupied,
)
from planner.obstacles import Box, Cylinder, Hill, Polygon, Sphere
from planner.world import World, rasterise
from uavtp.cli import main


def line(repeat: str, shape=None) -> MovingObstacle:
    return MovingObstacle(shape or Cylinder((0.0, 0.0), 1.0), np.array([[0.0, 0.0], [10.0, 0.0]]),
                          2.0, repeat)


SQUARE = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]])


# -- kinematics ------------------------------------------------------------------------------
def test_reverse_goes_back_and_forth():
    m = line("reverse")
    # 2 m/s on a 10 m line: out in 5 s, back by 10 s, out again
    t = np.array([0.0, 2.5, 5.0, 7.0, 10.0, 12.0, 23.0])
    np.testing.assert_allclose(m.offset(t)[:, 0], [0, 5, 10, 6, 0, 4, 6])
    np.testing.assert_allclose(m.offset(7.0), [6.0, 0.0, 0.0])
    np.testing.assert_allclose(m.velocity(np.array([1.0, 7.0, 11.0]))[:, 0], [2, -2, 2])
    assert m.period == 10.0


def test_loop_goes_round_the_closed_square():
    m = MovingObstacle(Sphere((0.0, 0.0, 5.0), 1.0), SQUARE, 1.0, "loop")
    assert m.length == 16.0  # closed: back from (0, 4) to (0, 0)
    want = {0: (0, 0), 3: (3, 0), 5: (4, 1), 9: (3, 4), 13: (0, 3), 16: (0, 0), 17: (1, 0)}
    got = m.offset(np.array(list(want), dtype=float))[:, :2]
    np.testing.assert_allclose(got, list(want.values()))
    np.testing.assert_allclose(m.velocity(np.array([3.0, 5.0, 9.0, 13.0]))[:, :2],
                               [[1, 0], [0, 1], [-1, 0], [0, -1]])


def test_stop_clamps_at_the_end_and_stands_still():
    m = MovingObstacle(Box((0.0, 0.0), (1.0, 1.0)), np.array([[0.0, 0.0], [3.0, 4.0]]), 1.0,
                       "stop")
    np.testing.assert_allclose(m.offset(np.array([2.5, 5.0, 100.0]))[:, :2],
                               [[1.5, 2.0], [3, 4], [3, 4]])
    np.testing.assert_allclose(m.velocity(np.array([1.0, 6.0])), [[0.6, 0.8, 0], [0, 0, 0]])
    assert m.period == math.inf


def test_a_3d_path_moves_in_z():
    m = MovingObstacle(Sphere((0.0, 0.0, 10.0), 2.0), np.array([[0.0, 0.0, 10.0],
                                                                 [0.0, 0.0, 30.0]]), 4.0, "stop")
    np.testing.assert_allclose(m.offset(2.0), [0, 0, 8])
    assert m.shape_at(2.0).center == (0.0, 0.0, 18.0)


def test_shape_at_moves_every_kind():
    off = (3.0, -1.0)  # reverse on [[0,0],[10,0]] at 2 m/s, t = 1.5 s -> +3 m in x
    t = 1.5
    assert line("reverse", Box((1.0, 1.0, 0.0), (2.0, 2.0, 5.0))).shape_at(t) == \
        Box((4.0, 1.0, 0.0), (5.0, 2.0, 5.0))
    assert line("reverse", Cylinder((0.0, 0.0), 1.0, (0.0, 9.0))).shape_at(t).center == (3.0, 0.0)
    assert line("reverse", Sphere((1.0, 2.0), 1.0)).shape_at(t).center == (4.0, 2.0)
    pg = line("reverse", Polygon(((0.0, 0.0), (1.0, 0.0), (0.0, 1.0)))).shape_at(t)
    assert pg.vertices == ((3.0, 0.0), (4.0, 0.0), (3.0, 1.0))
    h = line("reverse", Hill((0.0, 5.0), 30.0, 10.0)).shape_at(t)
    assert (h.center, h.height) == ((3.0, 5.0), 30.0)
    assert off[0] == 3.0


# -- distances -------------------------------------------------------------------------------
def test_distance_is_exact_for_the_solid_kinds_and_moves_with_time():
    p = np.array([[9.0, 0.0, 0.0], [6.0, 3.0, 0.0], [6.5, 0.0, 0.0]])
    np.testing.assert_allclose(line("reverse").distance(p, 7.0), [2.0, 2.0, 0.0])  # at x = 6
    # per-point times: the same point seen at t = 0 (x = 0) and t = 7 (x = 6)
    q = np.array([[9.0, 0.0, 0.0], [9.0, 0.0, 0.0]])
    np.testing.assert_allclose(line("reverse").distance(q, np.array([0.0, 7.0])), [8.0, 2.0])
    cyl = line("stop", Cylinder((0.0, 0.0), 1.0, (0.0, 10.0)))
    np.testing.assert_allclose(cyl.distance(np.array([[4.0, 0.0, 14.0]]), 0.0), [5.0])  # 3-4-5
    box = line("stop", Box((0.0, 0.0, 0.0), (1.0, 1.0, 1.0)))
    np.testing.assert_allclose(box.distance(np.array([[2.0, 2.0, 2.0]]), 0.0), [math.sqrt(3)])
    sph = line("stop", Sphere((0.0, 0.0, 0.0), 1.0))
    np.testing.assert_allclose(sph.distance(np.array([[0.0, 3.0, 4.0]]), 0.0), [4.0])
    tri = line("stop", Polygon(((0.0, 0.0), (4.0, 0.0), (0.0, 4.0)), (0.0, 2.0)))
    d = tri.distance(np.array([[3.0, 3.0, 1.0], [1.0, 1.0, 1.0], [1.0, 1.0, 6.0]]), 0.0)
    np.testing.assert_allclose(d, [math.sqrt(2), 0.0, 4.0])


def test_hill_distance_is_a_lower_bound_of_the_true_one():
    hill = line("stop", Hill((0.0, 0.0), 30.0, 10.0))
    p = np.array([[5.0, 3.0, 40.0], [12.0, -4.0, 20.0], [0.0, 0.0, 31.0]])
    bound = hill.distance(p, 0.0)
    g = np.linspace(-60, 60, 601)
    x, y = np.meshgrid(g, g)
    surf = np.column_stack([x.ravel(), y.ravel(), hill.shape.surface(x, y).ravel()])
    true = np.array([np.linalg.norm(surf - q, axis=1).min() for q in p])
    assert np.all(bound <= true + 1e-9) and np.all(bound > 0.3 * true)
    assert hill.distance(np.array([[0.0, 0.0, 10.0]]), 0.0)[0] == 0.0  # under the surface


def test_moving_clearance_is_the_minimum_over_obstacles():
    a, b = line("reverse"), MovingObstacle(Cylinder((0.0, 10.0), 1.0),
                                            np.array([[0.0, 10.0], [0.0, 0.0]]), 1.0, "stop")
    p = np.array([[6.0, 5.0, 0.0]])
    # t = 5: a at x = 10 (|(6,5)-(10,0)| - 1), b at (0, 5) (6 - 1 = 5)
    np.testing.assert_allclose(moving_clearance([a, b], p, 5.0), [min(math.hypot(4, 5) - 1, 5)])
    assert moving_clearance([], p, 0.0)[0] == math.inf


# -- swept volumes ---------------------------------------------------------------------------
def test_swept_occupancy_covers_every_position_in_the_window():
    world = World(np.zeros((41, 21), dtype=bool), 0.5, altitude=0.0)
    ob = MovingObstacle(Cylinder((2.0, 5.0), 1.0), np.array([[2.0, 5.0], [18.0, 5.0]]), 2.0,
                        "stop")
    occ = swept_occupancy(world, [ob], 1.0, 3.0)  # the centre runs x = 4 .. 8
    want = np.zeros(world.shape, dtype=bool)
    for t in np.linspace(1.0, 3.0, 201):
        want |= rasterise(world.shape, 0.5, (ob.shape_at(t),), 0.0)
    assert np.all(occ >= want)  # nothing missed
    # and not much more: within the sampling step (half a node) of the true sweep
    x = np.arange(41) * 0.5
    assert not occ[(x < 2.5) | (x > 9.5)].any()
    grown = swept_occupancy(world, [ob], 1.0, 3.0, inflate=1.0)
    assert grown.sum() > occ.sum() and np.all(grown >= occ)
    assert len(swept_shapes(ob, 1.0, 3.0, 0.5)) == 5


def test_with_occupied_blocks_nodes_and_keeps_the_world():
    world = World(np.zeros((5, 5), dtype=bool), 1.0, altitude=2.0)
    extra = np.zeros((5, 5), dtype=bool)
    extra[2, 2] = True
    w2 = with_occupied(world, extra)
    assert w2.occupied[2, 2] and not world.occupied.any()
    assert w2.clearance[2, 4] == 2.0 and w2.altitude == 2.0


# -- scenario --------------------------------------------------------------------------------
ROOM = """
[world]
size = [101, 101]
resolution = 0.05
[[obstacle]]
kind = "box"
min = [2.0, 0.0]
max = [2.4, 1.5]
[[moving]]
kind = "cylinder"
name = "bot"
center = [2.5, 4.0]
radius = 0.2
path = [[2.5, 4.0], [2.5, 1.0]]
speed = 0.2
[[moving]]
kind = "box"
min = [4.0, 4.0]
max = [4.3, 4.3]
path = [[4.15, 4.15], [4.15, 3.0], [3.5, 3.0]]
speed = 0.3
repeat = "loop"
known = true
[mission]
start = [0.25, 2.5]
goal = [4.75, 2.5]
altitude = 0.2
h_max = 1.0
v_max = 0.5
d_min = 0.15
cruise_speed = 0.5
margin = 0.0
sensor_range = 1.5
replan = "astar"
"""


def write(tmp_path, text: str):
    p = tmp_path / "m.toml"
    p.write_text(text)
    return p


def test_moving_tables_load(tmp_path):
    s = load_scenario(write(tmp_path, ROOM))
    a, b = s.moving
    assert (a.name, a.repeat, a.known, a.speed, a.icao) == ("bot", "reverse", False, 0.2,
                                                            ICAO_BASE + 1)
    assert (b.name, b.repeat, b.known, b.icao) == ("moving #2", "loop", True, ICAO_BASE + 2)
    assert isinstance(a.shape, Cylinder) and a.path.shape == (2, 2)
    assert (s.mission.sensor_range, s.mission.replan) == (1.5, "astar")
    # moving obstacles are not in the static world
    assert len(s.world.obstacles) == 1
    bare = load_scenario(write(tmp_path, ROOM.replace("sensor_range = 1.5\nreplan = \"astar\"\n",
                                                      "")))
    assert (bare.mission.sensor_range, bare.mission.replan) == (60.0, "none")


BAD = [
    ('speed = 0.2', 'speed = 0.0', "moving #1 (cylinder).speed", "must be > 0"),
    ('speed = 0.2', 'speed = "fast"', "moving #1 (cylinder).speed", "must be a number"),
    ('speed = 0.2\n', '', "moving #1 (cylinder).speed", "missing key"),
    ('path = [[2.5, 4.0], [2.5, 1.0]]', 'path = [[2.5, 4.0]]', "moving #1 (cylinder).path",
     "at least 2 points"),
    ('path = [[2.5, 4.0], [2.5, 1.0]]', 'path = [[2.5, 4.0], [2.5, 1.0, 3.0]]',
     "moving #1 (cylinder).path", "all be [x, y]"),
    ('path = [[2.5, 4.0], [2.5, 1.0]]', 'path = [[2.5, 4.0], [2.5, 4.0]]',
     "moving #1 (cylinder).path", "all points are the same"),
    ('path = [[2.5, 4.0], [2.5, 1.0]]', 'path = [[2.5, 4.0], [2.5, nan]]',
     "moving #1 (cylinder).path[1][1]", "must be finite"),
    ('path = [[2.5, 4.0], [2.5, 1.0]]\n', '', "moving #1 (cylinder).path", "missing key"),
    ('repeat = "loop"', 'repeat = "bounce"', "moving #2 (box).repeat",
     "must be one of reverse, loop, stop"),
    ('known = true', 'known = "yes"', "moving #2 (box).known", "must be true or false"),
    ('radius = 0.2', 'radius = 0.2\ncolour = 1', "moving #1 (cylinder).colour", "unknown key"),
    ('kind = "cylinder"', 'kind = "cone"', "moving #1.kind", "unknown obstacle kind"),
    ('sensor_range = 1.5', 'sensor_range = -1.0', "mission.sensor_range", "must be > 0"),
    ('replan = "astar"', 'replan = "magic"', "mission.replan", "must be one of none, aco-apf"),
    ('center = [2.5, 4.0]\n', 'center = [0.3, 2.5]\n', "mission.start",
     "inside moving #1 (cylinder, bot) at t = 0"),
    ('center = [2.5, 4.0]\n', 'center = [0.25, 2.8]\n', "mission.start",
     "only 0.1 m from moving #1 (cylinder, bot) at t = 0, d_min is 0.15 m"),
]


@pytest.mark.parametrize("old, new, key, reason", BAD, ids=[b[2] + ":" + b[3] for b in BAD])
def test_bad_moving_tables_give_one_line(tmp_path, capsys, old, new, key, reason):
    assert ROOM.count(old) == 1
    path = write(tmp_path, ROOM.replace(old, new))
    assert main(["world", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert f"{path}: {key}: " in err and reason in err, err


def test_a_hill_moves_only_horizontally(tmp_path):
    text = ROOM.replace('''kind = "cylinder"
name = "bot"
center = [2.5, 4.0]
radius = 0.2
path = [[2.5, 4.0], [2.5, 1.0]]''', '''kind = "hill"
center = [2.5, 4.0]
height = 0.1
sigma = 0.2
path = [[2.5, 4.0, 0.0], [2.5, 1.0, 0.0]]''')
    with pytest.raises(ScenarioError, match=r"moving #1 \(hill\)\.path: a hill moves "
                                            "horizontally"):
        load_scenario(write(tmp_path, text))


def test_moving_must_be_an_array_of_tables(tmp_path):
    with pytest.raises(ScenarioError, match=r"moving: must be an array of tables"):
        load_scenario(write(tmp_path, "moving = 3\n" + ROOM.split("[[moving]]")[0] +
                            "[mission]" + ROOM.split("[mission]")[1]))
