"""Every benchmark through ``uavtp bench NAME --runs 2 --quick``: its JSON has every column,
and the numbers that cannot be wrong are right."""

from __future__ import annotations

import json
import math

import pytest

from bench import runner, scales
from bench.report import Column, markdown, row, stats
from uavtp.cli import main


def _check_rows(rows, columns):
    assert rows
    for r in rows:
        assert set(r["values"]) == set(columns), r["label"]
        for c in columns:
            assert {"mean", "sd", "paper"} <= set(r["values"][c])
        assert r["n"] == len(r["runs"]) == len(r["seeds"])


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    out = {}
    d = tmp_path_factory.mktemp("bench")
    for name in runner.BENCHES:
        js, png = d / f"{name}.json", d / f"{name}.png"
        assert main(["bench", name, "--runs", "2", "--quick", "--json", str(js),
                     "--plot", str(png), "--quiet"]) == 0
        assert png.stat().st_size > 10_000
        out[name] = json.loads(js.read_text())
    return out


@pytest.mark.parametrize("name", list(runner.BENCHES))
def test_json_has_every_column(results, name):
    res = results[name]
    assert res["bench"] == name and res["runs"] == 2 and res["quick"] is True
    assert res["seeds"] == [1, 2] and res["wall_s"] > 0
    assert res["command"] == f"uavtp bench {name} --runs 2 --quick"
    assert res["machine"]["cores"] >= 1
    _check_rows(res["rows"], res["columns"])
    if name == "perf":
        _check_rows(res["planner_rows"], res["planner_columns"])


def test_seeds_are_one_to_n(results):
    for name in ("scales", "simple", "complex", "classic", "functions", "sensitivity"):
        for r in results[name]["rows"]:
            if r["key"] != "dijkstra":
                assert r["seeds"] == [1, 2], (name, r["label"])


CONTINUOUS = ("rrt", "rrt-star")  # off the lattice: RRT* may beat the lattice optimum


def test_no_path_is_shorter_than_dijkstra(results):
    for name in ("scales", "simple", "complex", "classic"):
        for r in results[name]["rows"]:
            found = [run for run in r["runs"] if run["found"]]
            assert found, (name, r["label"])  # else the row checks nothing
            for run in r["runs"]:
                if run["found"] and r["key"] in CONTINUOUS:
                    # never shorter than the straight line (the lattice optimum's bound)
                    ends = results[name]["optimum_path"]
                    straight = math.dist(ends[0], ends[-1])
                    assert 0 < run["fitness"] <= results[name]["optimum_m"] / straight + 1e-9, \
                        (name, r["label"])
                elif run["found"]:
                    assert 0 < run["fitness"] <= 1 + 1e-9, (name, r["label"])
                else:
                    assert run["fitness"] is None, (name, r["label"])


def test_path_tables_reference_rows(results):
    for name in ("simple", "complex", "classic"):
        res = results[name]
        ref = next(r for r in res["rows"] if r["key"] == "dijkstra")
        assert ref["values"]["length_m"]["mean"] == pytest.approx(res["optimum_m"])
    classic = {r["key"]: r for r in results["classic"]["rows"]}
    for k in ("astar", "jps"):  # optimal on the lattice, deterministic
        v = classic[k]["values"]["length_m"]
        assert v["mean"] == pytest.approx(results["classic"]["optimum_m"]) and v["sd"] == 0
    assert classic["astar"]["values"]["length_m"]["paper"] == 6.2


def test_simple_has_a_convergence_curve_per_colony(results):
    res = results["simple"]
    assert set(res["mean_history"]) == {"aco", "mmas", "aco-apf-paper", "aco-apf",
                                        "aco-apf-merge", "aco-apf-blind",
                                        "aco-apf-blind-merge"}
    for h in res["mean_history"].values():
        xs = [v for v in h if v is not None]
        assert len(h) == 20 and all(a >= b - 1e-9 for a, b in zip(xs, xs[1:], strict=False))


def test_scales_memory_is_per_process(results):
    for r in results["scales"]["rows"]:
        for run in r["runs"]:
            assert run["peak_rss_mb"] >= run["rss_before_mb"] > 50


