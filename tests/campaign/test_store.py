"""A campaign run serially: one row per cell with the stages' figures, each stored at once;
the table, the summary and the figure; Ctrl-C keeps what finished and a rerun runs only the
missing cells."""

from __future__ import annotations

import csv
import json
import signal
import subprocess
import time

import pytest

from tests.campaign.helpers import DATA, cell_rows, child, stored, wait_for, write_campaign
from uavtp.cli import main


def test_every_cell_has_a_row_with_every_stage(serial):
    rc, out, result = serial
    assert rc == 0
    rows = cell_rows(out)
    assert len(rows) == result["cells"] == result["done"] == 8 and result["failed"] == 0
    for r in rows.values():
        assert r["status"] == "passed" and r["failed_stage"] is None
        assert r["plan_found"] and r["check_feasible"] and r["fly_completed"]
        assert r["replay_completed"] and r["replay_legs"] >= 3
        # the optimum is the lattice's under the same margin: no planner beats it
        assert r["length_ratio"] >= 1.0 - 1e-9
        assert r["plan_length_m"] == pytest.approx(r["length_ratio"] * r["optimum_m"])
        # the replay of the flight's own log sees the flight the simulator flew
        assert r["replay_min_clearance_m"] == pytest.approx(r["fly_min_clearance_m"], abs=0.05)
        assert r["fly_min_clearance_m"] >= 5.0  # d_min
        assert r["host"] and r["pid"] and r["cell_time_s"] > 0
    astar = [r for r in rows.values() if r["algorithm"] == "astar"]
    assert all(r["length_ratio"] == pytest.approx(1.0) for r in astar)  # A* is optimal
    # a wind's turbulence is seeded by the cell's seed: two seeds fly two tracks
    gusty = sorted((r["seed"], r["fly_track_rms_m"]) for r in astar if r["wind"] != "0")
    assert gusty[0][1] != gusty[1][1]
    assert result["rows"] == [rows[r["cell"]] for r in result["rows"]]


