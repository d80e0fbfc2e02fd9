"""The fuzzing campaign: generated and mutated inputs fed to every way data gets into uavtp,
and the counts that prove none of them crashes it, hangs it or slips an invalid mission in.

Targets (hypothesis draws every case from the seed, so a run repeats exactly):

* ``scenario``: scenario TOMLs mutated from the shipped ones and from small worlds with every
  obstacle kind (values swapped for hostile ones, keys deleted or added, text bytes flipped,
  cut or inserted), read by :func:`planner.scenario.load_scenario`; the accepted ones then go
  through ``uavtp world`` and ``uavtp plan -a astar --json --plan`` in process.
* ``map``: scenarios whose Moving AI ``.map`` / ``.3dmap`` file is mutated (headers, rows,
  voxels, bytes).
* ``plan``: QGroundControl ``.plan`` files (the QGC test files and our own), mutated as JSON
  and as bytes, read by :func:`flight.plan_file.read_mission`.
* ``wpl``: ``QGC WPL 110`` files, mutated field by field and as bytes.
* ``mavlink``: byte streams sent over UDP to a running :class:`sim.endpoint.Endpoint`: random
  bytes, valid frames of any message with random fields, mission and command frames with
  hostile fields, truncated and bit-flipped frames, MAVLink 1 frames, and whole uploads of
  mutated missions. After each stream the endpoint must still answer a command.
* ``mavlink-signed``: the same streams, unsigned, to an endpoint that requires signing.

Each input ends as a *clean error* (a one-line :class:`planner.errors.UserError`, or for the
endpoint a datagram dropped and counted), *accepted*, a *crash* (any other exception, a
multi-line message, or a dead endpoint), a *hang* (over the time limit, or an endpoint that
stops answering) or an *invalid mission accepted* (an accepted input that breaks an invariant
checked here independently: a mission item MAVLink cannot carry, a latitude out of range, a
file that does not read back the same, a scenario whose start is not traversable, a planned
path with an illegal move, a stored mission the vehicle never received whole or that leaves
the world, the altitude band or d_min).

    python -m reliability.fuzz [--seed N] [--cases N] [--targets a,b] [--json FILE] [--save DIR]

``--cases`` is the total over the targets (default 10 500); ``--save DIR`` writes the inputs
that crashed, hung or were accepted invalid there.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import io
import json
import math
import signal
import socket
import sys
import tempfile
import threading
import time
import traceback
import warnings
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import seed as hypothesis_seed
from hypothesis import strategies as st

from flight import mission as fm
from flight.mission_protocol import item_from_msg, item_msg, mav
from planner.errors import UserError
from planner.files import write_json

ROOT = Path(__file__).resolve().parents[1]
LOAD_LIMIT_S = 10.0  # one input through a loader (and the commands after it): more is a hang
ANSWER_LIMIT_S = 3.0  # the endpoint must answer a command this soon after a stream
SPEEDUP = 20.0  # the endpoint's simulated seconds per second while it flies
PIPELINE_NODES = 40_000  # accepted scenarios up to this size are also planned
# the share of the cases each target gets
SHARES = {"scenario": 0.27, "map": 0.08, "plan": 0.22, "wpl": 0.18, "mavlink": 0.17,
          "mavlink-signed": 0.08}
OUTCOMES = ("clean", "accepted", "crash", "hang", "invalid")
KEY = bytes(range(1, 33))  # the signing key of the mavlink-signed target

INT32 = 2**31
F32_MAX = 3.4028234663852886e38


# =============================================================================================
# Tallies
# =============================================================================================
@dataclass
class Tally:
    """Outcome counts of one target, the worst time, and the first examples of failures."""

    name: str
    counts: Counter = field(default_factory=Counter)
    max_s: float = 0.0
    examples: list[dict] = field(default_factory=list)
    notes: Counter = field(default_factory=Counter)  # extra counts (frames sent, refused, ...)

    def add(self, outcome: str, detail: str = "", data: bytes | None = None,
            seconds: float = 0.0) -> None:
        self.counts[outcome] += 1
        self.max_s = max(self.max_s, seconds)
        if outcome in ("crash", "hang", "invalid") and len(self.examples) < 20:
            self.examples.append({"outcome": outcome, "detail": detail[:2000],
                                  "data": data})

    @property
    def tried(self) -> int:
        return sum(self.counts[o] for o in OUTCOMES)

    @property
    def failures(self) -> int:
        return sum(self.counts[o] for o in ("crash", "hang", "invalid"))

    def to_json(self) -> dict:
        return {"inputs": self.tried, **{o: self.counts[o] for o in OUTCOMES},
                "max_s": round(self.max_s, 3), "notes": dict(self.notes),
                "examples": [{k: v for k, v in e.items() if k != "data"}
                             for e in self.examples]}


class Hang(BaseException):
    """Raised by the alarm when one input runs over its limit (not an Exception, so no
    ``except Exception`` in the code under test swallows it)."""


@contextlib.contextmanager
def time_limit(seconds: float):
    """Raise :class:`Hang` in this (main) thread after ``seconds``."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def alarm(signum, frame):
        raise Hang(f"over {seconds:g} s")

    old = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def _where(e: BaseException) -> str:
    tb = traceback.extract_tb(e.__traceback__)
    last = tb[-1] if tb else None
    at = f" at {Path(last.filename).name}:{last.lineno}" if last else ""
    return f"{type(e).__name__}: {e}{at}"


