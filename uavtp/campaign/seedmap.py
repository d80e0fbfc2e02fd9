"""``uavtp bench NAME --workers N | --scheduler ...``: the benchmark's seed runs as Dask
tasks on the campaign's engine (:mod:`uavtp.campaign.cluster`), passed down to
:mod:`bench.seeds` as its mapper (bench cannot import uavtp).

Every job of a batch is submitted at once (a seed run is short and harmless: nothing needs
the campaign's one-cell-a-thread guard against a deadly cell); the results come back in the
jobs' order, so the tables are the serial run's. A worker that dies has its runs run again
elsewhere; a run given up by Dask (it was on 4 dying workers) stops the benchmark with a
one-line error.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from planner.errors import UserError
from uavtp.campaign.cluster import Connection, connect, set_numba_threads
from uavtp.campaign.engine import Engine, dask_config

Job = tuple[Callable[..., Any], tuple]


def _job(fn: Callable[..., Any], args: tuple, numba_threads: int | None) -> Any:
    set_numba_threads(numba_threads)
    return fn(*args)


class DaskMapper:
    """A :class:`bench.seeds.Mapper` on an open Dask connection."""

    def __init__(self, conn: Connection, name: str) -> None:
        self.conn, self.name = conn, name

    def __call__(self, jobs: Sequence[Job], done: Callable[[], None] | None = None
                 ) -> list[Any]:
        from distributed import as_completed
        from distributed.scheduler import KilledWorker

        client = self.conn.client
        futures = [client.submit(_job, fn, args, self.conn.numba_threads, pure=False)
                   for fn, args in jobs]
        index = {f.key: i for i, f in enumerate(futures)}
        out: list[Any] = [None] * len(futures)
        try:
            for fut in as_completed(futures):
                try:
                    out[index[fut.key]] = fut.result()
                except KilledWorker as e:
                    raise UserError(f"{self.name}: a seed run killed the workers it ran on "
                                    f"(Dask KilledWorker: {str(e)[:200]})") from None
                if done:
                    done()
        except BaseException:
            client.cancel(futures, force=True)
            raise
        return out


@contextlib.contextmanager
def dask_mapper(engine: Engine) -> Iterator[DaskMapper]:
    """A mapper on ``engine`` (``--workers`` or ``--scheduler``), closed on leaving. The
    workers warm numba's planning kernels at their start (the benchmarks' own scenarios
    and variants are warmed by each seed job, once a worker)."""
    kinds = [(2, "astar"), (3, "astar"), (2, "aco-apf"), (3, "aco-apf")]
    with connect(engine, kinds, dask_config(engine)) as conn:
        yield DaskMapper(conn, engine.name)
