"""Running the cells: here, one after the other, or as Dask tasks (``dask[distributed]``) on
a LocalCluster (``--workers N``: N processes on 127.0.0.1, one thread each) or on an
existing cluster (``--scheduler tcp://HOST:PORT``), with no change to the campaign.

Each cell is one task; its scenario travels once as a task of its own, copied to every
worker (recomputed, not lost, if every worker holding it dies, as scattered data would be),
and the lattice optimum of each scenario x vehicle x wind is computed once, as a task, before
the cells. As many cells are in flight as the cluster has threads. The workers need no
shared folder: rows come back to this process, which stores each at once.

A worker that dies has its tasks run again on another worker (the scheduler reassigns
them); a task that was running on ``allowed_failures + 1`` workers as they died is given up
(Dask's ``KilledWorker``) and its cell recorded as ``lost`` with that reason. On a
LocalCluster the limit is ours (:data:`ALLOWED_FAILURES`); an existing cluster's scheduler
keeps its own (``distributed.scheduler.allowed-failures``, default 3). Dask counts a death
against every task the dying worker held, queued ones too: that is why no more cells are in
flight than there are threads, and why no cell waits on a worker for its inputs, so that a
cell is not given up with a deadly one it was queued behind.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from planner.errors import UserError
from uavtp.campaign.cluster import connect, set_numba_threads
from uavtp.campaign.grid import Cell, run_order
from uavtp.campaign.stages import optimum, run_cell
from uavtp.campaign.warm import warm_kernels

ALLOWED_FAILURES = 3  # Dask's default: a cell may be running on 3 dying workers and retried
ADDRESS = re.compile(r"(tcp|tls)://[^\s/:]+:\d{1,5}")
OnRow = Callable[[Cell, dict[str, Any]], None]
Task = Callable[..., dict[str, Any]]


@dataclass(frozen=True)
class Engine:
    """Where the cells run: ``workers`` processes of a LocalCluster, the cluster at
    ``scheduler``, or (neither) this process."""

    workers: int | None = None
    scheduler: str | None = None
    allowed_failures: int = ALLOWED_FAILURES

    @property
    def name(self) -> str:
        if self.scheduler:
            return f"dask cluster at {self.scheduler}"
        if self.workers:
            return f"dask LocalCluster of {self.workers} worker{'s' * (self.workers != 1)}"
        return "serial (this process)"


def dask_config(engine: Engine) -> dict[str, Any]:
    """The scheduler settings a campaign runs under."""
    return {
        "distributed.scheduler.allowed-failures": engine.allowed_failures,
        # no root task queued on a worker beyond its threads (as the cells, see above)
        "distributed.scheduler.worker-saturation": 1.0,
        "distributed.admin.tick.limit": "1h",  # a long cell is not a stuck event loop
        # the worker's statistical profiler samples the task's stack every 10 ms and takes
        # the GIL to do it: a CPU-bound cell ran ~45 % slower in a worker than serially
        "distributed.worker.profile.enabled": False,
    }


def check_engine(engine: Engine) -> None:
    """The options' own values: a one-line error naming the option."""
    if engine.workers is not None and engine.scheduler is not None:
        raise UserError("--workers and --scheduler: give one or the other")
    if engine.workers is not None and not 1 <= engine.workers <= 1024:
        raise UserError(f"--workers must be in [1, 1024], got {engine.workers}")
    if engine.scheduler is not None:
        m = ADDRESS.fullmatch(engine.scheduler)
        if not m or not 1 <= int(engine.scheduler.rsplit(":", 1)[1]) <= 65535:
            raise UserError(f"--scheduler {engine.scheduler[:60]!r}: expected "
                            "tcp://HOST:PORT (a port in 1-65535)")


def run(cells: list[Cell], scenarios: list, engine: Engine, on_row: OnRow,
        task: Task = run_cell) -> None:
    """Run ``cells`` (``scenarios``: the loaded scenario of each index) and call
    ``on_row(cell, row)`` in this process as each finishes, in the order they finish
    (they start in :func:`uavtp.campaign.grid.run_order`).
    ``task`` is :func:`uavtp.campaign.stages.run_cell` (tests give one that misbehaves)."""
    cells = run_order(cells)
    if engine.workers is None and engine.scheduler is None:
        _serial(cells, scenarios, on_row, task)
    else:
        _dask(cells, scenarios, engine, on_row, task)


