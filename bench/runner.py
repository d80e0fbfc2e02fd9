"""The registry of the paper benchmarks behind ``uavtp bench NAME``.

Each benchmark is a module with ``TITLE``, ``measure(runs, quick, progress) -> dict`` (JSON-
ready: ``columns``, ``rows`` as :mod:`bench.report` describes, and whatever else it needs),
``render(result) -> str`` and ``plot(result, path)``. :func:`run` adds what every result
carries: the command that reproduces it, the seeds, the machine and the wall time.

Run r of every cell uses seed r (1..runs); cells that cap their runs say so and give their n.
The seed runs go through :mod:`bench.seeds`: here one after the other, or on the engine a
caller passes as ``mapper`` (``uavtp bench --workers N`` passes Dask's), the same numbers
either way.
"""

from __future__ import annotations

import importlib
import time
from pathlib import Path
from types import ModuleType
from typing import Any

from bench import seeds
from bench.report import machine, machine_text, seeds_text
from planner.api import ProgressCallback

BENCHES: dict[str, str] = {
    "functions": "bench.functions",      # Table 3, Fig. 7
    "sensitivity": "bench.sensitivity",  # Table 1
    "scales": "bench.scales",            # Table 4
    "simple": "bench.simple",            # Table 5, Figs. 8-9
    "complex": "bench.complex",          # Fig. 10
    "classic": "bench.classic",          # Fig. 11 (the ROS test)
    "perf": "bench.perf",                # planner speed, and a peer's ACO
    "flight": "bench.flight",            # the flight cost: exact reference, A*, the field
    "dynamic": "bench.dynamic",          # issue 18: moving obstacles, re-planning in flight
}
DEFAULT_RUNS = 20


def module(name: str) -> ModuleType:
    return importlib.import_module(BENCHES[name])


def command(name: str, runs: int, quick: bool) -> str:
    return f"uavtp bench {name} --runs {runs}" + (" --quick" if quick else "")


def run(name: str, runs: int = DEFAULT_RUNS, quick: bool = False,
        progress: ProgressCallback | None = None,
        mapper: seeds.Mapper | None = None) -> dict[str, Any]:
    """Measure benchmark ``name``: its result with the common header fields. ``mapper``
    runs its seeds (default: serially here; see :mod:`bench.seeds`)."""
    mod = module(name)
    info = machine()
    t0 = time.perf_counter()
    with seeds.using(mapper) as m:
        res = mod.measure(runs=runs, quick=quick, progress=progress)
    return {"bench": name, "title": mod.TITLE, "command": command(name, runs, quick),
            "runs": runs, "quick": quick, "seeds": list(range(1, runs + 1)),
            "engine": m.name, "machine": info, **res,
            "wall_s": round(time.perf_counter() - t0, 3)}


def text(res: dict[str, Any]) -> str:
    """The report: what was run, the table, and how long it took."""
    mod = module(res["bench"])
    return "\n".join([
        f"## {res['title']}",
        "",
        f"`{res['command']}`: seeds {seeds_text(res['seeds'])} (n per row below)"
        + ("; --quick: reduced sizes, not the paper's budget" if res["quick"] else ""),
        f"machine: {machine_text(res['machine'])}"
        + (f"; seeds run on {res['engine']}" if res.get("engine", seeds.SERIAL.name)
           != seeds.SERIAL.name else ""),
        "",
        mod.render(res),
        "",
        f"wall time {res['wall_s']:.1f} s",
    ])


def plot(res: dict[str, Any], path: str | Path) -> Path:
    out = Path(path)
    module(res["bench"]).plot(res, out)
    return out
