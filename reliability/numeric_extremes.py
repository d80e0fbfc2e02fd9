"""The ``extremes`` class of the fuzzing campaign: every numeric field of every format uavtp
reads, set in turn to each of :data:`EXTREMES` (zero and minus zero, the smallest
subnormal, the integer and float limits of 32 and 64 bits, float32's largest, the largest
double and one past it, NaN and the infinities, integers of 400 digits).

Formats and fields: scenario TOML (every number of a world with every obstacle kind, 2-D and
3-D, and of a voxel-map world; every numeric option of every algorithm's ``[planner]``
table), ``.map`` and ``.3dmap`` (their header sizes and a voxel's coordinates), ``.plan``
(every numeric key of QGroundControl's test files and of our own, once per key pattern:
``mission.items[*].params[4]``), ``QGC WPL 110`` (every column of the home row and of a
mission row). Each input goes through the target's own runner (:mod:`.scenario_target`,
:mod:`.mission_file_target`): read, invariants, and the commands after it."""

from __future__ import annotations

import copy
import json
import re
from collections.abc import Iterator
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

from reliability.mission_file_target import MissionFileRunner, _plan_corpus, _wpl_corpus
from reliability.outcomes import Tally
from reliability.scenario_target import VOXELS, ScenarioRunner, _small_worlds
from reliability.toml_writer import to_toml

BIG = "1" + "0" * 400
# (TOML / WPL text, JSON text): the same number in each syntax
EXTREMES: tuple[tuple[str, str], ...] = tuple((t, t) for t in (
    "0", "-0.0", "1", "-1", "5e-324", "-5e-324", "2.2250738585072014e-308", "1e-9",
    "2147483647", "2147483648", "-2147483649", "4294967296", "9007199254740993",
    "9223372036854775807", "9223372036854775808", "-9223372036854775809",
    "18446744073709551616", "100000000000000000000", BIG, "-" + BIG, "1e9",
    "3.4028234663852886e38", "3.5e38", "1e300", "1.7976931348623157e308",
    "-1.7976931348623157e308", "1e400", "-1e400")) + (
    ("nan", "NaN"), ("inf", "Infinity"), ("-inf", "-Infinity"))
MARK = "@@extreme@@"
BUDGET_OPTIONS = {"ants": 4, "iterations": 3, "samples": 300, "max_steps": 2000}


@dataclass(frozen=True)
class Case:
    format: str  # scenario | planner | map | 3dmap | plan | wpl
    doc: int  # which corpus document
    field: str  # the key pattern (or column)
    value: int  # index into EXTREMES

    @property
    def label(self) -> str:
        return f"{self.format}[{self.doc}] {self.field} = {EXTREMES[self.value][0][:24]}"


