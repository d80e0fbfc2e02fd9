"""One test per bug the fuzzing campaign (reliability/fuzz.py, bench/fuzz.py when it found
them: the commits say "found by bench/fuzz.py") found: each input used to crash uavtp or to
be accepted although it is invalid."""

from __future__ import annotations

import pytest

from planner.errors import ScenarioError
from planner.scenario import parse_scenario
from tests.reliability.helpers import command_ack

WORLD = {"size": [10, 10, 5], "resolution": 10.0}
MISSION = {"start": [0, 0, 20], "goal": [90, 90, 20], "h_min": 5.0, "h_max": 40.0}


@pytest.mark.parametrize("kind, name", [(["box"], "an array"), ({"a": 1}, "a table"),
                                        (3, "an integer")])
def test_an_obstacle_kind_that_is_not_a_string_is_one_line(kind, name):
    # was: TypeError: unhashable type (a list or table as the kind)
    doc = {"world": WORLD, "mission": MISSION,
           "obstacle": [{"kind": kind, "min": [0, 0, 0], "max": [1, 1, 1]}]}
    with pytest.raises(ScenarioError) as e:
        parse_scenario(doc, "x.toml")
    assert str(e.value) == f"x.toml: obstacle #1.kind: must be a string, got {name}"


@pytest.mark.parametrize("text, key", [
    ("voxel 10 10 10\n1 2 99999999999999999999\n", "voxels"),  # was OverflowError
    ("voxel 99999999999999999999 1 1\n", "line 1"),  # was OverflowError in np.prod
])
def test_huge_integers_in_a_3dmap_are_one_line(tmp_path, text, key):
    from planner.movingai import read_3dmap

    p = tmp_path / "v.3dmap"
    p.write_text(text)
    with pytest.raises(ScenarioError) as e:
        read_3dmap(p)
    assert str(e.value).startswith(f"{p}: {key}: ") and "\n" not in str(e.value)


@pytest.mark.parametrize("name, text", [
    ("big.3dmap", "rev_voxel 1000 1000 600\nnot a voxel\n"),
    ("big.map", "type octile\nheight 10000\nwidth 10000\nmap\n"),
])
def test_a_map_declaring_a_huge_world_is_refused_before_it_is_read(tmp_path, name, text):
    # was: the 3-D map allocated (and for rev_voxel filled) 0.6 GB before the node limit
    # refused it; the limit now applies to the header, so the body is never read: the
    # error is the estimate, not the malformed body
    (tmp_path / name).write_text(text)
    doc = {"world": {"map": name, "resolution": 1.0},
           "mission": {"start": [0, 0, 1] if name.endswith("3dmap") else [0, 0],
                       "goal": [5, 5, 1] if name.endswith("3dmap") else [5, 5]}}
    with pytest.raises(ScenarioError) as e:
        parse_scenario(doc, "x.toml", tmp_path)
    assert str(e.value) == ("x.toml: world.map: 6e+08 nodes exceed the limit of 20,000,000 "
                            "(would need about 24.0 GB); use a coarser resolution"
                            if name.endswith("3dmap") else
                            "x.toml: world.map: 1e+08 nodes exceed the limit of 20,000,000 "
                            "(would need about 4.0 GB); use a coarser resolution")


def _brute_segment_distance(world, a, b):
    """Distance from segment a-b to the nearest occupied node, over every occupied node."""
    import numpy as np

    c = np.argwhere(world.occupied) * world.resolution
    ab = b - a
    t = np.clip(((c - a) @ ab) / (ab @ ab), 0.0, 1.0)
    return float(np.min(np.linalg.norm(a + t[:, None] * ab - c, axis=1)))


@pytest.mark.parametrize("a, b", [
    ((50.0, 50.0, 20.0), (50.0, -1e15, 20.0)),  # to a point 1e15 m away
    ((-1e12, 45.0, 20.0), (1e12, 45.0, 20.0)),  # across the world, both ends far outside
    ((-5e9, -5e9, 20.0), (-4e9, -5e9, 20.0)),  # entirely outside
])
def test_segment_clearance_of_legs_far_outside_the_world(a, b):
    # was: a waypoint hundreds of km away made the exact search sample every quarter cell of
    # the whole leg (MemoryError for 10^16 samples): it killed the endpoint's thread when
    # such a mission was uploaded, and crashed `uavtp check --scenario`
    import numpy as np

    scn = parse_scenario({"world": WORLD, "mission": MISSION, "obstacle": [
        {"kind": "box", "min": [40, 30, 0], "max": [60, 40, 30]}]}, "x.toml")
    w = scn.world
    a, b = np.array(a), np.array(b)
    d, node = w.segment_clearance(a, b)
    truth = _brute_segment_distance(w, a, b)
    assert d == pytest.approx(truth, rel=1e-9, abs=1e-6)
    assert w.occupied[node] and np.linalg.norm(np.array(node) * 10.0 - a) < 1e16
    for d_min in (0.5 * truth, 1.5 * truth + 1.0):
        assert w.segment_is_clear(a, b, d_min) == (truth >= d_min and truth > 0)