def judge(fn, tally: Tally, data: bytes, limit: float = LOAD_LIMIT_S) -> None:
    """Run ``fn()`` (returns a list of invariant violations) and file its outcome."""
    t0 = time.perf_counter()
    try:
        with time_limit(limit), warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            violations = fn()
        if caught:  # noise on the user's terminal, not a failure: counted
            tally.notes["inputs with warnings"] += 1
            tally.notes[f"warning: {str(caught[0].message)[:60]}"] += 1
    except Hang as e:
        tally.add("hang", str(e), data, time.perf_counter() - t0)
        return
    except UserError as e:
        text = str(e)
        s = time.perf_counter() - t0
        if not text.strip() or "\n" in text:
            tally.add("crash", f"not a one-line message: {text!r}", data, s)
        else:
            tally.add("clean", "", data, s)
        return
    except Exception as e:  # noqa: BLE001 (what the campaign is looking for)
        tally.add("crash", _where(e), data, time.perf_counter() - t0)
        return
    s = time.perf_counter() - t0
    if s > limit:  # ran over without the alarm (not the main thread)
        tally.add("hang", f"took {s:.1f} s", data, s)
    elif violations:
        tally.add("invalid", "; ".join(violations), data, s)
    else:
        tally.add("accepted", "", data, s)


def run_cases(strategy, n: int, seed: int, body) -> None:
    """Draw ``n`` cases of ``strategy`` (seeded) and call ``body(case)`` on each; ``body``
    never raises (outcomes are tallied)."""
    if n <= 0:
        return

    @hypothesis_seed(seed)
    @settings(max_examples=n, database=None, deadline=None, phases=[Phase.generate],
              suppress_health_check=list(HealthCheck), print_blob=False)
    @given(strategy)
    def drive(case):
        body(case)

    drive()


# =============================================================================================
# Hostile values and mutations
# =============================================================================================
NASTY_INTS = [0, 1, -1, 2, 3, 5, 7, 10, 30, 31, 100, 255, 256, 65535, 65536, INT32 - 1, INT32,
              -INT32 - 1, 2**63 - 1, -2**63, 10**9, 10**20, 20_000_001]
NASTY_FLOATS = [0.0, -0.0, 0.5, 1.0, -1.0, 2.0, 5.0, 10.0, 20.0, 120.0, 1e-9, 1e9, 1e38,
                3.5e38, 1e300, -1e300, 5e-324, math.nan, math.inf, -math.inf, 90.0, -90.0,
                90.0000001, 180.0, -180.0, 180.5, 47.397742, 8.545594]
NASTY_STRINGS = ["", "x", "box", "hill", "sphere", "cylinder", "polygon", "multirotor",
                 "fixed-wing", "aco-apf", "astar", "dijkstra", "SimpleItem", "ComplexItem",
                 "Plan", "../../../../tmp/uavtp-fuzz-escape", "/etc/passwd", "\u00e9\u4e2d",
                 "a" * 300, "nan", "1", "maze_30.map", "v.3dmap", "missing.map", "\x00\x01",
                 "QGC WPL 110"]

scalars = st.one_of(
    st.sampled_from(NASTY_INTS), st.integers(-1000, 1000), st.sampled_from(NASTY_FLOATS),
    st.floats(allow_nan=True, allow_infinity=True), st.sampled_from(NASTY_STRINGS),
    st.text(max_size=12), st.booleans())


def values(null: bool):
    base = st.one_of(scalars, st.none()) if null else scalars
    return st.one_of(base, st.lists(base, max_size=6),
                     st.lists(st.lists(base, max_size=4), max_size=4),
                     st.dictionaries(st.text(max_size=8), base, max_size=3))


def _slots(doc: Any) -> list[tuple[Any, Any]]:
    """Every (container, key) of a JSON/TOML tree, depth first."""
    out = []
    stack = [doc]
    while stack:
        c = stack.pop()
        keys = list(c) if isinstance(c, dict) else range(len(c))
        for k in keys:
            out.append((c, k))
            if isinstance(c[k], dict | list):
                stack.append(c[k])
    return out


def _containers(doc: Any) -> list[Any]:
    return [doc] + [c[k] for c, k in _slots(doc) if isinstance(c[k], dict | list)]


def _near(v: Any, draw) -> Any:
    """A value close to a number (boundaries are where validation goes wrong)."""
    if isinstance(v, bool) or not isinstance(v, int | float):
        return v
    op = draw(st.sampled_from(["+1", "-1", "neg", "x1e6", "eps", "zero", "half"]))
    if op == "+1":
        return v + 1
    if op == "-1":
        return v - 1
    if op == "neg":
        return -v
    if op == "x1e6":
        return v * 10**6
    if op == "zero":
        return 0 if isinstance(v, int) else 0.0
    if op == "half":
        return v / 2
    return float(v) * (1 + 1e-9) + 1e-9


@st.composite
def mutated_tree(draw, corpus: list[Any], null: bool):
    """A copy of one corpus document with 1-4 structural mutations."""
    doc = copy.deepcopy(draw(st.sampled_from(corpus)))
    for _ in range(draw(st.integers(1, 4))):
        slots = _slots(doc)
        op = draw(st.sampled_from(["replace", "near", "near", "delete", "insert", "dup",
                                   "swap"]))
        if op == "insert" or not slots:
            c = draw(st.sampled_from(_containers(doc)))
            v = draw(values(null))
            if isinstance(c, dict):
                known = [k for _, k in slots if isinstance(k, str)]
                key = draw(st.one_of(st.sampled_from(known or ["x"]), st.text(max_size=8)))
                c[key] = v
            else:
                c.insert(draw(st.integers(0, len(c))), v)
            continue
        c, k = draw(st.sampled_from(slots))
        if op == "replace":
            c[k] = draw(values(null))
        elif op == "near":
            c[k] = _near(c[k], draw)
        elif op == "delete":
            del c[k]
        elif op == "dup" and isinstance(c, list):
            c.insert(k, copy.deepcopy(c[k]))
        elif op == "swap":
            c2, k2 = draw(st.sampled_from(slots))
            if c2 is not c or k2 != k:
                try:
                    c[k], c2[k2] = copy.deepcopy(c2[k2]), copy.deepcopy(c[k])
                except (IndexError, KeyError):
                    pass  # one slot was inside the other
    return doc


