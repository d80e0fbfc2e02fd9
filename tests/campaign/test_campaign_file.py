"""The campaign file: the issue's keys, the grid they make, and one-line errors naming the
file, the key and the bound for everything else (exit 2, no traceback)."""

from __future__ import annotations

import pytest

from tests.campaign.helpers import TINY, write_campaign
from uavtp.campaign.grid import cells
from uavtp.campaign.spec import load_campaign
from uavtp.cli import main


def test_the_issues_file_makes_its_grid(tmp_path):
    path = write_campaign(tmp_path, seeds="[1, 7, 9]", winds='["0", "6@270", '
                          '"10@270:moderate"]', vehicle='"scenario"')
    c = load_campaign(path)
    assert (c.name, c.seeds, c.winds, c.vehicle, c.link) == (
        "tiny", (1, 7, 9), ("0", "6@270", "10@270:moderate"), "scenario", "none")
    grid = cells(c)
    assert len(grid) == c.size == 1 * 2 * 3 * 3
    # scenario x algorithm x seed x wind, the wind turning fastest
    assert [(g.algorithm, g.seed, g.wind) for g in grid[:4]] == [
        ("aco-apf", 1, "0"), ("aco-apf", 1, "6@270"), ("aco-apf", 1, "10@270:moderate"),
        ("aco-apf", 7, "0")]
    assert len({g.id for g in grid}) == len(grid)
    # ids depend on what makes the result: another link is another cell
    other = cells(load_campaign(write_campaign(tmp_path, seeds="[1, 7, 9]", winds='["0", '
                                               '"6@270", "10@270:moderate"]', link='"mavsdk"')))
    assert not {g.id for g in grid} & {g.id for g in other}


def test_seeds_as_a_count_and_the_defaults(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text(f'[campaign]\nscenarios = ["{TINY}"]\nalgorithms = ["astar"]\nseeds = 5\n')
    c = load_campaign(path)
    assert (c.name, c.seeds, c.winds, c.vehicle, c.link, c.stages) == (
        "c", (1, 2, 3, 4, 5), ("0",), "scenario", "none", ("plan", "check", "fly", "replay"))


@pytest.mark.parametrize("key, value, message", [
    ("seeds", "0", "campaign.seeds: must be in [1, 10000], got 0"),
    ("seeds", "10001", "campaign.seeds: must be in [1, 10000], got 10001"),
    ("seeds", "[1, -2]", "campaign.seeds[1]: must be an integer in [0, 4294967295], got -2"),
    ("seeds", "[3, 3]", "campaign.seeds: seed 3 is given twice"),
    ("seeds", '"5"', "campaign.seeds: must be a count N (seeds 1..N) or a list of seeds"),
    ("algorithms", '["astar", "dstar"]', "campaign.algorithms[1]: unknown algorithm 'dstar'"),
    ("algorithms", "[]", "campaign.algorithms: must be a non-empty list of strings"),
    ("winds", '["0", "6@270:stormy"]', "campaign.winds[1]: '6@270:stormy': turbulence must"),
    ("winds", '["40"]', "campaign.winds[0]: '40': 40 m/s is more than the 30 m/s simulated"),
    ("vehicle", '"blimp"', "campaign.vehicle: must be one of 'scenario', 'multirotor', "
                           "'fixed-wing', got 'blimp'"),
    ("link", '"serial"', "campaign.link: must be one of 'none', 'mavsdk', 'pymavlink'"),
    ("stages", '["plan", "replay"]', "campaign.stages: 'replay' needs 'fly' before it"),
    ("stages", '["fly", "plan"]', "campaign.stages: must be in the order plan, check, fly"),
    ("stages", '["plan", "land"]', "campaign.stages[1]: unknown stage 'land'"),
    ("scenarios", '["nowhere.toml"]', "campaign.scenarios[0]: nowhere.toml: no such file"),
    ("name", '"a b"', "campaign.name: must be 1-64 letters"),
    ("planner", '"x"', "campaign.planner: unknown key (expected: name, scenarios"),
])
def test_bad_values_are_one_line_naming_file_key_and_bound(tmp_path, capsys, key, value,
                                                          message):
    path = write_campaign(tmp_path, **{key: value})
    assert main(["campaign", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith(f"uavtp campaign: {path}: {message}"), err
    assert not (tmp_path / "out").exists()  # nothing started


@pytest.mark.parametrize("args, message", [
    (["--workers", "0"], "--workers must be in [1, 1024], got 0"),
    (["--scheduler", "localhost:8786"], "--scheduler 'localhost:8786': expected tcp://HOST"),
    (["--scheduler", "tcp://127.0.0.1:70000"], "expected tcp://HOST:PORT (a port in 1-65535)"),
])
def test_bad_engine_options(tmp_path, capsys, args, message):
    path = write_campaign(tmp_path)
    assert main(["campaign", str(path), "--out", str(tmp_path / "out"), *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err


def test_a_scheduler_nobody_listens_on(tmp_path, capsys):
    import socket

    with socket.socket() as s:  # a port that was free a moment ago
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    path = write_campaign(tmp_path)
    rc = main(["campaign", str(path), "--out", str(tmp_path / "out"), "--scheduler",
               f"tcp://127.0.0.1:{port}"])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1, err
    assert f"--scheduler tcp://127.0.0.1:{port}: cannot connect" in err


def test_not_toml_and_no_campaign_table(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[campaign\n")
    assert main(["campaign", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert f"{bad}: invalid TOML" in capsys.readouterr().err
    bad.write_text("[world]\nsize = [3, 3]\n")
    assert main(["campaign", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert f"{bad}: world: unknown table" in capsys.readouterr().err
