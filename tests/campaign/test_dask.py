"""The campaign on Dask: a LocalCluster gives the serial run's rows cell for cell; a real
cluster (`dask scheduler` and two `dask worker` processes on 127.0.0.1) completes every
cell with the same results when one worker is killed mid-run; a cell that kills every
worker it lands on is recorded as lost with the reason."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
from pathlib import Path

from tests.campaign.helpers import (
    ROOT,
    TINY,
    cell_rows,
    child,
    results,
    stored,
    wait_for,
    write_campaign,
)
from uavtp.cli import main


def test_a_local_cluster_equals_the_serial_run_cell_for_cell(serial, tmp_path):
    _, serial_out, _ = serial
    path = write_campaign(tmp_path)
    out = tmp_path / "out"
    assert main(["campaign", str(path), "--out", str(out), "--workers", "2", "-q"]) == 0
    rows = cell_rows(out)
    assert results(rows) == results(cell_rows(serial_out))
    assert len(rows) == 8
    assert all(r["worker"].startswith("tcp://127.0.0.1:") for r in rows.values())
    assert len({r["worker"] for r in rows.values()}) == 2  # both workers took cells
    # each worker loaded numba's kernels once, at its start: no cell loaded or compiled one
    assert {(r["cell_numba_loads"], r["cell_numba_compiles"]) for r in rows.values()} == {(0, 0)}
    assert all(0 < r["cell_cpu_s"] for r in rows.values())


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _dask(*args: str, log: Path) -> subprocess.Popen:
    """``dask ARGS`` in a session of its own (a worker's nanny and its worker process die
    together), its output in ``log``."""
    exe = Path(sys.executable).with_name("dask")
    with open(log, "w") as f:
        return subprocess.Popen([str(exe), *args], cwd=ROOT, stdout=f, stderr=subprocess.STDOUT,
                                start_new_session=True, env={**os.environ,
                                                             "PYTHONPATH": str(ROOT)})


def _stop(p: subprocess.Popen) -> None:
    if p.poll() is None:
        try:
            os.killpg(p.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    p.wait(timeout=60)


def test_a_real_cluster_survives_a_killed_worker(serial, tmp_path):
    from distributed import Client

    _, serial_out, _ = serial
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs = [_dask("scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard",
                   log=tmp_path / "scheduler.log")]
    try:
        wait_for(lambda: _listening(port), 120, "the scheduler listening", procs[0])
        for name in ("w1", "w2"):
            procs.append(_dask("worker", address, "--name", name, "--nworkers", "1",
                               "--nthreads", "1", "--host", "127.0.0.1", "--no-dashboard",
                               log=tmp_path / f"{name}.log"))
        with Client(address, timeout="60s") as c:
            c.wait_for_workers(2, timeout=180)
            w1 = next(a for a, w in c.scheduler_info()["workers"].items()
                      if w["name"] == "w1")
        path = write_campaign(tmp_path)
        out = tmp_path / "out"
        camp = child("campaign", str(path), "--out", str(out), "--scheduler", address,
                     "--json", str(tmp_path / "c.json"), "-q")
        procs.append(camp)
        wait_for(lambda: len(stored(out)) >= 1, 600,
                 "a first cell stored", camp)
        stored_at_kill = len(stored(out))
        os.killpg(procs[1].pid, signal.SIGKILL)  # worker w1: nanny and worker, mid-run
        procs[1].wait(timeout=60)
        _, err = camp.communicate(timeout=900)
        assert camp.returncode == 0, err
        assert stored_at_kill < 8
        rows = cell_rows(out)
        assert len(rows) == 8 and all(r["status"] == "passed" for r in rows.values())
        assert results(rows) == results(cell_rows(serial_out))
        # every cell stored after the kill was run by the worker left standing
        late = [r for r in rows.values() if r["worker"] == w1]
        assert len(late) <= stored_at_kill
    finally:
        for p in reversed(procs):
            _stop(p)


def _listening(port: int) -> bool:
    with socket.socket() as s:
        return s.connect_ex(("127.0.0.1", port)) == 0


def deadly(cell, scenario, best):
    """A cell function that kills its worker for one cell (the others run as usual)."""
    from uavtp.campaign.stages import run_cell

    if cell.algorithm == "astar" and cell.seed == 1:
        os._exit(9)
    return run_cell(cell, scenario, best)


def test_a_cell_that_keeps_killing_workers_is_recorded_lost(tmp_path):
    from planner.scenario import load_scenario
    from uavtp.campaign import engine
    from uavtp.campaign.grid import cells
    from uavtp.campaign.spec import load_campaign

    c = load_campaign(write_campaign(tmp_path, algorithms='["astar", "aco-apf"]', winds='["0"]',
                                     stages='["plan"]'))
    grid = cells(c)
    got = {}
    engine.run(grid, [load_scenario(TINY)], engine.Engine(workers=2, allowed_failures=2),
               lambda cell, row: got.setdefault(cell.id, row), task=deadly)
    assert set(got) == {g.id for g in grid}  # nothing dropped
    lost = [r for r in got.values() if r["status"] == "lost"]
    assert [(r["algorithm"], r["seed"]) for r in lost] == [("astar", 1)]
    assert "died 3 times" in lost[0]["reason"] and "KilledWorker" in lost[0]["reason"]
    assert all(r["status"] == "passed" for r in got.values() if r not in lost)


def test_ctrl_c_stops_a_local_cluster_keeping_the_finished_cells(serial, tmp_path):
    import signal as sig

    _, serial_out, _ = serial
    path = write_campaign(tmp_path)
    out = tmp_path / "out"
    p = child("campaign", str(path), "--out", str(out), "--workers", "2", "-q")
    try:
        wait_for(lambda: len(stored(out)) >= 1, 600,
                 "a first cell stored", p)
        p.send_signal(sig.SIGINT)
        _, err = p.communicate(timeout=180)
    finally:
        _stop(p)
    assert p.returncode == 130 and "interrupted:" in err, err
    kept = cell_rows(out)
    assert 1 <= len(kept) < 8
    # the rest, serially this time: the same rows as a serial run from the start
    assert main(["campaign", str(path), "--out", str(out), "-q"]) == 0
    rows = cell_rows(out)
    assert {k: rows[k] for k in kept} == kept
    assert results(rows) == results(cell_rows(serial_out))


def _kernel_stats() -> tuple[int, int, int]:
    """In a worker: A*'s compiled signatures, numba cache hits and misses so far."""
    import planner.graph_search as g

    st = g.best_first.stats
    return len(g.best_first.signatures), sum(st.cache_hits.values()), \
        sum(st.cache_misses.values())


