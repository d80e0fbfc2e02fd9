"""Signing lock-outs without the key (issue 15, point 1): frames that fail verification change
no state, a timestamp may be at most a minute ahead of the vehicle's clock, and the vehicle's
own timestamps follow the wall clock. Each case ends with the real signed client served."""

from __future__ import annotations

import pytest

from flight import mission as fm
from flight.mission_protocol import MissionClient, connect, mav
from reliability.endpoint_target import base_mission, endpoint_scenario
from reliability.raw_gcs import RawGcs, pack_signed, read_all, taken
from sim.px4.endpoint import Endpoint
from sim.px4.signing import (
    BAD_SIGNATURE,
    FUTURE,
    OK,
    REPLAYED,
    TOO_OLD,
    SignatureCheck,
    signing_timestamp,
)

KEY = bytes(range(40, 72))
WRONG = bytes(32)
DAY = 86_400 * 100_000  # signing ticks


@pytest.fixture(scope="module")
def scn():
    return endpoint_scenario()


def _signed_upload(ep, scn) -> None:
    """The real ground station (255/190, signed) uploads the base mission."""
    conn, target = connect(ep.url, timeout_s=5)
    try:
        conn.setup_signing(KEY, sign_outgoing=True)
        MissionClient(conn, target).upload(base_mission(scn).items)
    finally:
        conn.close()


def test_forged_frames_on_every_link_id_do_not_lock_the_real_client_out(scn):
    with Endpoint(scn, signing_key=KEY) as ep:
        forger = RawGcs(ep.port, 255, 190)
        try:
            before = taken(ep)
            for link_id in range(256):  # wrong key, timestamp near the 48-bit end
                forger.mav.signing.secret_key = WRONG
                forger.mav.signing.sign_outgoing = True
                forger.mav.signing.link_id = link_id
                forger.send(mav.MAVLink_mission_count_message(1, 1, 3, 0), stamp=2**48 - 10)
            assert read_all(ep, before, 256)
        finally:
            forger.close()
        assert ep.refused["MISSION_COUNT"] == 256 and ep.autopilot.server.upload is None
        _signed_upload(ep, scn)
        assert len(ep.autopilot.server.items(fm.MISSION)) == len(base_mission(scn).items)


def test_a_signed_frame_dated_a_day_ahead_locks_nobody_out(scn):
    with Endpoint(scn, signing_key=KEY) as ep:
        early = RawGcs(ep.port, 255, 190, key=KEY)
        try:
            before = taken(ep)
            early.send(mav.MAVLink_command_long_message(1, 1, mav.MAV_CMD_REQUEST_MESSAGE, 0,
                                                        148.0, 0, 0, 0, 0, 0, 0),
                       stamp=signing_timestamp() + DAY)
            assert read_all(ep, before, 1)
            assert ep.stats["commands"] == 0  # refused, not obeyed
            # the same stream at the right time, and a new client, are served
            early.mav.signing.timestamp = signing_timestamp()
            assert early.ping()
        finally:
            early.close()
        _signed_upload(ep, scn)
        assert len(ep.autopilot.server.items(fm.MISSION)) == len(base_mission(scn).items)


def test_a_replayed_frame_is_refused_and_the_stream_goes_on(scn):
    with Endpoint(scn, signing_key=KEY) as ep:
        gcs = RawGcs(ep.port, 250, 190, key=KEY, link_id=3)
        try:
            frame = gcs.frame(mav.MAVLink_command_long_message(
                1, 1, mav.MAV_CMD_REQUEST_MESSAGE, 0, 148.0, 0, 0, 0, 0, 0, 0))
            gcs.send_frames([frame])
            assert gcs.wait(lambda m: m.get_type() == "COMMAND_ACK") is not None
            before = taken(ep)
            gcs.send_frames([frame])  # captured and sent again
            assert read_all(ep, before, 1)
            assert ep.stats["commands"] == 1
            assert gcs.ping()
        finally:
            gcs.close()


def test_an_endpoint_up_for_minutes_still_serves_a_new_signed_client(scn):
    # pymavlink adds 1 (10 us) per message to the timestamp it signs with: after a minute of
    # 100 messages a second the vehicle's timestamps are a minute behind the clock, and a new
    # signed client takes every message of the vehicle for a stale stream
    with Endpoint(scn, signing_key=KEY) as ep:
        ep.conn.mav.signing.timestamp -= 120 * 100_000  # two minutes of uptime
        conn, target = connect(ep.url, timeout_s=5)
        try:
            conn.setup_signing(KEY, sign_outgoing=True)
            MissionClient(conn, target).upload(base_mission(scn).items)
        finally:
            conn.close()


def test_the_checks_change_no_state_for_a_frame_that_fails():
    now = 1_800_000_000.0
    check = SignatureCheck(KEY, clock=lambda: now)
    hb = mav.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3)
    t = signing_timestamp(now)
    assert check.verify(pack_signed(hb, KEY, t + 61 * 100_000)) == FUTURE
    assert check.verify(pack_signed(hb, KEY, t - 61 * 100_000)) == TOO_OLD
    assert check.verify(pack_signed(hb, WRONG, 2**48 - 10)) == BAD_SIGNATURE
    assert check.streams == {}  # nothing learnt from three refusals
    frame = pack_signed(hb, KEY, t)
    assert check.verify(frame) == OK and check.verify(frame) == REPLAYED
    assert check.verify(pack_signed(hb, KEY, t + 59 * 100_000)) == OK  # within the minute
    assert dict(check.streams) == {(0, 255, 190): t + 59 * 100_000}
