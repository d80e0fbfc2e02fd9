"""QGroundControl .plan files: our round trip, QGroundControl's own files, malformed input."""

from __future__ import annotations

import json
import math

import pytest

from flight import mission as fm
from flight.errors import PlanFileError
from flight.mission import MissionItem, from_plan, same_mission
from flight.plan_file import parse_plan, plan_dict, read_mission, read_plan, write_plan
from tests.flight.helpers import PAPER_3D_PATH, QGC, known_result, paper_2d, paper_3d


@pytest.fixture(scope="module")
def m3():
    return from_plan(known_result(PAPER_3D_PATH), paper_3d())


def rich_mission(m3):
    """Rally points, a circle inclusion, NaN params and an AMSL item on top of m3."""
    from dataclasses import replace

    items = list(m3.items)
    items.insert(3, MissionItem(0, fm.FRAME_GLOBAL_INT, 16, param1=1.5, param2=2.0,
                                param3=math.nan, param4=45.0, x=473990000, y=85470000,
                                z=600.25))
    items.insert(4, MissionItem(0, fm.FRAME_MISSION, 112, param1=3.0))  # CONDITION_DELAY
    fence = list(m3.fence) + [MissionItem(0, 0, 5003, autocontinue=0, param1=700.0,
                                          x=473990000, y=85480000, mission_type=fm.FENCE)]
    rally = [MissionItem(0, 3, 5100, autocontinue=0, x=473980000 + k, y=85460000, z=30.0 + k,
                         mission_type=fm.RALLY) for k in range(2)]
    return replace(m3, items=fm.resequence(items, fm.MISSION),
                   fence=fm.resequence(fence, fm.FENCE), rally=fm.resequence(rally, fm.RALLY))


def test_round_trip_is_exact(tmp_path, m3):
    for k, m in enumerate([m3, rich_mission(m3),
                           from_plan(known_result([[0, 0], [290, 290]]), paper_2d())]):
        p = tmp_path / f"m{k}.plan"
        write_plan(m, p)
        back = read_plan(p)
        assert same_mission(m, back), fm.mission_differences(m, back)
        assert len(back.items) == len(m.items) and len(back.fence) == len(m.fence)


def test_written_json_is_qgc_shaped(tmp_path, m3):
    d = plan_dict(rich_mission(m3))
    assert (d["fileType"], d["version"], d["mission"]["version"], d["geoFence"]["version"],
            d["rallyPoints"]["version"]) == ("Plan", 1, 2, 2, 2)
    assert d["mission"]["firmwareType"] == 12 and d["mission"]["vehicleType"] == 2
    assert d["mission"]["plannedHomePosition"] == [47.397742, 8.545594, 488.0]
    first = d["mission"]["items"][0]
    assert first["params"] == [0.0, 0.0, 0.0, None, 47.4004402, 8.545594, 20.0]
    assert (first["AltitudeMode"], first["Altitude"], first["AMSLAltAboveTerrain"]) == \
        (1, 20.0, None)
    assert d["mission"]["items"][3]["AltitudeMode"] == 2  # AMSL item
    assert "AltitudeMode" not in d["mission"]["items"][1]  # DO_CHANGE_SPEED
    assert d["mission"]["items"][1]["params"] == [1.0, 10.0, -1.0, 0.0, 0, 0, 0.0]
    assert [p["inclusion"] for p in d["geoFence"]["polygons"]] == [True, False, False]
    assert d["geoFence"]["circles"][-1] == {"circle": {"center": [47.399, 8.548],
                                                       "radius": 700.0},
                                            "inclusion": True, "version": 1}
    assert d["rallyPoints"]["points"][1] == [47.3980001, 8.546, 31.0]
    p = tmp_path / "m.plan"
    write_plan(m3, p)
    text = p.read_text()
    assert "NaN" not in text and json.loads(text)["mission"]["items"][0]["params"][3] is None


def test_a_planned_mission_is_written_as_qgc_writes_one(m3):
    """Position items in frame 3 (QGC's own; 6 is what it sends over MISSION_ITEM_INT), both
    speed hints the mission's cruise speed, within v_max (QGC keeps both; a multirotor's plan
    said cruiseSpeed 15 m/s beside a v_max of 12)."""
    d = plan_dict(m3)["mission"]
    pos = [it for it in d["items"] if it["command"] in (16, 21, 22)]
    assert len(pos) == 8 and {it["frame"] for it in pos} == {3}
    assert {it["AltitudeMode"] for it in pos} == {1}  # relative to home
    v_max = paper_3d().mission.v_max
    assert d["cruiseSpeed"] == d["hoverSpeed"] == m3.cruise_speed <= v_max


