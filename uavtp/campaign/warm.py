"""numba's kernels loaded once per worker, when it starts, not in its first cell.

The planner's kernels are compiled with ``cache=True``: the first process on a machine
compiles them into ``planner/__pycache__`` and every later one (each Dask worker, a worker
restarted after a crash) loads them from there. A worker would still pay that load, and the
first compile on a new machine, in its first cell; :class:`WarmKernels` pays it at the
worker's start instead, with a plan of each of the campaign's algorithms on a tiny empty
world of each dimension the campaign has (numba compiles per array dimension), and imports
the stages' modules, so every cell's time is its own work.
"""

from __future__ import annotations

from typing import Any

try:
    from distributed.diagnostics.plugin import WorkerPlugin
except ImportError:  # the serial engine needs no Dask
    WorkerPlugin = object  # type: ignore[misc,assignment]


def warm_kernels(kinds: list[tuple[int, str]]) -> None:
    """A tiny plan of each ``(ndim, algorithm)``: its kernels compiled or loaded."""
    import numpy as np

    from planner.api import option_names, plan
    from planner.world import World

    for ndim, algorithm in kinds:
        world = World(occupied=np.zeros((6,) * ndim, dtype=bool), resolution=1.0)
        # two iterations: a colony walks its first serially and its second in parallel
        # (planner.cores), so both walks' kernels are loaded, not the parallel one in a cell
        budget = {"ants": 2, "iterations": 2, "samples": 200}
        opts = {k: v for k, v in budget.items() if k in option_names(algorithm)}
        plan(world, (0,) * ndim, (5,) * ndim, algorithm, seed=0, **opts)


class WarmKernels(WorkerPlugin):
    """Registered with the cluster: every worker, also one that joins later, warms at its
    start (the thread count of numba's parallel walk is set per cell, in the cell's thread)."""

    def __init__(self, kinds: list[tuple[int, str]], numba_threads: int | None) -> None:
        self.kinds = kinds
        self.numba_threads = numba_threads

    def setup(self, worker: Any) -> None:
        if self.numba_threads:
            import numba

            numba.set_num_threads(min(self.numba_threads, numba.config.NUMBA_NUM_THREADS))
        warm_kernels(self.kinds)
        # and the stages' modules (JSBSim, pymavlink, MAVSDK's binding): seconds, once
        import flight.feasibility  # noqa: F401
        import sim.flight  # noqa: F401
        import sim.px4.ground_station  # noqa: F401
        import sim.replay  # noqa: F401
        import sim.telemetry  # noqa: F401