def _serial(cells: list[Cell], scenarios: list, on_row: OnRow, task: Task) -> None:
    # as a worker does at its start: no cell's time holds the kernels' loading
    warm_kernels(sorted({(s.world.ndim, c.algorithm) for s in scenarios for c in cells}))
    best: dict[tuple, dict[str, Any]] = {}
    for cell in cells:
        k = (cell.scenario, cell.vehicle, cell.wind)
        if k not in best:
            best[k] = optimum(scenarios[cell.scenario], cell.vehicle, cell.wind)
        on_row(cell, task(cell, scenarios[cell.scenario], best[k]))


def _given(x: Any) -> Any:
    """A task whose result is its argument: data that Dask can recompute."""
    return x


def _cell_task(task: Task, cell: Cell, scenario, best: dict[str, Any],
               numba_threads: int | None) -> dict[str, Any]:
    set_numba_threads(numba_threads)
    return task(cell, scenario, best)


def _dask(cells: list[Cell], scenarios: list, engine: Engine, on_row: OnRow,
          task: Task) -> None:
    from distributed import as_completed
    from distributed.scheduler import KilledWorker

    kinds = {(s.world.ndim, a) for s in scenarios for a in {c.algorithm for c in cells}}
    with connect(engine, sorted(kinds), dask_config(engine)) as conn:
        client, numba_threads = conn.client, conn.numba_threads
        scen = {i: client.submit(_given, scenarios[i], key=f"scenario-{i}", pure=False)
                for i in sorted({c.scenario for c in cells})}
        asked = {}
        for c in cells:
            k = (c.scenario, c.vehicle, c.wind)
            if k not in asked:
                asked[k] = client.submit(optimum, scen[c.scenario], c.vehicle, c.wind,
                                         key=f"optimum-{len(asked)}-{c.id}", pure=False)
        # the optima come here and go to the cells as values, and every worker holds every
        # scenario: a cell then has no reason to queue on the worker that made its inputs
        # (and die there with another cell that kills it)
        best = {k: _optimum(f) for k, f in asked.items()}
        client.replicate(list(scen.values()))
        pending = list(reversed(cells))
        futures: dict[Any, Cell] = {}
        done = as_completed()

        def submit() -> None:
            # as many cells in flight as the cluster has threads (asked again as workers come
            # and go): a cell waits here, not queued on a worker that may die under another
            while pending and len(futures) < _threads(client):
                c = pending.pop()
                fut = client.submit(_cell_task, task, c, scen[c.scenario],
                                    best[(c.scenario, c.vehicle, c.wind)], numba_threads,
                                    key=f"cell-{c.id}", pure=False)
                futures[fut] = c
                done.add(fut)

        try:
            submit()
            for fut in done:
                cell = futures.pop(fut)
                try:
                    row = fut.result()
                except KilledWorker as e:
                    row = lost_row(cell, f"lost: the workers running it died "
                                   f"{engine.allowed_failures + 1} times (Dask KilledWorker: "
                                   f"{e})")
                except Exception as e:  # the task never ran (a lost dependency, ...)
                    row = lost_row(cell, f"lost: {type(e).__name__}: {e}")
                submit()  # the freed thread's next cell first, then the store's fsync
                on_row(cell, row)
                if not futures and pending:  # every worker gone: wait for one to come
                    client.wait_for_workers(1)
                    submit()
        except KeyboardInterrupt:
            client.cancel(list(futures), force=True)
            raise


def _optimum(fut) -> dict[str, Any]:
    try:
        return fut.result()
    except Exception:  # its workers died: the cells go on without length / optimum
        return {"optimum_m": None, "optimum_time_s": None}


def _threads(client) -> int:
    """The threads of the cluster's workers now (at least 1: with none, one cell waits for
    the first worker to come)."""
    return max(1, sum(client.nthreads().values()))


def lost_row(cell: Cell, reason: str) -> dict[str, Any]:
    """The row of a cell that produced none: recorded, never dropped."""
    return {"cell": cell.id, "scenario": cell.scenario_name, "algorithm": cell.algorithm,
            "seed": cell.seed, "wind": cell.wind, "vehicle": None, "link": cell.link,
            "status": "lost", "failed_stage": None, "reason": reason[:2000]}


__all__ = ["ALLOWED_FAILURES", "Engine", "check_engine", "lost_row", "run", "warm_kernels"]
