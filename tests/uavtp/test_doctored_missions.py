"""The doctored missions of the flight-true feasibility issue (tests/flight/doctored.py):
each is refused by `uavtp check` and by the mock PX4 endpoint at upload, with the same item
and reason, and the vehicle keeps the mission it had."""

from __future__ import annotations

import json

import pytest

from flight import link as fl
from flight import mission as fm
from flight.plan_file import write_plan
from sim.px4.endpoint import Endpoint
from tests.flight.doctored import doctored
from uavtp.cli import main

CASES = doctored()


@pytest.fixture(scope="module", autouse=True)
def quiet():
    fl.quiet_mavsdk_logs()


def _write(tmp_path, d):
    good, bad = tmp_path / "good.plan", tmp_path / "bad.plan"
    write_plan(d.good, good)
    write_plan(d.bad, bad)
    return good, bad


@pytest.mark.parametrize("d", CASES, ids=[d.name for d in CASES])
def test_check_refuses_it_naming_the_item_and_the_reason(d, tmp_path, capsys):
    _, bad = _write(tmp_path, d)
    rc = main(["check", str(bad), "--scenario", d.scenario.source, "--json", "-"])
    report = json.loads(capsys.readouterr().out)
    assert rc == 1 and report["feasible"] is False
    first = next(f for f in report["findings"] if f["severity"] == "error")
    assert first["item"] == d.item and d.reason in first["message"]


@pytest.mark.parametrize("client", ["pymavlink", "mavsdk"])
@pytest.mark.parametrize("d", CASES, ids=[d.name for d in CASES])
def test_the_endpoint_refuses_it_and_keeps_the_old_mission(d, client, tmp_path, capsys):
    good, bad = _write(tmp_path, d)
    with Endpoint(d.scenario, vehicle=d.good.vehicle) as ep:
        assert main(["upload", str(good), "--url", ep.url, "--client", client,
                     "--timeout", "5"]) == 0
        capsys.readouterr()
        rc = main(["upload", str(bad), "--url", ep.url, "--client", client, "--timeout", "5"])
        err = capsys.readouterr().err
        s = ep.autopilot.server
        kept = fm.Mission(d.good.home, s.items(fm.MISSION), s.items(fm.FENCE))
    assert rc == 1 and err.count("\n") == 1
    assert err.startswith("uavtp upload: ") and d.reason in err
    assert f"item {d.item}: " in err or d.item < 0
    assert fl.verify(d.good, kept) == []