def _square_plan() -> dict:
    import json
    from pathlib import Path

    qgc = Path(__file__).resolve().parents[1] / "data" / "qgc"
    return json.loads((qgc / "simple_square.plan").read_text())


@pytest.mark.parametrize("change, message", [
    (lambda d: d["mission"]["items"][1]["params"].__setitem__(2, 1e39),
     "mission.items[1]: param3 1e+39 is beyond the range of a 32-bit float"),
    (lambda d: d["mission"]["items"][1]["params"].__setitem__(6, -4e38),
     "mission.items[1]: z -4e+38 is beyond the range of a 32-bit float"),
    (lambda d: d["mission"]["items"][1].update(frame=2, command=178,
                                               params=[1, 5, -1, 0, 3e9, 0, 0]),
     "mission.items[1]: x 3000000000 is outside -2147483648..2147483647"),
    (lambda d: d["rallyPoints"].update(points=[[47.39, 8.54, 1e300]]),
     "rallyPoints.points[0]: z 1e+300 is beyond the range of a 32-bit float"),
    (lambda d: d["mission"]["items"].extend([d["mission"]["items"][1]] * 65535),
     "mission.items: 65540 items; MAVLink numbers at most 65,535"),
])
def test_a_plan_that_mavlink_cannot_carry_is_refused_on_reading(change, message):
    # was: read without complaint, then `uavtp upload --client pymavlink` died with
    # struct.error / OverflowError while packing MISSION_ITEM_INT (and MISSION_COUNT)
    import json

    from flight.errors import PlanFileError
    from flight.plan_file import parse_plan

    doc = _square_plan()
    change(doc)
    with pytest.raises(PlanFileError) as e:
        parse_plan(json.dumps(doc), "m.plan")
    assert str(e.value).startswith(f"m.plan: {message}")
    assert "\n" not in str(e.value)


@pytest.mark.parametrize("row, message", [
    ("1\t0\t3\t70000\t0\t0\t0\t0\t47.39\t8.54\t20\t1", "command 70000 is outside 0..65535"),
    ("1\t0\t300\t16\t0\t0\t0\t0\t47.39\t8.54\t20\t1", "frame 300 is outside 0..255"),
    ("1\t2\t3\t16\t0\t0\t0\t0\t47.39\t8.54\t20\t1", "current 2 is outside 0..1"),
    ("1\t0\t3\t16\t0\t0\t0\t0\t47.39\t8.54\t20\t7", "autocontinue 7 is outside 0..1"),
    ("1\t0\t9\t16\t0\t0\t0\t0\t1e300\t8.54\t20\t1",  # was OverflowError at 1e302
     "x 1e+300 is beyond MISSION_ITEM_INT's range (degrees * 1e7 in 32 bits)"),
    ("1\t0\t9\t16\t0\t0\t0\t0\t1e302\t8.54\t20\t1", "x 1e+302 is beyond"),
    ("1\t0\t2\t178\t1\t5\t-1\t0\t3000000000\t0\t0\t1", "x 3000000000 is outside"),
    ("1\t0\t2\t178\t1\t5\t-1\t0\t1e300\t0\t0\t1", "x ~10^300 is outside"),
    ("1\t0\t3\t16\t1e39\t0\t0\t0\t47.39\t8.54\t20\t1",
     "param1 1e+39 is beyond the range of a 32-bit float"),
])
def test_a_wpl_row_that_mavlink_cannot_carry_is_refused_on_reading(row, message):
    # was: read without complaint, then the pymavlink upload died in struct.pack
    from flight.errors import WplFileError
    from flight.wpl import parse_wpl

    text = f"QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47.39\t8.54\t488\t1\n{row}\n"
    with pytest.raises(WplFileError) as e:
        parse_wpl(text, "m.waypoints")
    assert str(e.value).startswith(f"m.waypoints: line 3: {message}")
    assert "\n" not in str(e.value)


