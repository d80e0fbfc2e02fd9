"""`uavtp replay FLIGHT.tlog --scenario S [--mission M] [--json F] [--plot F]`: it agrees with
the `uavtp fly` report of the flight that wrote the log (through the endpoint or not, passing
or violating), and bad logs are one line and exit 2."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from flight.plan_file import write_plan
from planner.scenario import load_scenario
from tests.sim.helpers import mission
from tests.uavtp.test_fly_cmd import CLEAR, CLOSE, REPORT_KEYS, SCENARIO
from uavtp.cli import main

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "tests" / "data" / "tlog"
# How far the replay's smallest clearance may be from the flight's: the flight checks its
# 20 Hz samples, the replay every straight segment between the log's 10 Hz fixes (a subset
# of those samples, rounded to 1e-7 deg ~ 1 cm and 1 mm). Clearance is 1-Lipschitz, so the
# replay can only be lower than the flight's sampled minimum by what the vehicle moves in
# half a sample (at most v_max * 0.05 s / 2 = 0.3 m here) or higher by the rounding and the
# chord of two 20 Hz steps (millimetres at these accelerations): 5 cm holds both with room.
CLEARANCE_TOL = 0.05


def _files(tmp_path: Path, waypoints) -> tuple[str, str]:
    s = tmp_path / "s.toml"
    s.write_text(SCENARIO)
    p = tmp_path / "m.plan"
    write_plan(mission(load_scenario(s), waypoints), p)
    return str(p), str(s)


def _fly_then_replay(tmp_path: Path, waypoints, link: str) -> tuple[int, dict, int, dict]:
    plan, scn = _files(tmp_path, waypoints)
    tlog, fly_json, rep_json = (str(tmp_path / n) for n in ("f.tlog", "f.json", "r.json"))
    rc_fly = main(["fly", plan, "--scenario", scn, "--link", link, "--tlog", tlog, "--json",
                   fly_json, "--quiet"])
    args = ["replay", tlog, "--scenario", scn, "--json", rep_json, "--quiet"]
    if link == "none":  # such a log holds no mission transfer
        args += ["--mission", plan]
    rc_rep = main(args)
    return (rc_fly, json.loads(Path(fly_json).read_text()), rc_rep,
            json.loads(Path(rep_json).read_text()))


@pytest.mark.parametrize("link", ["none", "mavsdk"])
def test_replay_agrees_with_the_flight(tmp_path, link):
    rc_fly, f, rc_rep, r = _fly_then_replay(tmp_path, CLEAR, link)
    assert rc_fly == rc_rep == 0
    assert list(r)[:len(REPORT_KEYS)] == REPORT_KEYS and list(r)[len(REPORT_KEYS):] == ["legs"]
    assert r["link"] == "replay" and r["vehicle"] == f["vehicle"] == "multirotor"
    for k in ("completed", "crashed", "items_reached", "items_total", "violations"):
        assert r[k] == f[k], k
    assert r["items_reached"] == 5
    assert r["min_clearance_m"] == pytest.approx(f["min_clearance_m"], abs=CLEARANCE_TOL)
    assert r["sim_time_s"] == pytest.approx(f["sim_time_s"], abs=0.1)
    assert r["max_ground_speed_mps"] == pytest.approx(f["max_ground_speed_mps"], abs=0.01)
    assert r["track_rms_m"] == pytest.approx(f["track_rms_m"], abs=0.02)
    assert [leg["item"] for leg in r["legs"]] == [0, 2, 3, 4]
    assert [leg["command"] for leg in r["legs"]] == ["takeoff", "waypoint", "waypoint", "land"]


def test_replay_agrees_on_a_violating_flight(tmp_path, capsys):
    rc_fly, f, rc_rep, r = _fly_then_replay(tmp_path, CLOSE, "none")
    assert rc_fly == rc_rep == 1
    assert f["completed"] and r["completed"] and r["items_reached"] == f["items_reached"]
    assert [v["kind"] for v in r["violations"]] == [v["kind"] for v in f["violations"]] == \
        ["clearance"]
    assert r["violations"][0]["t"] == pytest.approx(f["violations"][0]["t"], abs=0.1)
    assert "obstacle #1 (box, hangar)" in r["violations"][0]["detail"]
    # along y = 55, 5 m south of the hangar's nodes at y = 60
    assert r["min_clearance_m"] == pytest.approx(f["min_clearance_m"], abs=CLEARANCE_TOL)
    assert r["min_clearance_m"] == pytest.approx(5.0, abs=0.3)
    capsys.readouterr()
    plan, scn = str(tmp_path / "m.plan"), str(tmp_path / "s.toml")
    assert main(["replay", str(tmp_path / "f.tlog"), "--scenario", scn, "--mission",
                 plan]) == 1
    out = capsys.readouterr().out
    assert "clearance" in out and out.strip().splitlines()[-1] == "FAIL: 1 violation"


def test_the_stored_log_prints_its_legs_and_draws_the_plot(tmp_path, capsys):
    png = tmp_path / "r.png"
    assert main(["replay", str(DATA / "paper_3d_mavsdk.tlog"), "--scenario",
                 str(ROOT / "missions" / "paper_3d.toml"), "--plot", str(png)]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert "mission from the log: completed" in out[0]
    assert out[1].startswith("  items 8/8")
    assert out[-1] == "PASS: every check holds"
    assert sum(1 for line in out if "waypoint" in line) == 5
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_json_to_stdout_only(capsys):
    assert main(["replay", str(DATA / "fw_strip_none.tlog"), "--scenario",
                 str(DATA / "fw_strip.toml"), "--mission", str(DATA / "fw_strip.plan"),
                 "--json", "-"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["vehicle"] == "fixed-wing" and r["items_reached"] == 6 and len(r["legs"]) == 5


def _bad(tmp_path: Path, name: str, data: bytes | None) -> str:
    p = tmp_path / name
    if data is not None:
        p.write_bytes(data)
    return str(p)


@pytest.mark.parametrize("name, data, says", [
    ("missing.tlog", None, "no such file"),
    ("empty.tlog", b"", "empty file"),
    ("text.tlog", b"this is not a telemetry log\n" * 40, "not a MAVLink telemetry log"),
    ("noise.tlog", bytes((i * 7919 + 13) % 251 for i in range(20000)),
     "not a MAVLink telemetry log"),
    ("cut.tlog", (DATA / "fw_strip_none.tlog").read_bytes()[:50011], "truncated"),
    ("nomission.tlog", (DATA / "fw_strip_none.tlog").read_bytes(), "give it with --mission"),
])
def test_bad_logs_are_one_line_and_exit_2(tmp_path, capsys, name, data, says):
    path = _bad(tmp_path, name, data)
    rc = main(["replay", path, "--scenario", str(DATA / "fw_strip.toml")])
    cap = capsys.readouterr()
    err = cap.err.strip().splitlines()
    assert rc == 2 and cap.out == ""
    assert len(err) == 1 and err[0].startswith(f"uavtp replay: {path}: ") and says in err[0]


def test_bad_outputs_and_arguments(tmp_path, capsys):
    log = str(DATA / "fw_strip_none.tlog")
    scn = str(DATA / "fw_strip.toml")
    assert main(["replay", log, "--scenario", scn, "--json", str(tmp_path / "no" / "r.json")]) \
        == 2
    assert "does not exist" in capsys.readouterr().err
    with pytest.raises(SystemExit) as e:
        main(["replay", log])
    assert e.value.code == 2
