"""Where a benchmark's seed runs execute: one after the other here (the default, and what
``python -m bench.X`` does), or on an engine the caller gives (``uavtp bench NAME --workers
N | --scheduler ...`` gives Dask's: bench stands below the command line and cannot import it).

A benchmark hands its independent runs to :func:`map_runs` as ``(function, arguments)``
jobs of picklable module-level functions; whichever mapper is in force (:func:`using`)
returns their results in the jobs' order, so the tables are built the same way from the
same numbers whatever ran them. Each job warms what it needs itself (:func:`bench.measure.warm`
is cached per process), so a run on a fresh worker times its own work, not numba's load.
"""

from __future__ import annotations

import contextlib
import contextvars
from collections.abc import Callable, Iterator, Sequence
from typing import Any, Protocol

Job = tuple[Callable[..., Any], tuple]
Done = Callable[[], None]


class Mapper(Protocol):
    """Runs ``jobs`` (each ``(fn, args)``), calls ``done()`` here as each finishes and
    returns ``[fn(*args) for fn, args in jobs]`` in that order. ``name`` says where."""

    name: str

    def __call__(self, jobs: Sequence[Job], done: Done | None = None) -> list[Any]: ...


class Serial:
    """The jobs one after the other in this process."""

    name = "serial (this process)"

    def __call__(self, jobs: Sequence[Job], done: Done | None = None) -> list[Any]:
        out = []
        for fn, args in jobs:
            out.append(fn(*args))
            if done:
                done()
        return out


SERIAL = Serial()
_current: contextvars.ContextVar[Mapper] = contextvars.ContextVar("bench_mapper",
                                                                  default=SERIAL)


@contextlib.contextmanager
def using(mapper: Mapper | None) -> Iterator[Mapper]:
    """``mapper`` (None: serial) runs every :func:`map_runs` inside the block."""
    token = _current.set(mapper or SERIAL)
    try:
        yield _current.get()
    finally:
        _current.reset(token)


def current() -> Mapper:
    return _current.get()


def map_runs(jobs: Sequence[Job], done: Done | None = None) -> list[Any]:
    """The results of ``jobs`` in their order, run by the mapper in force."""
    return current()(list(jobs), done)