@pytest.mark.parametrize("field, value, why", [
    ("param1", float("inf"), "param1 inf is beyond the range of a 32-bit float"),
    ("param2", float("-inf"), "param2 -inf is beyond the range of a 32-bit float"),
    ("current", 24, "current 24 is outside 0..1"),
    ("autocontinue", 215, "autocontinue 215 is outside 0..1"),
])
def test_the_endpoint_refuses_items_with_infinite_params_or_flags_beyond_0_1(field, value,
                                                                               why):
    # was: stored by the endpoint (a NAV_WAYPOINT holding for an infinite time), flagged as
    # invalid missions accepted by the campaign's MAVLink streams
    from dataclasses import replace

    from flight import mission as fm
    from flight.feasibility import check, validator
    from flight.mission_protocol import INVALID, MissionServer, StatusTexts, item_msg, mav
    from reliability.endpoint_target import base_mission, endpoint_scenario

    scn = endpoint_scenario()
    m = base_mission(scn)
    server = MissionServer(validator(m.home, scn))
    server.stored[fm.MISSION] = m.items
    bad = list(m.items)
    bad[2] = replace(bad[2], **{field: value})
    enc, dec = mav.MAVLink(None, 255, 190), mav.MAVLink(None)
    out = []
    for msg in [mav.MAVLink_mission_count_message(1, 1, len(bad), 0)] + \
            [item_msg(it, (1, 1)) for it in bad]:
        out += server.handle(dec.decode(bytearray(msg.pack(enc))), 0.0)
    ack = [o for o in out if o.get_type() == "MISSION_ACK"][-1]
    texts = StatusTexts()
    for o in out:
        if o.get_type() == "STATUSTEXT":
            texts.add(o)
    assert ack.type == INVALID and texts.texts == [f"mission item 2: {why}"]
    assert server.items(fm.MISSION) == m.items  # the old mission stays
    for mt in (fm.FENCE, fm.RALLY):
        items = tuple(replace(it, mission_type=mt) for it in bad)
        assert validator(m.home, scn)(mt, items)[0] == INVALID
    codes = check(fm.Mission(m.home, tuple(bad)), scn).codes()
    assert (2, "invalid-value") in codes


@pytest.mark.parametrize("command, params", [
    (176, (float("inf"), 4.0, 4.0)),  # DO_SET_MODE
    (176, (1.0, float("nan"), 4.0)),
    (512, (float("nan"),)),  # REQUEST_MESSAGE
    (511, (float("-inf"), 1e6)),  # SET_MESSAGE_INTERVAL
])
def test_commands_with_non_finite_numbers_are_denied_not_fatal(command, params):
    # was: OverflowError / ValueError in int(param) killed the endpoint's thread
    from flight.mission_protocol import connect, mav
    from reliability.endpoint_target import endpoint_scenario
    from sim.px4.endpoint import Endpoint

    with Endpoint(endpoint_scenario()) as ep:
        conn, target = connect(ep.url, timeout_s=5)
        try:
            p = list(params) + [0.0] * (7 - len(params))
            conn.mav.command_long_send(*target, command, 0, *p)
            ack = command_ack(conn, command, 2.0)
            assert ack is not None and ack.result == mav.MAV_RESULT_DENIED
            conn.mav.command_long_send(*target, 512, 0, 148.0, 0, 0, 0, 0, 0, 0)
            ok = command_ack(conn, 512, 2.0)  # still alive and answering
            assert ok is not None and ok.result == mav.MAV_RESULT_ACCEPTED
        finally:
            conn.close()
        assert ep.alive and ep.error is None


def test_a_key_with_line_breaks_is_named_on_one_line(tmp_path):
    # was: the unknown key was printed raw, so the message spanned lines
    from planner.scenario import load_scenario

    p = tmp_path / "s.toml"
    p.write_text('"a\\nb\\r\\u0080" = 1\n[world]\nsize = [3, 3]\nresolution = 1.0\n')
    with pytest.raises(ScenarioError) as e:
        load_scenario(p)
    assert str(e.value) == (f"{p}: a\\nb\\r\\x80: unknown key (expected one of: mission, "
                            "moving, obstacle, planner, world)")