@st.composite
def byte_mutations(draw, data: bytes) -> bytes:
    """0-3 byte-level mutations: flip, delete a run, insert bytes, duplicate a run, cut."""
    b = bytearray(data)
    for _ in range(draw(st.integers(0, 3))):
        op = draw(st.sampled_from(["flip", "delete", "insert", "dup", "cut"]))
        n = len(b)
        i = draw(st.integers(0, max(0, n - 1)))
        if op == "flip" and n:
            b[i] ^= 1 << draw(st.integers(0, 7))
        elif op == "delete" and n:
            del b[i:i + draw(st.integers(1, 16))]
        elif op == "insert":
            b[i:i] = draw(st.one_of(st.binary(min_size=1, max_size=16),
                                    st.sampled_from([b"\n", b"\"", b"[", b"]", b"=", b"{",
                                                     b"\xff", b"\x00", b"#", b"\t"])))
        elif op == "dup" and n:
            b[i:i] = b[i:i + draw(st.integers(1, 64))]
        elif op == "cut":
            del b[i:]
    return bytes(b)


def maybe_bytes(text_strategy, p_bytes: int = 3):
    """The serialised document, byte-mutated in ``p_bytes`` cases of 10."""
    @st.composite
    def s(draw):
        data = draw(text_strategy)
        if draw(st.integers(0, 9)) < p_bytes:
            data = draw(byte_mutations(data))
        return data
    return s()


# -- TOML out (tomllib only reads) ------------------------------------------------------------
def _toml_key(k: str) -> str:
    if k and all(ch.isascii() and (ch.isalnum() or ch in "-_") for ch in k):
        return k
    return json.dumps(k)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        r = repr(v)
        return r if any(c in r for c in ".en") else r + ".0"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v if x is not None) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_toml_key(str(k))} = {_toml_value(x)}" for k, x in v.items()
                               if x is not None) + "}"
    return json.dumps(str(v))


def to_toml(doc: dict) -> bytes:
    """A TOML document: top-level values, then ``[tables]``, then ``[[arrays of tables]]``."""
    head, tables, arrays = [], [], []
    for k, v in doc.items():
        key = _toml_key(str(k))
        if isinstance(v, dict):
            tables.append(f"[{key}]\n" + "".join(f"{_toml_key(str(a))} = {_toml_value(b)}\n"
                                                 for a, b in v.items() if b is not None))
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            for t in v:
                arrays.append(f"[[{key}]]\n" + "".join(
                    f"{_toml_key(str(a))} = {_toml_value(b)}\n" for a, b in t.items()
                    if b is not None))
        elif v is not None:
            head.append(f"{key} = {_toml_value(v)}\n")
    return ("".join(head) + "\n".join(tables + arrays)).encode("utf-8", "surrogatepass")


# =============================================================================================
# Scenario TOMLs and map files
# =============================================================================================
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
    import tomllib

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


def scenario_violations(scn) -> list[str]:
    """What an accepted scenario must satisfy, checked without the loader's code."""
    from planner.lattice import Lattice
    from planner.scenario import MAX_NODES

    w, m, out = scn.world, scn.mission, []
    if w.occupied.size > MAX_NODES:
        out.append(f"{w.occupied.size} nodes accepted (limit {MAX_NODES})")
    if not (math.isfinite(w.resolution) and w.resolution > 0):
        out.append(f"resolution {w.resolution}")
    o = w.origin
    if not (-90 <= o.lat <= 90 and -180 <= o.lon <= 180 and math.isfinite(o.alt)):
        out.append(f"origin {o}")
    nums = (m.h_min, m.h_max, m.v_max, m.d_min, m.cruise_speed)
    if not all(math.isfinite(v) for v in nums):
        out.append(f"non-finite mission numbers {nums}")
    if not (m.h_min < m.h_max and 0 < m.cruise_speed <= m.v_max and m.d_min >= 0):
        out.append(f"inconsistent mission numbers {nums}")
    lat = Lattice(w, scn.constraints)
    for name in ("start", "goal"):
        node = getattr(scn, f"{name}_node")
        if not lat.is_traversable(node):
            out.append(f"{name} node {node} is not traversable")
    return out


class ScenarioRunner:
    """Writes each case to a scratch folder and loads, checks and plans it."""

    def __init__(self, tally: Tally, folder: Path) -> None:
        self.tally, self.folder = tally, folder

    def __call__(self, case: tuple[bytes, str, bytes]) -> None:
        text, map_name, map_bytes = case
        path = self.folder / "s.toml"
        path.write_bytes(text)
        for old in self.folder.glob("*map"):
            old.unlink()
        if map_name:
            (self.folder / map_name).write_bytes(map_bytes)
        data = text + b"\n#--- map " + map_name.encode() + b"\n" + map_bytes
        judge(lambda: self._check(path), self.tally, data)

    def _check(self, path: Path) -> list[str]:
        from planner.scenario import load_scenario

        scn = load_scenario(path)
        out = scenario_violations(scn)
        if not out and scn.world.occupied.size <= PIPELINE_NODES:
            out += self._commands(path, scn)
        return out

    @staticmethod
    def _own_algorithm(path: Path, scn, main) -> int:
        """``uavtp plan`` with the file's algorithm and options, on a small budget."""
        from planner.api import ALGORITHM_MODULES, option_names

        name = scn.planner.algorithm
        small = []
        if name in ALGORITHM_MODULES:
            names = option_names(name)
            small = [f"{k}={v}" for k, v in (("ants", 4), ("iterations", 3),
                                              ("samples", 300))
                     if k in names]
        return main(["plan", str(path), "-q", *[a for o in small for a in ("-o", o)]])

    def _commands(self, path: Path, scn) -> list[str]:
        """``uavtp world`` and ``uavtp plan -a astar`` on an accepted scenario; the JSON and
        the .plan they write must describe a legal path and a readable mission."""
        from flight.plan_file import read_plan
        from planner.lattice import Lattice
        from uavtp.cli import main

        js, plan = self.folder / "out.json", self.folder / "out.plan"
        for f in (js, plan):
            f.unlink(missing_ok=True)
        out = []
        sink = io.StringIO()
        with contextlib.redirect_stdout(sink), contextlib.redirect_stderr(sink):
            rc_world = main(["world", str(path), "--json", str(js)])
            rc_own = self._own_algorithm(path, scn, main)
            rc = main(["plan", str(path), "-a", "astar", "-q", "--json", str(js), "--plan",
                       str(plan)])
        self.tally.notes[f"plan exit {rc}"] += 1
        self.tally.notes[f"own algorithm exit {rc_own}"] += 1
        if rc_world != 0:
            out.append(f"uavtp world exit {rc_world} on an accepted scenario: {sink.getvalue()}")
        if rc != 0:
            return out
        res = json.loads(js.read_text())
        lat = Lattice(scn.world, scn.constraints)
        why = lat.check_path(res["grid_path"])
        if why:
            out.append(f"planned path: {why}")
        m = read_plan(plan)
        out += mission_violations(m)
        return out


