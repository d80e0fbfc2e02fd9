"""`uavtp upload`: upload with MAVSDK or pymavlink, download again, compare."""

from __future__ import annotations

import json
import socket
from dataclasses import replace

import pytest

from flight import mission as fm
from flight.feasibility import validator
from flight.mission import from_plan
from flight.plan_file import write_plan
from tests.flight.helpers import PAPER_3D_PATH, QGC, box_scenario, known_result, paper_3d
from tests.flight.vehicle_peer import VehiclePeer
from uavtp.cli import main

CLIENTS = ["mavsdk", "pymavlink"]


@pytest.fixture(scope="module")
def plan(tmp_path_factory):
    p = tmp_path_factory.mktemp("up") / "m.plan"
    write_plan(from_plan(known_result(PAPER_3D_PATH), paper_3d()), p)
    return p


@pytest.mark.parametrize("client", CLIENTS)
def test_upload_and_verify(plan, tmp_path, capsys, client):
    js = tmp_path / "up.json"
    with VehiclePeer() as peer:
        rc = main(["upload", str(plan), "--url", peer.url, "--client", client,
                   "--timeout", "5", "--json", str(js)])
        assert rc == 0
        assert [len(peer.server.items(t)) for t in (0, 1, 2)] == [9, 14, 0]
    out = capsys.readouterr().out
    assert f"uploaded 9 mission items, 14 fence items, 0 rally points to {peer.url} with " \
           f"{client}" in out and out.rstrip().endswith("identical")
    r = json.loads(js.read_text())
    assert r["verified"] is True and r["differences"] == [] and r["client"] == client
    assert (r["items"], r["fence_items"], r["rally_points"]) == (9, 14, 0)
    assert set(r["upload_s"]) == set(r["download_s"]) == {"mission", "fence", "rally"}


@pytest.mark.parametrize("client", CLIENTS)
def test_mismatch_after_upload_exits_1(plan, capsys, client):
    with VehiclePeer() as peer:
        s = peer.server

        def corrupt(mt, items):  # a vehicle that stores what it was not sent
            if mt == fm.MISSION and items:
                s.stored[mt] = (replace(items[0], z=items[0].z + 1.0),) + items[1:]

        s.on_change = corrupt
        rc = main(["upload", str(plan), "--url", peer.url, "--client", client,
                   "--timeout", "5"])
    err = capsys.readouterr().err
    assert rc == 1 and err.count("\n") == 1
    assert err == ("uavtp upload: the vehicle's copy differs from the upload: "
                   "mission item 0: z 20 -> 21\n")


@pytest.mark.parametrize("client", CLIENTS)
def test_rejected_upload_exits_1_with_the_reason(tmp_path, capsys, client):
    scn = box_scenario()
    m = from_plan(known_result([[0, 0, 20], [0, 80, 40], [100, 100, 20]]), scn)
    items = list(m.items)
    items[3] = replace(items[3], z=60.0)
    p = tmp_path / "high.plan"
    write_plan(replace(m, items=tuple(items)), p)
    with VehiclePeer(validator=validator(m.home, scn)) as peer:
        rc = main(["upload", str(p), "--url", peer.url, "--client", client, "--timeout", "5"])
        assert peer.server.items(fm.MISSION) == ()
    err = capsys.readouterr().err
    assert rc == 1 and err.count("\n") == 1
    assert err.startswith("uavtp upload: mission upload ")
    assert err.rstrip().endswith("item 3: the leg to item 3 reaches 60 m, above h_max 50 m")


@pytest.mark.parametrize("client", CLIENTS)
def test_no_vehicle_exits_1(plan, capsys, client):
    silent = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    silent.bind(("127.0.0.1", 0))
    try:
        url = f"udpout:127.0.0.1:{silent.getsockname()[1]}"
        assert main(["upload", str(plan), "--url", url, "--client", client,
                     "--timeout", "0.3"]) == 1
    finally:
        silent.close()
    err = capsys.readouterr().err
    assert err.startswith(f"uavtp upload: no vehicle heartbeat on {url} within 0.3 s")


def test_bad_input_exits_2(tmp_path, capsys):
    p = tmp_path / "bad.plan"
    p.write_text('{"fileType": "Plan", "version": 1, "mission": []}')
    assert main(["upload", str(p), "--timeout", "0.3"]) == 2
    assert capsys.readouterr().err == \
        f"uavtp upload: {p}: mission: must be an object, got an array\n"
    assert main(["upload", str(QGC / "simple_square.plan"), "--timeout", "0"]) == 2
    with pytest.raises(SystemExit) as e:  # argparse refuses the choice
        main(["upload", str(QGC / "simple_square.plan"), "--client", "qgc"])
    assert e.value.code == 2