def test_clearance_of_a_point_far_outside_is_exact_and_silent():
    # was: RuntimeWarning "invalid value encountered in cast" on stderr (uavtp check of a
    # waypoint at 3e38 m)
    import warnings

    import numpy as np

    scn = parse_scenario({"world": WORLD, "mission": MISSION, "obstacle": [
        {"kind": "box", "min": [40, 30, 0], "max": [60, 40, 30]}]}, "x.toml")
    w = scn.world
    occ = np.argwhere(w.occupied) * w.resolution
    for p in ([50.0, 35.0, 3e38], [-1e20, 35.0, 20.0], [45.0, 1e19, 10.0]):
        p = np.array(p)
        truth = float(np.min(np.linalg.norm(occ - p, axis=1)))
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            d = float(w.clearance_at(p[None])[0])
            d2, node = w.nearest_occupied(p)
        assert d == pytest.approx(truth, rel=1e-12) and d2 == pytest.approx(truth, rel=1e-12)
        assert w.occupied[node]


def test_obstacles_reaching_far_beyond_the_world_are_fenced_inside_it():
    # was: a box from y = -1e300 became fence vertices with NaN latitudes, and
    # `uavtp plan --plan` died with "cannot convert float NaN to integer"; since issue 15
    # a coordinate beyond 1e7 m is refused when the scenario is read, so the farthest an
    # obstacle may reach is what is fenced here
    import numpy as np

    from flight.geofence import world_zones
    from flight.mission import MissionBuildError, zone_items

    scn = parse_scenario({"world": {"size": [30, 30], "resolution": 10.0},
                          "mission": {"start": [0, 0], "goal": [290, 290], "altitude": 30.0},
                          "obstacle": [
                              {"kind": "box", "min": [90, -1e7], "max": [110, 80]},
                              {"kind": "polygon", "vertices": [[200, 200], [1e7, 210],
                                                               [200, 220]]},
                              {"kind": "cylinder", "center": [-5000, 0], "radius": 100},
                              {"kind": "sphere", "center": [-50, 150], "radius": 60}]},
                         "x.toml")
    zones, notes = world_zones(scn.world, np.zeros((0, 2)), 2.0)
    assert [z.name for z in zones] == ["world bounds", "obstacle #1 (box)",
                                       "obstacle #2 (polygon)", "obstacle #4 (sphere)"]
    assert zones[1].vertices == ((90, -2.0), (110, -2.0), (110, 80), (90, 80))
    poly = np.array(zones[2].vertices)
    assert poly[:, 0].max() == 292.0 and poly[:, 0].min() == 200  # cut at the world's edge
    items = zone_items(zones, scn.world.to_geodetic)
    assert len(items) == 4 + 4 + len(poly) + 1
    far = type(zones[1])(False, ((0.0, 0.0), (1e300, 0.0), (0.0, 1e300)), name="far")
    with pytest.raises(MissionBuildError, match="too far from home"):
        zone_items([far], scn.world.to_geodetic)
    with pytest.raises(ScenarioError, match=r"box\)\.min\[1\]: must be within \+-1e\+07"):
        parse_scenario({"world": {"size": [30, 30], "resolution": 10.0},
                        "mission": {"start": [0, 0], "goal": [290, 290], "altitude": 30.0},
                        "obstacle": [{"kind": "box", "min": [90, -1e300], "max": [110, 80]}]},
                       "x.toml")


@pytest.mark.parametrize("key", ["alpha", "beta"])
def test_a_huge_exponent_is_refused_in_the_file_and_as_an_option(key):
    # was: OverflowError in tau_min ** alpha (alpha = 2^31 - 1 in a scenario's [planner])
    from planner import PlanningError, plan_scenario

    doc = {"world": WORLD, "mission": MISSION, "planner": {key: 2147483647}}
    with pytest.raises(ScenarioError) as e:
        parse_scenario(doc, "x.toml")
    assert str(e.value) == f"x.toml: planner.{key}: must be in [0, 20] (got 2147483647)"
    scn = parse_scenario({"world": WORLD, "mission": MISSION}, "x.toml")
    with pytest.raises(PlanningError, match=rf"^aco-apf: {key} must be in \[0, 20\] \(got 21\)$"):
        plan_scenario(scn, "aco-apf", **{key: 21})
    assert plan_scenario(scn, "aco-apf", iterations=3, **{key: 20}).found
