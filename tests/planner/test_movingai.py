"""Moving AI formats: .map / .3dmap occupancy and .scen / .3dscen problem lists."""

from __future__ import annotations

import numpy as np
import pytest

from planner.errors import ScenarioError
from planner.movingai import read_3dmap, read_3dscen, read_map, read_scen, write_3dmap, write_map


def test_map_columns_are_x_rows_are_y(tmp_path):
    p = tmp_path / "a.map"
    p.write_text("type octile\nheight 3\nwidth 5\nmap\n.@...\n..T.G\nOS..W\n")
    occ = read_map(p)
    assert occ.shape == (5, 3)
    want = np.zeros((5, 3), dtype=bool)
    want[1, 0] = True   # '@' at column 1, row 0
    want[2, 1] = True   # 'T'
    want[0, 2] = True   # 'O'
    want[4, 2] = True   # 'W'
    assert (occ == want).all()  # '.', 'G' and 'S' are passable


def test_map_round_trip(tmp_path):
    occ = np.random.default_rng(1).random((17, 9)) < 0.3
    write_map(tmp_path / "r.map", occ)
    assert (read_map(tmp_path / "r.map") == occ).all()


def test_3dmap_voxel_and_rev_voxel(tmp_path):
    p = tmp_path / "a.3dmap"
    p.write_text("voxel 3 2 2\n0 0 0\n2 1 1\n")
    occ = read_3dmap(p)
    assert occ.shape == (3, 2, 2) and occ.sum() == 2 and occ[0, 0, 0] and occ[2, 1, 1]
    p.write_text("rev_voxel 3 2 2\n0 0 0\n")
    occ = read_3dmap(p)
    assert occ.sum() == 11 and not occ[0, 0, 0]
    rnd = np.random.default_rng(2).random((4, 5, 6)) < 0.2
    write_3dmap(tmp_path / "b.3dmap", rnd)
    assert (read_3dmap(tmp_path / "b.3dmap") == rnd).all()


def test_scen_files(tmp_path):
    s = tmp_path / "a.map.scen"
    s.write_text("version 1\n0\ta.map\t5\t3\t0\t0\t4\t2\t4.82842712\n")
    (pr,) = read_scen(s)
    assert pr.start == (0, 0) and pr.goal == (4, 2) and pr.optimal == pytest.approx(4.82842712)
    s3 = tmp_path / "a.3dscen"
    s3.write_text("version 1\na.3dmap\n1 2 3 4 5 6 7.5 1.1\n")
    (pr,) = read_3dscen(s3)
    assert pr.start == (1, 2, 3) and pr.goal == (4, 5, 6) and pr.optimal == 7.5
    assert pr.map_name == "a.3dmap"


@pytest.mark.parametrize("text, where", [
    ("type octile\nheight 2\nwidth 3\n", "no 'map' line"),
    ("type octile\nheight 2\nwidth 3\n...\n", "bad header line"),
    ("type octile\nheight 2\nwidth 3\nmap\n...\n", "1 rows"),
    ("type octile\nheight 2\nwidth 3\nmap\n...\n..\n", "2 columns"),
    ("type octile\nheight x\nwidth 3\nmap\n", "integers"),
])
def test_bad_map_files(tmp_path, text, where):
    p = tmp_path / "bad.map"
    p.write_text(text)
    with pytest.raises(ScenarioError, match=where):
        read_map(p)


@pytest.mark.parametrize("text, where", [
    ("cube 2 2 2\n", "expected 'voxel W H D'"),
    ("voxel 2 2 2\n0 0 5\n", "outside"),
    ("voxel 2 2 2\n0 0\n", "3 integers"),
])
def test_bad_3dmap_files(tmp_path, text, where):
    p = tmp_path / "bad.3dmap"
    p.write_text(text)
    with pytest.raises(ScenarioError, match=where):
        read_3dmap(p)
