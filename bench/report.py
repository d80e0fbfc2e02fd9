"""The form every paper benchmark reports in: rows of cells, each our mean and standard deviation
over n fixed seeds with the paper's value beside it, rendered as a Markdown table.

A row is a JSON-ready dict::

    {"group": "30x30", "key": "mmas", "label": "MMAS", "n": 20, "seeds": [1, ...],
     "values": {column: {"mean": float | None, "sd": float | None, "paper": float | None}},
     "runs": [{...one dict per seed...}]}

``sd`` is the sample standard deviation (n - 1; 0 for n = 1); ``None`` means not measured
(e.g. no run found a path) or, for ``paper``, not reported by the paper.
"""

from __future__ import annotations

import math
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from planner.api import ProgressCallback


@dataclass(frozen=True)
class Column:
    """One measured quantity: JSON key, header text and number format (``{:fmt}``)."""

    key: str
    header: str
    fmt: str = ".3g"
    paper: bool = True  # the paper reports this quantity: print its value beside ours


def stats(values: Iterable[float | None]) -> dict[str, float | None]:
    """Mean and sample standard deviation of the finite values (None if there are none)."""
    xs = [float(v) for v in values if v is not None and math.isfinite(float(v))]
    if not xs:
        return {"mean": None, "sd": None}
    return {"mean": statistics.fmean(xs), "sd": statistics.stdev(xs) if len(xs) > 1 else 0.0}


def cell(values: Iterable[float | None], paper: float | None = None,
         paper_sd: float | None = None) -> dict[str, Any]:
    """A table cell: our mean and sd over ``values`` and the paper's number (and its sd, for
    the tables that give one)."""
    out = {**stats(values), "paper": paper}
    if paper_sd is not None:
        out["paper_sd"] = paper_sd
    return out


def row(key: str, label: str, runs: Sequence[dict], columns: Sequence[Column],
        paper: dict[str, float | None] | None = None, group: str = "",
        values: dict[str, Callable[[dict], float | None]] | None = None,
        **extra: Any) -> dict[str, Any]:
    """A row from per-seed run dicts: column ``c`` is ``values[c](run)`` or ``run[c]``."""
    paper = paper or {}
    getters = values or {}
    cells = {}
    for c in columns:
        get = getters.get(c.key, lambda r, k=c.key: r.get(k))
        cells[c.key] = cell((get(r) for r in runs), paper.get(c.key))
    return {"group": group, "key": key, "label": label, "n": len(runs),
            "seeds": [r.get("seed") for r in runs], "values": cells, "runs": list(runs), **extra}


def _num(v: float | None, fmt: str) -> str:
    if v is None:
        return "-"
    return format(v, fmt)


def _published(v: float | None) -> str:
    """A number of the paper's as it printed it (no rounding to our format)."""
    if v is None:
        return "-"
    if float(v).is_integer() and abs(v) < 1e15:
        return str(int(v))
    return f"{float(v):.10g}"  # the printed digits (and no float noise of derived values)


def markdown(rows: Sequence[dict], columns: Sequence[Column], *, first: str = "algorithm",
             group: str | None = None, paper: bool = True) -> str:
    """Rows as a Markdown table: ``ours ± sd`` for each column, the paper's value beside it."""
    head = ([group] if group else []) + [first, "n"]
    for c in columns:
        head.append(c.header)
        if paper and c.paper:
            head.append("paper")
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join(["---"] * len(head)) + "|"]
    last_group = None
    for r in rows:
        cells = []
        if group:
            cells.append(r["group"] if r["group"] != last_group else "")
            last_group = r["group"]
        cells += [r["label"], str(r["n"])]
        for c in columns:
            v = r["values"][c.key]
            text = _num(v["mean"], c.fmt)
            if v["mean"] is not None and v["sd"] is not None and r["n"] > 1:
                text += " ± " + _num(v["sd"], c.fmt)
            cells.append(text)
            if paper and c.paper:
                ptext = _published(v["paper"])
                if v.get("paper_sd") is not None:
                    ptext += " ± " + _published(v["paper_sd"])
                cells.append(ptext)
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def seeds_text(seeds: Sequence[int]) -> str:
    """``1..20`` for a run of consecutive seeds, else the list."""
    s = list(seeds)
    if len(s) > 2 and s == list(range(s[0], s[0] + len(s))):
        return f"{s[0]}..{s[-1]}"
    return ", ".join(map(str, s))


def machine() -> dict[str, Any]:
    """What the numbers were measured on."""
    import numba
    import numpy
    import scipy

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    load = os.getloadavg() if hasattr(os, "getloadavg") else (math.nan,) * 3
    return {"cpu": cpu, "cores": os.cpu_count(), "system": platform.platform(),
            "python": sys.version.split()[0], "numpy": numpy.__version__,
            "scipy": scipy.__version__, "numba": numba.__version__,
            "load_average_1m": round(load[0], 2),
            "date": time.strftime("%Y-%m-%d %H:%M:%S %z")}


def machine_text(m: dict[str, Any]) -> str:
    return (f"{m['cpu']}, {m['cores']} cores (load {m['load_average_1m']} at the start), "
            f"{m['system']}, Python {m['python']}, numpy {m['numpy']}, numba {m['numba']}")


class Counter:
    """Counts finished units of work and forwards them to a progress callback."""

    def __init__(self, total: int, progress: ProgressCallback | None) -> None:
        self.total, self.done, self.progress = max(1, total), 0, progress

    def step(self, n: int = 1) -> None:
        self.done += n
        if self.progress:
            self.progress(min(self.done, self.total), self.total)