def test_comments_are_read_past_as_mavsdk_s_importer_does(tmp_path, m3):
    """PX4's own test missions carry ``// ...`` comments after items (jsoncpp, which MAVSDK's
    importer uses, skips them); a comment-like text inside a string stays."""
    text = json.dumps(plan_dict(m3), indent=4)
    first = text.index('"params"')
    line_end = text.index("\n", text.index("]", first))
    commented = ("/* written by a test */\n" + text[:line_end] +
                 "  // loiter_radius = 75, \"quoted\"" + text[line_end:])
    commented = commented.replace('"groundStation": "uavtp"',
                                  '"groundStation": "uavtp // not a comment"')
    p = tmp_path / "c.plan"
    p.write_text(commented)
    m = read_plan(p)
    assert same_mission(m, m3) and m.meta["notes"][-1].startswith("comments ignored")
    # an error after a comment still names its own line
    p.write_text(commented.replace('"fileType"', '"fileType" "Plan",', 1))
    with pytest.raises(PlanFileError, match="at line 3 column"):
        read_plan(p)


def test_simple_square_fixture():
    m = read_plan(QGC / "simple_square.plan")
    assert [it.command for it in m.items] == [22, 16, 16, 16, 16]
    assert all(it.frame == 3 and it.z == 20.0 for it in m.items)
    assert [(it.x, it.y) for it in m.items[1:]] == [(473987420, 85465940),
                                                     (473987420, 85445940),
                                                     (473967420, 85445940),
                                                     (473967420, 85465940)]
    assert m.home == (47.397742, 8.545594, 488.0)
    assert m.cruise_speed == 5.0 and m.vehicle == "multirotor"  # hoverSpeed of a quad
    assert [it.current for it in m.items] == [1, 0, 0, 0, 0]


def test_px4_sitl_fixture_altitude_modes_frames_and_nulls():
    m = read_plan(QGC / "PX4SITL-PX4-MultiRotor.plan")
    assert [it.command for it in m.items] == [22, 16, 178, 16, 195, 16, 19, 16, 16, 16, 21]
    assert [it.frame for it in m.items] == [3, 3, 2, 0, 3, 0, 3, 0, 3, 3, 3]
    z = [it.z for it in m.items]
    assert z[:5] == [30.0, 60.0, 0.0, 638.056, 0.0] and z[6] == 100.0 and z[8:] == [70, 15, 0]
    assert math.isnan(z[5]) and math.isnan(z[7])  # AltitudeMode 3, terrain not computed
    assert [n.split(":")[0] for n in m.meta["notes"]] == ["mission.items[5]",
                                                          "mission.items[7]"]
    assert m.items[2].params == (1.0, 10.0, -1.0, 0.0)
    assert m.items[6].param1 == 30.0 and m.items[6].param3 == 50.0  # loiter 30 s, radius 50
    assert math.isnan(m.items[0].param4) and m.items[4].param4 == 0.0
    # AMSL 638.056 m over a home at 488.056 m AMSL is 150 m above home
    assert fm.height_above_origin(m.items[3], m.home[2], m.home[2]) == pytest.approx(150.0)
    assert (m.items[3].x, m.items[3].y) == (473970000, 85853120)


def test_geofence_fixture_with_rally_version_1():
    m = read_plan(QGC / "ce_geofence_home_base.plan")
    assert m.items == () and m.rally == ()
    assert [it.command for it in m.fence] == [5001] * 4 + [5002] * 4
    assert all(it.param1 == 4.0 and it.frame == 0 for it in m.fence)
    assert (m.fence[0].x, m.fence[0].y) == (387507609, -774973591)
    assert m.fence[4].x == 387505520
    assert "rallyPoints version 1 (QGroundControl ignores it)" in m.meta["notes"]


def test_complex_item_precomputed_items_or_refusal():
    base = json.loads((QGC / "simple_square.plan").read_text())
    simple = base["mission"]["items"][1]
    base["mission"]["items"].append({"type": "ComplexItem", "complexItemType": "survey",
                                     "TransectStyleComplexItem": {"Items": [simple, simple]}})
    m = parse_plan(json.dumps(base))
    assert len(m.items) == 7 and m.items[6].x == m.items[1].x
    base["mission"]["items"][-1] = {"type": "ComplexItem", "complexItemType": "fwLandingPattern"}
    with pytest.raises(PlanFileError, match="'fwLandingPattern' carries no pre-computed"):
        parse_plan(json.dumps(base), "x.plan")