def _numbers(doc: Any, path: tuple = ()) -> Iterator[tuple[tuple, str]]:
    """(path, pattern) of every number in a JSON/TOML tree, the pattern with list indices
    as ``*`` except the last one (which says which coordinate or param it is)."""
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from _numbers(v, (*path, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield from _numbers(v, (*path, i))
    elif isinstance(doc, int | float) and not isinstance(doc, bool):
        parts = [str(p) if isinstance(p, str) else
                 (f"[{p}]" if n == len(path) - 1 else "[*]") for n, p in enumerate(path)]
        yield path, ".".join(parts).replace(".[", "[")


def _fields(doc: Any) -> dict[str, tuple]:
    """The first path of each numeric key pattern of ``doc``."""
    out: dict[str, tuple] = {}
    for path, pattern in _numbers(doc):
        out.setdefault(pattern, path)
    return out


def _set(doc: Any, path: tuple, value: Any) -> Any:
    doc = copy.deepcopy(doc)
    c = doc
    for k in path[:-1]:
        c = c[k]
    c[path[-1]] = value
    return doc


@cache
def _scenario_docs() -> list[tuple[dict, str]]:
    return [(d, d["world"].get("map", "")) for d in _small_worlds()]


def _option_world(algorithm: str) -> dict:
    return {"world": {"size": [10, 10], "resolution": 10.0},
            "mission": {"start": [0, 0], "goal": [90, 90], "altitude": 20.0},
            "planner": {"algorithm": algorithm}}


@cache
def _options() -> list[tuple[str, str]]:
    """(algorithm, option) of every numeric option of every algorithm."""
    from planner.api import ALGORITHM_MODULES, get_algorithm, option_kinds

    out = []
    for a in ALGORITHM_MODULES:
        cls = get_algorithm(a)[1]
        if cls is not None:
            out += [(a, k) for k, kinds in option_kinds(cls).items()
                    if (int in kinds or float in kinds) and bool not in kinds]
    return out


@cache
def _plan_docs() -> list[dict]:
    return _plan_corpus()


MAP_FIELDS = {"map": ("height", "width"), "3dmap": ("W", "H", "D", "voxel x", "voxel y",
                                                    "voxel z")}
WPL_COLUMNS = ("seq", "current", "frame", "command", "param1", "param2", "param3", "param4",
               "x", "y", "z", "autocontinue")


def cases() -> list[Case]:
    out = []
    n = len(EXTREMES)
    for d, (doc, _) in enumerate(_scenario_docs()):
        out += [Case("scenario", d, f, v) for f in _fields(doc) for v in range(n)]
    out += [Case("planner", 0, f"{a}.{k}", v) for a, k in _options() for v in range(n)]
    for fmt, names in MAP_FIELDS.items():
        out += [Case(fmt, 0, f, v) for f in names for v in range(n)]
    for d, doc in enumerate(_plan_docs()):
        out += [Case("plan", d, f, v) for f in _fields(doc) for v in range(n)]
    for d in range(len(_wpl_corpus())):
        out += [Case("wpl", d, f"row {r} {c}", v) for r in (1, 2) for c in WPL_COLUMNS
                for v in range(n)]
    return out


MAP_2D = "type octile\nheight 6\nwidth 8\nmap\n" + "\n".join(["........"] * 3 + ["..@@@@.."]
                                                            + ["........"] * 2) + "\n"


class ExtremeRunner:
    """Builds each case's file and hands it to the runner of its format."""

    def __init__(self, tally: Tally, folder: Path) -> None:
        self.tally = tally
        self.scenarios = ScenarioRunner(tally, folder)
        self.plans = MissionFileRunner(tally, folder, ".plan")
        self.wpls = MissionFileRunner(tally, folder, ".waypoints")

    def __call__(self, case: Case) -> None:
        toml, js = EXTREMES[case.value]
        if case.format == "scenario":
            doc, map_name = _scenario_docs()[case.doc]
            path = _fields(doc)[case.field]
            self.scenarios((_toml_with(doc, path, toml), map_name,
                            VOXELS.encode() if map_name else b""))
        elif case.format == "planner":
            algorithm, option = case.field.split(".", 1)
            doc = _option_world(algorithm)
            budget = {k: v for k, v in BUDGET_OPTIONS.items() if k != option}
            from planner.api import option_names

            doc["planner"].update({k: v for k, v in budget.items()
                                   if k in option_names(algorithm)})
            self.scenarios((_toml_with(doc, ("planner", option), toml), "", b""))
        elif case.format in MAP_FIELDS:
            self.scenarios(self._map_case(case.format, case.field, toml))
        elif case.format == "plan":
            doc = _plan_docs()[case.doc]
            path = _fields(doc)[case.field]
            text = json.dumps(_set(doc, path, MARK)).replace(json.dumps(MARK), js)
            self.plans(text.encode())
        else:
            self.wpls(_wpl_with(_wpl_corpus()[case.doc], case.field, toml).encode())

    @staticmethod
    def _map_case(fmt: str, name: str, value: str) -> tuple[bytes, str, bytes]:
        if fmt == "map":
            text = re.sub(rf"^{name} \d+$", f"{name} {value}", MAP_2D, flags=re.M)
            doc = {"world": {"map": "m.map", "resolution": 10.0},
                   "mission": {"start": [0, 0], "goal": [70, 50], "altitude": 20.0}}
            return to_toml(doc), "m.map", text.encode()
        head, *voxels = VOXELS.splitlines()
        words = head.split()
        if name.startswith("voxel"):
            v = voxels[0].split()
            v["xyz".index(name[-1])] = value
            voxels[0] = " ".join(v)
        else:
            words[1 + "WHD".index(name)] = value
        text = "\n".join([" ".join(words), *voxels]) + "\n"
        doc = {"world": {"map": "v.3dmap", "resolution": 10.0},
               "mission": {"start": [0, 0, 10], "goal": [90, 90, 50], "h_min": 0.0,
                           "h_max": 90.0}}
        return to_toml(doc), "v.3dmap", text.encode()


def _toml_with(doc: dict, path: tuple, literal: str) -> bytes:
    return to_toml(_set(doc, path, MARK)).replace(json.dumps(MARK).encode(), literal.encode())


def _wpl_with(text: str, field: str, value: str) -> str:
    _, row, column = field.split()
    rows = text.split("\n")
    cells = rows[int(row)].split("\t")
    cells[WPL_COLUMNS.index(column)] = value
    rows[int(row)] = "\t".join(cells)
    return "\n".join(rows)
