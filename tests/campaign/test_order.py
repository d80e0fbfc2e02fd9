"""The cells run seed by seed and wind by wind: a campaign stopped early holds a share of
every scenario and algorithm; the table keeps the grid's order."""

from __future__ import annotations

from types import SimpleNamespace

from tests.campaign.helpers import write_campaign
from uavtp.campaign import engine
from uavtp.campaign.grid import cells, run_order
from uavtp.campaign.spec import load_campaign


def test_the_first_cells_cover_every_scenario_and_algorithm(tmp_path):
    scen = tmp_path / "a.toml", tmp_path / "b.toml"
    for s in scen:
        s.write_text("")
    path = write_campaign(tmp_path, scenarios=f'["{scen[0]}", "{scen[1]}"]', seeds="3",
                          winds='["0", "4@270"]')
    grid = cells(load_campaign(path))
    order = run_order(grid)
    assert sorted(c.index for c in order) == list(range(len(grid))) == [c.index for c in grid]
    first = order[:4]  # 2 scenarios x 2 algorithms, seed 1, the first wind
    assert {(c.scenario, c.algorithm) for c in first} == {(0, "aco-apf"), (0, "astar"),
                                                          (1, "aco-apf"), (1, "astar")}
    assert {(c.seed, c.wind) for c in first} == {(1, "0")}
    assert [(c.seed, c.wind) for c in order[4:8]] == [(1, "4@270")] * 4
    assert [c.seed for c in order[-4:]] == [3] * 4


def test_the_engine_runs_them_in_that_order(tmp_path, monkeypatch):
    path = write_campaign(tmp_path, seeds="2")
    grid = cells(load_campaign(path))
    seen = []
    monkeypatch.setattr(engine, "warm_kernels", lambda kinds: None)
    monkeypatch.setattr(engine, "optimum", lambda s, v, w: {})
    scenario = SimpleNamespace(world=SimpleNamespace(ndim=2))
    engine.run(grid, [scenario], engine.Engine(),
               lambda cell, row: seen.append(cell.index),
               task=lambda cell, s, best: {"cell": cell.id})
    assert seen == [c.index for c in run_order(grid)] != [c.index for c in grid]