def _mutate(path: str, value):
    def f(d):
        keys = path.split("/")
        for k in keys[:-1]:
            d = d[int(k)] if isinstance(d, list) else d[k]
        last = keys[-1]
        if value is KeyError:
            del d[last]
        elif isinstance(d, list):
            d[int(last)] = value
        else:
            d[last] = value
    return f


MALFORMED = [
    ("bad JSON", lambda t: t[:-3], "not valid JSON"),
    ("NaN literal", lambda t: t.replace("47.398742", "NaN", 1), "NaN is not a JSON value"),
    ("top-level array", lambda t: "[1, 2]", "must be a JSON object, got an array"),
    ("file version", _mutate("version", 2), "version: unsupported version 2"),
    ("mission version", _mutate("mission/version", 3),
     "mission.version: unsupported version 3"),
    ("fence version", _mutate("geoFence/version", 1), "geoFence.version: unsupported version 1"),
    ("rally version", _mutate("rallyPoints/version", 3),
     "rallyPoints.version: unsupported version 3"),
    ("fileType", _mutate("fileType", "Mission"), "fileType: must be \"Plan\""),
    ("no mission", _mutate("mission", KeyError), "mission: missing key"),
    ("no geoFence", _mutate("geoFence", KeyError), "geoFence: missing key"),
    ("no items", _mutate("mission/items", KeyError), "mission.items: missing key"),
    ("no home", _mutate("mission/plannedHomePosition", KeyError),
     "mission.plannedHomePosition: missing key"),
    ("items type", _mutate("mission/items", {}), "mission.items: must be an array, got an obj"),
    ("command type", _mutate("mission/items/1/command", "16"),
     "mission.items[1].command: must be an integer, got a string"),
    ("param type", _mutate("mission/items/1/params/0", "0"),
     "mission.items[1].params[0]: must be a number or null, got a string"),
    ("six params", _mutate("mission/items/1/params", [0, 0, 0, 0, 47.3, 8.5]),
     "mission.items[1].params: must hold 7 values, got 6"),
    ("null latitude", _mutate("mission/items/2/params/4", None),
     "mission.items[2].params[4]: latitude must be a number, got null"),
    ("latitude range", _mutate("mission/items/2/params/4", 91.0),
     "mission.items[2].params[4]: latitude 91 is outside [-90, 90]"),
    ("autoContinue type", _mutate("mission/items/0/autoContinue", 1),
     "mission.items[0].autoContinue: must be true or false, got an integer"),
    ("item type", _mutate("mission/items/0/type", "Waypoint"),
     "must be \"SimpleItem\" or \"ComplexItem\""),
    ("home latitude", _mutate("mission/plannedHomePosition/0", "47"),
     "mission.plannedHomePosition[0]: latitude must be a number, got a string"),
    ("polygon vertices", _mutate("geoFence/polygons", [{"polygon": [[1, 2], [3, 4]]}]),
     "geoFence.polygons[0].polygon: needs at least 3 vertices, got 2"),
]


@pytest.mark.parametrize("name,change,expect", MALFORMED, ids=[c[0] for c in MALFORMED])
def test_malformed_plan_is_one_line(tmp_path, name, change, expect):
    text = (QGC / "simple_square.plan").read_text()
    if change.__name__ == "f":
        d = json.loads(text)
        change(d)
        text = json.dumps(d)
    else:
        text = change(text)
    p = tmp_path / "bad.plan"
    p.write_text(text)
    with pytest.raises(PlanFileError) as e:
        read_plan(p)
    msg = str(e.value)
    assert expect in msg and "\n" not in msg and msg.startswith(str(p))
    assert e.value.exit_status == 2


def test_missing_and_unreadable_files(tmp_path):
    with pytest.raises(PlanFileError, match="no such file"):
        read_plan(tmp_path / "none.plan")
    with pytest.raises(PlanFileError, match="is a directory"):
        read_plan(tmp_path)
    (tmp_path / "bin.plan").write_bytes(b"\xff\xfe\x00")
    with pytest.raises(PlanFileError, match="not UTF-8"):
        read_plan(tmp_path / "bin.plan")


def test_read_mission_sniffs_wpl():
    assert len(read_mission(QGC / "MissionPlanner.waypoints").items) == 5
    assert len(read_mission(QGC / "simple_square.plan").items) == 5
