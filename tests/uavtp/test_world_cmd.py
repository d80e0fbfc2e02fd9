"""``uavtp world``: summary JSON, the traversable mask as .npy, the picture."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from planner import load_scenario
from planner.lattice import traversable_mask
from uavtp.cli import main

ROOT = Path(__file__).resolve().parents[2]


def test_world_json_npy_and_plot(tmp_path, capsys):
    scn = ROOT / "missions/paper_3d.toml"
    out, npy, png = tmp_path / "w.json", tmp_path / "w.npy", tmp_path / "w.png"
    assert main(["world", str(scn), "--json", str(out), "--npy", str(npy),
                 "--plot", str(png)]) == 0
    s = json.loads(out.read_text())
    mask = np.load(npy)
    ref = traversable_mask(load_scenario(scn).world, load_scenario(scn).constraints)
    assert mask.dtype == bool and mask.shape == (25, 25, 15) and (mask == ref).all()
    assert s["nodes"] == 25 * 25 * 15 and s["traversable"] == int(mask.sum())
    assert s["start"]["node"] == [0, 15, 1] and s["goal"]["node"] == [24, 7, 1]
    assert s["start"]["clearance_m"] == 20.0  # the ground below
    assert s["reachable"] is True
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "traversable" in capsys.readouterr().out


def test_world_json_to_stdout_is_only_json(capsys):
    assert main(["world", str(ROOT / "missions/maze_30.toml"), "--json", "-"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["size"] == [30, 30] and s["map"] == "maze_30.map"


def test_unwritable_output_is_a_clean_error(tmp_path, capsys):
    assert main(["world", str(ROOT / "missions/maze_30.toml"), "--npy",
                 str(tmp_path / "no/such/dir/m.npy")]) == 2
    assert "does not exist" in capsys.readouterr().err
