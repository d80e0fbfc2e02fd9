"""The ``plan`` and ``wpl`` targets of the fuzzing campaign: QGroundControl ``.plan`` files
(the QGC test files and our own output) mutated as JSON and as bytes, and ``QGC WPL 110``
files mutated field by field and as bytes, read by :func:`flight.plan_file.read_mission`.
An accepted one must pass :func:`reliability.invariants.mission_violations`, read back the
same after writing, and go through the pre-upload feasibility check without a crash."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from hypothesis import strategies as st

import planner
from flight import mission as fm
from flight.feasibility import check
from flight.plan_file import plan_dict, read_mission
from flight.wpl import wpl_text
from planner.files import write_bytes
from planner.scenario import load_scenario
from reliability.invariants import mission_violations, round_trip_plan, round_trip_wpl
from reliability.mutations import byte_mutations, maybe_bytes, mutated_tree
from reliability.outcomes import Tally, judge
from sim.vehicle import GeoFrame

ROOT = Path(__file__).resolve().parents[1]


def _plan_corpus() -> list[Any]:
    docs = [json.loads(p.read_text()) for p in sorted((ROOT / "tests/data/qgc").glob("*.plan"))]
    docs.append(json.loads(_own_plan_text()))
    return docs


def _own_mission() -> fm.Mission:
    """paper_3d planned by A*, with its fence and two rally points: our own output."""
    scn = load_scenario(ROOT / "missions" / "paper_3d.toml")
    m = fm.from_plan(planner.plan_scenario(scn, "astar"), scn)
    geo = GeoFrame(scn.world.origin)
    rally = []
    for x, y in ((0.0, 260.0), (480.0, 100.0)):
        la, lo, _ = geo.geodetic(x, y, 0.0)
        rally.append(fm.MissionItem(0, fm.FRAME_GLOBAL_RELATIVE_ALT, fm.NAV_RALLY_POINT,
                                    autocontinue=0, x=round(la * 1e7), y=round(lo * 1e7),
                                    z=30.0, mission_type=fm.RALLY))
    return fm.Mission(m.home, m.items, m.fence, fm.resequence(rally, fm.RALLY),
                      m.cruise_speed, m.vehicle)


def _own_plan_text() -> str:
    return json.dumps(plan_dict(_own_mission()))


def plan_cases():
    """Mutated .plan documents, serialised (and in some cases byte-mutated)."""
    corpus = _plan_corpus()

    def dump(doc):
        return json.dumps(doc, allow_nan=True).encode("utf-8", "surrogatepass")
    return maybe_bytes(st.builds(dump, mutated_tree(corpus, null=True)))


class MissionFileRunner:
    """Reads each case as a mission file, checks it, writes it back, and runs the
    pre-upload feasibility check on it."""

    def __init__(self, tally: Tally, folder: Path, suffix: str) -> None:
        self.tally, self.path = tally, folder / f"m{suffix}"
        self.wpl = suffix != ".plan"
        self.scenario = load_scenario(ROOT / "missions" / "paper_3d.toml")

    def __call__(self, data: bytes) -> None:
        write_bytes(self.path, data)
        judge(self._check, self.tally, data)

    def _check(self) -> list[str]:
        m = read_mission(self.path)
        out = mission_violations(m)
        if out:
            return out
        out += round_trip_wpl(m) if self.wpl else round_trip_plan(m)
        check(m)
        check(m, self.scenario)  # ``uavtp check --scenario``: every leg against the world
        return out


def _wpl_corpus() -> list[str]:
    return [(ROOT / "tests/data/qgc/MissionPlanner.waypoints").read_text(),
            wpl_text(_own_mission())]


WPL_TOKENS = ["0", "1", "2", "3", "-1", "255", "256", "65535", "65536", "4294967296", "nan",
              "inf", "-inf", "1e400", "1e39", "1e300", "-0", "0x10", "", "abc", "90.0000001",
              "180.5", "47.5", "8.5", "16", "22", "21", "5001", "1.5", "1_0", "٣"]


def wpl_cases():
    """Mutated WPL files (ours and Mission Planner's)."""
    return wpl_case(_wpl_corpus())


@st.composite
def wpl_case(draw, corpus: list[str]) -> bytes:
    text = draw(st.sampled_from(corpus))
    rows = [r.split("\t") for r in text.split("\n")]
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(rows) - 1))
        op = draw(st.sampled_from(["field", "field", "field", "delete-field", "add-field",
                                   "dup-row", "delete-row", "swap-rows"]))
        r = rows[i]
        if op == "field" and r:
            r[draw(st.integers(0, len(r) - 1))] = draw(st.one_of(
                st.sampled_from(WPL_TOKENS), st.integers(-10**12, 10**12).map(str),
                st.floats().map(repr)))
        elif op == "delete-field" and r:
            del r[draw(st.integers(0, len(r) - 1))]
        elif op == "add-field":
            r.insert(draw(st.integers(0, len(r))), draw(st.sampled_from(WPL_TOKENS)))
        elif op == "dup-row":
            rows.insert(i, list(r))
        elif op == "delete-row" and len(rows) > 1:
            del rows[i]
        elif op == "swap-rows":
            j = draw(st.integers(0, len(rows) - 1))
            rows[i], rows[j] = rows[j], rows[i]
    out = "\n".join("\t".join(r) for r in rows).encode("utf-8", "surrogatepass")
    if draw(st.integers(0, 9)) < 3:
        out = draw(byte_mutations(out))
    return out
