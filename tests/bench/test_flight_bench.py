"""The unseen worlds of bench.flight_unseen: new seeded scenarios, measured by bench.flight's
rows with the exact reference as the floor."""

from __future__ import annotations

import numpy as np

from bench import flight
from bench.flight_unseen import write_worlds
from bench.measure import load
from planner.scenario import load_scenario


def test_the_worlds_are_new_scenarios_of_the_bundled_kinds(tmp_path):
    paths, slow = write_worlds(tmp_path, mazes=2, cities=1)
    assert len(paths) == 3 and slow == paths[2:]
    m1, m2, c = (load_scenario(p) for p in paths)
    assert m1.world.occupied.shape == m2.world.occupied.shape == (100, 100)
    assert not np.array_equal(m1.world.occupied, m2.world.occupied)
    assert not np.array_equal(m1.world.occupied, load("maze_100").world.occupied)
    assert c.world.occupied.shape == (200, 200, 50)
    assert not np.array_equal(c.world.occupied, load("city_3d").world.occupied)
    (tmp_path / "again").mkdir()
    again, _ = write_worlds(tmp_path / "again", mazes=1, cities=0)  # seeded: the same world
    assert np.array_equal(load_scenario(again[0]).world.occupied, m1.world.occupied)


def test_bench_flight_measures_a_world_given_by_its_path(tmp_path):
    paths, _ = write_worlds(tmp_path, mazes=1, cities=0)
    res = flight.measure(1, quick=True, worlds=paths, slow=())
    by = {r["key"]: r for r in res["rows"]}
    assert {r["group"] for r in res["rows"]} == {"maze_100_seed1001"}
    assert set(by) == {"reference", "astar", *flight.ROWS}
    ref = by["reference"]["values"]["cost_m"]["mean"]
    for key in flight.ROWS:
        assert by[key]["values"]["cost_m"]["mean"] >= ref - 1e-6
    assert by["astar"]["values"]["cost_m"]["mean"] >= ref - 1e-6
    text = flight.render(res)
    assert "maze_100_seed1001: colony" in text and "n = min" not in text


SMALL_CITY = """[world]
origin = { lat = 47.397742, lon = 8.545594, alt = 488.0 }
size = [24, 20, 8]
resolution = 5.0

[[obstacle]]
kind = "box"
min = [40, 0, 0]
max = [70, 60, 30.0]

[[obstacle]]
kind = "box"
min = [40, 80, 0]
max = [70, 100, 30.0]

[mission]
start = [0.0, 30.0, 15.0]
goal = [115.0, 30.0, 15.0]
h_min = 10.0
h_max = 30.0
v_max = 12.0
d_min = 5.0
vehicle = "multirotor"
cruise_speed = 10.0
"""


def test_the_references_search_the_lattice_the_rows_search(tmp_path):
    """With d_min one spacing (as on the cities) the flown-mission margin narrows the street;
    the references must not have it while the colony rows do not."""
    from planner import plan_scenario

    path = tmp_path / "street.toml"
    path.write_text(SMALL_CITY)
    scn = load_scenario(path)
    narrowed = plan_scenario(scn, "dijkstra-flight")
    assert narrowed.found
    ref = flight.references(str(path))
    assert ref["ref_m"] == plan_scenario(scn, "dijkstra-flight", margin=False).cost["total_m"]
    assert ref["ref_m"] < narrowed.cost["total_m"] - 1.0  # the margin binds: the test can tell
    res = flight.measure(1, quick=True, worlds=[str(path)], slow=())
    for r in res["rows"]:
        assert r["values"]["cost_m"]["mean"] >= ref["ref_m"] - 1e-6
