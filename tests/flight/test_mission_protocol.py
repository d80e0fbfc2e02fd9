"""The vehicle-side mission protocol state machine, fed real MAVLink frames and a fake clock."""

from __future__ import annotations

import threading

import pytest

from flight import mission_protocol as mp
from flight import mission_server as ms
from flight.mission import FENCE, MISSION, RALLY, MissionItem, resequence
from flight.mission_protocol import MissionServer, StatusTexts, mav

GCS = (255, 190)
_enc = mav.MAVLink(None, srcSystem=GCS[0], srcComponent=GCS[1])
_dec = mav.MAVLink(None)


def wire(msg, src=GCS):
    """``msg`` packed and parsed again, as it arrives from ``src`` over a link."""
    enc = _enc if src == GCS else mav.MAVLink(None, srcSystem=src[0], srcComponent=src[1])
    return _dec.decode(bytearray(msg.pack(enc)))


def items(n: int, mission_type: int = MISSION, z0: float = 10.0):
    return resequence([MissionItem(0, 6, 16, param2=2.0, x=473977420 + 100 * k,
                                   y=85455940 + 50 * k, z=z0 + k, mission_type=mission_type)
                       for k in range(n)], mission_type)


def names(out):
    return [m.get_type() for m in out]


def count(n, mt=MISSION, src=GCS):
    return wire(mav.MAVLink_mission_count_message(1, 1, n, mt), src)


def item(it, src=GCS):
    return wire(mp.item_msg(it, (1, 1)), src)


def upload(server, its, t=0.0):
    out = server.handle(count(len(its), its[0].mission_type if its else MISSION), t)
    for it in its:
        assert names(out)[-1] == "MISSION_REQUEST_INT" and out[-1].seq == it.seq
        out = server.handle(item(it), t)
    return out


def test_upload_accepted_with_repeated_final_ack():
    s = MissionServer()
    its = items(3)
    out = upload(s, its)
    assert names(out) == ["MISSION_ACK"] and out[0].type == mp.ACCEPTED
    assert (out[0].target_system, out[0].target_component) == GCS
    assert all(a.same_as(b) for a, b in zip(s.items(MISSION), its, strict=True))
    assert s.tick(0.5) == []
    acks = s.tick(0.76) + s.tick(1.0) + s.tick(1.51) + s.tick(5.0)
    assert names(acks) == ["MISSION_ACK", "MISSION_ACK"]  # three in all, 0.75 s apart
    assert s.next_deadline() is None


def test_rerequest_after_silence_then_give_up_keeping_the_old_mission():
    # PX4's timers: the item asked again every 250 ms, the upload given up 5 s after the
    # partner last sent a part of it
    s = MissionServer()
    old = items(2)
    upload(s, old)
    s.tick(10.0)
    out = s.handle(count(4), 20.0)
    assert names(out) == ["MISSION_REQUEST_INT"] and out[0].seq == 0
    s.handle(item(items(4)[0]), 20.0)
    assert s.tick(20.2) == []  # less than 250 ms of silence
    t, seen = 20.0, []
    for _ in range(19):
        t += 0.26
        out = s.tick(t)
        seen += [(m.get_type(), m.seq) for m in out]
    assert seen == [("MISSION_REQUEST_INT", 1)] * 19 and s.rerequests == 19
    assert s.next_deadline() == pytest.approx(25.0)  # not later than 5 s after the item
    assert s.tick(24.99) == []
    out = s.tick(25.0)
    assert names(out)[-1] == "MISSION_ACK" and out[-1].type == mp.OPERATION_CANCELLED
    assert names(out)[0] == "STATUSTEXT"
    assert out[0].text == "mission upload cancelled: no item 1 in 5 s"
    assert s.upload is None
    assert all(a.same_as(b) for a, b in zip(s.items(MISSION), old, strict=True))