def test_the_table_is_one_csv_row_per_cell(serial):
    _, out, result = serial
    with open(out / "cells.csv", newline="") as f:
        table = list(csv.DictReader(f))
    assert [t["cell"] for t in table] == [r["cell"] for r in result["rows"]]
    first, row = table[0], result["rows"][0]
    assert float(first["plan_length_m"]) == row["plan_length_m"]
    assert first["fly_completed"] == "True" and first["failed_stage"] == ""
    summary = json.loads((out / "summary.json").read_text())
    assert summary == result["summary"]
    assert [(p["algorithm"], p["passed"], p["done"]) for p in summary["pass_rate"]] == [
        ("aco-apf", 4, 4), ("astar", 4, 4)]
    worst = min(r["replay_min_clearance_m"] for r in result["rows"])
    assert summary["worst_clearance"]["min_clearance_m"] == worst
    slowest = max(result["rows"], key=lambda r: r["cell_time_s"])
    assert summary["slowest_cell"]["cell"] == slowest["cell"]
    assert (out / "campaign.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "campaign tiny: 8 of 8 cells" in (out / "summary.txt").read_text()


def test_a_rerun_of_a_finished_campaign_runs_nothing(serial, capsys):
    _, out, result = serial
    before = {p.name: p.stat().st_mtime_ns for p in (out / "cells").iterdir()}
    path = out.parent / "campaign.toml"
    assert main(["campaign", str(path), "--out", str(out)]) == 0
    assert "nothing to run, every cell was stored before" in capsys.readouterr().out
    assert {p.name: p.stat().st_mtime_ns for p in (out / "cells").iterdir()} == before


def test_a_failing_stage_stops_the_cell_and_says_why(tmp_path):
    # the scenario's 8 m/s cruise flown by the fixed-wing (stall 28 m/s): never feasible
    path = write_campaign(tmp_path, algorithms='["astar"]', seeds="1", winds='["0"]',
                          vehicle='"fixed-wing"')
    out = tmp_path / "out"
    rc = main(["campaign", str(path), "--out", str(out), "-q"])
    (row,) = cell_rows(out).values()
    assert rc == 1 and row["status"] == "failed"
    assert row["failed_stage"] in ("plan", "check") and row["reason"]
    later = ("fly", "replay")[("plan", "check").index(row["failed_stage"]):]
    assert not any(k.startswith(tuple(f"{s}_" for s in later)) for k in row), row


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_ctrl_c_keeps_the_finished_cells_and_the_rerun_runs_only_the_rest(tmp_path, signum):
    path = write_campaign(tmp_path, seeds="3", stages='["plan", "check", "fly"]')
    out = tmp_path / "out"
    p = child("campaign", str(path), "--out", str(out), "-q")
    try:
        wait_for(lambda: len(stored(out)) >= 1, 300,
                 "a first cell stored", p)
        err = ""
        deadline = time.monotonic() + 120
        while p.poll() is None and time.monotonic() < deadline:
            # again every 20 s, as a user presses Ctrl-C again: one signal that lands while
            # the cell runs in native code can be taken late (it failed once in 3 CI runs)
            p.send_signal(signum)
            try:
                _, err = p.communicate(timeout=20)
            except subprocess.TimeoutExpired:
                continue
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    assert p.returncode == 130, err
    assert "interrupted:" in err and "run the same command again" in err
    kept = cell_rows(out)
    assert 1 <= len(kept) < 12
    assert all(r["status"] == "passed" for r in kept.values()), kept  # none the stop made
    assert not list((out / "cells").glob(".*"))  # no half-written cell left behind
    summary = json.loads((out / "summary.json").read_text())
    assert summary["done"] == len(kept) and summary["missing"] == 12 - len(kept)
    rc = main(["campaign", str(path), "--out", str(out), "--json", str(tmp_path / "r.json"),
               "-q"])
    again = json.loads((tmp_path / "r.json").read_text())
    assert rc == 0, [(r["cell"], r["status"], r["reason"]) for r in again["rows"]
                     if r["status"] != "passed"]
    assert again["summary"]["this_run"]["cells_run"] == 12 - len(kept)
    rows = cell_rows(out)
    assert len(rows) == 12
    assert {k: rows[k] for k in kept} == kept  # the finished cells were not run again


def test_link_mavsdk_flies_each_cell_through_its_own_endpoint(tmp_path, serial):
    _, serial_out, _ = serial
    path = write_campaign(tmp_path, algorithms='["astar"]', seeds="1", winds='["0"]',
                          link='"mavsdk"')
    out = tmp_path / "out"
    assert main(["campaign", str(path), "--out", str(out), "-q"]) == 0
    (row,) = cell_rows(out).values()
    assert (row["status"], row["fly_link"], row["replay_link"]) == ("passed", "mavsdk",
                                                                   "replay")
    # the same mission as the serial run's link-none cell, uploaded by MAVSDK and flown by
    # the endpoint's vehicle, then replayed from the endpoint's own tlog
    plain = next(r for r in cell_rows(serial_out).values()
                 if (r["algorithm"], r["seed"], r["wind"]) == ("astar", 1, "0"))
    assert row["plan_length_m"] == plain["plan_length_m"]
    assert row["fly_items_reached"] == row["fly_items_total"] == plain["fly_items_total"]
    assert row["replay_min_clearance_m"] == pytest.approx(row["fly_min_clearance_m"], abs=0.05)


def test_a_scenario_whose_start_breaks_the_margin_fails_its_cells_not_the_campaign(tmp_path):
    text = (DATA / "tiny.toml").read_text().replace("cruise_speed = 8.0",
                                                    "cruise_speed = 8.0\nmargin = 50.0")
    (tmp_path / "wide.toml").write_text(text)  # the start is 50 m from the block: < 5 + 50
    path = write_campaign(tmp_path, scenarios='["wide.toml"]', algorithms='["astar"]',
                          seeds="1", winds='["0"]', stages='["plan"]')
    out = tmp_path / "out"
    assert main(["campaign", str(path), "--out", str(out), "-q"]) == 1
    (row,) = cell_rows(out).values()
    assert (row["status"], row["failed_stage"], row["optimum_m"]) == ("failed", "plan", None)
    assert "start" in row["reason"] and "margin" in row["reason"], row["reason"]


def test_a_stop_whose_interrupt_was_swallowed_stops_and_keeps_no_row_it_made(
        tmp_path, monkeypatch, capsys):
    # a KeyboardInterrupt raised where it cannot propagate (a finaliser, a callback from native
    # code) is only printed by Python, or comes back as another error: the signal's request
    # must still stop the campaign, and the cell it reached must not be stored (was: SIGTERM
    # in JSBSim's logger callback during load_model, a SystemError, the cell stored as an
    # error, and the rerun's exit status 1)
    import os

    from uavtp.campaign import engine

    run, calls = engine.run, []

    def swallowing(cell, scenario, best):
        calls.append(cell.index)
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.5)  # the handler runs here: its interrupt is caught and dropped
        except KeyboardInterrupt:
            pass
        return engine.lost_row(cell, "SystemError: <cyfunction FGFDMExec.load_model> "
                               "returned a result with an exception set")

    monkeypatch.setattr(engine, "run", lambda cells, scenarios, eng, on_row:
                        run(cells, scenarios, eng, on_row, task=swallowing))
    path = write_campaign(tmp_path, algorithms='["astar"]', stages='["plan"]')
    out = tmp_path / "out"
    assert main(["campaign", str(path), "--out", str(out), "-q"]) == 130
    assert len(calls) == 1 and cell_rows(out) == {}
    assert "interrupted: 0 of 4 cells stored" in capsys.readouterr().err
    monkeypatch.setattr(engine, "run", run)
    assert main(["campaign", str(path), "--out", str(out), "-q"]) == 0
    rows = cell_rows(out)
    assert len(rows) == 4 and all(r["status"] == "passed" for r in rows.values())