# =============================================================================================
# Mission files
# =============================================================================================
def mission_violations(m: fm.Mission) -> list[str]:
    """What an accepted mission must satisfy: every item fits MISSION_ITEM_INT, latitudes and
    longitudes are in range, lists are numbered, flags are 0 or 1, nothing is infinite."""
    out = []
    lat, lon, alt = m.home
    if not (-90 <= lat <= 90 and -180 <= lon <= 180 and math.isfinite(alt)):
        out.append(f"home {m.home}")
    packer = mav.MAVLink(None, 255, 190)
    for mt in (fm.MISSION, fm.FENCE, fm.RALLY):
        for n, it in enumerate(m.of_type(mt)):
            where = f"{fm.MISSION_TYPE_NAMES[mt]} item {n}"
            if it.seq != n or it.mission_type != mt:
                out.append(f"{where}: seq {it.seq}, mission_type {it.mission_type}")
            if it.current not in (0, 1) or it.autocontinue not in (0, 1):
                out.append(f"{where}: current {it.current}, autocontinue {it.autocontinue}")
            if it.frame in fm.GLOBAL_FRAMES and not (abs(it.x) <= 900_000_000 and
                                                     abs(it.y) <= 1_800_000_000):
                out.append(f"{where}: latitude/longitude {it.x}, {it.y} out of range")
            for name in ("param1", "param2", "param3", "param4", "z"):
                v = float(getattr(it, name))
                if math.isinf(v) or (math.isfinite(v) and abs(v) > F32_MAX):
                    out.append(f"{where}: {name} {v:g} has no float32")
            try:
                item_msg(it, (1, 1)).pack(packer)
            except Exception as e:  # noqa: BLE001 (struct.error, OverflowError, TypeError)
                out.append(f"{where}: cannot be sent as MISSION_ITEM_INT: {e}")
    return out


def _plan_corpus() -> list[Any]:
    docs = [json.loads(p.read_text()) for p in sorted((ROOT / "tests/data/qgc").glob("*.plan"))]
    docs.append(json.loads(_own_plan_text()))
    return docs


def _own_mission() -> fm.Mission:
    """paper_3d planned by A*, with its fence and two rally points: our own output."""
    import planner
    from planner.scenario import load_scenario
    from sim.vehicle import GeoFrame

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
    from flight.plan_file import plan_dict

    return json.dumps(plan_dict(_own_mission()))


def plan_cases():
    corpus = _plan_corpus()

    def dump(doc):
        return json.dumps(doc, allow_nan=True).encode("utf-8", "surrogatepass")
    return maybe_bytes(st.builds(dump, mutated_tree(corpus, null=True)))


def _round_trip_plan(m: fm.Mission) -> list[str]:
    from flight.plan_file import parse_plan, plan_dict

    try:
        again = parse_plan(json.dumps(plan_dict(m), allow_nan=False))
    except (UserError, ValueError) as e:
        return [f"accepted .plan does not write back: {e}"]
    diffs = fm.mission_differences(m, again)  # (a missing speed hint is written as QGC's)
    if again.vehicle != m.vehicle:
        diffs.append(f"vehicle {m.vehicle} -> {again.vehicle}")
    return [f"accepted .plan reads back different: {diffs[0]}"] if diffs else []


def _round_trip_wpl(m: fm.Mission) -> list[str]:
    from flight.wpl import parse_wpl, wpl_text

    try:
        again = parse_wpl(wpl_text(m))
    except UserError as e:
        return [f"accepted WPL does not write back: {e}"]
    diffs = fm.mission_differences(m, again)
    return [f"accepted WPL reads back different: {diffs[0]}"] if diffs else []


class MissionFileRunner:
    """Reads each case as a mission file, checks it, writes it back, and runs the
    pre-upload feasibility check on it."""

    def __init__(self, tally: Tally, folder: Path, suffix: str) -> None:
        from planner.scenario import load_scenario

        self.tally, self.path = tally, folder / f"m{suffix}"
        self.wpl = suffix != ".plan"
        self.scenario = load_scenario(ROOT / "missions" / "paper_3d.toml")

    def __call__(self, data: bytes) -> None:
        self.path.write_bytes(data)
        judge(self._check, self.tally, data)

    def _check(self) -> list[str]:
        from flight.feasibility import check
        from flight.plan_file import read_mission

        m = read_mission(self.path)
        out = mission_violations(m)
        if out:
            return out
        out += _round_trip_wpl(m) if self.wpl else _round_trip_plan(m)
        check(m)
        check(m, self.scenario)  # ``uavtp check --scenario``: every leg against the world
        return out


def _wpl_corpus() -> list[str]:
    from flight.wpl import wpl_text

    return [(ROOT / "tests/data/qgc/MissionPlanner.waypoints").read_text(),
            wpl_text(_own_mission())]


WPL_TOKENS = ["0", "1", "2", "3", "-1", "255", "256", "65535", "65536", "4294967296", "nan",
              "inf", "-inf", "1e400", "1e39", "1e300", "-0", "0x10", "", "abc", "90.0000001",
              "180.5", "47.5", "8.5", "16", "22", "21", "5001", "1.5", "1_0", "٣"]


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


