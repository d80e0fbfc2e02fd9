"""``uavtp bench NAME --workers N``: the seeds on the campaign's Dask engine give the serial
run's numbers, number for number (the times, memory and machine excepted)."""

from __future__ import annotations

import json

import pytest

from bench import runner, seeds
from uavtp.cli import main

# what the engine may change: how long, how much memory, on what
CIRCUMSTANTIAL = {"time_s", "wall_s", "walk_s", "machine", "engine", "plot", "peak_rss_mb",
                  "rss_before_mb", "plan_mb", "us_per_step", "ref_s"}


def found(x):
    """``x`` without its circumstantial fields, at every depth."""
    if isinstance(x, dict):
        return {k: found(v) for k, v in x.items() if k not in CIRCUMSTANTIAL}
    if isinstance(x, list):
        return [found(v) for v in x]
    return x


def test_simple_on_a_local_cluster_equals_the_serial_run(tmp_path):
    serial = runner.run("simple", runs=2, quick=True)
    js = tmp_path / "w.json"
    assert main(["bench", "simple", "--runs", "2", "--quick", "--workers", "2", "--json",
                 str(js), "--plot", str(tmp_path / "w.png"), "--quiet"]) == 0
    dask = json.loads(js.read_text())
    assert serial["engine"] == "serial (this process)"
    assert dask["engine"] == "dask LocalCluster of 2 workers"
    # the seeds ran on the workers: every run's own numbers, in the serial order
    a, b = found(json.loads(json.dumps(serial))), found(dask)
    assert [r["key"] for r in a["rows"]] == [r["key"] for r in b["rows"]]
    for ra, rb in zip(a["rows"], b["rows"], strict=True):
        assert ra["runs"] == rb["runs"], ra["key"]
        assert [r["seed"] for r in rb["runs"]] == ([1, 2] if rb["key"] != "dijkstra" else [1])
    assert a == b


class Reversed:
    """A mapper that runs the jobs last to first: the results must still come in order."""

    name = "reversed"

    def __init__(self) -> None:
        self.jobs = 0

    def __call__(self, jobs, done=None):
        self.jobs += len(jobs)
        out = [fn(*args) for fn, args in reversed(jobs)][::-1]
        for _ in jobs:
            if done:
                done()
        return out


def test_the_runner_passes_its_mapper_to_every_seed_run():
    m = Reversed()
    steps = []
    res = runner.run("functions", runs=2, quick=True, progress=lambda d, t: steps.append(d),
                     mapper=m)
    # 3 functions x 4 algorithms x 2 seeds, every one through the mapper
    assert m.jobs == 24 and steps[-1] == 24
    assert res["engine"] == "reversed"
    assert found(res) == found(runner.run("functions", runs=2, quick=True))
    assert seeds.current() is seeds.SERIAL  # the mapper holds only inside the run


@pytest.mark.parametrize(("args", "message"), [
    (["--workers", "0"], "--workers must be in [1, 1024], got 0"),
    (["--scheduler", "localhost:8786"], "expected tcp://HOST:PORT"),
])
def test_bad_engine_options(tmp_path, capsys, args, message):
    assert main(["bench", "simple", "--quick", "--plot", str(tmp_path / "p.png"), *args]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err