def test_a_duplicate_item_shows_the_partner_is_there_and_keeps_the_upload():
    s = MissionServer()
    s.handle(count(3), 0.0)
    s.handle(item(items(3)[0]), 0.0)
    for k in range(1, 8):  # every second the partner sends item 0 again, never item 1
        s.tick(k - 0.5)
        s.handle(item(items(3)[0]), float(k))
    assert s.upload is not None and len(s.upload.items) == 1
    out = s.tick(7.0 + 5.0)
    assert names(out)[-1] == "MISSION_ACK" and out[-1].type == mp.OPERATION_CANCELLED


def test_rejected_upload_says_why_and_changes_nothing():
    reason = "item 4: altitude 250 m is above h_max 200 m, which is the scenario's ceiling"
    calls = []

    def validate(mt, its):
        calls.append((mt, len(its)))
        return (mp.INVALID_PARAM7, reason) if its[-1].z > 12 else (mp.ACCEPTED, "")

    s = MissionServer(validate)
    good = items(3)
    assert upload(s, good)[-1].type == mp.ACCEPTED
    out = upload(s, items(5), t=10.0)
    assert names(out) == ["STATUSTEXT", "STATUSTEXT", "MISSION_ACK"]  # 76 bytes: 2 chunks
    assert out[-1].type == mp.INVALID_PARAM7
    texts = StatusTexts()
    for m in out[:2]:
        texts.add(wire(m, (1, 1)))
    assert texts.texts == [reason]
    assert calls == [(MISSION, 3), (MISSION, 5)]
    assert all(a.same_as(b) for a, b in zip(s.items(MISSION), good, strict=True))


def test_duplicates_are_ignored_and_a_lost_final_ack_is_resent():
    s = MissionServer()
    its = items(3)
    s.handle(count(3), 0.0)
    s.handle(item(its[0]), 0.0)
    assert s.handle(item(its[0]), 0.01) == []  # duplicate: the timer asks again if needed
    assert s.handle(item(its[2]), 0.02) == []  # skipped ahead: ignored
    s.handle(item(its[1]), 0.03)
    out = s.handle(item(its[2]), 0.04)
    assert out[-1].type == mp.ACCEPTED
    again = s.handle(item(its[2]), 0.5)  # the client did not get the ACK and resends
    assert names(again) == ["MISSION_ACK"] and again[0].type == mp.ACCEPTED


def test_final_ack_repeats_stop_once_the_partner_moves_on():
    s = MissionServer()
    upload(s, items(2))
    out = s.handle(wire(mav.MAVLink_mission_request_list_message(1, 1, MISSION)), 0.01)
    assert names(out) == ["MISSION_COUNT"]
    assert s.tick(0.8) + s.tick(1.6) == []  # no stale ACK in the middle of the download


def test_one_transfer_at_a_time_and_no_space():
    s = MissionServer(capacity=10)
    s.handle(count(3), 0.0)
    other = s.handle(count(2, src=(200, 1)), 0.1)
    assert names(other) == ["STATUSTEXT", "MISSION_ACK"] and other[1].type == mp.DENIED
    assert (other[1].target_system, other[1].target_component) == (200, 1)
    texts = StatusTexts()
    texts.add(wire(other[0], (1, 1)))
    assert texts.texts == ["mission upload denied: another upload runs"]
    s.tick(10)  # the first one times out eventually
    big = s.handle(count(11), 20.0)
    assert big[0].type == mp.NO_SPACE


