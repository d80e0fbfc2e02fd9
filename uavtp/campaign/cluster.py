"""The Dask client of a run: a LocalCluster of ``--workers N`` processes on 127.0.0.1 (one
thread each) or the cluster at ``--scheduler``, with :class:`WarmKernels` registered, so
that every worker (also one that joins later) loads numba's kernels at its start. Shared by
the campaign's cells and ``uavtp bench``'s seeds."""

from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from planner.errors import UserError
from uavtp.campaign.warm import WarmKernels

if TYPE_CHECKING:
    from uavtp.campaign.engine import Engine


@dataclass(frozen=True)
class Connection:
    client: Any
    # numba's threads in each task: a worker a core on a LocalCluster; None leaves an
    # existing cluster's own arrangement
    numba_threads: int | None


def local_numba_threads(workers: int) -> int:
    """numba threads per LocalCluster worker: the cores shared out, at least 1 (two workers
    each running numba's parallel walk on both cores would fight over them)."""
    return max(1, (os.cpu_count() or 1) // workers)


@contextlib.contextmanager
def connect(engine: Engine, kinds: list[tuple[int, str]],
            config: dict[str, Any] | None = None) -> Iterator[Connection]:
    """A client on ``engine`` whose workers warm ``kinds`` (``(ndim, algorithm)``) at their
    start; ``config``: Dask settings held while it is open. Closed on leaving."""
    import dask
    from distributed import Client, LocalCluster

    cluster = client = None
    with contextlib.ExitStack() as stack:
        stack.enter_context(dask.config.set(config or {}))
        if engine.scheduler:
            try:
                client = Client(engine.scheduler, timeout="10s")
            except (OSError, TimeoutError) as e:
                raise UserError(f"--scheduler {engine.scheduler}: cannot connect: "
                                f"{str(e).splitlines()[0][:160]}") from None
            numba_threads = None
        else:
            cluster = LocalCluster(n_workers=engine.workers, threads_per_worker=1,
                                   processes=True, host="127.0.0.1", dashboard_address=None,
                                   silence_logs=logging.CRITICAL)
            client = Client(cluster)
            numba_threads = local_numba_threads(engine.workers or 1)
        stack.callback(_close, client, cluster)
        try:
            client.register_plugin(WarmKernels(sorted(kinds), numba_threads),
                                   name="uavtp-warm")
        except Exception as e:  # a worker without uavtp (or another version of it)
            raise UserError(f"{engine.name}: the workers cannot run uavtp's tasks (is the "
                            f"same uavtp installed on them?): {type(e).__name__}: "
                            f"{str(e).splitlines()[0][:200] if str(e) else ''}") from None
        yield Connection(client, numba_threads)


def set_numba_threads(n: int | None) -> None:
    """In a task's thread (numba's thread count is per thread): ``n`` threads at most."""
    if n:
        import numba

        numba.set_num_threads(min(n, numba.config.NUMBA_NUM_THREADS))


def _close(client, cluster) -> None:
    with contextlib.suppress(Exception):
        client.close(timeout=10)
    if cluster is not None:
        with contextlib.suppress(Exception):
            cluster.close(timeout=20)
