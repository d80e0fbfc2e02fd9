"""Hostile values and the mutations the fuzzing campaign applies to its corpus: structural
ones on JSON/TOML trees (replace, nudge a number to its boundary, delete, insert, duplicate,
swap) and byte-level ones on the serialised text (flip, delete, insert, duplicate, cut)."""

from __future__ import annotations

import copy
import math
from typing import Any

from hypothesis import strategies as st

INT32 = 2**31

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