# =============================================================================================
# MAVLink streams to a running endpoint
# =============================================================================================
def endpoint_scenario():
    """A 300 m x 300 m x 70 m world at 10 m with one building (the endpoint's)."""
    from planner.scenario import parse_scenario

    return parse_scenario({
        "world": {"size": [31, 31, 8], "resolution": 10.0},
        "obstacle": [{"kind": "box", "min": [100, 60, 0], "max": [140, 90, 30]}],
        "mission": {"start": [20, 20, 20], "goal": [200, 200, 20], "h_min": 5.0,
                    "h_max": 60.0, "v_max": 12.0, "d_min": 5.0, "cruise_speed": 8.0}},
        "<fuzz endpoint>")


def base_mission(scn) -> fm.Mission:
    """A feasible mission in :func:`endpoint_scenario`: takeoff, speed, 3 waypoints, land."""
    from sim.vehicle import GeoFrame

    geo = GeoFrame(scn.world.origin)

    def at(seq, cmd, x, y, z, **kw):
        la, lo, _ = geo.geodetic(x, y, 0.0)
        return fm.MissionItem(seq, fm.FRAME_GLOBAL_RELATIVE_ALT_INT, cmd, x=round(la * 1e7),
                              y=round(lo * 1e7), z=z, **kw)

    items = [at(0, fm.NAV_TAKEOFF, 20, 20, 20, current=1),
             fm.MissionItem(1, fm.FRAME_MISSION, fm.DO_CHANGE_SPEED, param1=1.0, param2=8.0,
                            param3=-1.0),
             at(2, fm.NAV_WAYPOINT, 200, 20, 20, param2=2.0),
             at(3, fm.NAV_WAYPOINT, 200, 200, 25, param2=2.0),
             at(4, fm.NAV_LAND, 200, 200, 0.0)]
    o = scn.world.origin
    return fm.Mission((o.lat, o.lon, o.alt), tuple(items))


_INT_RANGES = {"uint8_t": (0, 255), "int8_t": (-128, 127), "uint16_t": (0, 65535),
               "int16_t": (-32768, 32767), "uint32_t": (0, 2**32 - 1),
               "int32_t": (-INT32, INT32 - 1), "uint64_t": (0, 2**64 - 1),
               "int64_t": (-2**63, 2**63 - 1)}
HANDLED = ["MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_REQUEST_INT",
           "MISSION_REQUEST", "MISSION_REQUEST_LIST", "MISSION_CLEAR_ALL", "MISSION_ACK",
           "MISSION_SET_CURRENT", "COMMAND_LONG", "COMMAND_INT", "SET_MODE", "HEARTBEAT",
           "PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET"]
COMMANDS = [400, 176, 22, 21, 20, 178, 192, 512, 511, 300, 224, 17, 16, 246, 520, 0, 65535]
FIELD_FLOATS = st.one_of(st.sampled_from([0.0, 1.0, -1.0, 4.0, 21196.0, math.nan, math.inf,
                                          -math.inf, 3.4e38, 1e-45, 47.397742, 8.545594]),
                         st.floats(width=32))


def _class(name: str):
    return getattr(mav, f"MAVLink_{name.lower()}_message")


def _field(draw, ftype: str, length: int, name: str):
    def one():
        if ftype == "char":
            return draw(st.binary(max_size=max(1, length)))
        if ftype in ("float", "double"):
            return draw(FIELD_FLOATS)
        lo, hi = _INT_RANGES[ftype]
        if name in ("target_system", "target_component"):
            return draw(st.sampled_from([1, 1, 1, 0, 2, 255]))
        if name == "command":
            return draw(st.one_of(st.sampled_from(COMMANDS), st.integers(lo, hi)))
        if name == "mission_type":
            return draw(st.sampled_from([0, 0, 1, 2, 3, 255]))
        if name in ("seq", "count"):
            return draw(st.one_of(st.integers(0, 12), st.integers(lo, hi)))
        return draw(st.one_of(st.integers(lo, hi), st.sampled_from([lo, hi, 0, 1])))
    if ftype == "char":
        return one()
    return [one() for _ in range(length)] if length else one()


@st.composite
def random_message(draw, names: list[str] | None = None):
    """A message of any type (or of ``names``) with random field values."""
    if names:
        cls = _class(draw(st.sampled_from(names)))
    else:
        cls = draw(st.sampled_from(sorted(mav.mavlink_map.values(), key=lambda c: c.id)))
    args = [_field(draw, t, n, f) for f, t, n in zip(cls.fieldnames, cls.fieldtypes,
                                                      cls.array_lengths, strict=True)]
    return cls(*args)


def _item_field(draw, it: fm.MissionItem) -> fm.MissionItem:
    from dataclasses import replace

    name = draw(st.sampled_from(["frame", "command", "x", "y", "z", "param1", "param2",
                                 "param3", "param4", "current", "autocontinue", "seq"]))
    if name in ("x", "y"):
        v = draw(st.one_of(st.integers(-INT32, INT32 - 1), st.sampled_from(
            [0, 900_000_001, -900_000_001, getattr(it, name) + 1000, getattr(it, name) - 1])))
    elif name in ("z", "param1", "param2", "param3", "param4"):
        v = draw(FIELD_FLOATS)
    elif name == "frame":
        v = draw(st.sampled_from([0, 1, 2, 3, 4, 5, 6, 10, 11, 255]))
    elif name == "command":
        v = draw(st.sampled_from([16, 17, 20, 21, 22, 31, 178, 5001, 5003, 5100, 0, 65535]))
    elif name == "seq":
        v = draw(st.integers(0, 65535))
    else:
        v = draw(st.integers(0, 255))
    return replace(it, **{name: v})


