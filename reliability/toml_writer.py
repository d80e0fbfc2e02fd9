"""TOML out, for the mutated scenarios (``tomllib`` only reads): any tree of tables, arrays
and scalars, NaN and infinities included, written the way a user could have typed it."""

from __future__ import annotations

import json
import math
from typing import Any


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
