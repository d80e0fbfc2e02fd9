"""The ``scenario`` and ``map`` targets of the fuzzing campaign: scenario TOMLs mutated from
the shipped ones and from small worlds with every obstacle kind (values swapped for hostile
ones, keys deleted or added, text bytes flipped, cut or inserted), or scenarios whose Moving
AI ``.map`` / ``.3dmap`` file is mutated (headers, rows, voxels, bytes). Each is read by
:func:`planner.scenario.load_scenario`; an accepted one must pass
:func:`reliability.invariants.scenario_violations`, and the small ones then go through what
``uavtp world`` and ``uavtp plan`` do (:mod:`reliability.pipeline`)."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

from hypothesis import strategies as st

from flight.plan_file import read_plan
from planner.api import ALGORITHM_MODULES, option_names
from planner.files import write_bytes
from planner.lattice import Lattice
from planner.scenario import load_scenario
from reliability.invariants import mission_violations, scenario_violations
from reliability.mutations import NASTY_INTS, byte_mutations, maybe_bytes, mutated_tree
from reliability.outcomes import Tally, judge
from reliability.pipeline import plan_status, world_status
from reliability.toml_writer import to_toml

ROOT = Path(__file__).resolve().parents[1]
PIPELINE_NODES = 40_000  # accepted scenarios up to this size are also planned
SMALL_BUDGET = (("ants", 4), ("iterations", 3), ("samples", 300))  # the file's own algorithm


def _small_worlds() -> list[dict]:
    """Small scenarios with every obstacle kind, 2-D and 3-D, and a voxel map."""
    m3 = {"start": [0, 0, 20], "goal": [180, 180, 20], "h_min": 5.0, "h_max": 60.0,
          "v_max": 12.0, "d_min": 5.0, "vehicle": "multirotor", "cruise_speed": 8.0}
    return [
        {"world": {"origin": {"lat": 47.397742, "lon": 8.545594, "alt": 488.0},
                   "size": [19, 19, 7], "resolution": 10.0},
         "obstacle": [{"kind": "box", "min": [60, 60, 0], "max": [100, 100, 50]},
                      {"kind": "sphere", "center": [140, 40, 20], "radius": 15},
                      {"kind": "cylinder", "center": [40, 140], "radius": 12, "z": [0, 60]}],
         "mission": m3, "planner": {"algorithm": "astar", "seed": 3}},
        {"world": {"size": [20, 20], "resolution": 5.0},
         "obstacle": [{"kind": "polygon", "vertices": [[20, 20], [60, 25], [40, 70]],
                       "name": "tri"}, {"kind": "hill", "center": [80, 20], "height": 30,
                                        "sigma": 8}],
         "mission": {"start": [0, 95], "goal": [95, 0], "altitude": 20.0, "d_min": 2.0},
         "planner": {"algorithm": "aco-apf", "ants": 10, "iterations": 5, "rho": 0.3,
                     "heuristic": "paper"}},
        {"world": {"map": "v.3dmap", "resolution": 10.0},
         "mission": {"start": [0, 0, 10], "goal": [90, 90, 50], "h_min": 0.0, "h_max": 90.0}},
    ]


VOXELS = "voxel 10 10 10\n" + "".join(f"{x} {y} {z}\n" for x in (4, 5) for y in range(2, 8)
                                       for z in range(0, 6))


def scenario_corpus() -> list[tuple[dict, str, bytes]]:
    """(document, map file name, map bytes) of the shipped scenarios that load in
    milliseconds, and the small worlds."""
    out = []
    for name in ("paper_grid_30", "paper_3d", "maze_30", "maze_100", "fixed_wing_valley"):
        path = ROOT / "missions" / f"{name}.toml"
        doc = tomllib.loads(path.read_text())
        mp = doc.get("world", {}).get("map")
        out.append((doc, mp or "", (path.parent / mp).read_bytes() if mp else b""))
    for doc in _small_worlds():
        mp = doc["world"].get("map", "")
        out.append((doc, mp, VOXELS.encode() if mp else b""))
    return out


MAP_WORDS = ["", "x", "1.5", "0x10", "1e3", "voxel", "rev_voxel", "octile", "map", "height",
             "width", "type"]


@st.composite
def map_mutation(draw, data: bytes) -> bytes:
    """Line-level mutations of a map file (header numbers, rows, voxels), then bytes."""
    lines = data.decode("ascii").split("\n")
    for _ in range(draw(st.integers(1, 3))):
        i = draw(st.integers(0, max(0, len(lines) - 1)))
        op = draw(st.sampled_from(["header", "header", "row", "delete", "dup", "voxel"]))
        if op == "header":  # the first lines: a .map header or a .3dmap size line
            h = draw(st.integers(0, min(3, len(lines) - 1)))
            words = lines[h].split()
            if words:
                j = draw(st.integers(0, len(words) - 1))
                words[j] = str(draw(st.one_of(st.sampled_from(NASTY_INTS),
                                              st.integers(-5, 5000), st.sampled_from(
                                                  MAP_WORDS))))
                lines[h] = " ".join(words)
        elif op == "row":
            lines[i] = draw(st.text(alphabet=".@GSOTW \t\r", max_size=120))
        elif op == "delete" and lines:
            del lines[i]
        elif op == "dup" and lines:
            lines.insert(i, lines[i])
        elif op == "voxel":
            lines.insert(i, " ".join(str(draw(st.one_of(st.sampled_from(NASTY_INTS),
                                                        st.integers(-3, 12))))
                                     for _ in range(draw(st.integers(1, 4)))))
    out = "\n".join(lines).encode("ascii")
    if draw(st.integers(0, 9)) < 2:
        out = draw(byte_mutations(out))
    return out


def scenario_cases(corpus, mutate_map: bool):
    @st.composite
    def s(draw):
        doc, map_name, map_bytes = draw(st.sampled_from(corpus if not mutate_map else
                                                        [c for c in corpus if c[1]]))
        if mutate_map:
            text = to_toml(doc)
            if draw(st.integers(0, 9)) < 2:
                text = to_toml(draw(mutated_tree([doc], null=False)))
            return text, map_name, draw(map_mutation(map_bytes))
        text = draw(maybe_bytes(st.builds(to_toml, mutated_tree([doc], null=False))))
        return text, map_name, map_bytes
    return s()


class ScenarioRunner:
    """Writes each case to a scratch folder and loads, checks and plans it."""

    def __init__(self, tally: Tally, folder: Path) -> None:
        self.tally, self.folder = tally, folder

    def __call__(self, case: tuple[bytes, str, bytes]) -> None:
        text, map_name, map_bytes = case
        path = self.folder / "s.toml"
        write_bytes(path, text)
        for old in self.folder.glob("*map"):
            old.unlink()
        if map_name:
            write_bytes(self.folder / map_name, map_bytes)
        data = text + b"\n#--- map " + map_name.encode() + b"\n" + map_bytes
        judge(lambda: self._check(path), self.tally, data)

    def _check(self, path: Path) -> list[str]:
        scn = load_scenario(path)
        out = scenario_violations(scn)
        if not out and scn.world.occupied.size <= PIPELINE_NODES:
            out += self._commands(path, scn)
        return out

    def _commands(self, path: Path, scn) -> list[str]:
        """``uavtp world``, ``uavtp plan`` with the file's algorithm on a small budget, and
        ``uavtp plan -a astar`` on an accepted scenario; the JSON and the .plan the last
        writes must describe a legal path and a readable mission."""
        js, plan = self.folder / "out.json", self.folder / "out.plan"
        for f in (js, plan):
            f.unlink(missing_ok=True)
        out = []
        rc_world = world_status(path, js)
        rc_own = plan_status(path, options=small_budget(scn.planner.algorithm))
        rc = plan_status(path, "astar", json_path=js, plan_path=plan)
        self.tally.notes[f"plan exit {rc}"] += 1
        self.tally.notes[f"own algorithm exit {rc_own}"] += 1
        if rc_world != 0:
            out.append(f"uavtp world exit {rc_world} on an accepted scenario")
        if rc != 0:
            return out
        res = json.loads(js.read_text())
        lat = Lattice(scn.world, scn.constraints)
        why = lat.check_path(res["grid_path"])
        if why:
            out.append(f"planned path: {why}")
        out += mission_violations(read_plan(plan))
        return out


def small_budget(algorithm: str) -> dict[str, object]:
    """The options of :data:`SMALL_BUDGET` that ``algorithm`` has (none if it is unknown:
    planning then fails with the user error the command line gives)."""
    if algorithm not in ALGORITHM_MODULES:
        return {}
    names = option_names(algorithm)
    return {k: v for k, v in SMALL_BUDGET if k in names}