@st.composite
def upload_session(draw, base: tuple[fm.MissionItem, ...]):
    """MISSION_COUNT then the items of a mutated copy of ``base``: what a ground station
    uploading a wrong mission sends (sometimes with the count or the order wrong too)."""
    items = list(base)
    for _ in range(draw(st.integers(0, 3))):
        k = draw(st.integers(0, len(items) - 1))
        items[k] = _item_field(draw, items[k])
    mt = draw(st.sampled_from([0, 0, 0, 1, 2]))
    from dataclasses import replace

    items = [replace(it, mission_type=mt) for it in items]
    count = len(items)
    if draw(st.integers(0, 9)) == 0:
        count = draw(st.integers(0, 12))
    msgs = [mav.MAVLink_mission_count_message(1, 1, count, mt)]
    msgs += [item_msg(it, (1, 1)) for it in items]
    if draw(st.integers(0, 9)) == 0 and len(msgs) > 2:
        i, j = draw(st.integers(1, len(msgs) - 1)), draw(st.integers(1, len(msgs) - 1))
        msgs[i], msgs[j] = msgs[j], msgs[i]
    return msgs


# what a ground station sends to fly: (command, params) with the usual values
FLYING = [(400, (1.0,)), (400, (0.0,)), (400, (0.0, 21196.0)), (176, (1.0, 4.0, 4.0)),
          (176, (1.0, 4.0, 3.0)), (176, (1.0, 4.0, 5.0)), (176, (1.0, 4.0, 6.0)),
          (176, (1.0, 4.0, 2.0)), (22, (0.0, 0.0, 0.0, math.nan, math.nan, math.nan, 520.0)),
          (21, ()), (20, ()), (300, (0.0, 0.0)), (300, (3.0, 0.0)), (178, (1.0, 6.0, -1.0)),
          (224, (2.0,)), (192, (-1.0, 1.0, 0.0, math.nan, 47.3986, 8.5470, 510.0)),
          (192, (-1.0, 1.0, 0.0, math.nan, 47.5, 9.0, 510.0))]


@st.composite
def flying(draw):
    """A COMMAND_LONG that flies the vehicle (arm, modes, takeoff, land, RTL, reposition,
    speed, start, jump), with up to two parameters made hostile."""
    command, params = draw(st.sampled_from(FLYING))
    p = list(params) + [0.0] * (7 - len(params))
    for _ in range(draw(st.integers(0, 2))):
        p[draw(st.integers(0, 6))] = draw(FIELD_FLOATS)
    return mav.MAVLink_command_long_message(1, 1, command, 0, *p)


@st.composite
def stream(draw, base: tuple[fm.MissionItem, ...]):
    """A list of datagrams."""
    packers = [mav.MAVLink(None, s, c) for s, c in ((255, 190), (254, 190), (1, 1))]
    out: list[bytes] = []
    for _ in range(draw(st.integers(1, 8))):
        kind = draw(st.sampled_from(["garbage", "any", "handled", "handled", "handled",
                                     "upload", "upload", "fly", "fly", "truncated",
                                     "flipped", "v1"]))
        p = packers[draw(st.sampled_from([0, 0, 0, 1, 2]))]
        if kind == "garbage":
            junk = draw(st.binary(max_size=300))
            out.append(draw(st.sampled_from([b"", b"\xfd", b"\xfe"])) + junk)
            continue
        if kind == "upload":
            out += [m.pack(packers[0]) for m in draw(upload_session(base))]
            continue
        if kind == "fly":
            out.append(draw(flying()).pack(p))
            continue
        msg = draw(random_message(None if kind == "any" else HANDLED))
        try:
            frame = msg.pack(p, force_mavlink1=kind == "v1")
        except Exception:  # noqa: BLE001 (a value pymavlink cannot pack: the generator's fault)
            continue
        if kind == "truncated":
            frame = frame[:draw(st.integers(0, max(0, len(frame) - 1)))]
        elif kind == "flipped" and frame:
            b = bytearray(frame)
            i = draw(st.integers(0, len(b) - 1))
            b[i] ^= 1 << draw(st.integers(0, 7))
            frame = bytes(b)
        out.append(frame)
    return out


