"""numba's kernels: loaded once a process (its warm-up), never inside a cell."""

from __future__ import annotations

from tests.campaign.helpers import cell_rows
from uavtp.campaign import kernels
from uavtp.campaign.warm import warm_kernels


def test_no_serial_cell_loads_or_compiles_a_kernel(serial):
    _, out, _ = serial
    rows = cell_rows(out)
    assert len(rows) == 8
    assert {(r["cell_numba_loads"], r["cell_numba_compiles"]) for r in rows.values()} == {(0, 0)}
    # the CPU beside the wall time: a cell of one thread cannot have used more
    for r in rows.values():
        assert 0 < r["cell_cpu_s"] <= r["cell_time_s"] * 4, r["cell"]


def test_the_counts_see_a_first_use_and_not_a_second():
    from planner import ants

    warm_kernels([(2, "aco-apf")])
    before = kernels.counts()
    warm_kernels([(2, "aco-apf")])
    assert kernels.since(before) == {"cell_numba_loads": 0, "cell_numba_compiles": 0}
    # the colony's kernels are ours and counted: each loaded (or compiled) at least once
    seen = {d.__name__ for d in kernels._dispatchers()}
    assert {"walk_colony", "walk_colony_serial"} <= seen
    assert sum(ants.walk_colony.stats.cache_hits.values()) + \
        sum(ants.walk_colony.stats.cache_misses.values()) >= 1


def test_how_many_iterations_walked_in_parallel_is_circumstantial():
    # the colony picks its parallel or serial walk by measured speed (planner.cores): a
    # loaded machine changes the count, never the path, so rows may differ there only
    from uavtp.campaign.stages import circumstantial

    assert circumstantial("plan_stats_parallel_iterations")
    assert not circumstantial("plan_stats_ant_steps")