def test_a_worker_loads_the_kernels_at_its_start_from_numbas_cache():
    import logging

    from distributed import Client, LocalCluster

    from uavtp.campaign.warm import WarmKernels, warm_kernels

    warm_kernels([(2, "astar")])  # the machine's cache holds the kernel (compiled once)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None, silence_logs=logging.CRITICAL) as cluster, \
            Client(cluster) as client:
        assert list(client.run(_kernel_stats).values()) == [(0, 0, 0)]  # a fresh process
        client.register_plugin(WarmKernels([(2, "astar")], 1), name="uavtp-warm")
        # before any cell: loaded from the cache, not compiled again
        ((n, hits, misses),) = client.run(_kernel_stats).values()
        assert n == 1 and hits >= 1 and misses == 0


def _profiler_enabled() -> bool:
    import dask

    return bool(dask.config.get("distributed.worker.profile.enabled"))


def test_the_workers_run_cells_without_dask_s_sampling_profiler():
    # it samples the running task's stack every 10 ms under the GIL: a CPU-bound cell took
    # ~45 % more CPU in a worker than serially, and the second worker gained 1.71x, not 1.84x
    from uavtp.campaign.cluster import connect
    from uavtp.campaign.engine import Engine, dask_config

    engine = Engine(workers=1)
    with connect(engine, [], dask_config(engine)) as conn:
        assert conn.client.submit(_profiler_enabled, pure=False).result(timeout=120) is False
