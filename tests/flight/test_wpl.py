"""QGC WPL 110 files: our round trip, pymavlink's MAVWPLoader, Mission Planner's file."""

from __future__ import annotations

import pytest

from flight.errors import WplFileError
from flight.mission import f32, from_plan
from flight.mission_protocol import mavutil
from flight.wpl import read_wpl, write_wpl
from tests.flight.helpers import PAPER_3D_PATH, QGC, known_result, paper_3d


@pytest.fixture(scope="module")
def m3():
    return from_plan(known_result(PAPER_3D_PATH), paper_3d())


def test_round_trip(tmp_path, m3):
    p = tmp_path / "m.waypoints"
    write_wpl(m3, p)
    back = read_wpl(p)
    assert back.home == m3.home
    assert len(back.items) == 9
    assert all(a.same_as(b) for a, b in zip(m3.items, back.items, strict=True))


def test_mavwp_loader_reads_our_file(tmp_path, m3):
    from pymavlink import mavwp

    p = tmp_path / "m.waypoints"
    write_wpl(m3, p)
    loader = mavwp.MAVWPLoader()
    assert loader.load(str(p)) == 10  # home + 9 items
    home = loader.wp(0)
    assert (home.seq, home.frame, home.command) == (0, 0, 16)
    assert (home.x, home.y, home.z) == m3.home
    for it in m3.items:
        w = loader.wp(it.seq + 1)
        assert (w.seq, w.frame, w.command, w.current, w.autocontinue) == \
            (it.seq + 1, it.frame, it.command, it.current, it.autocontinue)
        scale = 1 if it.frame == 2 else 1e7
        assert (round(w.x * scale), round(w.y * scale)) == (it.x, it.y)
        for name in ("param1", "param2", "param3", "param4", "z"):
            a, b = f32(getattr(w, name)), f32(getattr(it, name))
            assert a == b or (a != a and b != b), name


def test_positions_are_in_the_frame_qgc_reads_as_relative(tmp_path, m3):
    """QGroundControl's WPL reader takes only frame 3 (GLOBAL_RELATIVE_ALT) as relative to
    home; frame 6 altitudes would load as AMSL, ~470 m below a home 488 m up."""
    p = tmp_path / "m.waypoints"
    write_wpl(m3, p)
    rows = [line.split("\t") for line in p.read_text().splitlines()[1:]]
    assert rows[0][1:4] == ["1", "0", "16"]  # QGC's home row: current, frame GLOBAL, waypoint
    position = [r for r in rows[1:] if r[3] in ("16", "21", "22")]
    assert len(position) == 8 and all(r[2] == "3" for r in position)
    assert [float(r[10]) for r in position if r[3] == "16"] == [p[2] for p in PAPER_3D_PATH]


def test_file_saved_by_mavwp_reads_back(tmp_path, m3):
    from pymavlink import mavwp

    p, q = tmp_path / "ours.waypoints", tmp_path / "theirs.waypoints"
    write_wpl(m3, p)
    loader = mavwp.MAVWPLoader()
    loader.load(str(p))
    loader.save(str(q))  # pymavlink writes 6 decimals: 1e-6 degree = 10 degE7
    back = read_wpl(q)
    assert [it.command for it in back.items] == [it.command for it in m3.items]
    assert max(abs(a.x - b.x) + abs(a.y - b.y) for a, b in zip(m3.items, back.items,
                                                                strict=True)) <= 10


def test_mission_planner_fixture():
    m = read_wpl(QGC / "MissionPlanner.waypoints")
    assert m.home == (47.660459, -122.103167, 5.21)
    assert len(m.items) == 5
    assert all((it.frame, it.command, it.z, it.current) == (3, 16, 100.0, 0) for it in m.items)
    assert [it.x for it in m.items] == [476612980, 476610300, 476599610, 476591950, 476604590]
    assert m.items[4].y == -1221055380


@pytest.mark.parametrize("text,expect", [
    ("QGC WPL 100\n", "expected 'QGC WPL 110'"),
    ("", "expected 'QGC WPL 110'"),
    ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47\t8\t5\n", "line 2: expected 12"),
    ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47\t8\t5\t1\n2\t0\t3\t16\t0\t0\t0\t0\t47\t8\t5\t1\n",
     "line 3: seq 2, expected 1"),
    ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47\t8\t5\t1\n1\t0\t3\t16\tx\t0\t0\t0\t47\t8\t5\t1\n",
     "line 3: param1 must be a number, got 'x'"),
    ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47\t8\t5\t1\n1\t0\t3\t16\t0\t0\t0\t0\t95\t8\t5\t1\n",
     "line 3: latitude 95 is outside"),
    ("QGC WPL 110\n", "no home row"),
])
def test_malformed_wpl(tmp_path, text, expect):
    p = tmp_path / "bad.waypoints"
    p.write_text(text)
    with pytest.raises(WplFileError) as e:
        read_wpl(p)
    assert expect in str(e.value) and "\n" not in str(e.value)


def test_mavutil_is_mavlink2():
    # fence and rally transfers need the mission_type extension field
    assert mavutil.mavlink.WIRE_PROTOCOL_VERSION == "2.0"
