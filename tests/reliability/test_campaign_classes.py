"""The fast part of the campaign's systematic classes (issue 15, "Done when"): a fixed
selection of each class's cases through the class's own runner must give no crash, no hang,
no invalid outcome (no lost file, no lock-out, no mixed mission, no misaddressed answer).
``python -m reliability.fuzz`` runs every case of every class."""

from __future__ import annotations

import os

import pytest

from flight.link import quiet_mavsdk_logs
from reliability import (
    addressed_replies,
    concurrent_uploads,
    fuzz,
    long_flight,
    numeric_extremes,
    peer_load,
    permissions,
    signed_abuse,
    special_inputs,
    write_faults,
)
from reliability.outcomes import Tally


@pytest.fixture(scope="module", autouse=True)
def quiet():
    quiet_mavsdk_logs()


def run(name: str, cases: list, folder) -> Tally:
    tally = Tally(name)
    runner = fuzz.SYSTEMATIC[name][1](tally, folder)
    try:
        for case in cases:
            runner(case)
    finally:
        getattr(runner, "close", lambda: None)()
    assert tally.tried + sum(v for k, v in tally.notes.items() if "skipped" in k) == \
        len(cases)
    assert tally.failures == 0, tally.examples
    return tally


def test_writes_killed_or_failing_mid_way_lose_no_file(tmp_path):
    every = write_faults.cases()
    half = {w.name: write_faults.sizes_cached()[w.name] // 2 for w in write_faults.WRITERS}
    chosen = [c for c in every if (c.fault in ("kill", "efbig") and c.at == half[c.writer])
              or (c.fault == "kill-9" and c.at in (-1, 5)) or
              (c.fault == "enospc" and c.at == 0)]
    t = run("writes", chosen, tmp_path)
    assert t.notes["writers killed"] >= 2 * len(write_faults.WRITERS)
    assert t.notes["files lost"] == 0


def test_devices_and_fifos_are_refused_by_every_reader(tmp_path):
    t = run("devices", special_inputs.cases(), tmp_path)
    assert t.counts["clean"] >= len(special_inputs.READERS) * 12  # all but a few


def test_numeric_extremes_in_every_format(tmp_path):
    run("extremes", fuzz.sample(numeric_extremes.cases(), 120, 15), tmp_path)


@pytest.mark.skipif(os.geteuid() != 0, reason="switching to nobody needs root")
def test_as_another_user_every_forbidden_file_is_one_line(tmp_path):
    chosen = [c for c in permissions.cases() if c.situation in
              ("folder not enterable", "read-only folder", "read-only file",
               "unreadable file", "map unreadable")]
    t = run("permissions", chosen, tmp_path)
    assert t.counts["clean"] == len(chosen)


def test_signed_frame_abuse_locks_nobody_out(tmp_path):
    t = run("signing", signed_abuse.cases(), tmp_path)
    assert t.notes["abusive frames"] > 10_000 and t.notes["lock-outs"] == 0


def test_concurrent_uploaders_never_leave_a_mix(tmp_path):
    chosen = [c for c in concurrent_uploads.cases() if c.seed < 3 and c.items == 8]
    t = run("uploaders", chosen, tmp_path)
    assert t.notes["uploads refused while another ran"] > 0 and t.notes["mixed"] == 0


def test_replies_reach_only_the_station_that_asked(tmp_path):
    t = run("replies", addressed_replies.cases(), tmp_path)
    assert t.notes["misaddressed"] == 0 and t.notes["lock-outs"] == 0


def test_floods_take_no_clients_place(tmp_path):
    chosen = [peer_load.FloodCase(300, "unsigned", False),
              peer_load.FloodCase(300, "unsigned", True),
              peer_load.FloodCase(500, "forged", True)]
    t = run("floods", chosen, tmp_path)
    assert t.notes["turned away"] > 0 and t.notes["evicted"] == 0


def test_a_slow_check_under_a_large_upload_stops_no_heartbeat(tmp_path):
    chosen = [peer_load.UploadCase(105, "pymavlink", True), peer_load.UploadCase(2506, "mavsdk")]
    t = run("large-uploads", chosen, tmp_path)
    assert t.notes["checks over the budget (told: upload it again)"] >= 1


def test_a_served_vehicle_s_memory_stays_flat_over_a_two_hour_loiter(tmp_path):
    t = run("long-flights", [long_flight.LongFlightCase(2.0)], tmp_path)
    assert t.notes["simulated hours flown"] >= 2
    assert t.notes["largest growth MB"] <= long_flight.GROWTH_LIMIT_MB