class EndpointRunner:
    """Sends each stream to a running endpoint, then checks that it lives, answers, and
    stores only missions it received whole that keep the scenario's rules."""

    def __init__(self, tally: Tally, signed: bool) -> None:
        from sim.endpoint import Endpoint

        self.tally, self.signed = tally, signed
        self.scn = endpoint_scenario()
        self.base = base_mission(self.scn)
        self.ep = Endpoint(self.scn, speedup=SPEEDUP, signing_key=KEY if signed else None)
        self.ep.start()
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.addr = ("127.0.0.1", self.ep.port)
        self.sent = 0
        self.prober = mav.MAVLink(None, 255, 191)
        if signed:
            self.prober.signing.secret_key = KEY
            self.prober.signing.sign_outgoing = True
            self.prober.signing.timestamp = _signing_now()
        self.parser = mav.MAVLink(None, 255, 191)
        self.parser.robust_parsing = True
        self.received: dict[int, set[tuple]] = {fm.MISSION: set(), fm.FENCE: set(),
                                                fm.RALLY: set()}
        self.seen = {mt: () for mt in self.received}
        self.uploads: dict[tuple[int, int], tuple[int, int, list]] = {}
        self.dead = False
        # the previous mission: the base one, uploaded whole (signed as the prober)
        self._send_all([m.pack(self.prober) for m in
                        [mav.MAVLink_mission_count_message(1, 1, len(self.base.items), 0)]
                        + [item_msg(it, (1, 1)) for it in self.base.items]])
        if not (self._settle() and self._answers()):  # answered: everything before is read
            raise RuntimeError("the endpoint does not answer")
        st_ = self.ep.autopilot.server.items(fm.MISSION)
        if len(st_) != len(self.base.items):
            raise RuntimeError("the endpoint refused the campaign's base mission")
        self.seen[fm.MISSION] = st_
        self.received[fm.MISSION].add(_key(st_))

    def close(self) -> None:
        self.sock.close()
        try:
            self.ep.close()
        except Exception as e:  # noqa: BLE001 (the endpoint thread died: a crash)
            self.tally.add("crash", f"endpoint thread: {_where(e)}")

    def _send_all(self, frames: list[bytes]) -> None:
        for n, f in enumerate(frames):
            self.sock.sendto(f, self.addr)
            self.sent += 1
            if n % 32 == 31:
                time.sleep(0.001)

    def _settle(self, timeout: float = ANSWER_LIMIT_S) -> bool:
        """Wait until the endpoint has read every datagram sent."""
        deadline = time.monotonic() + timeout
        while self.ep.stats["datagrams"] < self.sent:
            if time.monotonic() > deadline or not self.ep.alive:
                return False
            time.sleep(0.0005)
        return True

    def _drain(self) -> None:
        while True:
            try:
                self.sock.recv(65535)
            except (BlockingIOError, InterruptedError):
                return

    def _answers(self) -> bool:
        """A REQUEST_MESSAGE(AUTOPILOT_VERSION) gets its COMMAND_ACK in time."""
        self._drain()
        probe = mav.MAVLink_command_long_message(1, 1, mav.MAV_CMD_REQUEST_MESSAGE, 0, 148.0,
                                                 0, 0, 0, 0, 0, 0)
        self._send_all([probe.pack(self.prober)])
        deadline = time.monotonic() + ANSWER_LIMIT_S
        while time.monotonic() < deadline:
            try:
                data = self.sock.recv(65535)
            except (BlockingIOError, InterruptedError):
                time.sleep(0.0005)
                continue
            for m in self.parser.parse_buffer(data) or []:
                if m.get_type() == "COMMAND_ACK" and m.command == mav.MAV_CMD_REQUEST_MESSAGE:
                    return True
        return False

    def __call__(self, frames: list[bytes]) -> None:
        if self.dead:
            return
        ep = self.ep
        before = (ep.stats["datagrams"], ep.stats["received"], sum(ep.refused.values()))
        self._remember(frames)
        t0 = time.perf_counter()
        self._send_all(frames)
        settled = self._settle()
        answers = settled and self._answers()
        s = time.perf_counter() - t0
        data = b"".join(len(f).to_bytes(2, "big") + f for f in frames)
        if not ep.alive or ep.error is not None:
            self.dead = True
            self.tally.add("crash", f"endpoint died: {ep.error!r}", data, s)
            return
        if not answers:
            self.tally.add("hang", "no COMMAND_ACK within "
                           f"{ANSWER_LIMIT_S:g} s after the stream", data, s)
            return
        got = ep.stats["datagrams"] - before[0] - 1  # the probe
        handled = ep.stats["received"] - before[1] - 1
        self.tally.notes["datagrams"] += got
        self.tally.notes["frames handled"] += max(0, handled)
        self.tally.notes["refused unsigned"] += sum(ep.refused.values()) - before[2]
        bad = self._violations()
        if bad:
            self.tally.add("invalid", "; ".join(bad), data, s)
        elif handled > 0:
            self.tally.add("accepted", "", data, s)
        else:
            self.tally.add("clean", "", data, s)

    def _remember(self, frames: list[bytes]) -> None:
        """Every list the endpoint may have received whole: uploads followed as the endpoint
        decodes them (a fresh parser per datagram, one upload per partner, across streams).
        A superset is fine: the check is that nothing else gets stored."""
        for f in frames:
            p = mav.MAVLink(None, 1, 1)
            p.robust_parsing = True
            try:
                msgs = p.parse_buffer(f) or []
            except Exception:  # noqa: BLE001 (the endpoint drops these too)
                continue
            for m in msgs:
                name = m.get_type()
                partner = (m.get_srcSystem(), m.get_srcComponent())
                if name == "MISSION_COUNT":
                    self.uploads[partner] = (int(m.mission_type), int(m.count), [])
                elif name in ("MISSION_ITEM_INT", "MISSION_ITEM") and partner in self.uploads:
                    mt, count, items = self.uploads[partner]
                    if int(m.mission_type) == mt and int(m.seq) == len(items):
                        items.append(item_from_msg(m))
                        if len(items) == count and mt in self.received:
                            self.received[mt].add(_key(tuple(items)))

    def _violations(self) -> list[str]:
        ap, out = self.ep.autopilot, []
        for mt in self.received:
            cur = ap.server.items(mt)
            if cur == self.seen[mt]:
                continue
            self.seen[mt] = cur
            if self.signed:
                out.append(f"{fm.MISSION_TYPE_NAMES[mt]} list changed by unsigned traffic")
            elif cur and _key(cur) not in self.received[mt]:
                out.append(f"stored {fm.MISSION_TYPE_NAMES[mt]} list was never uploaded whole")
            elif cur:
                self.tally.notes[f"{fm.MISSION_TYPE_NAMES[mt]} uploads stored"] += 1
                out += stored_violations(self.scn, self.base.home, mt, cur)
        if ap.armed and self.signed:
            out.append("armed by unsigned traffic")
        return out


def _key(items: tuple[fm.MissionItem, ...]) -> tuple:
    return tuple((it.seq, it.frame, it.command, it.autocontinue, it.x, it.y, it.mission_type,
                  *(round(fm.f32(v), 3) if math.isfinite(v) else str(v) for v in
                    (it.param1, it.param2, it.param3, it.param4, it.z))) for it in items)


def _signing_now() -> int:
    from sim.endpoint import signing_timestamp

    return signing_timestamp()