def test_download_serves_a_snapshot():
    s = MissionServer()
    its = items(3)
    upload(s, its)
    s.tick(5.0)
    out = s.handle(wire(mav.MAVLink_mission_request_list_message(1, 1, MISSION)), 6.0)
    assert names(out) == ["MISSION_COUNT"] and out[0].count == 3
    upload(s, items(1), t=6.1)  # a new mission arrives while the download runs
    got = []
    for k in range(3):
        out = s.handle(wire(mav.MAVLink_mission_request_int_message(1, 1, k, MISSION)), 6.2)
        got.append(mp.item_from_msg(wire(out[0], (1, 1))))
    assert all(a.same_as(b) for a, b in zip(got, its, strict=True))
    bad = s.handle(wire(mav.MAVLink_mission_request_int_message(1, 1, 7, MISSION)), 6.3)
    assert bad[0].type == mp.INVALID_SEQUENCE
    s.handle(wire(mav.MAVLink_mission_ack_message(1, 1, 0, MISSION)), 6.4)
    out = s.handle(wire(mav.MAVLink_mission_request_list_message(1, 1, MISSION)), 6.5)
    assert out[0].count == 1


def test_fence_rally_clear_and_current():
    s = MissionServer()
    upload(s, items(4))
    upload(s, items(5, FENCE), t=1.0)
    upload(s, items(2, RALLY), t=2.0)
    assert [len(s.items(t)) for t in (MISSION, FENCE, RALLY)] == [4, 5, 2]
    out = s.handle(wire(mav.MAVLink_mission_set_current_message(1, 1, 2)), 3.0)
    assert names(out) == ["MISSION_CURRENT"] and (out[0].seq, out[0].total) == (2, 4)
    served = s.handle(wire(mav.MAVLink_mission_request_int_message(1, 1, 2, MISSION)), 3.1)
    assert served[0].current == 1  # as PX4: the vehicle reports its current item
    assert names(s.handle(wire(mav.MAVLink_mission_set_current_message(1, 1, 9)), 3.2)) == \
        ["STATUSTEXT"]
    out = s.handle(wire(mav.MAVLink_mission_clear_all_message(1, 1, FENCE)), 4.0)
    assert out[0].type == mp.ACCEPTED and s.items(FENCE) == () and len(s.items(RALLY)) == 2
    s.handle(wire(mav.MAVLink_mission_clear_all_message(1, 1, 255)), 5.0)
    assert [len(s.items(t)) for t in (MISSION, FENCE, RALLY)] == [0, 0, 0]
    assert upload(s, [], t=6.0)[0].type == mp.ACCEPTED  # count 0 is a valid (empty) upload


def test_messages_for_another_vehicle_are_ignored():
    s = MissionServer()
    assert s.handle(wire(mav.MAVLink_mission_count_message(7, 1, 3, MISSION)), 0.0) == []
    assert s.upload is None