def test_functions_table_carries_the_papers_numbers(results):
    rows = {(r["group"].split()[0], r["key"]): r for r in results["functions"]["rows"]}
    f2 = rows[("F2", "aco-apf")]["values"]["best"]
    assert f2["paper"] == -12569.48 and f2["paper_sd"] == 9.83e-3
    assert rows[("F2", "aco-apf-no7")]["values"]["best"]["paper"] is None
    for (fkey, _), r in rows.items():
        fmin = results["functions"]["minima"][fkey]
        assert all(run["best"] >= fmin - 1e-6 for run in r["runs"])


def test_perf_has_the_peer_or_says_why_not(results):
    res = results["perf"]
    keys = [r["key"] for r in res["rows"]]
    if res["peer_missing"]:
        assert "peer" not in keys
    else:
        # the peer against its own mean: mean(ref / x_i) with ref = mean(x_i), from the runs'
        # own numbers (>= 1 by Jensen, = 1 only when the runs take the same time)
        steps = [run["us_per_step"] for run in res["rows"][0]["runs"]]
        ref = sum(steps) / len(steps)
        assert keys[0] == "peer" and res["rows"][0]["values"]["ratio"]["mean"] == (
            pytest.approx(sum(ref / x for x in steps) / len(steps), rel=1e-9))
        ours = res["rows"][1]["values"]
        assert ours["ratio"]["mean"] == pytest.approx(
            res["rows"][0]["values"]["us_per_step"]["mean"] / ours["us_per_step"]["mean"],
            rel=0.2)


def test_slow_cells_are_capped_and_the_fast_one_is_not():
    assert scales.runs_for("maze_500", "aco", 20) == scales.SLOW_CAP
    assert scales.runs_for("maze_500", "aco", 3) == 3
    assert scales.runs_for("maze_500", "aco-apf", 20) == 20
    assert scales.runs_for("maze_100", "aco", 20) == 20


def test_stats_and_markdown():
    assert stats([1.0, 2.0, 3.0, None, math.inf]) == {"mean": 2.0, "sd": 1.0}
    assert stats([None]) == {"mean": None, "sd": None}
    cols = (Column("x", "x", ".1f"), Column("t", "t", ".2f", paper=False))
    r = row("k", "K", [{"seed": 1, "x": 1.0, "t": 0.5}, {"seed": 2, "x": 3.0, "t": 0.5}], cols,
            paper={"x": 38.57})
    text = markdown([r], cols)
    assert text.splitlines()[0] == "| algorithm | n | x | paper | t |"
    assert text.splitlines()[2] == "| K | 2 | 2.0 ± 1.4 | 38.57 | 0.50 ± 0.00 |"


@pytest.mark.parametrize("argv, message", [
    (["bench", "nope"], "unknown benchmark 'nope'"),
    (["bench", "simple", "--runs", "0"], "--runs must be >= 1"),
    (["bench", "simple", "--plot", "x.jpg"], "must be a .png file"),
    (["bench", "simple", "--json", "/no/such/dir/x.json"], "does not exist"),
])
def test_bad_input_is_one_line_and_exit_2(capsys, argv, message):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1 and err.startswith("uavtp bench:")


def test_perf_without_the_peer_measures_ours_and_says_so(monkeypatch):
    import sys

    from bench import perf
    from bench.report import Counter

    monkeypatch.setitem(sys.modules, "python_motion_planning", None)  # import fails
    why = perf.peer_available()
    assert why and "python_motion_planning" in why
    rows = perf._peer_rows(1, True, Counter(1, None), why)
    assert [r["key"] for r in rows] == ["aco-peer", "aco-apf", "aco-apf-blind"]
    assert all(r["values"]["ratio"]["mean"] is None for r in rows)
    text = perf.render({"compile": None, "planner_rows": [], "planner_seeds": [1],
                        "peer": perf.PEER, "peer_missing": why, "rows": rows})
    assert "The peer is not installed" in text and "pip install" in text


def test_json_to_stdout_keeps_the_table_off_stdout(tmp_path, capsys):
    assert main(["bench", "functions", "--runs", "1", "--quick", "--json", "-",
                 "--plot", str(tmp_path / "f.png"), "--quiet"]) == 0
    out, err = capsys.readouterr()
    assert json.loads(out)["bench"] == "functions"
    assert "| function | algorithm |" in err and "wall time" in err