def stored_violations(scn, home, mt: int, items: tuple[fm.MissionItem, ...]) -> list[str]:
    """A list the vehicle stored: numbered, sendable, and (mission items) every waypoint and
    takeoff inside the world, inside [h_min, h_max] and at least d_min from obstacles,
    measured here from the world itself; the feasibility check must agree."""
    import numpy as np

    from flight.feasibility import check

    w, m = scn.world, scn.mission
    out = mission_violations(fm.Mission(home, **{
        {fm.MISSION: "items", fm.FENCE: "fence", fm.RALLY: "rally"}[mt]: items}))
    if out or mt != fm.MISSION:
        return out
    for it in items:
        if it.command not in (fm.NAV_WAYPOINT, fm.NAV_TAKEOFF):
            continue
        if it.frame not in fm.RELATIVE_FRAMES:
            out.append(f"item {it.seq}: position in frame {it.frame}")
            continue
        p = w.from_geodetic(np.array([[it.lat, it.lon, w.origin.alt]]))[0]
        z = float(it.z) + home[2] - w.origin.alt
        q = np.array([p[0], p[1], z]) if w.ndim == 3 else p[:2]
        if not (m.h_min - 0.01 <= z <= m.h_max + 0.01):
            out.append(f"item {it.seq}: altitude {z:g} outside the band")
        ext = np.array(w.extent)
        if np.any(q < -0.05) or np.any(q > ext + 0.05):
            out.append(f"item {it.seq}: outside the world")
        elif it.command == fm.NAV_WAYPOINT and \
                float(w.clearance_at(q[None])[0]) < m.d_min - 0.05:
            out.append(f"item {it.seq}: closer than d_min to an obstacle")
    errors = check(fm.Mission(home, items), scn).errors
    if errors:
        out.append(f"stored despite: {errors[0].message}")
    return out


# =============================================================================================
# The campaign
# =============================================================================================
LABELS = {"scenario": "scenario TOML", "map": "Moving AI map", "plan": ".plan file",
          "wpl": "WPL 110 file", "mavlink": "MAVLink stream", "mavlink-signed":
          "MAVLink, signing on"}


def split_cases(total: int, targets: list[str]) -> dict[str, int]:
    share = sum(SHARES[t] for t in targets)
    n = {t: max(1, round(total * SHARES[t] / share)) for t in targets}
    return n


def campaign(cases: dict[str, int], seed: int = 1) -> dict[str, Tally]:
    """Run every target for its number of cases; the tallies by target."""
    out = {}
    with tempfile.TemporaryDirectory(prefix="uavtp-fuzz-") as d:
        folder = Path(d)
        for k, (name, n) in enumerate(cases.items()):
            tally = Tally(name)
            out[name] = tally
            target_seed = seed * 1000 + k
            if name in ("scenario", "map"):
                corpus = scenario_corpus()
                run_cases(scenario_cases(corpus, name == "map"), n, target_seed,
                          ScenarioRunner(tally, folder))
            elif name == "plan":
                run_cases(plan_cases(), n, target_seed, MissionFileRunner(tally, folder,
                                                                          ".plan"))
            elif name == "wpl":
                run_cases(wpl_case(_wpl_corpus()), n, target_seed, MissionFileRunner(tally, folder,
                                                                        ".waypoints"))
            elif name in ("mavlink", "mavlink-signed"):
                runner = EndpointRunner(tally, signed=name == "mavlink-signed")
                try:
                    run_cases(stream(runner.base.items), n, target_seed, runner)
                finally:
                    runner.close()
            else:
                raise ValueError(f"unknown target {name!r}")
    return out


def table(tallies: dict[str, Tally]) -> list[str]:
    head = (f"{'target':<20} {'inputs':>7} {'clean errors':>13} {'accepted':>9} "
            f"{'crashes':>8} {'hangs':>6} {'invalid accepted':>17} {'max s':>6}")
    rows = [head, "-" * len(head)]
    total = Tally("total")
    for t in tallies.values():
        total.counts.update(t.counts)
        total.max_s = max(total.max_s, t.max_s)
        rows.append(_row(LABELS.get(t.name, t.name), t))
    rows += ["-" * len(head), _row("total", total)]
    return rows


def _row(label: str, t: Tally) -> str:
    c = t.counts
    return (f"{label:<20} {t.tried:>7} {c['clean']:>13} {c['accepted']:>9} {c['crash']:>8} "
            f"{c['hang']:>6} {c['invalid']:>17} {t.max_s:>6.2f}")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m reliability.fuzz",
                                description=__doc__.split("\n")[0])
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--cases", type=int, default=10_500, help="total over the targets")
    p.add_argument("--targets", default=",".join(SHARES),
                   help=f"comma-separated (default: {','.join(SHARES)})")
    p.add_argument("--json", metavar="FILE", help="write the counts as JSON ('-' for stdout)")
    p.add_argument("--save", metavar="DIR", help="write failing inputs to DIR")
    a = p.parse_args(argv)
    targets = [t.strip() for t in a.targets.split(",") if t.strip()]
    unknown = [t for t in targets if t not in SHARES]
    if unknown or a.cases < 1:
        print(f"python -m reliability.fuzz: unknown target {unknown[0]!r}" if unknown else
              "python -m reliability.fuzz: --cases must be >= 1", file=sys.stderr)
        return 2
    if a.save and not Path(a.save).is_dir():
        print(f"python -m reliability.fuzz: --save {a.save}: not a folder", file=sys.stderr)
        return 2
    from flight.link import quiet_mavsdk_logs

    quiet_mavsdk_logs()
    t0 = time.perf_counter()
    tallies = campaign(split_cases(a.cases, targets), a.seed)
    wall = time.perf_counter() - t0
    rows = table(tallies)
    out = sys.stderr if a.json == "-" else sys.stdout
    print(f"uavtp fuzzing campaign, seed {a.seed}, {wall:.0f} s", file=out)
    print("\n".join(rows), file=out)
    for t in tallies.values():
        if t.notes:
            print(f"  {t.name}: " + ", ".join(f"{k} {v}" for k, v in sorted(t.notes.items())),
                  file=out)
        for e in t.examples[:5]:
            print(f"  {t.name} {e['outcome']}: {e['detail'][:300]}", file=out)
    if a.save:
        for t in tallies.values():
            for n, e in enumerate(t.examples):
                if e["data"] is not None:
                    Path(a.save, f"{t.name}-{e['outcome']}-{n}.bin").write_bytes(e["data"])
    if a.json:
        doc = {"seed": a.seed, "wall_s": round(wall, 1),
               "targets": {k: v.to_json() for k, v in tallies.items()}}
        write_json(doc, a.json)
    return 1 if any(t.failures for t in tallies.values()) else 0


if __name__ == "__main__":
    sys.exit(main())