@pytest.mark.parametrize("n", [10, 50, 100, 120])
def test_statustext_chunks(n):
    text = "".join(chr(ord("a") + k % 26) for k in range(n))
    msgs = mp.statustext_msgs(text, 3, 9)
    assert len(msgs) == (1 if n <= 50 else n // 50 + 1)
    texts = StatusTexts()
    for m in msgs:
        texts.add(wire(m, (1, 1)))
    assert texts.texts == [text]


def test_result_text():
    assert mp.result_text(12) == "MAV_MISSION_INVALID_PARAM7 (z / altitude is invalid)"
    assert mp.result_text(14).startswith("MAV_MISSION_DENIED")


# -- partners, answers, background checks (issue 15) ----------------------------------------
A, B = ("127.0.0.1", 5000), ("127.0.0.1", 5001)  # two ground stations with the same ids


def test_a_partner_is_its_address_and_its_ids():
    s = MissionServer()
    its, other = items(4), items(4, z0=50.0)
    assert names(s.handle(count(4), 0.0, A)) == ["MISSION_REQUEST_INT"]
    s.handle(item(its[0]), 0.0, A)
    denied = s.handle(count(4), 0.1, B)  # same ids, another address
    assert names(denied)[-1] == "MISSION_ACK" and denied[-1].type == mp.DENIED
    assert s.handle(item(other[1]), 0.1, B) == []  # not its transfer
    for it in its[1:]:
        out = s.handle(item(it), 0.2, A)
    assert out[-1].type == mp.ACCEPTED
    assert all(a.same_as(b) for a, b in zip(s.items(MISSION), its, strict=True))


def test_timer_messages_say_whom_they_are_for():
    s = MissionServer()
    s.handle(count(3), 0.0, A)
    assert [(to, m.get_type()) for to, m in s.tick_addressed(0.3)] == \
        [(A, "MISSION_REQUEST_INT")]
    with s.heard_from(B):  # (for callers that reach handle() through another object)
        s.handle(count(2, src=(200, 1)), 0.4)
    assert s.upload.partner == (A, *GCS)


def test_a_cancel_or_a_new_transfer_ends_the_partners_upload_without_a_word():
    s = MissionServer()
    s.handle(count(3), 0.0, A)
    assert s.handle(wire(mav.MAVLink_mission_ack_message(1, 1, mp.OPERATION_CANCELLED, 0)),
                    0.1, A) == []
    assert s.upload is None and s.tick(5.0) == []  # no late OPERATION_CANCELLED
    s.handle(count(3), 6.0, A)
    out = s.handle(wire(mav.MAVLink_mission_request_list_message(1, 1, MISSION)), 6.1, A)
    assert names(out) == ["MISSION_COUNT"] and s.upload is None and s.tick(10.0) == []


def test_download_snapshots_are_bounded():
    s = MissionServer()
    upload(s, items(2))
    for k in range(3 * ms.MAX_DOWNLOADS):
        s.handle(wire(mav.MAVLink_mission_request_list_message(1, 1, MISSION), (100 + k, 1)),
                 1.0)
    assert len(s._downloads) == ms.MAX_DOWNLOADS


def _gated(gate):
    def validate(mt, its):
        assert gate.wait(10.0)
        return (mp.ACCEPTED, "")
    return validate


def test_a_check_in_the_background_answers_when_it_is_done():
    gate = threading.Event()
    s = MissionServer(_gated(gate), check_budget_s=1.0)
    old, new = items(2), items(3, z0=40.0)
    s.stored[MISSION] = tuple(old)
    assert upload(s, new, t=0.0) == []  # complete: the check runs, no answer yet
    assert s.checking and s.tick_addressed(0.5) == [] and s.items(MISSION) == tuple(old)
    assert names(s.handle(count(5, src=(200, 1)), 0.6)) == ["STATUSTEXT", "MISSION_ACK"]
    gate.set()
    assert s._check.job.wait(5.0)
    out = s.tick_addressed(0.7)
    assert [(to, m.get_type()) for to, m in out] == [(None, "MISSION_ACK")]
    assert out[0][1].type == mp.ACCEPTED and not s.checking
    assert all(a.same_as(b) for a, b in zip(s.items(MISSION), new, strict=True))


def test_a_check_over_the_budget_is_denied_and_answers_the_same_list_later():
    gate = threading.Event()
    s = MissionServer(_gated(gate), check_budget_s=1.0)
    new = items(3, z0=40.0)
    upload(s, new, t=0.0)
    out = s.tick(1.01)
    assert names(out) == ["STATUSTEXT", "MISSION_ACK"] and out[-1].type == mp.DENIED
    texts = StatusTexts()
    texts.add(wire(out[0], (1, 1)))
    assert mp.check_pending(texts.texts[0]) and s.slow_checks == 1
    gate.set()
    assert s._check.job.wait(5.0)
    s.tick(1.1)
    assert s.items(MISSION) == () and not s.checking  # its uploader was told it failed
    out = upload(s, new, t=2.0)  # the same list again: the verdict at once
    assert out[-1].type == mp.ACCEPTED and len(s.items(MISSION)) == 3


def test_a_validator_that_raises_refuses_the_list():
    def broken(mt, its):
        raise ValueError("no")
    s = MissionServer(broken, check_budget_s=1.0)
    upload(s, items(2))
    assert s._check.job.wait(5.0)
    out = s.tick(0.1)
    assert out[-1].type == mp.ERROR and s.items(MISSION) == ()
